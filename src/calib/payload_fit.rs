//! The payload's least squares: the gravity regressor of a point mass at
//! the flange, the per-pose averages of the wizard's two passes, and the
//! weighted fit of `(m, m c)` with its standard errors.
//!
//! A point mass `m` at `c` (flange frame) under gravity `g` (base frame)
//! puts the wrench `f = m g`, `n = (R c) x m g` on the flange origin, `R`
//! the flange's orientation; the torque that holds it is `-J^T (f, n)`,
//! `J` the flange's geometric Jacobian. With `h = m c` that is linear in
//! `(m, h)`: joint `i`'s row is `[-Jv_i . g, -(R^T (g x Jw_i))^T]`.

use nalgebra::{Matrix4, Vector3, Vector4};
use zfd_core::{fk, jacobian, ModelError, Robot, Workspace};

use super::CalibError;

/// The regressor rows (one per joint, columns `m, hx, hy, hz`) of a point
/// mass at the flange at `q`, into `rows`.
pub(super) fn gravity_regressor(
    robot: &Robot,
    ws: &mut Workspace,
    q: &[f64],
    rows: &mut [[f64; 4]],
) -> Result<(), ModelError> {
    let n = robot.dof();
    let flange = n - 1;
    let r = fk(robot, ws, q)?[flange].rotation;
    let g = Vector3::from(robot.gravity());
    let jac = jacobian(robot, ws, q, flange)?;
    for (i, row) in rows.iter_mut().enumerate().take(n) {
        let jv = Vector3::new(jac[(0, i)], jac[(1, i)], jac[(2, i)]);
        let jw = Vector3::new(jac[(3, i)], jac[(4, i)], jac[(5, i)]);
        let mom = r.transpose() * g.cross(&jw);
        *row = [-jv.dot(&g), -mom.x, -mom.y, -mom.z];
    }
    Ok(())
}

/// Sums over one pass of the wizard at one pose: per joint, the torque
/// the model does not explain and the regressor row.
#[derive(Clone, Debug)]
pub(super) struct PassSums {
    pub(super) count: usize,
    pub(super) y: Vec<f64>,
    pub(super) a: Vec<[f64; 4]>,
}

impl PassSums {
    pub(super) fn new(n: usize) -> Self {
        Self {
            count: 0,
            y: vec![0.0; n],
            a: vec![[0.0; 4]; n],
        }
    }

    pub(super) fn add(&mut self, y: &[f64], a: &[[f64; 4]]) {
        self.count += 1;
        for (j, (yj, aj)) in y.iter().zip(a).enumerate() {
            self.y[j] += yj;
            for c in 0..4 {
                self.a[j][c] += aj[c];
            }
        }
    }

    /// Joint `j`'s mean over the pass.
    fn mean(&self, j: usize) -> (f64, [f64; 4]) {
        let k = self.count.max(1) as f64;
        let a = self.a[j];
        (self.y[j] / k, [a[0] / k, a[1] / k, a[2] / k, a[3] / k])
    }
}

/// One equation of the fit: joint `joint` at one pose, the mean of the two
/// passes (the sliding friction's sign flips between them and cancels).
#[derive(Clone, Copy, Debug)]
pub(super) struct Row {
    pub(super) joint: usize,
    pub(super) a: [f64; 4],
    pub(super) y: f64,
}

/// The rows of one pose from its two passes.
pub(super) fn pose_rows(down: &PassSums, up: &PassSums) -> Vec<Row> {
    (0..down.y.len())
        .map(|j| {
            let (yd, ad) = down.mean(j);
            let (yu, au) = up.mean(j);
            Row {
                joint: j,
                a: core::array::from_fn(|c| 0.5 * (ad[c] + au[c])),
                y: 0.5 * (yd + yu),
            }
        })
        .collect()
}

/// The fit: `(m, hx, hy, hz)`, its covariance, the joints used and their
/// residual RMS.
#[derive(Clone, Debug)]
pub(super) struct Fit {
    pub(super) theta: Vector4<f64>,
    pub(super) cov: Matrix4<f64>,
    /// Joints whose rows carry information (indices).
    pub(super) joints: Vec<usize>,
    /// Residual RMS per joint used \[N*m\].
    pub(super) residual_rms: Vec<f64>,
    /// Equations used.
    pub(super) rows: usize,
}

/// A joint's rows carry information when its regressor reaches this
/// fraction of the largest joint's (a vertical first axis has none: gravity
/// has no moment about it).
const INFORMATIVE: f64 = 1e-3;

/// Weighted least squares over `rows` of `n` joints: an ordinary fit, then
/// each joint weighted by the inverse variance of its residuals (the joints'
/// noise and unmodelled friction differ by orders of magnitude), then the
/// covariance `s^2 (A^T W A)^-1` from the weighted residuals.
pub(super) fn fit(rows: &[Row], n: usize) -> Result<Fit, CalibError> {
    let norm = |a: &[f64; 4]| a.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut scale = vec![0.0f64; n];
    for r in rows {
        scale[r.joint] = scale[r.joint].max(norm(&r.a));
    }
    let top = scale.iter().cloned().fold(0.0, f64::max);
    let joints: Vec<usize> = (0..n).filter(|&j| scale[j] > INFORMATIVE * top).collect();
    let used: Vec<Row> = rows
        .iter()
        .filter(|r| joints.contains(&r.joint))
        .copied()
        .collect();
    if used.len() < 5 {
        return Err(CalibError::NotEnoughData {
            rows: used.len(),
            parameters: 4,
            min_speed: 0.0,
        });
    }
    let mut w = vec![1.0; n];
    let (theta, _) = solve(&used, &w)?;
    let rms = residual_rms(&used, &theta, n);
    let floor = 1e-9 * rms.iter().cloned().fold(0.0, f64::max).max(1e-12);
    for &j in &joints {
        w[j] = 1.0 / rms[j].max(floor).powi(2);
    }
    let (theta, ninv) = solve(&used, &w)?;
    let wrss: f64 = used
        .iter()
        .map(|r| w[r.joint] * (r.y - Vector4::from(r.a).dot(&theta)).powi(2))
        .sum();
    let s2 = wrss / (used.len() - 4) as f64;
    let rms = residual_rms(&used, &theta, n);
    Ok(Fit {
        theta,
        cov: ninv * s2,
        residual_rms: joints.iter().map(|&j| rms[j]).collect(),
        joints,
        rows: used.len(),
    })
}

/// Solves the weighted normal equations (columns scaled to unit norm);
/// returns the estimate and `(A^T W A)^-1`.
fn solve(rows: &[Row], w: &[f64]) -> Result<(Vector4<f64>, Matrix4<f64>), CalibError> {
    let mut nm = Matrix4::zeros();
    let mut b = Vector4::zeros();
    for r in rows {
        let a = Vector4::from(r.a);
        nm += a * a.transpose() * w[r.joint];
        b += a * (w[r.joint] * r.y);
    }
    let d = Vector4::from_fn(|i, _| nm[(i, i)].max(0.0).sqrt());
    let unexcited: Vec<String> = ["mass", "m*cx", "m*cy", "m*cz"]
        .iter()
        .zip(d.iter())
        .filter(|(_, &di)| di <= 1e-12)
        .map(|(s, _)| s.to_string())
        .collect();
    let rank_deficient = |condition| CalibError::RankDeficient {
        condition,
        unexcited: if unexcited.is_empty() {
            vec!["the centre of mass (vary the flange's orientation)".into()]
        } else {
            unexcited.clone()
        },
    };
    if !unexcited.is_empty() {
        return Err(rank_deficient(f64::INFINITY));
    }
    let dinv = Matrix4::from_diagonal(&d.map(|x| 1.0 / x));
    let s = dinv * nm * dinv;
    let ev = s.symmetric_eigenvalues();
    let (lo, hi) = (ev.min(), ev.max());
    let condition = if lo > 0.0 {
        (hi / lo).sqrt()
    } else {
        f64::INFINITY
    };
    if condition.is_nan() || condition >= 1e6 {
        return Err(rank_deficient(condition));
    }
    let sinv = s.try_inverse().ok_or_else(|| rank_deficient(condition))?;
    let ninv = dinv * sinv * dinv;
    Ok((ninv * b, ninv))
}

fn residual_rms(rows: &[Row], theta: &Vector4<f64>, n: usize) -> Vec<f64> {
    let mut ss = vec![0.0; n];
    let mut k = vec![0usize; n];
    for r in rows {
        ss[r.joint] += (r.y - Vector4::from(r.a).dot(theta)).powi(2);
        k[r.joint] += 1;
    }
    (0..n)
        .map(|j| (ss[j] / k[j].max(1) as f64).sqrt())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use zfd_core::{gravity_torque, Payload};

    /// The regressor is the gravity torque a point mass adds through
    /// `Robot::with_payload` (the one implementation of the flange frame).
    #[test]
    fn regressor_matches_with_payload() {
        let robot = Robot::paper_arm();
        let p = Payload::point(1.7, [0.03, -0.02, 0.08]).unwrap();
        let loaded = robot.with_payload(&p).unwrap();
        let q = [0.3, 0.6, -0.9, 0.3, 1.2, 0.4];
        let mut ws = Workspace::new(&robot);
        let mut rows = [[0.0; 4]; 6];
        gravity_regressor(&robot, &mut ws, &q, &mut rows).unwrap();
        let g0 = gravity_torque(&robot, &mut ws, &q).unwrap().clone();
        let mut wl = Workspace::new(&loaded);
        let g1 = gravity_torque(&loaded, &mut wl, &q).unwrap();
        let h = [
            p.mass,
            p.mass * p.com[0],
            p.mass * p.com[1],
            p.mass * p.com[2],
        ];
        for j in 0..6 {
            let pred: f64 = (0..4).map(|c| rows[j][c] * h[c]).sum();
            assert!((g1[j] - g0[j] - pred).abs() < 1e-9, "joint {j}");
        }
    }
}
