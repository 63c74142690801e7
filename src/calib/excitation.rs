//! Excitation trajectories for identification: the condition number of the
//! identification regressor along a [`FourierTrajectory`], and a search for
//! a trajectory that makes it small within the arm's limits.

use zfd_core::{regressor, RegressorWorkspace, Robot};

use super::identify::IdentifyOptions;
use super::least_squares::Normal;
use super::regressor::Layout;
use super::CalibError;
use crate::scenario::{FourierTrajectory, ScenarioKind};

/// Settings of [`optimise_excitation`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExcitationOptions {
    /// Base frequency \[Hz\].
    pub base_hz: f64,
    /// Harmonics per joint.
    pub harmonics: usize,
    /// Full periods of the run.
    pub periods: u32,
    /// Fade-in / fade-out time \[s\].
    pub fade: f64,
    /// Largest excursion from the start pose per joint \[rad\].
    pub max_excursion: f64,
    /// Largest speed, as a fraction of each joint's velocity limit (and at
    /// most 1.5 rad/s).
    pub speed_fraction: f64,
    /// Largest acceleration \[rad/s^2\].
    pub max_acceleration: f64,
    /// Largest torque, as a fraction of each joint's limit.
    pub torque_fraction: f64,
    /// Search iterations.
    pub iterations: usize,
    /// Time samples per period where the condition number is evaluated.
    pub samples: usize,
    /// Seed of the search.
    pub seed: u64,
    /// Start pose \[rad\] (default: the `excitation` scenario's).
    pub q0: Option<Vec<f64>>,
}

impl Default for ExcitationOptions {
    fn default() -> Self {
        Self {
            base_hz: 0.2,
            harmonics: 4,
            periods: 2,
            fade: 0.5,
            max_excursion: 1.0,
            speed_fraction: 0.4,
            max_acceleration: 6.0,
            torque_fraction: 0.7,
            iterations: 1500,
            samples: 200,
            seed: 1,
            q0: None,
        }
    }
}

/// Condition number of the identification regressor (base inertial
/// parameters and asymmetric friction, columns scaled to unit norm) along
/// one period of `traj` about `q0`, with the rows of joints slower than
/// 0.04 rad/s left out as [`identify`](fn@super::identify) does. `INFINITY` if rank-deficient.
pub fn excitation_condition(
    robot: &Robot,
    traj: &FourierTrajectory,
    q0: &[f64],
    samples: usize,
) -> Result<f64, CalibError> {
    let opts = IdentifyOptions::default();
    let lay = Layout::new(robot, &opts)?;
    let mut rws = RegressorWorkspace::new(robot);
    Ok(condition_of(robot, &lay, &mut rws, traj, q0, samples, None)?.0)
}

/// Condition number along a trajectory and whether it respects the torque
/// limits (`limits` = `(fraction, torque limits)`).
fn condition_of(
    robot: &Robot,
    lay: &Layout,
    rws: &mut RegressorWorkspace,
    traj: &FourierTrajectory,
    q0: &[f64],
    samples: usize,
    limits: Option<(f64, &[f64])>,
) -> Result<(f64, bool), CalibError> {
    let n = robot.dof();
    let p = lay.ncols();
    let mut nrm = Normal::new((0..p).collect());
    let period = 1.0 / traj.base_hz;
    let t0 = traj.fade;
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut phi = vec![0.0; p];
    let mut torque_ok = true;
    let pi = &lay.pi_model;
    for s in 0..samples.max(1) {
        let t = t0 + period * s as f64 / samples.max(1) as f64;
        for j in 0..n {
            let (a, b, c) = traj.eval_joint(j, t);
            q[j] = q0[j] + a;
            qd[j] = b;
            qdd[j] = c;
        }
        let y = regressor(robot, rws, &q, &qd, &qdd)?;
        for j in 0..n {
            if let Some((frac, lim)) = limits {
                let mut tau = lay.armature[j] * qdd[j];
                for (c, &v) in pi.iter().enumerate() {
                    tau += y[(j, c)] * v;
                }
                let f = robot.friction()[j];
                tau += f.viscous * qd[j] + f.coulomb_positive.max(f.coulomb_negative);
                if tau.abs() > frac * lim[j] {
                    torque_ok = false;
                }
            }
            if qd[j].abs() < 0.04 {
                continue;
            }
            phi.fill(0.0);
            for (c, &col) in lay.base.iter().enumerate() {
                phi[c] = y[(j, col)];
            }
            lay.add_friction(j, qd[j], 0.0, 1.0, &mut phi);
            nrm.add(&phi, 0.0);
        }
    }
    let (_, cond, _) = nrm.solve();
    Ok((cond, torque_ok))
}

/// Designs an excitation trajectory for `robot`: a finite Fourier series
/// per joint ([`FourierTrajectory`]) whose identification regressor has a
/// small condition number, within an excursion, speed, acceleration and
/// torque budget. A (1+1) evolution strategy on the coefficients: each
/// candidate is scaled per joint so that its tightest limit is just met,
/// and kept if it lowers the condition number. Returns the trajectory and
/// its condition number. Deterministic for a seed.
pub fn optimise_excitation(
    robot: &Robot,
    opts: &ExcitationOptions,
) -> Result<(FourierTrajectory, f64), CalibError> {
    let n = robot.dof();
    if opts.harmonics == 0 || opts.samples < 10 || !(opts.base_hz > 0.0 && opts.fade > 0.0) {
        return Err(CalibError::ExcitationOptions);
    }
    let q0 = opts
        .q0
        .clone()
        .unwrap_or_else(|| ScenarioKind::Excitation.initial_q(robot));
    if q0.len() != n {
        return Err(CalibError::StartPose {
            found: q0.len(),
            expected: n,
        });
    }
    let lay = Layout::new(robot, &IdentifyOptions::default())?;
    let mut rws = RegressorWorkspace::new(robot);
    let lim: Vec<f64> = robot.limits().iter().map(|l| l.effort).collect();
    let vmax: Vec<f64> = robot
        .limits()
        .iter()
        .map(|l| (opts.speed_fraction * l.velocity).min(1.5))
        .collect();
    let h = opts.harmonics;
    let mut rng = crate::rng::Rng::new(opts.seed);
    let make = |c: &[f64]| scaled_trajectory(opts, n, &vmax, c);
    let dim = n * 2 * h;
    let mut best: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
    let mut traj = make(&best);
    let (mut cost, mut ok) = condition_of(
        robot,
        &lay,
        &mut rws,
        &traj,
        &q0,
        opts.samples,
        Some((opts.torque_fraction, &lim)),
    )?;
    if !ok {
        cost = f64::INFINITY;
    }
    let mut sigma = 0.3;
    for _ in 0..opts.iterations {
        let cand: Vec<f64> = best.iter().map(|&c| c + sigma * rng.normal()).collect();
        let t = make(&cand);
        let (c, tok) = condition_of(
            robot,
            &lay,
            &mut rws,
            &t,
            &q0,
            opts.samples,
            Some((opts.torque_fraction, &lim)),
        )?;
        if tok && c < cost {
            best = cand;
            traj = t;
            cost = c;
            ok = true;
            sigma *= 1.5;
        } else {
            sigma *= 0.9;
        }
        sigma = sigma.clamp(0.01, 1.0);
    }
    if !ok {
        return Err(CalibError::NoFeasibleExcitation);
    }
    Ok((traj, cost))
}

/// The trajectory of coefficients `c` (per joint, `a` then `b`, `opts.harmonics`
/// each), each joint scaled so that its tightest limit (excursion, speed
/// `vmax`, acceleration) is just met.
fn scaled_trajectory(
    opts: &ExcitationOptions,
    n: usize,
    vmax: &[f64],
    c: &[f64],
) -> FourierTrajectory {
    let h = opts.harmonics;
    let mut t = FourierTrajectory {
        base_hz: opts.base_hz,
        periods: opts.periods,
        fade: opts.fade,
        a: (0..n)
            .map(|j| c[j * 2 * h..j * 2 * h + h].to_vec())
            .collect(),
        b: (0..n)
            .map(|j| c[j * 2 * h + h..(j + 1) * 2 * h].to_vec())
            .collect(),
    };
    // scale each joint to its tightest limit
    let w = core::f64::consts::TAU * opts.base_hz;
    for j in 0..n {
        let (mut mq, mut mv, mut ma) = (0.0f64, 0.0f64, 0.0f64);
        for s in 0..opts.samples {
            let tt = s as f64 / (opts.samples as f64 * opts.base_hz);
            let (mut f, mut fd, mut fdd) = (0.0, 0.0, 0.0);
            for l in 0..h {
                let wl = w * (l + 1) as f64;
                let (sn, cs) = (wl * tt).sin_cos();
                f += (t.a[j][l] * sn - t.b[j][l] * cs) / wl;
                fd += t.a[j][l] * cs + t.b[j][l] * sn;
                fdd += wl * (t.b[j][l] * cs - t.a[j][l] * sn);
            }
            mq = mq.max(f.abs());
            mv = mv.max(fd.abs());
            ma = ma.max(fdd.abs());
        }
        let k = (opts.max_excursion / mq.max(1e-12))
            .min(vmax[j] / mv.max(1e-12))
            .min(opts.max_acceleration / ma.max(1e-12));
        for l in 0..h {
            t.a[j][l] *= k;
            t.b[j][l] *= k;
        }
    }
    t
}
