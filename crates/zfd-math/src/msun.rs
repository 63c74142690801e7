//! The FreeBSD msun constants both `sincos` kernels share: the argument
//! reduction's `2/pi` and first part of `pi/2`, the rounding trick, and the
//! kernel polynomials of `k_sin.c` and `k_cos.c` on `[-pi/4, pi/4]`:
//! `sin r = r + r z (S1 + z S2 + ... + z^5 S6)`,
//! `cos r = 1 - z/2 + z^2 (C1 + ... + z^5 C6)`, `z = r^2`.

/// `2 / pi`.
pub(crate) const INV_PIO2: f64 = core::f64::consts::FRAC_2_PI;
/// First 33 bits of `pi / 2` (msun `pio2_1`).
pub(crate) const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
/// `1.5 * 2^52`: adding it rounds to an integer held in the low mantissa bits.
pub(crate) const TO_INT: f64 = 6_755_399_441_055_744.0;
/// Largest argument reduced by Cody-Waite here: `n = round(x 2/pi)` stays
/// below `2^20`, so `n PIO2_1` (33 + 20 bits) is exact.
pub(crate) const MAX_REDUCED: f64 = 1_647_099.0; // < 2^20 pi/2 = 1_647_099.3...

pub(crate) const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
pub(crate) const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
pub(crate) const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
pub(crate) const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
pub(crate) const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
pub(crate) const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);
pub(crate) const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
pub(crate) const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
pub(crate) const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
pub(crate) const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
pub(crate) const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
pub(crate) const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);
