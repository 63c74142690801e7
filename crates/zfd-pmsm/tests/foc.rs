//! Closed-loop checks of the FOC current controller on the RK4 plant.
//!
//! **Delay model** (all tests): the drive samples the phase currents, angle
//! and speed at `t_k`, computes the voltage, and the inverter applies it over
//! the *next* period `[t_{k+1}, t_{k+2})` (one period of computation delay,
//! as a drive that updates its PWM registers at the next period), held
//! constant in the rotor frame (zero-order hold in dq). The plant is the RK4
//! model, 4 substeps per 100 us control period (10 kHz).

use std::f64::consts::PI;

use proptest::prelude::*;
use zfd_pmsm::{
    electrical_angle, inverse_clarke, inverse_park, Abc, CurrentController, CurrentStrategy, Dq,
    FocConfig, FocFault, MotorInput, MotorParams, MotorState, Pmsm, Rk4,
};

struct Loop {
    m: Pmsm,
    c: CurrentController,
    x: MotorState,
    pending: Dq,
    rk4: Rk4,
}

impl Loop {
    fn new(p: MotorParams) -> Self {
        let m = Pmsm::new(p).unwrap();
        let c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
        let rk4 = Rk4::new(c.period(), 4).unwrap();
        Self {
            m,
            c,
            x: MotorState::default(),
            pending: Dq::default(),
            rk4,
        }
    }

    /// Phase currents as the drive's sensors see them.
    fn phase_currents(&self) -> Abc {
        let th = electrical_angle(self.m.params().pole_pairs, self.x.theta);
        inverse_clarke(inverse_park(self.x.current(), th))
    }

    /// One control period at imposed speed `w` (rad/s).
    fn period(&mut self, i_ref: Dq, w: f64) -> zfd_pmsm::FocOutput {
        self.x.w = w;
        let out = self.c.step(self.phase_currents(), self.x.theta, w, i_ref);
        assert!(out.fault.is_none());
        self.m
            .step_imposed_speed(&mut self.x, self.pending, w, &self.rk4);
        self.pending = out.voltage;
        out
    }
}

/// Sampled unit-step response of the linear design loop of one axis at
/// standstill: the ZOH-discretised RL circuit `i[k+1] = a i[k] + (1 - a)/Rs u`,
/// `a = exp(-Rs Ts / L)`, driven by the voltage computed one period earlier
/// (one period of delay), from the PI `x += Ki Ts e; u = Kp e + x`.
fn design_response(kp: f64, ki: f64, rs: f64, l: f64, ts: f64, n: usize) -> Vec<f64> {
    let a = (-rs * ts / l).exp();
    let (mut i, mut x, mut u_prev) = (0.0, 0.0, 0.0);
    let mut y = Vec::with_capacity(n);
    for _ in 0..n {
        y.push(i);
        let e = 1.0 - i;
        x += ki * ts * e;
        let u = kp * e + x;
        i = a * i + (1.0 - a) / rs * u_prev;
        u_prev = u;
    }
    y
}

/// 10 %-90 % rise time (s) of a sampled unit-normalised step response
/// (linear interpolation between samples) and the overshoot (fraction).
fn rise_and_overshoot(y: &[f64], ts: f64) -> (f64, f64) {
    let cross = |lvl: f64| {
        let k = y.iter().position(|&v| v >= lvl).unwrap();
        (k as f64 - 1.0 + (lvl - y[k - 1]) / (y[k] - y[k - 1])) * ts
    };
    let peak = y.iter().cloned().fold(f64::MIN, f64::max);
    (cross(0.9) - cross(0.1), (peak - 1.0).max(0.0))
}

/// An iq step to rated current, at standstill and at speed. At standstill
/// the dq plant is linear and decoupled, so the sampled response must be the
/// design loop's (`design_response`) to RK4 accuracy: the whole chain
/// (Clarke/Park of the sensed phase currents, PI, RK4 plant) implements the
/// designed bandwidth. At speed the decoupling acts through the delay, which
/// rotates the applied voltage by about `np w 1.5 Ts` rad relative to the
/// state it was computed for; we allow the rise time to deviate from the
/// design by that fraction (0.11 for A at 150 rad/s, 0.18 for B at 300).
/// Overshoot < 5 % in all cases (design: 3-4 %). The rise time is shorter
/// than the first-order `ln 9 / wc` because the delay makes the loop second
/// order with faster, lightly underdamped poles (`z^2 - z + K = 0`, `K ~ wc Ts`).
#[test]
fn iq_step_tracks_with_designed_bandwidth() {
    for (name, p, speeds) in [
        ('A', MotorParams::preset_a(), [0.0, 150.0]),
        ('B', MotorParams::preset_b(), [0.0, 300.0]),
    ] {
        for w in speeds {
            let mut l = Loop::new(p);
            let ts = l.c.period();
            let iref = Dq::new(0.0, p.rated_current);
            // settle at zero current at this speed first
            for _ in 0..50 {
                l.period(Dq::default(), w);
            }
            let n = 400;
            let mut y = Vec::with_capacity(n);
            let mut id_dev: f64 = 0.0;
            for _ in 0..n {
                let out = l.period(iref, w);
                y.push(out.current.q / p.rated_current);
                id_dev = id_dev.max(out.current.d.abs());
                assert!(!out.voltage_limited && !out.current_limited);
            }
            let (tr, os) = rise_and_overshoot(&y, ts);
            let wc = 2.0 * PI / ts / zfd_pmsm::DEFAULT_BANDWIDTH_DIVISOR;
            let cfg = l.c.config();
            let yd = design_response(cfg.kp_q, cfg.ki_q, p.rs, p.lq, ts, n);
            let (tr_design, os_design) = rise_and_overshoot(&yd, ts);
            let max_dev = y
                .iter()
                .zip(&yd)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!(
                "motor {name} w {w:>5} rad/s: rise {:.1} us (design {:.1} us; first-order ln9/wc {:.1} us), overshoot {:.2} % (design {:.2} %), max|iq/I - design| {max_dev:.1e}, max|id| {id_dev:.3} A, final iq {:.9} A",
                tr * 1e6, tr_design * 1e6, 9f64.ln() / wc * 1e6, os * 100.0, os_design * 100.0, y[n - 1] * p.rated_current
            );
            if w == 0.0 {
                // RK4 (4 substeps, z = Rs h / L <= 0.041 for B) vs the exact
                // exponential: like the locked-rotor step, the error peaks
                // near z^4 / (120 e) times the first voltage step over Rs
                // ((Kp + Ki Ts) / Rs ~ 2.2 per unit for B): ~2e-8. A
                // structural difference (gain, one sample of delay) would
                // show at >= 1e-2, so 1e-7 separates the two.
                assert!(
                    max_dev < 1e-7,
                    "{name}: standstill response differs from design by {max_dev}"
                );
            } else {
                let allowed = p.pole_pairs as f64 * w * 1.5 * ts;
                assert!(
                    (tr / tr_design - 1.0).abs() <= allowed,
                    "{name}: rise {tr} vs {tr_design}"
                );
            }
            assert!(os < 0.05, "{name}: overshoot {os}");
            // The slow closed-loop pole next to the (almost) cancelled plant
            // pole a ~ 0.93 leaves a tiny tail; after 40 ms it is gone.
            assert!(
                (y[n - 1] - 1.0).abs() < 1e-9,
                "steady-state error {}",
                y[n - 1] - 1.0
            );
            // Cross-coupling through the delay: the decoupling term
            // -np w Lq iq uses iq sampled ~1.5 Ts before the voltage acts
            // on average, so the d axis sees the disturbance
            // np w Lq (iq(t) - iq(t - 1.5 Ts)), whose time integral over the
            // step is np w Lq 1.5 Ts dI; without any d-loop reaction that
            // moves id by at most (Lq / Ld) np w 1.5 Ts dI (1.3 A for motor A
            // at 150 rad/s). At standstill there is no coupling at all.
            let id_bound = p.lq / p.ld * p.pole_pairs as f64 * w.abs() * 1.5 * ts * p.rated_current;
            assert!(
                id_dev <= id_bound + 1e-12,
                "{name}: id deviates {id_dev} > {id_bound}"
            );
        }
    }
}

/// Voltage saturation on a low (24 V) bus at high speed: motor B asked for
/// rated iq at 500 rad/s needs |u| ~ 14.7 V > 24/sqrt(3) = 13.9 V. For 20 ms
/// the loop runs saturated; the integrators must stay bounded (by the circle
/// radius) and, once the speed is back to 300 rad/s (|u| ~ 10 V needed),
/// the currents must be back within 2 % of rated current within 2 ms.
/// The same scenario with a plain PI (no anti-windup, written here) shows
/// that the test is not trivially passed: it takes far longer.
#[test]
fn saturation_keeps_integrators_bounded_and_recovers_fast() {
    let p = MotorParams::preset_b().with_dc_bus_voltage(24.0);
    let iref = Dq::new(0.0, p.rated_current);
    let tol = 0.02 * p.rated_current;

    let mut l = Loop::new(p);
    let ts = l.c.period();
    let vmax = l.c.voltage_limit();
    for k in 0..100 {
        let out = l.period(iref, 300.0);
        // (the start from rest at 300 rad/s may saturate briefly)
        assert!(k < 50 || !out.voltage_limited);
    }
    let mut n_sat = 0;
    let mut xmax: f64 = 0.0;
    for _ in 0..200 {
        let out = l.period(iref, 500.0);
        n_sat += out.voltage_limited as usize;
        let xi = l.c.integrators();
        xmax = xmax.max(xi.d.abs()).max(xi.q.abs());
        assert!(out.voltage.magnitude() <= vmax * (1.0 + 1e-12));
    }
    let iq_sat = l.x.iq;
    assert!(n_sat > 190, "the scenario must saturate ({n_sat} of 200)");
    assert!(xmax <= vmax, "integrator {xmax} beyond {vmax}");
    let recovery = recovery_time(|| l.period(iref, 300.0).current, iref, tol, ts);
    println!("saturated: iq {iq_sat:.3} A of {} A, max|integrator| {xmax:.3} V (limit {vmax:.3} V); recovery {:.0} us", p.rated_current, recovery * 1e6);
    assert!(recovery <= 2e-3, "recovery {recovery}");

    // Negative control: a PI without anti-windup on the same plant.
    let m = Pmsm::new(p).unwrap();
    let cfg = FocConfig::default_for(&p).unwrap();
    let rk4 = Rk4::new(ts, 4).unwrap();
    let mut x = MotorState::default();
    let (mut xd, mut xq, mut pending) = (0.0, 0.0, Dq::default());
    let mut naive = |w: f64, x: &mut MotorState| {
        let we = p.pole_pairs as f64 * w;
        let (ed, eq) = (iref.d - x.id, iref.q - x.iq);
        xd += cfg.ki_d * ts * ed;
        xq += cfg.ki_q * ts * eq;
        let vd = (-we * p.lq * x.iq + cfg.kp_d * ed + xd).clamp(-vmax, vmax);
        let vq_max = (vmax * vmax - vd * vd).sqrt();
        let vq = (we * (p.ld * x.id + p.flux_linkage) + cfg.kp_q * eq + xq).clamp(-vq_max, vq_max);
        let i = x.current();
        m.step_imposed_speed(x, pending, w, &rk4);
        pending = Dq::new(vd, vq);
        i
    };
    for _ in 0..100 {
        naive(300.0, &mut x);
    }
    for _ in 0..200 {
        naive(500.0, &mut x);
    }
    let naive_recovery = recovery_time(|| naive(300.0, &mut x), iref, tol, ts);
    println!(
        "without anti-windup: recovery {:.0} us",
        naive_recovery * 1e6
    );
    assert!(naive_recovery > 2e-3);
}

/// Time (s) after which the sampled current stays within `tol` of `iref`
/// (searched over 50 ms).
fn recovery_time(mut sample: impl FnMut() -> Dq, iref: Dq, tol: f64, ts: f64) -> f64 {
    let mut last_out = 0;
    for k in 0..500 {
        let i = sample();
        if (i.q - iref.q).abs() > tol || (i.d - iref.d).abs() > tol {
            last_out = k + 1;
        }
    }
    last_out as f64 * ts
}

/// MTPA theory at a current magnitude `I`: on the MTPA curve
/// `id = (psi - sqrt(psi^2 + 8 dL^2 I^2)) / (4 dL)`, `iq = sqrt(I^2 - id^2)`,
/// `Te = 1.5 np iq (psi - dL id)`, while `id = 0` gives `1.5 np psi I`.
fn mtpa_theory(p: &MotorParams, i: f64) -> (f64, f64, f64) {
    let dl = p.lq - p.ld;
    let psi = p.flux_linkage;
    let id = (psi - (psi * psi + 8.0 * dl * dl * i * i).sqrt()) / (4.0 * dl);
    let iq = (i * i - id * id).sqrt();
    (id, iq, 1.5 * p.pole_pairs as f64 * iq * (psi - dl * id))
}

/// On the salient motor A, MTPA yields more torque per ampere than id = 0,
/// by the ratio the closed form predicts (+0.33 % at rated 9 A, +1.6 % at
/// 20 A). Both references are tracked by the closed loop and the ratio is
/// measured from the plant's steady-state currents; the PI leaves no
/// steady-state error and Newton stops at 1e-13, so measured and theoretical
/// ratios must agree to 1e-9.
#[test]
fn mtpa_beats_zero_d_by_the_theoretical_ratio() {
    let p = MotorParams::preset_a();
    let kt = 1.5 * p.pole_pairs as f64 * p.flux_linkage;
    for i_mag in [p.rated_current, 15.0] {
        let (id_th, iq_th, t_mtpa) = mtpa_theory(&p, i_mag);
        let ratio_th = t_mtpa / (kt * i_mag);
        for w in [0.0, 100.0] {
            let mut per_amp = [0.0; 2];
            for (k, (strategy, torque)) in [
                (CurrentStrategy::Mtpa, t_mtpa),
                (CurrentStrategy::ZeroD, kt * i_mag),
            ]
            .into_iter()
            .enumerate()
            {
                let mut l = Loop::new(p);
                let r = l.m.current_reference(torque, strategy).unwrap();
                assert!(!r.limited);
                for _ in 0..300 {
                    l.period(r.current, w);
                }
                let i = l.x.current();
                assert!(
                    (i.magnitude() - i_mag).abs() < 1e-9 * i_mag,
                    "{strategy:?}: |i| {}",
                    i.magnitude()
                );
                if strategy == CurrentStrategy::Mtpa {
                    assert!((i.d - id_th).abs() < 1e-9 && (i.q - iq_th).abs() < 1e-9);
                }
                per_amp[k] = l.m.torque(i) / i.magnitude();
            }
            let ratio = per_amp[0] / per_amp[1];
            println!("motor A |i| {i_mag} A, w {w}: torque/ampere MTPA {:.6} vs id=0 {:.6} N m/A; ratio {ratio:.9} (theory {ratio_th:.9}); MTPA id {id_th:.4} A", per_amp[0], per_amp[1]);
            assert!(ratio > 1.0);
            assert!(
                (ratio / ratio_th - 1.0).abs() < 1e-9,
                "ratio {ratio} vs theory {ratio_th}"
            );
        }
    }
}

/// On the non-salient motor B, MTPA is id = 0.
#[test]
fn mtpa_is_zero_d_on_non_salient_motor() {
    let m = Pmsm::new(MotorParams::preset_b()).unwrap();
    for t in [-0.2, 0.0, 0.05, 0.3] {
        let a = m.current_reference(t, CurrentStrategy::Mtpa).unwrap();
        let b = m.current_reference(t, CurrentStrategy::ZeroD).unwrap();
        assert_eq!(a.current.d, 0.0);
        assert!((a.current.q - b.current.q).abs() < 1e-15);
    }
}

/// Current limit: a torque beyond what max_current gives is cut to the MTPA
/// point at |i| = max_current; and a dq reference beyond the limit is cut by
/// the controller, d first.
#[test]
fn current_limit() {
    let p = MotorParams::preset_a();
    let m = Pmsm::new(p).unwrap();
    let r = m.current_reference(5.0, CurrentStrategy::Mtpa).unwrap();
    assert!(r.limited);
    assert!((r.current.magnitude() - p.max_current).abs() < 1e-12);
    let (id, iq, t) = mtpa_theory(&p, p.max_current);
    assert!((r.current.d - id).abs() < 1e-12 && (r.current.q - iq).abs() < 1e-12);
    assert!((r.torque - t).abs() < 1e-12);
    let r = m.current_reference(-5.0, CurrentStrategy::ZeroD).unwrap();
    assert_eq!(r.current, Dq::new(0.0, -p.max_current));
    assert!(m
        .current_reference(f64::NAN, CurrentStrategy::Mtpa)
        .is_err());

    let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
    let out = c.step_dq(Dq::default(), 0.0, 0.0, Dq::new(-12.0, 30.0));
    assert!(out.current_limited);
    assert_eq!(out.current_ref.d, -12.0);
    assert!((out.current_ref.q - 16.0).abs() < 1e-12);
}

proptest! {
    /// For any torque request within the current limit, the MTPA reference
    /// produces exactly that torque, needs no more current than id = 0, and
    /// no other current angle at the same magnitude gives more torque.
    #[test]
    fn mtpa_reference_is_exact_and_optimal(t in -1.3f64..1.3) {
        let m = Pmsm::new(MotorParams::preset_a()).unwrap();
        let r = m.current_reference(t, CurrentStrategy::Mtpa).unwrap();
        let z = m.current_reference(t, CurrentStrategy::ZeroD).unwrap();
        prop_assert!(!r.limited);
        prop_assert!((m.torque(r.current) - t).abs() <= 1e-12 * (1.0 + t.abs()));
        prop_assert!(r.current.magnitude() <= z.current.magnitude() + 1e-15);
        let i = r.current.magnitude();
        let beta0 = r.current.q.atan2(r.current.d);
        for db in [-0.05, -0.01, -0.001, 0.001, 0.01, 0.05] {
            let b = beta0 + db;
            let other = m.torque(Dq::new(i * b.cos(), i * b.sin()));
            prop_assert!(other.abs() <= r.torque.abs() + 1e-15);
        }
    }

    /// Whatever finite numbers come in (including absurd ones), the command
    /// is finite and inside the voltage circle; the integrators stay within
    /// the circle radius.
    #[test]
    fn foc_output_always_finite_and_within_circle(
        v in prop::array::uniform7(prop_oneof![-1e300f64..1e300, -100.0f64..100.0]),
        steps in 1usize..5,
    ) {
        let p = MotorParams::preset_a();
        let m = Pmsm::new(p).unwrap();
        let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
        for _ in 0..steps {
            let out = c.step(Abc { a: v[0], b: v[1], c: v[2] }, v[3], v[4], Dq::new(v[5], v[6]));
            prop_assert!(out.voltage.is_finite() && out.voltage_ab.alpha.is_finite() && out.voltage_ab.beta.is_finite());
            prop_assert!(out.voltage.magnitude() <= c.voltage_limit() * (1.0 + 1e-12));
            let xi = c.integrators();
            prop_assert!(xi.d.abs() <= c.voltage_limit() && xi.q.abs() <= c.voltage_limit());
        }
    }
}

/// NaN or infinite measurements or references: zero voltage, a fault flag,
/// integrators untouched.
#[test]
fn non_finite_inputs_give_zero_voltage_and_a_fault() {
    let p = MotorParams::preset_a();
    let m = Pmsm::new(p).unwrap();
    let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
    let good = Abc {
        a: 1.0,
        b: -0.5,
        c: -0.5,
    };
    for _ in 0..5 {
        assert!(c.step(good, 0.3, 10.0, Dq::new(0.0, 2.0)).fault.is_none());
    }
    let xi = c.integrators();
    let nan = f64::NAN;
    let bad_inputs = [
        (Abc { a: nan, ..good }, 0.3, 10.0, Dq::new(0.0, 2.0)),
        (
            Abc {
                c: f64::INFINITY,
                ..good
            },
            0.3,
            10.0,
            Dq::new(0.0, 2.0),
        ),
        (good, nan, 10.0, Dq::new(0.0, 2.0)),
        (good, 0.3, nan, Dq::new(0.0, 2.0)),
        (good, 0.3, 10.0, Dq::new(nan, 2.0)),
        (good, 0.3, 10.0, Dq::new(0.0, f64::NEG_INFINITY)),
    ];
    for (i, th, w, r) in bad_inputs {
        let out = c.step(i, th, w, r);
        assert_eq!(out.fault, Some(FocFault::NonFiniteInput));
        assert_eq!(out.voltage, Dq::default());
        assert_eq!((out.voltage_ab.alpha, out.voltage_ab.beta), (0.0, 0.0));
        assert_eq!(c.integrators(), xi);
    }
    let out = c.step_dq(Dq::new(nan, 0.0), 0.0, 0.0, Dq::default());
    assert_eq!(out.fault, Some(FocFault::NonFiniteInput));
    // ...and the model's checked step refuses what a faulty FOC might pass.
    let mut x = MotorState::default();
    let rk4 = Rk4::new(1e-4, 4).unwrap();
    assert!(m
        .try_step(
            &mut x,
            &MotorInput {
                ud: nan,
                ..MotorInput::default()
            },
            &rk4
        )
        .is_err());
}
