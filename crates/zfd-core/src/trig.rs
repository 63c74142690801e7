//! `sin` and `cos` of all joint angles at once, fast.
//!
//! Every algorithm of this crate starts with the sine and cosine of each
//! joint angle. `libm::sincos` is accurate for any argument but branchy, one
//! angle at a time (about 5.5 ns each here). Joint angles are small (a few
//! turns at most), which allows a branch-free path that the compiler
//! vectorises over a slice of angles (6 angles in about 26 ns against 33 ns,
//! `examples/kernel_count.rs sincos6|libm_sincos`):
//!
//! 1. **Reduction** by the nearest multiple `n` of pi/2, `r = x - n pi/2`,
//!    with pi/2 split in three parts (Cody and Waite): 33 + 33 + 53 bits, so
//!    that `n * P1` and `n * P2` are exact for `|n| <= 2^19` and `r` carries
//!    the error of about one rounding. `n` comes from the "round by adding
//!    1.5 * 2^52" trick, its two low bits from the sum's bit pattern.
//! 2. **Polynomials** on `|r| <= pi/4`: the Taylor series of `sin` to `r^17`
//!    and of `cos` to `r^16`; the first omitted terms are below
//!    `(pi/4)^19 / 19! = 8e-20` and `(pi/4)^18 / 18! = 2e-18`, far below
//!    half an ulp of the result, so the error is that of the floating-point
//!    evaluation (Horner in `r^2`): within 2 ulp of `libm`, checked in the
//!    tests below. The coefficients are `1/k!` rounded once, not fitted.
//! 3. **Quadrant**: swap and negate by the two low bits of `n`.
//!
//! A slice with any `|x| >= 2^19 pi/2` (about 8.2e5 rad) or a non-finite
//! element goes through `libm::sincos`, which reduces any argument exactly;
//! so the results are right for every `f64`, only faster for joint angles.

/// pi/2 = P1 + P2 + P3: P1 and P2 have 33 significant bits, P3 is the rest
/// rounded to double.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;
/// 1.5 * 2^52: adding it rounds a double of magnitude < 2^51 to an integer
/// (round half to even) and leaves that integer in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;
/// Largest |x| for the fast path: |n| <= 2^19, so n * P1 (19 + 33 bits)
/// and n * P2 are exact.
const FAST_LIMIT: f64 = 524_288.0 * core::f64::consts::FRAC_PI_2;

// 1/k! for the Taylor series
const S3: f64 = -1.0 / 6.0;
const S5: f64 = 1.0 / 120.0;
const S7: f64 = -1.0 / 5_040.0;
const S9: f64 = 1.0 / 362_880.0;
const S11: f64 = -1.0 / 39_916_800.0;
const S13: f64 = 1.0 / 6_227_020_800.0;
const S15: f64 = -1.0 / 1_307_674_368_000.0;
const S17: f64 = 1.0 / 355_687_428_096_000.0;
const C4: f64 = 1.0 / 24.0;
const C6: f64 = -1.0 / 720.0;
const C8: f64 = 1.0 / 40_320.0;
const C10: f64 = -1.0 / 3_628_800.0;
const C12: f64 = 1.0 / 479_001_600.0;
const C14: f64 = -1.0 / 87_178_291_200.0;
const C16: f64 = 1.0 / 20_922_789_888_000.0;

/// `sin` and `cos` of every element of `x` \[rad\] into `s` and `cos`;
/// about 1 ulp, exact quadrant.
///
/// The loop has no branch when every `|x| < 8.2e5` (any joint angle), so
/// the compiler vectorises it; otherwise (huge, infinite or NaN elements)
/// the whole slice goes through `libm::sincos` (NaN in, NaN out).
///
/// # Panics
/// If `s` or `c` is shorter than `x`.
#[inline]
pub fn sincos_slice(x: &[f64], s: &mut [f64], c: &mut [f64]) {
    let (s, c) = (&mut s[..x.len()], &mut c[..x.len()]);
    if x.iter().all(|v| v.abs() < FAST_LIMIT) {
        for ((x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            (*s, *c) = sincos_reduced(*x);
        }
    } else {
        for ((x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
            (*s, *c) = libm::sincos(*x);
        }
    }
}

/// `(sin x, cos x)` element by element for a fixed-size array \[rad\], see
/// [`sincos_slice`].
#[inline]
pub fn sincos<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    let (mut s, mut c) = ([0.0; N], [0.0; N]);
    sincos_slice(&x, &mut s, &mut c);
    (s, c)
}

#[inline(always)]
fn sincos_reduced(x: f64) -> (f64, f64) {
    let k = x * core::f64::consts::FRAC_2_PI + SHIFTER;
    let quadrant = k.to_bits();
    let n = k - SHIFTER;
    let r = (x - n * PIO2_1) - n * PIO2_2 - n * PIO2_3;
    let z = r * r;
    let sp = S15 + z * S17;
    let sp = S13 + z * sp;
    let sp = S11 + z * sp;
    let sp = S9 + z * sp;
    let sp = S7 + z * sp;
    let sp = S5 + z * sp;
    let sp = S3 + z * sp;
    // sin r has the sign of r for |r| <= pi/4; copysign also keeps -0
    let sin_r = (r + (r * z) * sp).copysign(r);
    let cp = C14 + z * C16;
    let cp = C12 + z * cp;
    let cp = C10 + z * cp;
    let cp = C8 + z * cp;
    let cp = C6 + z * cp;
    let cp = C4 + z * cp;
    let cos_r = (1.0 - 0.5 * z) + (z * z) * cp;
    // quadrant n mod 4: (s, c) = (sr, cr), (cr, -sr), (-sr, -cr), (-cr, sr)
    let (s, c) = if quadrant & 1 == 0 {
        (sin_r, cos_r)
    } else {
        (cos_r, -sin_r)
    };
    let neg = (quadrant & 2) << 62;
    (
        f64::from_bits(s.to_bits() ^ neg),
        f64::from_bits(c.to_bits() ^ neg),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sc(x: f64) -> (f64, f64) {
        let (s, c) = sincos([x]);
        (s[0], c[0])
    }

    /// Error in units of the last place of the libm value (libm's own
    /// error, < 1 ulp, is included in the budget).
    fn ulps(ours: f64, reference: f64) -> f64 {
        if ours == reference {
            return 0.0;
        }
        let ulp = (reference.abs().max(f64::MIN_POSITIVE)).to_bits();
        let ulp = f64::from_bits(ulp + 1) - f64::from_bits(ulp);
        (ours - reference).abs() / ulp
    }

    fn check(x: f64, worst: &mut (f64, f64)) {
        let (s, c) = sc(x);
        let (sr, cr) = libm::sincos(x);
        let (es, ec) = (ulps(s, sr), ulps(c, cr));
        // far from zero the result has full relative accuracy; near a zero
        // of sin or cos the reduced argument's absolute error (1 ulp of
        // pi/2-sized values at most) is what counts
        let abs_budget = 2.5e-16 * (1.0 + x.abs() * 1e-16);
        assert!(
            es <= 2.0 || (s - sr).abs() <= abs_budget,
            "sin({x:e}): {s:e} vs {sr:e}, {es} ulp"
        );
        assert!(
            ec <= 2.0 || (c - cr).abs() <= abs_budget,
            "cos({x:e}): {c:e} vs {cr:e}, {ec} ulp"
        );
        worst.0 = worst.0.max(es.min(1e3));
        worst.1 = worst.1.max(ec.min(1e3));
    }

    #[test]
    fn agrees_with_libm_over_joint_range_and_beyond() {
        let mut worst = (0.0_f64, 0.0_f64);
        // dense sweep over a few turns, through every quadrant boundary
        let m = 400_000;
        for i in 0..=m {
            let x = -20.0 + 40.0 * i as f64 / m as f64;
            check(x, &mut worst);
        }
        // pseudo-random over the whole fast range and past it
        let mut u: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200_000 {
            u ^= u << 13;
            u ^= u >> 7;
            u ^= u << 17;
            let unit = (u >> 11) as f64 / (1u64 << 53) as f64;
            let mag = 10f64.powf(-12.0 + 19.0 * unit); // 1e-12 .. 1e7
            let x = if u & 1 == 0 { mag } else { -mag };
            check(x, &mut worst);
        }
        eprintln!(
            "worst error against libm: sin {} ulp, cos {} ulp",
            worst.0, worst.1
        );
        assert!(worst.0 <= 2.0 && worst.1 <= 2.0, "{worst:?}");
    }

    #[test]
    fn exact_values_and_quadrant_boundaries() {
        assert_eq!(sc(0.0), (0.0, 1.0));
        let (s, c) = sc(-0.0);
        assert!(s == 0.0 && s.is_sign_negative() && c == 1.0);
        for k in -8..=8 {
            let x = k as f64 * core::f64::consts::FRAC_PI_2;
            let (s, c) = sc(x);
            let (sr, cr) = libm::sincos(x);
            assert!((s - sr).abs() < 1e-15 && (c - cr).abs() < 1e-15, "{k}");
        }
        // tiny arguments: sin x = x exactly, cos x = 1
        assert_eq!(sc(1e-300), (1e-300, 1.0));
        assert_eq!(sc(5e-324).0, 5e-324);
    }

    #[test]
    fn pythagoras_and_continuity() {
        let mut x = -7.0;
        while x < 7.0 {
            let (s, c) = sc(x);
            assert!((s * s + c * c - 1.0).abs() < 4.5e-16, "{x}");
            x += 1e-3;
        }
    }

    #[test]
    fn non_finite_and_huge_arguments() {
        let (s, c) = sc(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sc(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        for x in [FAST_LIMIT, -FAST_LIMIT, 1e6, 1e22, -3.7e300] {
            assert_eq!(sc(x), libm::sincos(x));
        }
    }

    #[test]
    fn slices_with_an_out_of_range_element_take_libm_for_all() {
        let x = [0.3, -1.2, f64::NAN, 2.5, 1e7];
        let (mut s, mut c) = ([9.0; 6], [9.0; 6]);
        sincos_slice(&x, &mut s, &mut c);
        for i in 0..x.len() {
            let (sr, cr) = libm::sincos(x[i]);
            assert!(s[i] == sr || (s[i].is_nan() && sr.is_nan()), "{i}");
            assert!(c[i] == cr || (c[i].is_nan() && cr.is_nan()), "{i}");
        }
        // untouched past x.len()
        assert_eq!((s[5], c[5]), (9.0, 9.0));
        // all in range: the fast path, within 2 ulp of libm
        let x: Vec<f64> = (0..37).map(|k| -6.0 + 0.33 * k as f64).collect();
        let (mut s, mut c) = (vec![0.0; 37], vec![0.0; 37]);
        sincos_slice(&x, &mut s, &mut c);
        for i in 0..x.len() {
            let (sr, cr) = libm::sincos(x[i]);
            assert!((s[i] - sr).abs() <= 4.5e-16 && (c[i] - cr).abs() <= 4.5e-16);
        }
    }

    #[test]
    fn split_of_pi_over_2_is_exact_enough() {
        // P1 and P2 have at most 33 significant bits (so n * P1, n * P2 are
        // exact for |n| <= 2^19), and P1 + P2 + P3 equals pi/2 to far below
        // an ulp of pi/2
        for p in [PIO2_1, PIO2_2] {
            let mantissa = p.to_bits() & ((1u64 << 52) - 1);
            assert_eq!(mantissa & ((1u64 << 20) - 1), 0, "{p:e}");
        }
        let sum = PIO2_1 + PIO2_2;
        assert_eq!(sum, core::f64::consts::FRAC_PI_2);
        const { assert!(PIO2_3 < 1e-20) };
    }
}
