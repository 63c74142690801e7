//! The Coriolis matrix `C(q, qd)` in the Christoffel form, in O(n^2).

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::spatial::{hat, joint_transforms, sandwich_sym};
use crate::error::Result;
use crate::model::{JointType, Robot};
use crate::workspace::{check_input, check_ws, Workspace};

/// Coriolis matrix `C(q, qd)` \[N*m*s/rad\] in the Christoffel form
/// `C_ij = sum_k 1/2 (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) qd_k`, so that
/// `C qd` is the Coriolis/centrifugal torque and `dH/dt - 2 C` is
/// skew-symmetric (Pinocchio's `computeCoriolisMatrix`).
///
/// Computed in O(n^2) from the body-level factorisation
/// `v x* I v = B(v) v`, `B = 1/2 (v x* I - I v x + (I v) xbar)`, summed over
/// subtrees in the base frame.
pub fn coriolis_matrix<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
    qd: &[f64],
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, ws)?;
    let n = robot.dof();
    check_input("q", n, q)?;
    check_input("qd", n, qd)?;
    joint_transforms(robot, ws, q);
    // Forward: world poses, motion subspaces S = (s_w; s_v) at the base
    // origin, spatial velocities, S-dot; per-body world inertia and B.
    for i in 0..n {
        let b = &robot.bodies[i];
        let (pr, pp, pw, pv) = match b.parent {
            None => (
                Matrix3::identity(),
                Vector3::zeros(),
                Vector3::zeros(),
                Vector3::zeros(),
            ),
            Some(k) => (ws.wrot[k], ws.wpos[k], ws.w[k], ws.a[k]),
        };
        let r = pr * ws.rot[i];
        let p = pp + pr * ws.pos[i];
        ws.wrot[i] = r;
        ws.wpos[i] = p;
        let z = r.column(2).into_owned();
        let (sw, sv) = match b.kind {
            JointType::Revolute => (z, p.cross(&z)),
            JointType::Prismatic => (Vector3::zeros(), z),
        };
        let w = pw + sw * qd[i];
        let v = pv + sv * qd[i];
        ws.w[i] = w;
        ws.a[i] = v; // linear part of the spatial velocity at the base origin
        ws.s_w[i] = sw;
        ws.s_v[i] = sv;
        ws.sd_w[i] = w.cross(&sw);
        ws.sd_v[i] = w.cross(&sv) + v.cross(&sw);
        // world-frame inertia about the base origin
        let c = p + r * b.com;
        let m = b.mass;
        let h = c * m;
        let ibar = sandwich_sym(&r, &b.inertia_c)
            + (Matrix3::from_diagonal_element(c.norm_squared()) - c * c.transpose()) * m;
        let nmom = ibar * w + h.cross(&v);
        let fmom = v * m + w.cross(&h);
        // B11 = 1/2 (w^ I - I w^ - v^ h^ - h^ v^ - n^), with
        // w^ I - I w^ = X + X^T for X = w^ I (I symmetric) and
        // v^ h^ + h^ v^ = h v^T + v h^T - 2 (v . h) 1
        let x = Matrix3::from_columns(&[
            w.cross(&ibar.column(0).into_owned()),
            w.cross(&ibar.column(1).into_owned()),
            w.cross(&ibar.column(2).into_owned()),
        ]);
        let vhs =
            h * v.transpose() + v * h.transpose() - Matrix3::from_diagonal_element(2.0 * v.dot(&h));
        let b11 = (x + x.transpose() - vhs - hat(&nmom)) * 0.5;
        ws.mc[i] = m;
        ws.hc[i] = h;
        ws.ic[i] = ibar;
        ws.bc[i] = b11;
        ws.pc[i] = fmom;
    }
    // Backward: composites over subtrees.
    for i in (0..n).rev() {
        if let Some(k) = robot.bodies[i].parent {
            let (m, h, ib, bb, fm) = (ws.mc[i], ws.hc[i], ws.ic[i], ws.bc[i], ws.pc[i]);
            ws.mc[k] += m;
            ws.hc[k] += h;
            ws.ic[k] += ib;
            ws.bc[k] += bb;
            ws.pc[k] += fm;
        }
    }
    // Entries: for each j and each ancestor-or-self i of j,
    //   C_ij = S_i . (Ic_j Sd_j + Bc_j S_j),
    //   C_ji = Sd_i . (Ic_j S_j) + S_i . (Bc_j^T S_j)   (i != j).
    ws.coriolis.fill(0.0);
    for j in 0..n {
        let (m, h, ib, bb, fm) = (ws.mc[j], ws.hc[j], ws.ic[j], ws.bc[j], ws.pc[j]);
        let (sw, sv, sdw, sdv) = (ws.s_w[j], ws.s_v[j], ws.sd_w[j], ws.sd_v[j]);
        // F1 = Ic Sd + Bc S
        let f1w = ib * sdw + h.cross(&sdv) + bb * sw;
        let f1v = sdv * m - h.cross(&sdw) - fm.cross(&sw);
        // F2 = Ic S
        let f2w = ib * sw + h.cross(&sv);
        let f2v = sv * m - h.cross(&sw);
        // F3 = Bc^T S (linear part zero)
        let f3w = bb.tr_mul(&sw) + fm.cross(&sv);
        ws.coriolis[(j, j)] = sw.dot(&f1w) + sv.dot(&f1v);
        let mut i = j;
        while let Some(k) = robot.bodies[i].parent {
            i = k;
            let (siw, siv) = (ws.s_w[i], ws.s_v[i]);
            ws.coriolis[(i, j)] = siw.dot(&f1w) + siv.dot(&f1v);
            ws.coriolis[(j, i)] = ws.sd_w[i].dot(&f2w) + ws.sd_v[i].dot(&f2v) + siw.dot(&f3w);
        }
    }
    Ok(&ws.coriolis)
}
