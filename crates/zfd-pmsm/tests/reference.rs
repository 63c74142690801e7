//! Comparison with the scipy DOP853 (rtol = atol = 1e-12) reference
//! trajectories in `tests/data/pmsm-{A,B}.json`.

mod common;

use std::f64::consts::PI;

use common::{case, load, params, Case};
use zfd_pmsm::{MotorInput, MotorState, Pmsm, Rk4};

/// Max abs deviation (id, iq, w, theta) of our RK4 run from the reference.
#[derive(Debug, Default, Clone, Copy)]
struct Err4 {
    id: f64,
    iq: f64,
    w: f64,
    theta: f64,
}

#[derive(Clone, Copy, PartialEq)]
enum Inputs {
    /// Inputs sampled at `t_k` and held over `[t_k, t_k + dt)`.
    Zoh,
    /// The case's input formulas evaluated at the RK4 stage times.
    Continuous,
}

/// The input formulas of `meta.cases.<case>` (checked against the sampled
/// `ud`, `uq`, `TL` columns in `input_formulas_match_the_sampled_columns`).
fn formula(name: &str, t: f64) -> MotorInput {
    match name {
        "locked_rotor" => MotorInput {
            ud: 0.0,
            uq: 2.0,
            load_torque: 0.0,
        },
        "free_acceleration" => MotorInput {
            ud: 0.0,
            uq: 6.0,
            load_torque: 0.0,
        },
        "sinusoidal" => MotorInput {
            ud: (2.0 * PI * 300.0 * t).cos(),
            uq: 4.0 * (2.0 * PI * 200.0 * t).sin(),
            load_torque: 0.05,
        },
        _ => unreachable!(),
    }
}

fn run(motor: char, name: &str, substeps: u32, inputs: Inputs) -> Err4 {
    let doc = load(motor);
    let c: Case = case(&doc, name);
    let m = Pmsm::new(params(&doc, &c)).unwrap();
    let rk4 = Rk4::new(c.dt, substeps).unwrap();
    let mut x = MotorState::default();
    let mut e = Err4::default();
    for k in 0..c.t.len() {
        e.id = e.id.max((x.id - c.id[k]).abs());
        e.iq = e.iq.max((x.iq - c.iq[k]).abs());
        e.w = e.w.max((x.w - c.w[k]).abs());
        e.theta = e.theta.max((x.theta - c.theta[k]).abs());
        if k + 1 == c.t.len() {
            break;
        }
        let u = MotorInput {
            ud: c.ud[k],
            uq: c.uq[k],
            load_torque: c.tl[k],
        };
        match (c.locked, inputs) {
            (true, Inputs::Zoh) => m.step_imposed_speed(&mut x, u.voltage(), 0.0, &rk4),
            (true, Inputs::Continuous) => unreachable!("locked-rotor inputs are constant"),
            (false, Inputs::Zoh) => m.step(&mut x, &u, &rk4),
            (false, Inputs::Continuous) => {
                m.step_with_input_fn(&mut x, c.t[k], &rk4, |t| formula(name, t))
            }
        }
    }
    println!(
        "motor {motor} {name:18} substeps {substeps} {:10}: max|did| {:.3e} A, max|diq| {:.3e} A, max|dw| {:.3e} rad/s, max|dtheta| {:.3e} rad",
        if inputs == Inputs::Zoh { "ZOH" } else { "continuous" },
        e.id, e.iq, e.w, e.theta
    );
    e
}

const MOTORS: [char; 2] = ['A', 'B'];

/// Tolerances of the issue: RK4 at the files' 10 us sampling without substeps
/// must stay within 1e-6 (A, rad/s); with 4 substeps the RK4 truncation error
/// (~ h^4) drops by 256 and the comparison is limited by the reference itself,
/// whose rerun at max_step 1 us moved it by up to 2.2e-10: 1e-9 leaves a
/// factor ~4 over that floor.
fn tolerance(substeps: u32) -> f64 {
    match substeps {
        1 => 1e-6,
        4 => 1e-9,
        _ => unreachable!(),
    }
}

fn assert_within(e: Err4, tol: f64, what: &str) {
    assert!(e.id <= tol, "{what}: max|did| = {:e} > {tol:e}", e.id);
    assert!(e.iq <= tol, "{what}: max|diq| = {:e} > {tol:e}", e.iq);
    assert!(e.w <= tol, "{what}: max|dw| = {:e} > {tol:e}", e.w);
}

/// Locked rotor (imposed w = 0) and the free acceleration have constant
/// inputs, so the zero-order hold is exact and our RK4 must reproduce the
/// reference to the truncation error of RK4.
#[test]
fn constant_input_cases_match_reference() {
    for motor in MOTORS {
        for name in ["locked_rotor", "free_acceleration"] {
            for s in [1, 4] {
                let e = run(motor, name, s, Inputs::Zoh);
                assert_within(e, tolerance(s), &format!("{motor} {name} x{s}"));
            }
        }
    }
}

/// The sinusoidal case of the reference was integrated by `solve_ivp` with
/// the input formulas evaluated continuously in time (the generator line in
/// `meta`; the sampled `ud`, `uq` columns are only a record). With the
/// formulas evaluated at the RK4 stage times our RK4 meets the same
/// tolerances as the constant-input cases.
#[test]
fn sinusoidal_case_matches_reference_with_continuous_inputs() {
    for motor in MOTORS {
        for s in [1, 4] {
            let e = run(motor, "sinusoidal", s, Inputs::Continuous);
            assert_within(e, tolerance(s), &format!("{motor} sinusoidal x{s}"));
        }
    }
}

/// With a zero-order hold the sinusoidal inputs lag the continuous ones by
/// half a sample on average (dt/2 = 5 us: about 0.025 V on uq = 4 sin(2 pi
/// 200 t)), which moves the currents by ~1e-2 A: the ZOH product stepping
/// cannot match this reference, and the gap is the input convention, not the
/// integrator: ZOH at 1 and 4 substeps agree with each other to RK4 accuracy
/// while both sit ~1e-2 A away from the continuous-input reference.
#[test]
fn sinusoidal_zoh_differs_from_reference_by_the_input_convention_only() {
    for motor in MOTORS {
        let e1 = run(motor, "sinusoidal", 1, Inputs::Zoh);
        let e4 = run(motor, "sinusoidal", 4, Inputs::Zoh);
        assert!(e1.iq > 1e-3 && e4.iq > 1e-3, "ZOH unexpectedly matches");
        assert!((e1.iq - e4.iq).abs() < 1e-6 && (e1.id - e4.id).abs() < 1e-6);
    }
}

/// The sampled input columns are the meta formulas at the sample times, and
/// the `Te` column is our torque formula applied to the sampled currents.
#[test]
fn input_formulas_and_torque_match_the_sampled_columns() {
    for motor in MOTORS {
        let doc = load(motor);
        for name in ["locked_rotor", "free_acceleration", "sinusoidal"] {
            let c = case(&doc, name);
            let m = Pmsm::new(params(&doc, &c)).unwrap();
            for k in 0..c.t.len() {
                assert!((c.t[k] - k as f64 * c.dt).abs() < 1e-15);
                let u = formula(name, c.t[k]);
                // The argument 2 pi f t (up to 38 rad) is rounded differently
                // by numpy and by us (operation order): a few ulp of the
                // argument, times the amplitude, plus the 17-digit printout.
                let arg_ulps = 8.0 * f64::EPSILON * (2.0 * PI * 300.0 * c.t[k] + 1.0);
                let (dud, duq) = ((u.ud - c.ud[k]).abs(), (u.uq - c.uq[k]).abs());
                assert!(dud <= 1.0 * arg_ulps, "{motor} {name} ud[{k}]: {dud:e}");
                assert!(duq <= 4.0 * arg_ulps, "{motor} {name} uq[{k}]: {duq:e}");
                assert!((u.load_torque - c.tl[k]).abs() < 1e-15);
                let te = m.torque(zfd_pmsm::Dq::new(c.id[k], c.iq[k]));
                assert!(
                    (te - c.te[k]).abs() <= 1e-14 * (1.0 + te.abs()),
                    "{motor} {name} Te[{k}]"
                );
            }
        }
    }
}
