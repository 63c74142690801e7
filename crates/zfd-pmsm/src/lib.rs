//! # zfd-pmsm: the joint motors of a collaborative arm
//!
//! The motor side of zero-force drag, usable on its own and on a drive's
//! microcontroller: a permanent-magnet synchronous motor (PMSM) in the rotor
//! (dq) frame integrated with classic RK4, the Clarke and Park transforms, and
//! a field-oriented (FOC) current loop. `no_std` without the default `std`
//! feature (math through [`libm`]); nothing allocates.
//!
//! ## Model
//!
//! State `(id, iq, w, theta)`, inputs `(ud, uq, TL)`:
//!
//! ```text
//! Ld did/dt = -Rs id + np w Lq iq + ud
//! Lq diq/dt = -Rs iq - np w Ld id - np w psi + uq
//! J  dw/dt  = Te - TL - b w
//! Te        = 1.5 np ((Ld - Lq) id iq + psi iq)
//! dtheta/dt = w
//! ```
//!
//! Two couplings: a free rotor with its own inertia ([`Pmsm::step`]), or the
//! mechanical speed imposed from outside ([`Pmsm::step_imposed_speed`]; the
//! arm's gearbox ties motor and link; locked rotor is `w = 0`). An outer
//! integrator that couples the motor currents with the arm calls
//! [`Pmsm::current_derivative`] (currents' derivative at an imposed `w`) and
//! [`Pmsm::torque`] in its own stages; [`Pmsm::derivative`] is the full
//! free-rotor state derivative.
//!
//! [`step_motors`] steps several motors at once (same result, interleaved
//! for speed).
//!
//! Integration: classic RK4 with [`Rk4`]`::new(period, substeps)`, inputs held
//! constant over the period (zero-order hold, as an inverter applies one
//! period's voltage). [`Pmsm::step_with_input_fn`] evaluates inputs given as
//! functions of time at the RK4 stage times instead.
//!
//! Power ([`Pmsm::input_power`], [`Pmsm::copper_loss`],
//! [`Pmsm::mechanical_power`], [`Pmsm::magnetic_energy`]):
//! `P_in = 1.5 (ud id + uq iq) = 1.5 Rs (id^2 + iq^2) + Te w + d/dt [1.5 x 1/2 (Ld id^2 + Lq iq^2)]`;
//! [`Pmsm::step_with_energy`] integrates the terms with the state.
//!
//! ## Conventions
//!
//! - SI units throughout: V, A, ohm, H, Wb, N m, kg m^2, rad, rad/s, s, W, J.
//! - `w` and `theta` are **mechanical** (rotor) speed and angle; the
//!   electrical ones are `np w` and `theta_e = np theta` ([`electrical_angle`]
//!   wraps it into `[-pi, pi)`). `theta` in the state is not wrapped.
//! - Transforms are **amplitude-invariant**: a balanced set of amplitude `A`
//!   gives a dq vector of magnitude `A`; hence the factor 1.5 in power and
//!   torque (`ua ia + ub ib + uc ic = 1.5 (ud id + uq iq)`), and `psi` is the
//!   peak phase flux linkage.
//! - Clarke: `alpha = (2a - b - c)/3`, `beta = (b - c)/sqrt(3)` (zero sequence
//!   dropped); phase `a` on the alpha axis, `b` at +120 deg, `c` at +240 deg.
//! - Park: `d = alpha cos(theta_e) + beta sin(theta_e)`,
//!   `q = -alpha sin(theta_e) + beta cos(theta_e)`; `d` along the magnet flux,
//!   `q` leads `d` by 90 electrical degrees; positive rotation is a -> b -> c.
//!   A balanced set `x_a = A cos(theta_e + phi)` has `d = A cos(phi)`,
//!   `q = A sin(phi)`.
//! - Positive `Te` accelerates positive `w`; positive `TL` opposes it; the
//!   viscous loss `b w` always opposes the motion.
//! - Voltage limit: circle of radius `Vdc / sqrt(3)` (linear range of SVPWM),
//!   d axis first.
//!
//! ## Current control
//!
//! [`CurrentController`]: PI per axis with clamping (conditional-integration) anti-windup,
//! decoupling, back-EMF feed-forward, current and voltage limits;
//! [`FocConfig::from_bandwidth`] sets `Kp = L wc`, `Ki = Rs wc`,
//! `wc <= 2 pi fs / 6`. [`Pmsm::current_reference`] turns a torque into a
//! current reference (`id = 0` or MTPA). Non-finite inputs make the
//! controller output zero volts with a fault flag.
//!
//! ## Example
//!
//! ```
//! use zfd_pmsm::{CurrentController, CurrentStrategy, FocConfig, MotorParams, Pmsm, Rk4};
//!
//! let params = MotorParams::preset_a();
//! let motor = Pmsm::new(params)?;
//! let mut foc = CurrentController::new(&motor, FocConfig::default_for(&params)?)?;
//! let rk4 = Rk4::new(foc.period(), 4)?; // 100 us, 4 substeps
//! let i_ref = motor.current_reference(0.3, CurrentStrategy::Mtpa)?.current;
//! let mut x = zfd_pmsm::MotorState::default();
//! for _ in 0..200 {
//!     // rotor held by the arm at 10 rad/s; voltage applied at once (no delay)
//!     let out = foc.step_dq(x.current(), x.theta, 10.0, i_ref);
//!     motor.step_imposed_speed(&mut x, out.voltage, 10.0, &rk4);
//! }
//! assert!((motor.torque(x.current()) - 0.3).abs() < 1e-6);
//! # Ok::<(), zfd_pmsm::PmsmError>(())
//! ```
//!
//! ## Presets
//!
//! [`MotorParams::preset_a`] (salient, joints 1-3) and
//! [`MotorParams::preset_b`] (non-salient, wrist joints); both with the
//! viscous loss [`PRESET_VISCOUS_LOSS`] `= 1e-5 N m s/rad` of the reference
//! data.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

mod error;
mod foc;
mod model;
mod params;
mod transforms;

pub use error::PmsmError;
pub use foc::{
    CurrentController, CurrentReference, CurrentStrategy, FocConfig, FocFault, FocOutput,
    DEFAULT_BANDWIDTH_DIVISOR, DEFAULT_SAMPLE_RATE,
};
pub use model::{step_motors, EnergyLedger, MotorInput, MotorState, Pmsm, Rk4};
pub use params::{MotorParams, PRESET_VISCOUS_LOSS};
pub use transforms::{
    clarke, electrical_angle, inverse_clarke, inverse_park, park, wrap_angle, Abc, AlphaBeta, Dq,
};
