//! Physics checks of the dq model and of its RK4 integration.

use zfd_pmsm::{Dq, EnergyLedger, MotorInput, MotorParams, MotorState, Pmsm, PmsmError, Rk4};

fn motors() -> [(char, Pmsm); 2] {
    [
        ('A', Pmsm::new(MotorParams::preset_a()).unwrap()),
        ('B', Pmsm::new(MotorParams::preset_b()).unwrap()),
    ]
}

/// Locked rotor (imposed w = 0): the two axes decouple into RL circuits,
/// `i(t) = u/Rs (1 - exp(-Rs t / L))`. The RK4 amplification factor
/// `1 + z + z^2/2 + z^3/6 + z^4/24` (z = -Rs h / L) differs from `exp(z)` by
/// `~ |z|^5 / 120` per step; summed over the step response the error peaks
/// near `t = L / Rs` at `(u / Rs) z^4 / (120 e)`. We assert that bound
/// (+10 % for the higher-order terms) at one substep of 10 us, so the test
/// fails if the integrator is anything less than 4th order.
#[test]
fn locked_rotor_is_the_analytic_rl_step() {
    for (name, m) in motors() {
        let p = *m.params();
        let u = Dq::new(1.5, 2.0);
        let dt = 1e-5;
        let rk4 = Rk4::new(dt, 1).unwrap();
        let mut x = MotorState::default();
        let (mut ed, mut eq): (f64, f64) = (0.0, 0.0);
        for k in 1..=1000 {
            m.step_imposed_speed(&mut x, u, 0.0, &rk4);
            let t = k as f64 * dt;
            ed = ed.max((x.id - u.d / p.rs * (1.0 - (-p.rs * t / p.ld).exp())).abs());
            eq = eq.max((x.iq - u.q / p.rs * (1.0 - (-p.rs * t / p.lq).exp())).abs());
            assert_eq!(x.w, 0.0);
            assert_eq!(x.theta, 0.0);
        }
        let bound = |ui: f64, l: f64| {
            let z = p.rs * dt / l;
            1.1 * (ui / p.rs) * z.powi(4) / (120.0 * std::f64::consts::E) + 1e-14
        };
        println!("motor {name}: locked rotor max err id {ed:.3e} A (bound {:.3e}), iq {eq:.3e} A (bound {:.3e})", bound(u.d, p.ld), bound(u.q, p.lq));
        assert!(ed <= bound(u.d, p.ld), "{name}: id err {ed:e}");
        assert!(eq <= bound(u.q, p.lq), "{name}: iq err {eq:e}");
    }
}

/// Constant voltage at constant imposed speed: the currents settle at the
/// solution of the linear 2x2 system
/// `[ Rs, -we Lq ; we Ld, Rs ] [id; iq] = [ud; uq - we psi]`. A steady state of
/// `x' = A x + b` is a fixed point of RK4 (all stages vanish), so the only
/// residual is the decayed transient, `exp(-Rs t / L)` over 60 ms (< 1e-12 A)
/// plus rounding.
#[test]
fn imposed_speed_steady_state_solves_the_linear_system() {
    for (name, m) in motors() {
        let p = *m.params();
        for (w, u) in [(100.0, Dq::new(-1.0, 5.0)), (-250.0, Dq::new(2.0, -3.0))] {
            let we = p.pole_pairs as f64 * w;
            let (a11, a12, a21, a22) = (p.rs, -we * p.lq, we * p.ld, p.rs);
            let (b1, b2) = (u.d, u.q - we * p.flux_linkage);
            let det = a11 * a22 - a12 * a21;
            let id = (b1 * a22 - a12 * b2) / det;
            let iq = (a11 * b2 - a21 * b1) / det;
            let rk4 = Rk4::new(1e-4, 4).unwrap();
            let mut x = MotorState::default();
            for _ in 0..600 {
                m.step_imposed_speed(&mut x, u, w, &rk4);
            }
            println!("motor {name} w {w}: steady id {:.12} (analytic {id:.12}), iq {:.12} (analytic {iq:.12})", x.id, x.iq);
            assert!((x.id - id).abs() < 1e-9, "{name}: id {} vs {id}", x.id);
            assert!((x.iq - iq).abs() < 1e-9, "{name}: iq {} vs {iq}", x.iq);
            assert!((x.theta - w * 0.06).abs() < 1e-9);
        }
    }
}

fn free_acceleration(m: &Pmsm, dt: f64, t_end: f64) -> Vec<MotorState> {
    let n = (t_end / dt).round() as usize;
    let rk4 = Rk4::new(dt, 1).unwrap();
    let u = MotorInput {
        ud: 0.0,
        uq: 6.0,
        load_torque: 0.0,
    };
    let mut x = MotorState::default();
    let mut out = vec![x];
    for _ in 0..n {
        m.step(&mut x, &u, &rk4);
        out.push(x);
    }
    out
}

/// Max deviation of a trajectory at step `dt` from a fine one at `dt / r`, on
/// the coarse grid; currents (A) and speed (rad/s) separately.
fn max_dev(coarse: &[MotorState], fine: &[MotorState], r: usize) -> (f64, f64) {
    let mut ei: f64 = 0.0;
    let mut ew: f64 = 0.0;
    for (k, c) in coarse.iter().enumerate() {
        let f = &fine[k * r];
        ei = ei.max((c.id - f.id).abs()).max((c.iq - f.iq).abs());
        ew = ew.max((c.w - f.w).abs());
    }
    (ei, ew)
}

/// Observed order of RK4: the error at dt against dt/2, measured against a
/// 64x finer RK4 run (whose own error is 64^4 = 1.7e7 times smaller), on the
/// free-acceleration case (uq = 6 V step, motor A, 20 ms). dt = 100 us and
/// 50 us keep |h lambda| small enough for the asymptotic regime (fastest
/// electrical pole Rs/L ~ 1e3/s, electrical speed up to ~700 rad/s) and the
/// errors far above rounding. Expected: log2(err(dt) / err(dt/2)) = 4 +- 0.3.
#[test]
fn rk4_observed_order_is_four() {
    for (name, m) in motors() {
        let dt = 1e-4;
        let t_end = 0.02;
        let fine = free_acceleration(&m, dt / 64.0, t_end);
        let c1 = free_acceleration(&m, dt, t_end);
        let c2 = free_acceleration(&m, dt / 2.0, t_end);
        let (ei1, ew1) = max_dev(&c1, &fine, 64);
        let (ei2, ew2) = max_dev(&c2, &fine, 32);
        let oi = (ei1 / ei2).log2();
        let ow = (ew1 / ew2).log2();
        println!("motor {name}: err(dt=100us) i {ei1:.3e} A w {ew1:.3e} rad/s; err(50us) i {ei2:.3e} w {ew2:.3e}; order i {oi:.3} w {ow:.3}");
        assert!((oi - 4.0).abs() <= 0.3, "{name}: current order {oi}");
        assert!((ow - 4.0).abs() <= 0.3, "{name}: speed order {ow}");
    }
}

/// Relative energy-balance residuals (electrical, mechanical) of a 50 ms
/// free-rotor run with sinusoidal voltages and a load, 100 us periods with
/// `substeps` RK4 substeps each; relative to the largest term.
fn free_run_energy_residual(m: &Pmsm, substeps: u32, report: bool) -> (f64, f64) {
    let rk4 = Rk4::new(1e-4, substeps).unwrap();
    let mut x = MotorState::default();
    let mut led = EnergyLedger::default();
    for k in 0..500 {
        let t = k as f64 * 1e-4;
        let u = MotorInput {
            ud: 1.5 * (2.0 * std::f64::consts::PI * 70.0 * t).cos(),
            uq: 5.0 * (2.0 * std::f64::consts::PI * 40.0 * t).sin() + 2.0,
            load_torque: 0.01,
        };
        m.step_with_energy(&mut x, &mut led, &u, &rk4);
    }
    let wmag = m.magnetic_energy(x.current());
    let ekin = m.kinetic_energy(x.w);
    let scale = led.input.abs().max(led.copper).max(led.shaft.abs());
    let e_el = (led.input - led.copper - led.shaft - wmag) / scale;
    let e_mech = (led.shaft - ekin - led.viscous - led.load) / scale;
    if report {
        println!("  x{substeps:<2}: E_in {:.6e} J, E_cu {:.6e}, W_shaft {:.6e}, W_mag {wmag:.3e}, E_kin {ekin:.3e}, E_visc {:.3e}, E_load {:.3e}; rel. residual electrical {e_el:.2e}, mechanical {e_mech:.2e}", led.input, led.copper, led.shaft, led.viscous, led.load);
    }
    // The run must actually exercise all terms.
    assert!(led.copper > 0.0 && led.viscous > 0.0 && led.load.abs() > 0.0 && ekin > 0.0);
    (e_el, e_mech)
}

/// Energy balance over a run with sinusoidal voltages and a load:
/// `E_in = E_cu + W_shaft + delta(W_mag)` and
/// `W_shaft = delta(E_kin) + E_visc + E_load`. The integrals ride along as
/// extra RK4 states, so a bookkeeping error (a missing 1.5, a wrong sign)
/// would leave an O(1) residual; what remains is RK4's truncation of the
/// quadratic invariants (W_mag and E_kin are quadratic in the state; RK4
/// conserves only linear ones), which scales like h^4. We check both: the
/// residual at 10 us substeps (the reference sampling) is <= 1e-9 of the
/// largest term, and halving the substep from 25 us to 12.5 us shrinks it by
/// 2^(4 +- 0.5), i.e. it is truncation, not a modelling gap. (At the
/// product's 25 us substeps the residual is ~2e-9 for motor B.)
#[test]
fn energy_balance_closes() {
    for (name, m) in motors() {
        println!("motor {name}:");
        let (el, me) = free_run_energy_residual(&m, 10, true);
        assert!(el.abs() <= 1e-9, "{name}: electrical balance {el:e}");
        assert!(me.abs() <= 1e-9, "{name}: mechanical balance {me:e}");
        let (el4, me4) = free_run_energy_residual(&m, 4, true);
        let (el8, me8) = free_run_energy_residual(&m, 8, true);
        let (oe, om) = ((el4 / el8).abs().log2(), (me4 / me8).abs().log2());
        println!("  residual order electrical {oe:.2}, mechanical {om:.2}");
        assert!((oe - 4.0).abs() <= 0.5 && (om - 4.0).abs() <= 0.5);
    }
}

/// Same balance with the speed imposed from outside (shaft work goes to
/// whatever drives the rotor), 10 us substeps.
#[test]
fn energy_balance_closes_at_imposed_speed() {
    for (name, m) in motors() {
        let rk4 = Rk4::new(1e-4, 10).unwrap();
        let mut x = MotorState::default();
        let mut led = EnergyLedger::default();
        for k in 0..500 {
            let t = k as f64 * 1e-4;
            let w = 150.0 * (2.0 * std::f64::consts::PI * 10.0 * t).sin();
            let u = Dq::new(
                -1.0,
                4.0 + 2.0 * (2.0 * std::f64::consts::PI * 55.0 * t).cos(),
            );
            m.step_imposed_speed_with_energy(&mut x, &mut led, u, w, &rk4);
        }
        let wmag = m.magnetic_energy(x.current());
        let scale = led.input.abs().max(led.copper).max(led.shaft.abs());
        let e = (led.input - led.copper - led.shaft - wmag) / scale;
        println!(
            "motor {name}: imposed speed, rel. residual {e:.2e} (E_in {:.4e} J, W_shaft {:.4e} J)",
            led.input, led.shaft
        );
        assert!(e.abs() <= 1e-9, "{name}: balance {e:e}");
    }
}

/// The functions exposed for an outer coupled integrator
/// ([`Pmsm::current_derivative`], [`Pmsm::torque`]) are exactly what the
/// free-rotor step integrates: an RK4 written here from them (with the
/// rotor equation `J w' = Te - TL - b w`) reproduces `Pmsm::step` to rounding.
#[test]
fn outer_integrator_with_exposed_functions_reproduces_step() {
    for (name, m) in motors() {
        let p = *m.params();
        let u = MotorInput {
            ud: 0.7,
            uq: 3.0,
            load_torque: 0.02,
        };
        let f = |y: [f64; 4]| -> [f64; 4] {
            let i = Dq::new(y[0], y[1]);
            let di = m.current_derivative(i, y[2], u.voltage());
            let dw = (m.torque(i) - u.load_torque - p.viscous_loss * y[2]) / p.rotor_inertia;
            [di.d, di.q, dw, y[2]]
        };
        let h = 2.5e-5;
        let mut y = [0.0; 4];
        let mut x = MotorState::default();
        let rk4 = Rk4::new(h, 1).unwrap();
        for _ in 0..400 {
            let add = |a: [f64; 4], b: [f64; 4], s: f64| {
                [
                    a[0] + s * b[0],
                    a[1] + s * b[1],
                    a[2] + s * b[2],
                    a[3] + s * b[3],
                ]
            };
            let k1 = f(y);
            let k2 = f(add(y, k1, h / 2.0));
            let k3 = f(add(y, k2, h / 2.0));
            let k4 = f(add(y, k3, h));
            for i in 0..4 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            m.step(&mut x, &u, &rk4);
        }
        let d = [x.id - y[0], x.iq - y[1], x.w - y[2], x.theta - y[3]];
        println!("motor {name}: step vs outer RK4 {d:?}");
        // 400 steps of O(10) flops, relative rounding ~1e-16 each.
        for (k, v) in [x.id, x.iq, x.w, x.theta].iter().enumerate() {
            assert!(
                d[k].abs() <= 1e-12 * (1.0 + v.abs()),
                "{name}: component {k} differs by {}",
                d[k]
            );
        }
        // ... and the derivative agrees with the pieces.
        let s = MotorState {
            id: 1.0,
            iq: 2.0,
            w: 30.0,
            theta: 0.1,
        };
        let dx = m.derivative(&s, &u);
        let di = m.current_derivative(s.current(), s.w, u.voltage());
        assert_eq!((dx.id, dx.iq, dx.theta), (di.d, di.q, s.w));
    }
}

/// Sign conventions: positive iq gives positive torque for both motors; for
/// the salient motor A (Ld < Lq) a negative id adds reluctance torque.
#[test]
fn torque_signs() {
    let a = Pmsm::new(MotorParams::preset_a()).unwrap();
    let b = Pmsm::new(MotorParams::preset_b()).unwrap();
    assert!(a.torque(Dq::new(0.0, 1.0)) > 0.0);
    assert!(b.torque(Dq::new(0.0, 1.0)) > 0.0);
    // 1.5 np psi iq
    assert!((a.torque(Dq::new(0.0, 2.0)) - 1.5 * 5.0 * 0.0088 * 2.0).abs() < 1e-15);
    assert!(a.torque(Dq::new(-2.0, 2.0)) > a.torque(Dq::new(0.0, 2.0)));
    assert_eq!(b.torque(Dq::new(-2.0, 2.0)), b.torque(Dq::new(0.0, 2.0)));
}

/// The checked step refuses non-finite state or inputs with a typed error and
/// leaves the state as it was; the unchecked hot path is documented to
/// propagate them.
#[test]
fn try_step_refuses_nan() {
    let m = Pmsm::new(MotorParams::preset_a()).unwrap();
    let rk4 = Rk4::new(1e-4, 4).unwrap();
    let x0 = MotorState {
        id: 1.0,
        iq: 2.0,
        w: 3.0,
        theta: 4.0,
    };
    let mut x = x0;
    let bad = MotorInput {
        ud: f64::NAN,
        uq: 1.0,
        load_torque: 0.0,
    };
    assert!(matches!(
        m.try_step(&mut x, &bad, &rk4),
        Err(PmsmError::NonFinite { name: "ud", .. })
    ));
    assert_eq!(x, x0);
    let bad = MotorInput {
        ud: 0.0,
        uq: 1.0,
        load_torque: f64::INFINITY,
    };
    assert!(matches!(
        m.try_step(&mut x, &bad, &rk4),
        Err(PmsmError::NonFinite {
            name: "load_torque",
            ..
        })
    ));
    let mut xn = MotorState { w: f64::NAN, ..x0 };
    assert!(matches!(
        m.try_step(&mut xn, &MotorInput::default(), &rk4),
        Err(PmsmError::NonFinite { name: "w", .. })
    ));
    assert!(m.try_step(&mut x, &MotorInput::default(), &rk4).is_ok());
    assert_ne!(x, x0);
}
