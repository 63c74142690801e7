//! zfd's elementary functions: `sin`/`cos` (one angle, and two angles in
//! the two lanes of an SIMD register), `exp` and angle wrapping, for the
//! dynamics (`zfd-core`) and the motor model and current loop (`zfd-pmsm`).
//!
//! `#![no_std]`, no allocation: what a drive's microcontroller builds.
//!
//! They are hand-written because they are measurably faster on the hot
//! paths than the `libm` calls they replace, with the same (FreeBSD msun)
//! kernels and within 1 ulp of `libm` (each module's tests check it
//! against `libm` over sweeps and at the hard points):
//!
//! * [`sincos()`]: a branch-free quadrant pick (the electrical angle of a
//!   current loop sweeps every quadrant, mispredicting `libm`'s branches);
//! * [`sincos2()`], [`cos_sin_all`]: two joint angles at once, which cut the
//!   closed-form model's tau from 28.7 to 26.4 ns and made room for its
//!   two-lane evaluation (20.5 ns; figures of the session that wrote it,
//!   `closed_form_count min-tau-inline 2000000`, examples of zfd-core);
//! * [`exp()`]: table-driven and inlined (the C library's `exp` through the
//!   PLT was 9 % of a control tick, by perf, when it was introduced);
//! * [`wrap_angle`]: into `[-pi, pi)` with an inlined `floor`.
//!
//! Beyond their fast ranges (and for infinities and NaN) each falls back to
//! `libm`.

#![cfg_attr(not(test), no_std)]

mod angle;
mod exp;
mod msun;
mod sincos;
mod sincos2;

pub use angle::wrap_angle;
pub use exp::exp;
pub use sincos::{sincos, sincos_wrapped};
pub use sincos2::{cos_sin_all, sincos2};
