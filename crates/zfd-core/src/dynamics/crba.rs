//! The composite-rigid-body algorithm for the mass matrix `H(q)`: the
//! general tree version and the unrolled one for serial revolute chains of
//! 6 and 7 joints (whose levels forward dynamics also rides on).

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::spatial::{joint_transforms_local, rot_mat, rot_mul, rot_sandwich, sandwich_sym, sym6};
use crate::error::Result;
use crate::model::{Body, JointType, Robot, Rot0};
use crate::workspace::{check_input, check_ws, Workspace};

/// Joint-space inertia (mass) matrix `H(q)` \[kg*m^2\], symmetric positive
/// definite, rigid bodies only (Pinocchio's `crba`), by the composite-rigid-
/// body algorithm.
pub fn mass_matrix<'w>(
    robot: &Robot,
    ws: &'w mut Workspace,
    q: &[f64],
) -> Result<&'w DMatrix<f64>> {
    check_ws(robot, ws)?;
    check_input("q", robot.dof(), q)?;
    joint_transforms_local(robot, ws, q);
    crba_passes(robot, ws);
    Ok(&ws.mass)
}

/// [`crba_passes`] for a serial chain of `N` revolute joints (body `i`'s
/// parent is `i - 1`; the 6- and 7-axis arms): [`crba_chain`] into `ws.mass`.
fn crba_revolute_chain<const N: usize>(robot: &Robot, ws: &mut Workspace) {
    let bodies: &[Body; N] = robot.bodies[..N].try_into().expect("N bodies");
    let cs: [(f64, f64); N] = ws.cs[..N].try_into().expect("N joints");
    // H written in place: column-major, so h[j][i] = H[i][j]
    let (h, _) = ws.mass.as_mut_slice().as_chunks_mut::<N>();
    let h: &mut [[f64; N]; N] = (&mut h[..N]).try_into().expect("n x n");
    let pos: [Vector3<f64>; N] = ws.pos[..N].try_into().expect("N joints");
    crba_chain(bodies, &cs, &pos, h, &mut ());
}

/// Work that rides on the levels of [`crba_chain`]. At level `i` (from
/// `N - 1`, the tip, down to 1) the chain moves quantities from body `i`'s
/// frame to its parent's: a force `f` to `f' = R f` and a moment about the
/// origin `m` to `m' = p x f' + R m`, with `R = R0 Rz(q_i)` (`R0` applied by
/// `r0`, `Rz` from `(c, s) = (cos q_i, sin q_i)`) and `p` the joint's offset
/// in the parent's frame. An implementor moves its own wrenches with the
/// same transform. `()` does nothing (the plain mass matrix).
pub(super) trait ChainLevel {
    /// Whether `H`'s upper triangle is written too (else only the lower
    /// one, `h[j][i]` with `i >= j`).
    const UPPER: bool;
    fn level<R: Fn(f64, f64, f64) -> (f64, f64, f64)>(
        &mut self,
        i: usize,
        c: f64,
        s: f64,
        p: Vector3<f64>,
        r0: &R,
    );
}

impl ChainLevel for () {
    const UPPER: bool = true;
    #[inline(always)]
    fn level<R: Fn(f64, f64, f64) -> (f64, f64, f64)>(
        &mut self,
        _: usize,
        _: f64,
        _: f64,
        _: Vector3<f64>,
        _: &R,
    ) {
    }
}

/// The composite-rigid-body algorithm for a serial chain of `N` revolute
/// joints at the joint angles `cs = (cos q, sin q)` and offsets `pos` (the
/// bodies' `pos0`: a revolute joint does not move its origin): writes `H`
/// into `h` (column-major, `h[j][i] = H[i][j]`; both triangles are written
/// as they are found, H is symmetric, or the lower one, `i >= j`, only if
/// `L::UPPER` is false) and runs `extra` at every level. The
/// composite inertia (symmetric, 6 numbers) stays in registers instead of
/// the workspace, the sums are ordered so that the chain of dependent
/// operations from the tip to the base is short, and the last step of each
/// column and the base body's composite compute only what `H` needs.
#[inline(always)]
pub(super) fn crba_chain<const N: usize, L: ChainLevel>(
    bodies: &[Body; N],
    cs: &[(f64, f64); N],
    pos: &[Vector3<f64>; N],
    h: &mut [[f64; N]; N],
    extra: &mut L,
) {
    // composite of the current body: first moment and inertia about the
    // origin (xx, xy, xz, yy, yz, zz), in its own frame
    let b = &bodies[N - 1];
    let mut hc = b.h;
    let mut ic = sym6(&b.inertia_o);
    // the columns F_c = Ic_c S_c (force f, moment m) of every body c >= i,
    // expressed in body i's frame; moved one body towards the base per level,
    // all with the same transform (structure of arrays, independent work)
    let mut col = [[0.0; N]; 6];
    for i in (0..N).rev() {
        col[0][i] = -hc.y;
        col[1][i] = hc.x;
        col[2][i] = 0.0;
        col[3][i] = ic[2];
        col[4][i] = ic[4];
        col[5][i] = ic[5];
        h[i][i] = ic[5];
        if i > 0 {
            let (c, s) = cs[i];
            let b = &bodies[i];
            let p = pos[i];
            match b.rot0_kind {
                Rot0::Identity => {
                    let r0 = |x: f64, y: f64, z: f64| (x, y, z);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::XPos => {
                    let r0 = |x: f64, y: f64, z: f64| (x, -z, y);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::XNeg => {
                    let r0 = |x: f64, y: f64, z: f64| (x, z, -y);
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
                Rot0::General => {
                    let r = b.rot0;
                    let r0 = |x: f64, y: f64, z: f64| {
                        let v = r * Vector3::new(x, y, z);
                        (v.x, v.y, v.z)
                    };
                    move_columns(&mut col, h, i, c, s, p, r0, L::UPPER);
                    extra.level(i, c, s, p, &r0);
                }
            }
        }
        if i == 1 {
            // into the base body: only its composite zz is used (H[0][0])
            let bi = &bodies[1];
            let (c, s) = cs[1];
            let p = pos[1];
            let hp = rot_mul(bi, cs[1], &hc);
            let [m00, m01, _, m11, _, m22] = ic;
            let zz = match bi.rot0_kind {
                Rot0::Identity => m22,
                Rot0::XPos | Rot0::XNeg => s * s * m00 + 2.0 * (c * s) * m01 + c * c * m11,
                Rot0::General => {
                    let [m00, m01, m02, m11, m12, m22] = ic;
                    let i3 = Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22);
                    let r = rot_mat(bi, cs[1]);
                    (r.row(2) * i3 * r.row(2).transpose())[0]
                }
            };
            let d = 2.0 * p.dot(&hp);
            ic[5] = zz + (bi.crba_inertia0[5] + (d - 2.0 * p.z * hp.z));
        } else if i > 1 {
            let bi = &bodies[i];
            let (c, s) = cs[i];
            let p = pos[i];
            let hp = rot_mul(bi, cs[i], &hc);
            // R Ic R^T with R = R0 Rz(q)
            let [m00, m01, m02, m11, m12, m22] = ic;
            let (cc, ss, cs2) = (c * c, s * s, c * s);
            let a00 = cc * m00 - 2.0 * cs2 * m01 + ss * m11;
            let a11 = ss * m00 + 2.0 * cs2 * m01 + cc * m11;
            let a01 = cs2 * (m00 - m11) + (cc - ss) * m01;
            let a02 = c * m02 - s * m12;
            let a12 = s * m02 + c * m12;
            let a22 = m22;
            let r = match bi.rot0_kind {
                Rot0::Identity => [a00, a01, a02, a11, a12, a22],
                Rot0::XPos => [a00, -a02, a01, a22, -a12, a11],
                Rot0::XNeg => [a00, a02, -a01, a22, -a12, a11],
                Rot0::General => sym6(&sandwich_sym(
                    &bi.rot0,
                    &Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
                )),
            };
            // parallel-axis shift to the parent's origin,
            // M (|p|^2 1 - p p^T) + 2 (p . h) 1 - p h^T - h p^T: the
            // configuration-independent part (with the parent's own
            // inertia) is precomputed in `crba_inertia0`, and summed before
            // the rotated composite, which is on the critical path
            let d = 2.0 * p.dot(&hp);
            let (px, py, pz) = (p.x, p.y, p.z);
            let (hx, hy, hz) = (hp.x, hp.y, hp.z);
            let k0 = &bi.crba_inertia0;
            ic = [
                r[0] + (k0[0] + (d - 2.0 * px * hx)),
                r[1] + (k0[1] - (px * hy + hx * py)),
                r[2] + (k0[2] - (px * hz + hx * pz)),
                r[3] + (k0[3] + (d - 2.0 * py * hy)),
                r[4] + (k0[4] - (py * hz + hy * pz)),
                r[5] + (k0[5] + (d - 2.0 * pz * hz)),
            ];
            hc = hp + bi.crba_moment0;
        }
    }
}

/// One level of [`crba_revolute_chain`]: the columns of bodies `i..N`, in
/// body `i`'s frame, to its parent's (`R = R0 Rz(q)` with `R0` applied by
/// `r0`, then the moment about the parent's origin), and `H[c][i - 1]`
/// (and `H[i - 1][c]` if `upper`).
#[inline(always)]
fn move_columns<const N: usize>(
    col: &mut [[f64; N]; 6],
    h: &mut [[f64; N]; N],
    i: usize,
    c: f64,
    s: f64,
    p: Vector3<f64>,
    r0: impl Fn(f64, f64, f64) -> (f64, f64, f64),
    upper: bool,
) {
    let [fx, fy, fz, mx, my, mz] = col;
    if i == 1 {
        // into the base body: only the z moment is needed
        for k in 1..N {
            let (gx, gy, _) = r0(c * fx[k] - s * fy[k], s * fx[k] + c * fy[k], fz[k]);
            let (_, _, nz) = r0(c * mx[k] - s * my[k], s * mx[k] + c * my[k], mz[k]);
            let hk0 = (p.x * gy - p.y * gx) + nz;
            if upper {
                h[k][0] = hk0;
            }
            h[0][k] = hk0;
        }
        return;
    }
    for k in i..N {
        let (gx, gy, gz) = r0(c * fx[k] - s * fy[k], s * fx[k] + c * fy[k], fz[k]);
        let (nx, ny, nz) = r0(c * mx[k] - s * my[k], s * mx[k] + c * my[k], mz[k]);
        // m' = p x f' + R m
        let (ax, ay, az) = (
            p.y * gz - p.z * gy,
            p.z * gx - p.x * gz,
            p.x * gy - p.y * gx,
        );
        fx[k] = gx;
        fy[k] = gy;
        fz[k] = gz;
        mx[k] = ax + nx;
        my[k] = ay + ny;
        mz[k] = az + nz;
        if upper {
            h[k][i - 1] = az + nz;
        }
        h[i - 1][k] = az + nz;
    }
}

/// CRBA on precomputed transforms; writes `ws.mass`.
pub(crate) fn crba_passes(robot: &Robot, ws: &mut Workspace) {
    if robot.revolute_chain() {
        match robot.dof() {
            6 => return crba_revolute_chain::<6>(robot, ws),
            7 => return crba_revolute_chain::<7>(robot, ws),
            _ => {}
        }
    }
    let n = robot.dof();
    for i in 0..n {
        let b = &robot.bodies[i];
        ws.mc[i] = b.mass;
        ws.hc[i] = b.h;
        ws.ic[i] = b.inertia_o;
    }
    for i in (0..n).rev() {
        let bi = &robot.bodies[i];
        let hc = ws.hc[i];
        let (mut f, mut m) = match bi.kind {
            JointType::Revolute => (
                Vector3::new(-hc.y, hc.x, 0.0),
                ws.ic[i].column(2).into_owned(),
            ),
            JointType::Prismatic => (
                Vector3::new(0.0, 0.0, ws.mc[i]),
                Vector3::new(hc.y, -hc.x, 0.0),
            ),
        };
        let mass = ws.mass.as_mut_slice();
        mass[i * n + i] = match bi.kind {
            JointType::Revolute => m.z,
            JointType::Prismatic => f.z,
        };
        let mut j = i;
        while let Some(k) = robot.bodies[j].parent {
            let bj = &robot.bodies[j];
            let cs = ws.cs[j];
            let rf = rot_mul(bj, cs, &f);
            m = rot_mul(bj, cs, &m) + ws.pos[j].cross(&rf);
            f = rf;
            let hki = match robot.bodies[k].kind {
                JointType::Revolute => m.z,
                JointType::Prismatic => f.z,
            };
            mass[i * n + k] = hki;
            mass[k * n + i] = hki;
            j = k;
        }
        if let Some(k) = bi.parent {
            let cs = ws.cs[i];
            let p = ws.pos[i];
            let mi = ws.mc[i];
            let hp = rot_mul(bi, cs, &hc);
            let ip = rot_sandwich(bi, cs, &ws.ic[i]);
            // parallel-axis shift to the parent's origin:
            // m (|p|^2 1 - p p^T) + 2 (p . h) 1 - p h^T - h p^T
            let d = mi * p.norm_squared() + 2.0 * p.dot(&hp);
            let (px, py, pz) = (p.x, p.y, p.z);
            let (hx, hy, hz) = (hp.x, hp.y, hp.z);
            let s00 = d - mi * px * px - 2.0 * px * hx;
            let s11 = d - mi * py * py - 2.0 * py * hy;
            let s22 = d - mi * pz * pz - 2.0 * pz * hz;
            let s01 = -mi * px * py - px * hy - hx * py;
            let s02 = -mi * px * pz - px * hz - hx * pz;
            let s12 = -mi * py * pz - py * hz - hy * pz;
            let shift = Matrix3::new(s00, s01, s02, s01, s11, s12, s02, s12, s22);
            ws.mc[k] += mi;
            ws.hc[k] += hp + p * mi;
            ws.ic[k] += ip + shift;
        }
    }
}
