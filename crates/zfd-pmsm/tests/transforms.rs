//! Clarke/Park transforms: identities and power conservation.

use std::f64::consts::{PI, TAU};

use proptest::prelude::*;
use zfd_pmsm::{
    clarke, electrical_angle, inverse_clarke, inverse_park, park, wrap_angle, Abc, AlphaBeta, Dq,
};

fn balanced(amp: f64, theta: f64) -> Abc {
    Abc {
        a: amp * theta.cos(),
        b: amp * (theta - 2.0 * PI / 3.0).cos(),
        c: amp * (theta + 2.0 * PI / 3.0).cos(),
    }
}

/// Amplitude invariance and orientation: a balanced set
/// `x_k = A cos(theta_e + phi - k 2pi/3)` seen at rotor angle `theta_e` is the
/// constant vector `(A cos phi, A sin phi)`; in particular phase `a` at its
/// peak lies on the d axis.
#[test]
fn balanced_set_is_a_constant_dq_vector_of_the_phase_amplitude() {
    let (amp, phi) = (3.0, 0.4);
    for k in 0..100 {
        let th = -7.0 + 0.137 * k as f64;
        let dq = park(clarke(balanced(amp, th + phi)), th);
        assert!((dq.d - amp * phi.cos()).abs() < 1e-14 && (dq.q - amp * phi.sin()).abs() < 1e-14);
        assert!((dq.magnitude() - amp).abs() < 1e-14);
    }
}

proptest! {
    /// abc -> alpha beta -> dq -> alpha beta -> abc is the identity on
    /// balanced (zero-sequence-free) sets; 1e-12 relative covers a few
    /// roundings of O(1) coefficients.
    #[test]
    fn abc_dq_abc_is_identity(amp in 0.0f64..100.0, phase in -10.0f64..10.0, th in -100.0f64..100.0) {
        let x = balanced(amp, phase);
        let back = inverse_clarke(inverse_park(park(clarke(x), th), th));
        let tol = 1e-12 * (1.0 + amp);
        prop_assert!((back.a - x.a).abs() < tol && (back.b - x.b).abs() < tol && (back.c - x.c).abs() < tol);
    }

    /// Any three phase values with zero sum (star connection) survive the
    /// round trip, not only sinusoids.
    #[test]
    fn zero_sum_sets_round_trip(a in -50.0f64..50.0, b in -50.0f64..50.0, th in -10.0f64..10.0) {
        let x = Abc { a, b, c: -a - b };
        let back = inverse_clarke(inverse_park(park(clarke(x), th), th));
        prop_assert!((back.a - x.a).abs() < 1e-12 && (back.b - x.b).abs() < 1e-12 && (back.c - x.c).abs() < 1e-12);
    }

    /// Instantaneous power is conserved with the factor 1.5 of the
    /// amplitude-invariant transform: `ua ia + ub ib + uc ic = 1.5 (ud id + uq iq)`
    /// for any zero-sequence-free voltages and currents at any angle.
    #[test]
    fn power_is_conserved_with_factor_1_5(
        ua in -50.0f64..50.0, ub in -50.0f64..50.0,
        ia in -20.0f64..20.0, ib in -20.0f64..20.0,
        th in -10.0f64..10.0,
    ) {
        let u = Abc { a: ua, b: ub, c: -ua - ub };
        let i = Abc { a: ia, b: ib, c: -ia - ib };
        let p_abc = u.a * i.a + u.b * i.b + u.c * i.c;
        let (ud, id) = (park(clarke(u), th), park(clarke(i), th));
        let p_dq = 1.5 * (ud.d * id.d + ud.q * id.q);
        prop_assert!((p_abc - p_dq).abs() < 1e-11 * (1.0 + p_abc.abs()));
    }

    /// Park is a rotation: it preserves the vector length and the inverse undoes it.
    #[test]
    fn park_is_a_rotation(al in -10.0f64..10.0, be in -10.0f64..10.0, th in -50.0f64..50.0) {
        let x = AlphaBeta { alpha: al, beta: be };
        let dq = park(x, th);
        prop_assert!((dq.magnitude() - (al * al + be * be).sqrt()).abs() < 1e-13);
        let y = inverse_park(dq, th);
        prop_assert!((y.alpha - al).abs() < 1e-13 && (y.beta - be).abs() < 1e-13);
    }

    /// `theta_e = np theta_m` modulo 2 pi, in [-pi, pi).
    #[test]
    fn electrical_angle_wraps(np in 1u32..10, th in -1000.0f64..1000.0) {
        let e = electrical_angle(np, th);
        prop_assert!((-PI..PI).contains(&e));
        // Same angle as np * th: compare through sin/cos (the direct product
        // loses ~np*|th|*eps of absolute accuracy).
        let r = np as f64 * th;
        let tol = 1e-12 * (1.0 + r.abs());
        prop_assert!((e.sin() - r.sin()).abs() < tol && (e.cos() - r.cos()).abs() < tol);
    }
}

#[test]
fn wrap_angle_edges() {
    assert_eq!(wrap_angle(0.0), 0.0);
    assert!((wrap_angle(PI) + PI).abs() < 1e-15); // pi maps to -pi: half-open interval
    assert!((wrap_angle(3.0 * TAU + 0.5) - 0.5).abs() < 1e-14);
    assert!((wrap_angle(-3.0 * TAU - 0.5) + 0.5).abs() < 1e-14);
    assert!(wrap_angle(f64::NAN).is_nan());
    assert!((electrical_angle(5, TAU / 5.0 * 7.0 + 0.1) - 0.5).abs() < 1e-12);
    let _ = Dq::default();
}
