//! The identification's regressor: the column layout (base inertial
//! parameters, then friction per joint), the state of every record by the
//! chosen source, and the block-averaged equations walked from the records.

use zfd_core::{gravity_torque, regressor, BaseParameters, RegressorWorkspace, Robot, Workspace};

use super::identify::{FrictionModel, IdentifyOptions, StateSource};
use super::CalibError;
use zfd_control::motor_params_for;
use zfd_control::TickRecord;

/// Column layout of the identification regressor.
#[derive(Clone, Debug, PartialEq, Default)]
pub(super) struct Layout {
    pub(super) n: usize,
    /// Structural base parameters (indices into pi).
    pub(super) base: Vec<usize>,
    pub(super) base_names: Vec<String>,
    pub(super) base_model: Vec<f64>,
    /// Model pi (for the friction-only target).
    pub(super) pi_model: Vec<f64>,
    /// Columns per joint for friction: viscous, coulomb+, coulomb- (the
    /// same as coulomb+ when symmetric), stribeck+, stribeck-, load
    /// (`|G_j| s(qd)`, with the load friction model).
    pub(super) asym: bool,
    pub(super) stribeck: Option<f64>,
    pub(super) load: bool,
    pub(super) friction_per_joint: usize,
    /// Whether the inertial columns are in the fitted set.
    pub(super) full: bool,
    /// Known drive-train terms per joint: Jm r^2, r^2 b.
    pub(super) armature: Vec<f64>,
    pub(super) rotor_loss: Vec<f64>,
}

impl Layout {
    pub(super) fn new(robot: &Robot, opts: &IdentifyOptions) -> Result<Self, CalibError> {
        let n = robot.dof();
        let base = BaseParameters::compute(robot, 40, 1)?;
        let pi = robot.inertial_parameters();
        let names = robot.inertial_parameter_names();
        let fpj = 2
            + usize::from(opts.asymmetric_coulomb)
            + opts
                .stribeck_velocity
                .map_or(0, |_| 1 + usize::from(opts.asymmetric_coulomb))
            + usize::from(opts.friction_model == FrictionModel::Load);
        let mut rotor_loss = Vec::with_capacity(n);
        for j in 0..n {
            let r = robot.drive()[j].gear_ratio;
            rotor_loss.push(r * r * motor_params_for(robot, j)?.viscous_loss);
        }
        Ok(Self {
            n,
            base_names: base.describe(&names),
            base_model: base.reduce(&pi),
            base: base.independent,
            pi_model: pi,
            asym: opts.asymmetric_coulomb,
            stribeck: opts.stribeck_velocity,
            load: opts.friction_model == FrictionModel::Load,
            friction_per_joint: fpj,
            full: true,
            armature: robot.armature(),
            rotor_loss,
        })
    }

    /// The load column's offset in a joint's friction columns (the last).
    pub(super) fn load_offset(&self) -> Option<usize> {
        self.load.then(|| self.friction_per_joint - 1)
    }

    pub(super) fn nb(&self) -> usize {
        self.base.len()
    }

    /// Columns of the full set: base, then friction.
    pub(super) fn ncols(&self) -> usize {
        self.nb() + self.friction_per_joint * self.n
    }

    pub(super) fn friction_names(&self, robot: &Robot) -> Vec<(String, &'static str)> {
        let mut v = Vec::new();
        for name in robot.joint_names() {
            v.push((format!("viscous_{name}"), "N*m*s/rad"));
            if self.asym {
                v.push((format!("coulomb+_{name}"), "N*m"));
                v.push((format!("coulomb-_{name}"), "N*m"));
            } else {
                v.push((format!("coulomb_{name}"), "N*m"));
            }
            if self.stribeck.is_some() {
                if self.asym {
                    v.push((format!("stribeck_excess+_{name}"), "N*m"));
                    v.push((format!("stribeck_excess-_{name}"), "N*m"));
                } else {
                    v.push((format!("stribeck_excess_{name}"), "N*m"));
                }
            }
            if self.load {
                v.push((format!("load_{name}"), "1"));
            }
        }
        v
    }

    pub(super) fn friction_model(&self, robot: &Robot) -> Vec<f64> {
        let mut v = Vec::new();
        for f in robot.friction() {
            v.push(f.viscous);
            v.push(f.coulomb_positive);
            if self.asym {
                v.push(f.coulomb_negative);
            }
            if self.stribeck.is_some() {
                let (sp, sn) = f.stribeck.map_or((0.0, 0.0), |s| {
                    (
                        s.static_positive - f.coulomb_positive,
                        s.static_negative - f.coulomb_negative,
                    )
                });
                v.push(sp);
                if self.asym {
                    v.push(sn);
                }
            }
            if self.load {
                v.push(f.load);
            }
        }
        v
    }

    /// Fills the friction columns of joint `j` for one sample at the
    /// gravity load `load = |G_j(q)|` \[N*m\] (added, for block averaging).
    pub(super) fn add_friction(&self, j: usize, qd: f64, load: f64, w: f64, phi: &mut [f64]) {
        let o = self.nb() + self.friction_per_joint * j;
        let s = if qd > 0.0 { 1.0 } else { -1.0 };
        let mut c = o;
        phi[c] += w * qd;
        c += 1;
        if self.asym {
            if s > 0.0 {
                phi[c] += w;
            } else {
                phi[c + 1] -= w;
            }
            c += 2;
        } else {
            phi[c] += w * s;
            c += 1;
        }
        if let Some(vs) = self.stribeck {
            let e = (-(qd / vs) * (qd / vs)).exp();
            if self.asym {
                if s > 0.0 {
                    phi[c] += w * e;
                } else {
                    phi[c + 1] -= w * e;
                }
            } else {
                phi[c] += w * s * e;
            }
        }
        if let Some(off) = self.load_offset() {
            phi[o + off] += w * load * s;
        }
    }
}

/// The state of every record by the chosen source, and its validity.
struct States {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    jerk: Vec<f64>,
    valid: Vec<bool>,
}

/// Computes (q, qd, qdd) per record (`n` values each, record-major) and the
/// jerk by a central difference of qdd over +-`jerk_span` seconds.
///
/// The controller's estimates are its observer's prediction for the next
/// tick, so [`StateSource::Estimated`] moves them back by one control
/// period (`q - T qd`, `qd - T qdd`, `T` from the records' tick numbers).
fn compute_states(recs: &[TickRecord], src: StateSource, n: usize, jerk_span: f64) -> States {
    let m = recs.len();
    let mut st = States {
        q: vec![0.0; m * n],
        qd: vec![0.0; m * n],
        qdd: vec![0.0; m * n],
        jerk: vec![0.0; m * n],
        valid: vec![false; m],
    };
    // the control period, from tick numbers and times
    let period = if m >= 2 && recs[m - 1].tick > recs[0].tick {
        (recs[m - 1].t - recs[0].t) / (recs[m - 1].tick - recs[0].tick) as f64
    } else {
        0.0
    };
    for k in 0..m {
        let r = &recs[k];
        let o = k * n;
        match src {
            StateSource::EstimatedRaw => {
                st.q[o..o + n].copy_from_slice(&r.q_est[..n]);
                st.qd[o..o + n].copy_from_slice(&r.qd_est[..n]);
                st.qdd[o..o + n].copy_from_slice(&r.qdd_est[..n]);
                st.valid[k] = true;
            }
            StateSource::Estimated | StateSource::True => {
                if k == 0 || k + 1 >= m {
                    continue;
                }
                let (a, b) = (&recs[k - 1], &recs[k + 1]);
                let dt = b.t - a.t;
                if !(dt > 0.0 && dt.is_finite()) {
                    continue;
                }
                for j in 0..n {
                    if src == StateSource::Estimated {
                        let qdd = (b.qd_est[j] - a.qd_est[j]) / dt;
                        st.q[o + j] = r.q_est[j] - period * r.qd_est[j];
                        st.qd[o + j] = r.qd_est[j] - period * qdd;
                        st.qdd[o + j] = qdd;
                    } else {
                        st.q[o + j] = r.q[j];
                        st.qd[o + j] = r.qd[j];
                        st.qdd[o + j] = (b.qd[j] - a.qd[j]) / dt;
                    }
                }
                st.valid[k] = true;
            }
        }
    }
    let dt_rec = if m >= 2 {
        ((recs[m - 1].t - recs[0].t) / (m - 1) as f64).max(1e-9)
    } else {
        1e-4
    };
    let h = ((jerk_span / dt_rec).round() as usize).max(1);
    let had = st.valid.clone();
    for k in 0..m {
        if k < h || k + h >= m || !had[k - h] || !had[k + h] {
            st.valid[k] = false;
            continue;
        }
        let dt = recs[k + h].t - recs[k - h].t;
        for j in 0..n {
            st.jerk[k * n + j] = (st.qdd[(k + h) * n + j] - st.qdd[(k - h) * n + j]) / dt;
        }
    }
    st
}

/// One block-averaged equation: joint, regressor row (full layout), the
/// measured torque and the known drive-train and model torques.
pub(super) struct Row<'a> {
    pub(super) joint: usize,
    pub(super) phi: &'a [f64],
    /// `tau_joint + tau_hand` \[N*m\].
    pub(super) measured: f64,
    /// Known rotor terms `Jm r^2 qdd + r^2 b qd` \[N*m\].
    pub(super) rotor: f64,
    /// The model's rigid-body torque `Y pi_model` \[N*m\].
    pub(super) rigid_model: f64,
    /// The block's mean gravity load `|G_j(q)|` of the model \[N*m\] (0
    /// without the load term).
    pub(super) load: f64,
}

/// Walks the records in blocks and calls `f` for every usable equation.
pub(super) fn for_each_row(
    recs: &[TickRecord],
    robot: &Robot,
    lay: &Layout,
    opts: &IdentifyOptions,
    mut f: impl FnMut(&Row<'_>),
) -> Result<(), CalibError> {
    let n = robot.dof();
    let p = lay.ncols();
    let mut rws = RegressorWorkspace::new(robot);
    let mut ws = Workspace::new(robot);
    let mut gabs = vec![0.0; n];
    let mut load = vec![0.0; n];
    let st = compute_states(recs, opts.state, n, JERK_SPAN);
    let dt = if recs.len() >= 2 {
        ((recs[recs.len() - 1].t - recs[0].t) / (recs.len() - 1) as f64).max(1e-9)
    } else {
        1e-4
    };
    let block = ((opts.block_time / dt).round() as usize).max(1);
    let max_jerk = opts.max_jerk.unwrap_or(f64::INFINITY);
    let mut phi = vec![vec![0.0; p]; n];
    let mut meas = vec![0.0; n];
    let mut rotor = vec![0.0; n];
    let mut rigid = vec![0.0; n];
    let mut sign = vec![0i8; n];
    let mut ok = vec![true; n];
    let mut k = 0;
    while k < recs.len() {
        let end = (k + block).min(recs.len());
        for j in 0..n {
            phi[j].fill(0.0);
            meas[j] = 0.0;
            rotor[j] = 0.0;
            rigid[j] = 0.0;
            load[j] = 0.0;
            sign[j] = 0;
            ok[j] = true;
        }
        let mut count = 0usize;
        for kk in k..end {
            if !st.valid[kk] {
                continue;
            }
            let o = kk * n;
            let (q, qd, qdd) = (&st.q[o..o + n], &st.qd[o..o + n], &st.qdd[o..o + n]);
            // rows of joints too slow, reversing or too jerky anywhere in
            // the block are dropped
            for j in 0..n {
                let s = if qd[j] >= opts.min_speed {
                    1
                } else if qd[j] <= -opts.min_speed {
                    -1
                } else {
                    0
                };
                if s == 0 || (sign[j] != 0 && sign[j] != s) || st.jerk[o + j].abs() > max_jerk {
                    ok[j] = false;
                }
                sign[j] = s;
            }
            if !ok.iter().any(|&o| o) {
                continue;
            }
            let y = match regressor(robot, &mut rws, q, qd, qdd) {
                Ok(y) => y,
                Err(_) => {
                    // a NaN in the log: drop the block for every joint
                    ok.fill(false);
                    continue;
                }
            };
            if lay.load {
                match gravity_torque(robot, &mut ws, q) {
                    Ok(g) => {
                        for j in 0..n {
                            gabs[j] = g[j].abs();
                        }
                    }
                    Err(_) => {
                        ok.fill(false);
                        continue;
                    }
                }
            }
            count += 1;
            let r = &recs[kk];
            for j in 0..n {
                if !ok[j] {
                    continue;
                }
                let pj = &mut phi[j];
                for (c, &col) in lay.base.iter().enumerate() {
                    pj[c] += y[(j, col)];
                }
                let mut rm = 0.0;
                for (c, &v) in lay.pi_model.iter().enumerate() {
                    rm += y[(j, c)] * v;
                }
                rigid[j] += rm;
                lay.add_friction(j, qd[j], gabs[j], 1.0, pj);
                load[j] += gabs[j];
                meas[j] += r.tau_joint[j] + r.tau_operator[j];
                rotor[j] += lay.armature[j] * qdd[j] + lay.rotor_loss[j] * qd[j];
            }
        }
        if count > 0 {
            let w = 1.0 / count as f64;
            for j in 0..n {
                if !ok[j] || !meas[j].is_finite() {
                    continue;
                }
                for v in phi[j].iter_mut() {
                    *v *= w;
                }
                f(&Row {
                    joint: j,
                    phi: &phi[j],
                    measured: meas[j] * w,
                    rotor: rotor[j] * w,
                    rigid_model: rigid[j] * w,
                    load: load[j] * w,
                });
            }
        }
        k = end;
    }
    Ok(())
}

/// Half-width of the central difference that estimates the jerk \[s\].
const JERK_SPAN: f64 = 0.01;
