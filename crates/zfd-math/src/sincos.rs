//! Branch-free `sincos` for the transforms and the current loop.
//!
//! `libm::sincos` branches on the octant of its argument; in a current loop
//! the electrical angle sweeps all of them, so those branches are
//! mispredicted a good part of the time. Here the quadrant is picked by an
//! index instead, with the same three-part reduction (and its tail) and the
//! same (FreeBSD msun) kernel polynomials as `libm`, evaluated in a shorter
//! dependency chain: within about 1 ulp of `libm::sincos` for
//! `|x| <= 2^20 pi/2` (checked below), and `libm::sincos` itself beyond, for
//! infinities and NaN.

use crate::msun::*;

// The rest of the three-part reduction (FreeBSD msun `e_rem_pio2.c`).
/// Next 33 bits of `pi / 2`.
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
/// `pi / 2 - (PIO2_1 + PIO2_2)`.
const PIO2_2T: f64 = f64::from_bits(0x3BA3_198A_2E03_7073);

/// `(sin x, cos x)`.
///
/// For `|x| <= 1_647_099` (`2^20 pi/2`): `n = round(2x/pi)`, three-part
/// Cody-Waite reduction `r = x - n pi/2`, the two kernel polynomials on `r`,
/// and `(sin r, cos r, -sin r, -cos r)` indexed by `n mod 4` (no branch on
/// the quadrant). Otherwise (and for infinities and NaN) `libm::sincos`.
/// (The sign of a zero result can differ from `libm`'s.)
#[inline(always)]
pub fn sincos(x: f64) -> (f64, f64) {
    if libm::fabs(x) <= MAX_REDUCED {
        sincos_reduced(x)
    } else {
        libm::sincos(x)
    }
}

/// [`sincos`] of an electrical angle that may have many turns: beyond
/// `2^20 pi/2` it is first wrapped into `[-pi, pi)` with
/// [`crate::wrap_angle`] (rounding of about `|x| 1e-16` rad) instead of
/// going to `libm`'s slow large-argument reduction.
#[inline(always)]
pub fn sincos_wrapped(x: f64) -> (f64, f64) {
    let x = if libm::fabs(x) <= MAX_REDUCED {
        x
    } else {
        crate::wrap_angle(x)
    };
    sincos_reduced(x)
}

#[inline(always)]
fn sincos_reduced(x: f64) -> (f64, f64) {
    let t = x * INV_PIO2 + TO_INT;
    let n = t - TO_INT;
    // t = 1.5 2^52 + n with a unit last place: the low bits of the mantissa
    // are n in two's complement.
    let q = (t.to_bits() & 3) as usize;

    // r = x - n pi/2 as y0 + y1 (y1 the rounding tails, as libm's
    // reduction passes them to its kernels): n PIO2_1, x - n PIO2_1 and
    // n PIO2_2 are exact (n < 2^20, Sterbenz); e1 is the rounding error of
    // a - b (exact when |a| >= |b|, and zero when a - b is exact).
    let a = x - n * PIO2_1;
    let b = n * PIO2_2;
    let ab = a - b;
    let e1 = (a - ab) - b;
    let nt = n * PIO2_2T;
    let y0 = ab - nt;
    let y1 = ((ab - y0) - nt) + e1;

    // The kernels' polynomials in z = y0^2, evaluated in Estrin's scheme
    // (pairs, then powers of w = z^2) for a shorter dependency chain than
    // Horner's: sin r = r + r z ps(z), cos r = 1 - z/2 + w pc(z), plus the
    // first-order terms of the tail: sin' = cos ~ 1 - z/2, cos' = -sin ~ -r.
    let z = y0 * y0;
    let w = z * z;
    let w2 = w * w;
    let ps = ((S1 + z * S2) + w * (S3 + z * S4)) + w2 * (S5 + z * S6);
    let pc = ((C1 + z * C2) + w * (C3 + z * C4)) + w2 * (C5 + z * C6);
    let hz = 0.5 * z;
    let s = y0 + ((y0 * z) * ps + (y1 - hz * y1));
    let one_hz = 1.0 - hz;
    // (1 - one_hz) - hz: the rounding error of one_hz, exactly.
    let c = one_hz + (((1.0 - one_hz) - hz) + (w * pc - y0 * y1));

    // sin(x) = (s, c, -s, -c)[q], cos(x) = (c, -s, -c, s)[q] = the same at
    // q + 1, from a table laid out as (s, -s, c, -c), so at index
    // (0, 2, 1, 3, 0)[m] for m = q, q + 1: two-bit fields of 0b00_11_01_10_00.
    // (With s and c side by side the compiler pairs their whole evaluation
    // in vector registers, which costs more shuffles than it saves.)
    let k = [s, -s, c, -c];
    const IDX: u32 = 0b00_11_01_10_00;
    let sh = 2 * q as u32;
    (
        k[((IDX >> sh) & 3) as usize],
        k[((IDX >> (sh + 2)) & 3) as usize],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units of the last place of `want`.
    fn ulps(got: f64, want: f64) -> f64 {
        let ulp = if want == 0.0 {
            f64::from_bits(1)
        } else {
            let a = libm::fabs(want);
            f64::from_bits(a.to_bits() + 1) - a
        };
        libm::fabs(got - want) / ulp
    }

    fn check(x: f64, worst: &mut (f64, f64)) {
        let (s, c) = sincos(x);
        let (ls, lc) = libm::sincos(x);
        let e = ulps(s, ls).max(ulps(c, lc));
        if e > worst.0 {
            *worst = (e, x);
        }
    }

    /// Within 1.5 ulp of `libm::sincos` (itself within 1 ulp of the truth;
    /// 1 ulp is what this sample finds) on a dense, log-uniform sample of
    /// the reduced range `2^-30 <= |x| <= 2^20 pi/2`, near multiples of
    /// `pi/2` (where the reduction cancels) and on the quadrant edges.
    #[test]
    fn agrees_with_libm() {
        let mut worst = (0.0, 0.0);
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..2_000_000 {
            // xorshift64*
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let u = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            let mag = (u >> 11) as f64 / (1u64 << 53) as f64; // [0, 1)
            let x = libm::exp2(-30.0 + 50.0 * mag) * if u & 1 == 0 { 1.0 } else { -1.0 };
            if libm::fabs(x) <= MAX_REDUCED {
                check(x, &mut worst);
            }
        }
        let pio2 = core::f64::consts::FRAC_PI_2;
        let mut k = 1.0;
        while k * pio2 <= MAX_REDUCED {
            for x0 in [k * pio2, -k * pio2, (k + 0.5) * pio2] {
                let mut x = x0;
                for _ in 0..4 {
                    check(x, &mut worst);
                    x = f64::from_bits(x.to_bits() + 1);
                }
            }
            k = libm::floor(k * 1.01) + 1.0;
        }
        for x in [
            0.0,
            -0.0,
            1e-300,
            f64::MIN_POSITIVE,
            core::f64::consts::FRAC_PI_4,
        ] {
            check(x, &mut worst);
        }
        let (s, c) = sincos(worst.1);
        let (ls, lc) = libm::sincos(worst.1);
        println!(
            "worst: {} ulp at x = {:e}: {s:e} {c:e} vs {ls:e} {lc:e}",
            worst.0, worst.1
        );
        assert!(worst.0 <= 1.5, "{} ulp at x = {:e}", worst.0, worst.1);
    }

    /// Huge and non-finite arguments go to `libm` (bit for bit).
    #[test]
    fn falls_back_to_libm() {
        for x in [
            MAX_REDUCED * 1.000_001,
            -1e7,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            let (s, c) = sincos(x);
            let (ls, lc) = libm::sincos(x);
            assert_eq!((s.to_bits(), c.to_bits()), (ls.to_bits(), lc.to_bits()));
        }
        let (s, c) = sincos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    /// The constants are the msun ones: `2/pi`, `pi/2` in three parts, the
    /// kernels' coefficients close to the Taylor ones.
    #[test]
    fn constants() {
        assert_eq!(INV_PIO2.to_bits(), 0x3FE4_5F30_6DC9_C883);
        let pio2 = core::f64::consts::FRAC_PI_2;
        assert_eq!(PIO2_1 + PIO2_2, pio2);
        assert!((PIO2_1 - pio2).abs() < 1e-10 && PIO2_1.to_bits() & 0xFFFFF == 0);
        assert!(PIO2_2.to_bits() & 0xFFFFF == 0);
        assert!((PIO2_2T - 2.022_266_248_795_95e-21).abs() < 1e-35);
        assert_eq!(TO_INT, 1.5 * libm::exp2(52.0));
        assert!(MAX_REDUCED < libm::exp2(20.0) * pio2);
        let mut f = 1.0;
        for (k, (s, c)) in [(S1, C1), (S2, C2), (S3, C3), (S4, C4), (S5, C5), (S6, C6)]
            .into_iter()
            .enumerate()
        {
            let n = 2 * k as i32 + 3;
            f *= ((n - 1) * n) as f64;
            let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
            // 1/(2k+3)! and 1/(2k+4)!, up to the minimax corrections.
            assert!((s * f * sign - 1.0).abs() < 2e-2, "S{}", k + 1);
            assert!(
                (c * f * (n + 1) as f64 * -sign - 1.0).abs() < 2e-2,
                "C{}",
                k + 1
            );
        }
    }
}
