//! Sine and cosine of two joint angles at once, in the two lanes of an
//! [`f64x2`] (SSE2 on x86_64, NEON on aarch64, scalar code elsewhere).
//!
//! Every algorithm here starts from the sines and cosines of the joint
//! angles, and nothing else can start before them: in the closed-form model
//! two `libm::sincos` calls were a third of its time, and pairing the six of
//! the 6-axis arm's gravity torque saves a fifth of it. Here two angles run
//! in one instruction stream
//! (the closed form's two, the recursions' joints in pairs), with the
//! FreeBSD msun kernel polynomials on `[-pi/4, pi/4]` that `libm` uses
//! (the constants of [`crate::msun`], shared with the scalar
//! [`sincos`](crate::sincos())), evaluated in Estrin's scheme for a shorter chain:
//!
//! * both `|x| <= pi/4`: the polynomials on `x` itself (as `libm`, no
//!   reduction);
//! * both `|x| <= 2^20 pi/2`: `n = round(2x/pi)`, `r = (x - n P1) - n P1t`
//!   (`P1` the first 33 bits of `pi/2`, so `n P1` and `x - n P1` are exact,
//!   `P1t` the next 53), the polynomials on `r`, and the quadrant
//!   `n mod 4` picked by bit operations (no branch on it);
//! * otherwise (huge, infinite or NaN): `libm::sincos` on each lane.
//!
//! Accuracy: within 1 ulp of `libm::sincos` (itself within 1 ulp of the
//! truth) wherever the result is not tiny; near a zero of sin or cos (x
//! within about 1e-9 of a multiple of pi/2) the two-part `pi/2` leaves an
//! absolute error below `|n| 2^-85` (about `1e-25 |n|`), where `libm`'s
//! three-part reduction is relatively exact. For dynamics, where sines and
//! cosines multiply lengths and masses, that is far below rounding. Checked
//! in the tests below.

use bytemuck::cast;
use wide::{f64x2, i64x2, CmpLe};

use crate::msun::*;

/// `pi / 2 - PIO2_1` to 53 bits (msun `pio2_1t`).
const PIO2_1T: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);

/// `[[sin a, cos a], [sin b, cos b]]` for `x = [a, b]` \[rad\] (see the
/// module docs for the method and its accuracy).
#[inline(always)]
pub fn sincos2(x: [f64; 2]) -> [[f64; 2]; 2] {
    let v = f64x2::new(x);
    let a = v.abs();
    // (NaN compares false: it takes the libm path.)
    let (s, c) = if a.cmp_le(f64x2::splat(core::f64::consts::FRAC_PI_4)).all() {
        kernels(v)
    } else if a.cmp_le(f64x2::splat(MAX_REDUCED)).all() {
        reduced(v)
    } else {
        let [(sa, ca), (sb, cb)] = x.map(libm::sincos);
        return [[sa, ca], [sb, cb]];
    };
    let [s, c] = [s.to_array(), c.to_array()];
    [[s[0], c[0]], [s[1], c[1]]]
}

/// `(cos q_i, sin q_i)` of every angle of `q` into `cs` (the first
/// `q.len()` entries), two angles at a time with [`sincos2`].
#[inline(always)]
pub fn cos_sin_all(q: &[f64], cs: &mut [(f64, f64)]) {
    let n = q.len();
    let mut i = 0;
    while i + 1 < n {
        let [[sa, ca], [sb, cb]] = sincos2([q[i], q[i + 1]]);
        cs[i] = (ca, sa);
        cs[i + 1] = (cb, sb);
        i += 2;
    }
    if i < n {
        let (s, c) = libm::sincos(q[i]);
        cs[i] = (c, s);
    }
}

/// `(sin r, cos r)` for `|r| <= pi/4` (lane-wise).
#[inline(always)]
fn kernels(r: f64x2) -> (f64x2, f64x2) {
    let z = r * r;
    let w = z * z;
    let pair = |a: f64, b: f64| f64x2::splat(a) + z * f64x2::splat(b);
    let ps = pair(S1, S2) + w * (pair(S3, S4) + w * pair(S5, S6));
    let pc = pair(C1, C2) + w * (pair(C3, C4) + w * pair(C5, C6));
    let s = r + (r * z) * ps;
    // cos r = (1 - z/2) + w pc, with the rounding error of 1 - z/2 added back
    // (msun's k_cos): with hz <= 0.31, (1 - one_hz) - hz is that error exactly.
    let one = f64x2::splat(1.0);
    let hz = f64x2::splat(0.5) * z;
    let one_hz = one - hz;
    let c = one_hz + (((one - one_hz) - hz) + w * pc);
    (s, c)
}

/// `(sin x, cos x)` for `|x| <= MAX_REDUCED` (lane-wise).
#[inline(always)]
fn reduced(x: f64x2) -> (f64x2, f64x2) {
    let t = x * f64x2::splat(INV_PIO2) + f64x2::splat(TO_INT);
    let n = t - f64x2::splat(TO_INT);
    // t = 1.5 2^52 + n with a unit last place: its low bits are n in two's
    // complement, so bit 0 is the quadrant's parity and bit 1 its half turn.
    let q: i64x2 = cast(t);
    let r = (x - n * f64x2::splat(PIO2_1)) - n * f64x2::splat(PIO2_1T);
    let (s, c) = kernels(r);
    // sin x = (s, c, -s, -c)[q mod 4], cos x = (c, -s, -c, s)[q mod 4]:
    // swap s and c in odd quadrants, then flip the signs.
    let odd = i64x2::splat(0) - (q & i64x2::splat(1)); // all ones if q is odd
    let d = (s ^ c) & cast::<i64x2, f64x2>(odd);
    let two = i64x2::splat(2);
    let sign_s: f64x2 = cast((q & two) << 62);
    let sign_c: f64x2 = cast(((q + i64x2::splat(1)) & two) << 62);
    ((s ^ d) ^ sign_s, (c ^ d) ^ sign_c)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One unit in the last place of `v`.
    fn ulp(v: f64) -> f64 {
        let a = v.abs();
        if a == 0.0 {
            f64::from_bits(1)
        } else {
            f64::from_bits(a.to_bits() + 1) - a
        }
    }

    /// Worst error against `libm::sincos` over `xs`, in ulps of the result
    /// once the absolute allowance `|n| 2^-85` of the two-part reduction
    /// (module docs) is taken off; returns (worst, at x).
    fn worst(xs: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut worst = (0.0f64, 0.0);
        for x in xs {
            let (ls, lc) = libm::sincos(x);
            let allow = (x * INV_PIO2).round().abs() * 2f64.powi(-85);
            // x in lane 0 and in lane 1, beside an angle that sends the
            // pair down the path x alone would take
            for (pair, lane) in [([x, 0.5 * x], 0), ([0.5 * x, x], 1)] {
                let [s, c] = sincos2(pair)[lane];
                let e = ((s - ls).abs() - allow).max(0.0) / ulp(ls);
                let e = e.max(((c - lc).abs() - allow).max(0.0) / ulp(lc));
                if e > worst.0 {
                    worst = (e, x);
                }
            }
        }
        worst
    }

    /// Dense log-uniform sample of `2^-30 <= |x| <= 2^20 pi/2`, multiples of
    /// `pi/2` and their neighbours (where the reduction cancels), the octant
    /// edges: within 1 ulp of `libm` beyond the reduction's allowance.
    #[test]
    fn agrees_with_libm() {
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let random = (0..400_000).map(move |_| {
            state ^= state >> 12;
            state ^= state << 25;
            state ^= state >> 27;
            let u = state.wrapping_mul(0x2545_F491_4F6C_DD1D);
            let mag = (u >> 11) as f64 / (1u64 << 53) as f64;
            let x = libm::exp2(-30.0 + 50.0 * mag) * if u & 1 == 0 { 1.0 } else { -1.0 };
            x.clamp(-MAX_REDUCED, MAX_REDUCED)
        });
        let (e, x) = worst(random);
        assert!(e <= 1.0, "{e} ulp at x = {x:e}");

        let pio2 = core::f64::consts::FRAC_PI_2;
        let mut special = vec![
            0.0,
            -0.0,
            1e-300,
            f64::MIN_POSITIVE,
            MAX_REDUCED,
            -MAX_REDUCED,
        ];
        let mut k = 0.5;
        while k * pio2 <= MAX_REDUCED {
            for x0 in [k * pio2, -k * pio2] {
                let mut x = x0;
                for _ in 0..4 {
                    special.push(x);
                    special.push(-x);
                    x = f64::from_bits(x.to_bits() + 1);
                }
            }
            k = if k < 64.0 {
                k + 0.5
            } else {
                (k * 1.01).floor() + 0.5
            };
        }
        let (e, x) = worst(special.into_iter());
        assert!(e <= 1.0, "{e} ulp at x = {x:e}");
    }

    /// Joint angles of a few turns: agrees with `libm` to 1 ulp plus at
    /// most 1e-24 absolute, in both lanes and on every path.
    #[test]
    fn joint_range_absolute() {
        let mut worst = 0.0f64;
        for i in 0..20_000 {
            let a = -20.0 + 40.0 * (i as f64 / 20_000.0);
            let b = 0.7 - 0.01 * a;
            for (lane, x) in sincos2([a, b]).into_iter().zip([a, b]) {
                let (ls, lc) = libm::sincos(x);
                for (got, want) in [(lane[0], ls), (lane[1], lc)] {
                    worst = worst.max(((got - want).abs() - ulp(want)).max(0.0));
                }
            }
        }
        assert!(worst <= 1e-24, "{worst:e}");
    }

    /// Huge and non-finite arguments are `libm`'s, bit for bit, in both
    /// lanes, whatever the other lane holds.
    #[test]
    fn falls_back_to_libm() {
        for x in [
            MAX_REDUCED * 1.000_001,
            -1e7,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ] {
            for pair in [[x, 0.3], [0.3, x]] {
                let got = sincos2(pair);
                for (lane, xi) in got.into_iter().zip(pair) {
                    let (ls, lc) = libm::sincos(xi);
                    assert_eq!(lane[0].to_bits(), ls.to_bits(), "sin {xi}");
                    assert_eq!(lane[1].to_bits(), lc.to_bits(), "cos {xi}");
                }
            }
        }
    }
}
