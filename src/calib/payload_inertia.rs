//! The payload's inertia (`zfd calibrate payload --inertia`): after the
//! static wizard, the wrist (the last three joints) follows a finite
//! Fourier trajectory with the tracking controller, and the torque the bare
//! model does not explain on the wrist joints is fitted to the last body's
//! ten standard inertial parameters (`zfd_core::regressor`'s columns of
//! the last body: `m, m c, I_o` in the flange frame, `I_o` about the flange
//! origin) plus, per wrist joint, a Coulomb and a viscous friction
//! correction (the true arm's friction is not the model's). All ten are
//! fitted (the gravity part is not fixed to the static values: their errors
//! would leak into the inertia); the static mass and COM are kept as the
//! result, and the inertia about the COM is `I_o - m (|c|^2 1 - c c^T)`
//! with the static `m`, `c` (so that the tool file's `I_o` is the fitted
//! one). Its standard errors are those of `I_o` (the parallel-axis term's
//! uncertainty is not added).

use nalgebra::{DMatrix, DVector};
use zfd_core::{regressor, RegressorWorkspace, Robot, PARAMS_PER_BODY};

use super::CalibError;
use crate::scenario::FourierTrajectory;

/// Velocity amplitudes of the wrist's excitation (3 joints x 4 harmonics,
/// the built-in excitation's wrist rows) \[rad/s\].
const WRIST_A: [[f64; 4]; 3] = [
    [-0.179998, 0.153250, -0.359771, 0.367819],
    [0.637444, 0.321020, 0.401670, 0.046044],
    [0.389522, -0.125123, -0.241824, 0.018463],
];
const WRIST_B: [[f64; 4]; 3] = [
    [-0.333542, -0.256942, 0.381027, -0.509694],
    [0.277925, -0.672592, -0.433733, 0.329066],
    [0.881913, -0.166979, 0.310841, -0.120044],
];

/// Samples slower than this on a joint are not used for it: the true
/// arm's Stribeck friction is not a sign and a line there \[rad/s\].
const MIN_SPEED: f64 = 0.1;

/// Samples per block of the standard errors' batch means (0.1 s of
/// decimated ticks at the default 10 kHz).
const BLOCK: usize = 200;

/// The excitation: the wrist's rows only, base `base_hz`, scaled up to
/// `scale` (at most) and then down into the joints' ranges and velocity
/// limits about `q0`.
pub(super) fn wrist_excitation(
    robot: &Robot,
    q0: &[f64],
    base_hz: f64,
    periods: u32,
    scale: f64,
) -> FourierTrajectory {
    let n = robot.dof();
    let mut a = vec![vec![0.0; 4]; n];
    let mut b = vec![vec![0.0; 4]; n];
    for (k, j) in (n.saturating_sub(3)..n).enumerate() {
        a[j] = WRIST_A[k].iter().map(|x| x * scale).collect();
        b[j] = WRIST_B[k].iter().map(|x| x * scale).collect();
    }
    let f = FourierTrajectory {
        base_hz,
        periods,
        fade: 0.5,
        a,
        b,
    };
    // inside the ranges (and 1.25x the velocity limit), then inside 0.9x
    // the velocity limit
    let mut f = f.fitted(robot, q0);
    let samples = 4000;
    for j in 0..f.joints() {
        let v = (0..=samples)
            .map(|k| {
                f.eval_joint(j, f.duration() * k as f64 / samples as f64)
                    .1
                    .abs()
            })
            .fold(0.0, f64::max);
        let s = (0.9 * robot.limits()[j].velocity / (1.02 * v.max(1e-12))).min(1.0);
        for c in f.a[j].iter_mut().chain(f.b[j].iter_mut()) {
            *c *= s;
        }
    }
    f
}

/// The samples of the excitation and their fit.
pub(super) struct InertiaFit {
    joints: Vec<usize>,
    rws: RegressorWorkspace,
    /// Per wrist joint: rows (10 payload + 2 friction columns) and `y`.
    rows: Vec<(usize, [f64; PARAMS_PER_BODY + 2], f64)>,
}

/// The fitted inertia: `I_o` (flange origin, flange frame) and its
/// standard errors, the residual RMS per wrist joint, the equations.
pub(super) struct InertiaResult {
    pub(super) inertia_o: [f64; 6],
    pub(super) inertia_o_std: [f64; 6],
    pub(super) theta: Vec<f64>,
    pub(super) residual_rms: Vec<f64>,
    pub(super) rows: usize,
}

impl InertiaFit {
    pub(super) fn new(robot: &Robot) -> Self {
        let n = robot.dof();
        Self {
            joints: (n.saturating_sub(3)..n).collect(),
            rws: RegressorWorkspace::new(robot),
            rows: Vec::new(),
        }
    }

    /// One sample: the state, the reference's acceleration and the torque
    /// the bare model does not explain, per joint.
    pub(super) fn sample(
        &mut self,
        robot: &Robot,
        q: &[f64],
        qd: &[f64],
        qdd: &[f64],
        y: &[f64],
    ) -> Result<(), CalibError> {
        let n = robot.dof();
        let reg = regressor(robot, &mut self.rws, &q[..n], &qd[..n], &qdd[..n])?;
        let c0 = PARAMS_PER_BODY * (n - 1);
        for &j in &self.joints {
            if qd[j].abs() < MIN_SPEED {
                continue;
            }
            let mut row = [0.0; PARAMS_PER_BODY + 2];
            for c in 0..PARAMS_PER_BODY {
                row[c] = reg[(j, c0 + c)];
            }
            row[PARAMS_PER_BODY] = qd[j].signum();
            row[PARAMS_PER_BODY + 1] = qd[j];
            self.rows.push((j, row, y[j]));
        }
        Ok(())
    }

    /// `B var(block means) / var(residuals)` over blocks of [`BLOCK`]
    /// consecutive samples, the largest over the joints (at least 1).
    fn inflation(
        &self,
        theta: &DVector<f64>,
        full: &impl Fn(&[f64; PARAMS_PER_BODY + 2], usize) -> DVector<f64>,
        slot: &impl Fn(usize) -> usize,
    ) -> f64 {
        let mut series = vec![Vec::new(); self.joints.len()];
        for (j, r, y) in &self.rows {
            series[slot(*j)].push(y - full(r, *j).dot(theta));
        }
        let mut out = 1.0f64;
        for e in &series {
            let blocks: Vec<f64> = e
                .chunks_exact(BLOCK)
                .map(|c| c.iter().sum::<f64>() / BLOCK as f64)
                .collect();
            if blocks.len() < 4 {
                continue;
            }
            let var = |v: &[f64]| {
                let m = v.iter().sum::<f64>() / v.len() as f64;
                v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64
            };
            let ve = var(e);
            if ve > 0.0 {
                out = out.max(BLOCK as f64 * var(&blocks) / ve);
            }
        }
        out
    }

    /// Weighted least squares: an ordinary fit, then each joint weighted by
    /// the inverse variance of its residuals; covariance `s^2 (A^T W A)^-1`.
    pub(super) fn fit(&self) -> Result<InertiaResult, CalibError> {
        let nj = self.joints.len();
        let np = PARAMS_PER_BODY + 2 * nj;
        if self.rows.len() < 2 * np {
            return Err(CalibError::NotEnoughData {
                rows: self.rows.len(),
                parameters: np,
                min_speed: MIN_SPEED,
            });
        }
        let slot = |j: usize| self.joints.iter().position(|&k| k == j).unwrap_or(0);
        let full = |r: &[f64; PARAMS_PER_BODY + 2], j: usize| {
            let mut v = DVector::zeros(np);
            for c in 0..PARAMS_PER_BODY {
                v[c] = r[c];
            }
            let s = slot(j);
            v[PARAMS_PER_BODY + 2 * s] = r[PARAMS_PER_BODY];
            v[PARAMS_PER_BODY + 2 * s + 1] = r[PARAMS_PER_BODY + 1];
            v
        };
        let solve = |w: &[f64]| -> Result<(DVector<f64>, DMatrix<f64>), CalibError> {
            let mut nm = DMatrix::zeros(np, np);
            let mut b = DVector::zeros(np);
            for (j, r, y) in &self.rows {
                let a = full(r, *j);
                let wj = w[slot(*j)];
                nm += &a * a.transpose() * wj;
                b += &a * (wj * y);
            }
            let d = DVector::from_fn(np, |i, _| nm[(i, i)].max(1e-300).sqrt());
            let dinv = DMatrix::from_diagonal(&d.map(|x| 1.0 / x));
            let s = &dinv * nm * &dinv;
            let ev = s.clone().symmetric_eigenvalues();
            let condition = (ev.max() / ev.min().max(1e-300)).sqrt();
            let rank = |condition| CalibError::RankDeficient {
                condition,
                unexcited: vec!["the payload's inertia (excite the wrist more)".into()],
            };
            if !condition.is_finite() || condition >= 1e6 {
                return Err(rank(condition));
            }
            let sinv = s.try_inverse().ok_or_else(|| rank(condition))?;
            let ninv = &dinv * sinv * &dinv;
            Ok((&ninv * b, ninv))
        };
        let resid = |theta: &DVector<f64>| {
            let mut ss = vec![0.0; nj];
            let mut k = vec![0usize; nj];
            for (j, r, y) in &self.rows {
                let e = y - full(r, *j).dot(theta);
                ss[slot(*j)] += e * e;
                k[slot(*j)] += 1;
            }
            (0..nj)
                .map(|s| (ss[s] / k[s].max(1) as f64).sqrt())
                .collect::<Vec<f64>>()
        };
        let mut w = vec![1.0; nj];
        let (theta, _) = solve(&w)?;
        let rms = resid(&theta);
        for (wi, r) in w.iter_mut().zip(&rms) {
            *wi = 1.0 / r.max(1e-9).powi(2);
        }
        let (theta, ninv) = solve(&w)?;
        let wrss: f64 = self
            .rows
            .iter()
            .map(|(j, r, y)| w[slot(*j)] * (y - full(r, *j).dot(&theta)).powi(2))
            .sum();
        // the samples are correlated (the smoothing window, the tracking,
        // the friction's errors): the variance is inflated by the batch
        // means' ratio over blocks of BLOCK samples per joint
        let s2 = wrss / (self.rows.len() - np) as f64 * self.inflation(&theta, &full, &slot);
        Ok(InertiaResult {
            inertia_o: core::array::from_fn(|i| theta[4 + i]),
            inertia_o_std: core::array::from_fn(|i| (ninv[(4 + i, 4 + i)] * s2).max(0.0).sqrt()),
            theta: theta.iter().copied().collect(),
            residual_rms: resid(&theta),
            rows: self.rows.len(),
        })
    }
}

/// The inertia about the COM from `I_o` about the flange origin (parallel
/// axis), `[ixx, ixy, ixz, iyy, iyz, izz]`, `+Ixy` off-diagonals.
pub(super) fn about_com(io: &[f64; 6], m: f64, c: &[f64; 3]) -> [f64; 6] {
    let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    [
        io[0] - m * (c2 - c[0] * c[0]),
        io[1] + m * c[0] * c[1],
        io[2] + m * c[0] * c[2],
        io[3] - m * (c2 - c[1] * c[1]),
        io[4] + m * c[1] * c[2],
        io[5] - m * (c2 - c[2] * c[2]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use zfd_core::{rnea, Payload, Workspace};

    /// The last body's regressor columns times the payload's parameters
    /// (about the flange origin) are the torque `Robot::with_payload` adds.
    #[test]
    fn last_body_columns_match_with_payload() {
        let robot = Robot::paper_arm();
        let p = Payload::new(
            1.7,
            [0.03, -0.02, 0.08],
            [0.01, 0.001, -0.002, 0.012, 0.0015, 0.006],
        )
        .unwrap();
        let loaded = robot.with_payload(&p).unwrap();
        let (q, qd, qdd) = (
            [0.3, 0.6, -0.9, 0.3, 1.2, 0.4],
            [0.2, -0.4, 0.5, 1.1, -0.7, 0.9],
            [1.0, 0.5, -2.0, 3.0, -1.5, 2.5],
        );
        let mut ws = Workspace::new(&robot);
        let t0 = rnea(&robot, &mut ws, &q, &qd, &qdd).unwrap().clone();
        let mut wl = Workspace::new(&loaded);
        let t1 = rnea(&loaded, &mut wl, &q, &qd, &qdd).unwrap().clone();
        let mut rws = RegressorWorkspace::new(&robot);
        let y = regressor(&robot, &mut rws, &q, &qd, &qdd).unwrap();
        let (m, c) = (p.mass, p.com);
        // I_o from I_c: the inverse of about_com
        let ic = p.inertia;
        let zero = about_com(&[0.0; 6], m, &c);
        let io: [f64; 6] = core::array::from_fn(|i| ic[i] - zero[i]);
        assert!(about_com(&io, m, &c)
            .iter()
            .zip(&ic)
            .all(|(a, b)| (a - b).abs() < 1e-15));
        let pi = [
            m,
            m * c[0],
            m * c[1],
            m * c[2],
            io[0],
            io[1],
            io[2],
            io[3],
            io[4],
            io[5],
        ];
        for j in 0..6 {
            let pred: f64 = (0..10).map(|k| y[(j, 50 + k)] * pi[k]).sum();
            assert!(
                (t1[j] - t0[j] - pred).abs() < 1e-9,
                "joint {j}: {} vs {pred}",
                t1[j] - t0[j]
            );
        }
    }
}

/// `[ixx, ixy, ixz, iyy, iyz, izz]` moved to the nearest (in its principal
/// moments) physically consistent inertia: the principal moments clamped
/// at zero and, if `I1 + I2 < I3`, projected onto `I1 + I2 = I3`; the
/// principal axes kept. Returns it and whether it moved.
pub(super) fn consistent(i: &[f64; 6]) -> ([f64; 6], bool) {
    let m = nalgebra::Matrix3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5]);
    let eig = m.symmetric_eigen();
    let mut ev = eig.eigenvalues;
    let before = ev;
    for v in ev.iter_mut() {
        *v = v.max(0.0);
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| ev[a].total_cmp(&ev[b]));
    let (a, b, c) = (idx[0], idx[1], idx[2]);
    let gap = ev[c] - ev[a] - ev[b];
    if gap > 0.0 {
        let d = gap / 3.0;
        ev[a] += d;
        ev[b] += d;
        ev[c] -= d;
    }
    let moved = (ev - before).amax() > 0.0;
    if !moved {
        return (*i, false);
    }
    let v = eig.eigenvectors;
    let r = v * nalgebra::Matrix3::from_diagonal(&ev) * v.transpose();
    (
        [
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            r[(1, 1)],
            r[(1, 2)],
            r[(2, 2)],
        ],
        true,
    )
}

#[cfg(test)]
mod consistent_tests {
    use super::*;

    #[test]
    fn consistent_keeps_a_valid_inertia_and_fixes_an_invalid_one() {
        let ok = [0.01, 0.001, 0.0, 0.012, 0.0, 0.005];
        assert_eq!(consistent(&ok), (ok, false));
        let (fixed, moved) = consistent(&[0.0001, 0.0, 0.0, 0.0002, 0.0, 0.0008]);
        assert!(moved);
        zfd_core::Payload::new(1.0, [0.0; 3], fixed).unwrap();
        let (fixed, moved) = consistent(&[-0.001, 0.0, 0.0, 0.004, 0.0, 0.004]);
        assert!(moved);
        zfd_core::Payload::new(1.0, [0.0; 3], fixed).unwrap();
    }
}
