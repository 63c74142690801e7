//! A PMSM driven by sampled inputs: pure Rust, no Python here.

use zfd_pmsm::{Dq, MotorInput, MotorState, Pmsm, Rk4};

/// The columns of a run, one entry per sample time.
#[derive(Clone, Debug, Default)]
pub struct MotorRun {
    /// d-axis current \[A\].
    pub id: Vec<f64>,
    /// q-axis current \[A\].
    pub iq: Vec<f64>,
    /// Mechanical speed \[rad/s\].
    pub w: Vec<f64>,
    /// Mechanical angle \[rad\] (not wrapped).
    pub theta: Vec<f64>,
    /// Electromagnetic torque \[N*m\].
    pub te: Vec<f64>,
}

/// Integrates `motor` from `x0` over the sample times `t` (strictly
/// increasing, finite), the inputs of sample `k` held on `[t[k], t[k+1])`
/// (zero-order hold), `substeps` RK4 steps per interval. With
/// `locked_rotor` the speed is held at 0 (only the currents move).
/// The state at `t[k]` is sample `k`.
pub fn run(
    motor: &Pmsm,
    t: &[f64],
    ud: &[f64],
    uq: &[f64],
    load: &[f64],
    substeps: u32,
    locked_rotor: bool,
    x0: MotorState,
) -> Result<MotorRun, String> {
    let n = t.len();
    for (name, v) in [("ud", ud), ("uq", uq), ("load_torque", load)] {
        if v.len() != n {
            return Err(format!(
                "{name}: expected {n} samples (the length of t), got {}",
                v.len()
            ));
        }
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return Err(format!("{name}[{k}] is not finite ({})", v[k]));
        }
    }
    if let Some(k) = t.iter().position(|x| !x.is_finite()) {
        return Err(format!("t[{k}] is not finite ({})", t[k]));
    }
    if let Some(k) = (1..n).find(|&k| t[k] <= t[k - 1]) {
        return Err(format!(
            "t must be strictly increasing: t[{}] = {} <= t[{}] = {}",
            k,
            t[k],
            k - 1,
            t[k - 1]
        ));
    }
    if substeps == 0 {
        return Err("substeps must be >= 1".into());
    }
    if !x0.is_finite() {
        return Err(format!("initial_state is not finite: {x0:?}"));
    }
    let mut out = MotorRun {
        id: Vec::with_capacity(n),
        iq: Vec::with_capacity(n),
        w: Vec::with_capacity(n),
        theta: Vec::with_capacity(n),
        te: Vec::with_capacity(n),
    };
    let mut x = x0;
    if locked_rotor {
        x.w = 0.0;
    }
    for k in 0..n {
        out.id.push(x.id);
        out.iq.push(x.iq);
        out.w.push(x.w);
        out.theta.push(x.theta);
        out.te.push(motor.torque(x.current()));
        if k + 1 == n {
            break;
        }
        let rk4 = Rk4::new(t[k + 1] - t[k], substeps).map_err(|e| e.to_string())?;
        if locked_rotor {
            motor.step_imposed_speed(&mut x, Dq { d: ud[k], q: uq[k] }, 0.0, &rk4);
        } else {
            let u = MotorInput {
                ud: ud[k],
                uq: uq[k],
                load_torque: load[k],
            };
            motor.step(&mut x, &u, &rk4);
        }
    }
    Ok(out)
}
