//! Angle wrapping, without a call to `libm::floor`.

use core::f64::consts::{PI, TAU};

/// Wrap an angle (rad) into `[-pi, pi)`. Non-finite input gives NaN.
///
/// `theta - 2 pi k` with `k = floor((theta + pi) / (2 pi))`; the rounding of
/// `2 pi k` costs about `|theta| x 1e-16` rad.
#[inline]
pub fn wrap_angle(theta: f64) -> f64 {
    const INV_TAU: f64 = 1.0 / TAU;
    let k = floor((theta + PI) * INV_TAU);
    let r = theta - k * TAU;
    // Rounding can leave r a hair outside [-pi, pi).
    if r >= PI {
        r - TAU
    } else if r < -PI {
        r + TAU
    } else {
        r
    }
}

/// `floor(x)` without a call (the baseline x86-64 has no rounding
/// instruction, and `libm::floor` is not inlined): round to an integer by
/// adding and subtracting `2^52` with the sign of `x` (exact for
/// `|x| < 2^52`, from where on every `f64` is an integer), then step down if
/// that rounded up. Infinities and NaN are returned as they are. Same result
/// as `libm::floor` except that `floor(-0.0)` is `+0.0`.
#[inline(always)]
fn floor(x: f64) -> f64 {
    const TWO_POW_52: f64 = 4_503_599_627_370_496.0;
    if libm::fabs(x) < TWO_POW_52 {
        let big = f64::from_bits(TWO_POW_52.to_bits() | (x.to_bits() & (1 << 63)));
        let t = (x + big) - big;
        // A select of constants, which compiles to a compare mask (no branch).
        t - if t > x { 1.0 } else { 0.0 }
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_is_libm_floor() {
        let mut x: f64 = -3.0e6;
        while x < 3.0e6 {
            for v in [
                x,
                x + 0.5,
                x + 0.25,
                x - 1e-9,
                f64::from_bits(x.to_bits() + 1),
            ] {
                assert_eq!(floor(v), libm::floor(v), "{v}");
            }
            x += 0.997;
        }
        for v in [
            0.0,
            0.49999999999999994,
            -0.49999999999999994,
            -0.5,
            0.5,
            -1.0,
            4.5e15,
            -4.5e15,
            2_251_799_813_685_247.5,
            -2_251_799_813_685_247.5,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_497.0,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(floor(v), libm::floor(v), "{v}");
        }
        assert!(floor(f64::NAN).is_nan());
        assert_eq!(floor(-0.0), 0.0);
    }
}
