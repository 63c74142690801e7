//! Spatial helpers shared by the algorithms: the joint rotation
//! `R = R0 Rz(q)` applied to vectors and symmetric matrices (exploiting the
//! structure of `R0`), and the joint transforms at `q`.

use nalgebra::{Matrix3, Vector3};

use crate::model::{Body, JointType, Robot, Rot0};
use crate::workspace::Workspace;

/// The six independent entries of a symmetric 3x3 matrix, in the order
/// `(xx, xy, xz, yy, yz, zz)` of the unrolled kernels.
#[inline(always)]
pub(super) fn sym6(m: &Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)],
    ]
}

/// `R I R^T` for a symmetric `I`, written out (nalgebra's generic 3x3
/// products are not fully unrolled).
#[inline(always)]
pub(crate) fn sandwich_sym(r: &Matrix3<f64>, i: &Matrix3<f64>) -> Matrix3<f64> {
    // A = R I (9 entries), then A R^T, symmetric: 6 entries
    let (r00, r01, r02) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
    let (r10, r11, r12) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let (r20, r21, r22) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let [i00, i01, i02, i11, i12, i22] = sym6(i);
    let a00 = r00 * i00 + r01 * i01 + r02 * i02;
    let a01 = r00 * i01 + r01 * i11 + r02 * i12;
    let a02 = r00 * i02 + r01 * i12 + r02 * i22;
    let a10 = r10 * i00 + r11 * i01 + r12 * i02;
    let a11 = r10 * i01 + r11 * i11 + r12 * i12;
    let a12 = r10 * i02 + r11 * i12 + r12 * i22;
    let a20 = r20 * i00 + r21 * i01 + r22 * i02;
    let a21 = r20 * i01 + r21 * i11 + r22 * i12;
    let a22 = r20 * i02 + r21 * i12 + r22 * i22;
    let b00 = a00 * r00 + a01 * r01 + a02 * r02;
    let b01 = a00 * r10 + a01 * r11 + a02 * r12;
    let b02 = a00 * r20 + a01 * r21 + a02 * r22;
    let b11 = a10 * r10 + a11 * r11 + a12 * r12;
    let b12 = a10 * r20 + a11 * r21 + a12 * r22;
    let b22 = a20 * r20 + a21 * r21 + a22 * r22;
    Matrix3::new(b00, b01, b02, b01, b11, b12, b02, b12, b22)
}

#[inline(always)]
pub(super) fn hat(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `R v` with `R = R0 Rz(q)` the joint's rotation (parent <- child), from
/// `cs = (cos q, sin q)`, exploiting the structure of `R0`.
#[inline(always)]
pub(crate) fn rot_mul(b: &Body, cs: (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
    let (c, s) = cs;
    let (x, y, z) = (c * v.x - s * v.y, s * v.x + c * v.y, v.z);
    match b.rot0_kind {
        Rot0::Identity => Vector3::new(x, y, z),
        Rot0::XPos => Vector3::new(x, -z, y),
        Rot0::XNeg => Vector3::new(x, z, -y),
        Rot0::General => b.rot0 * Vector3::new(x, y, z),
    }
}

/// The joint rotation `R = R0 Rz(q)` as a matrix.
#[inline(always)]
pub(super) fn rot_mat(b: &Body, cs: (f64, f64)) -> Matrix3<f64> {
    let (c, s) = cs;
    b.rot0 * Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// `R^T v` (child <- parent), see [`rot_mul`].
#[inline(always)]
pub(crate) fn rot_tr_mul(b: &Body, cs: (f64, f64), v: &Vector3<f64>) -> Vector3<f64> {
    let w = match b.rot0_kind {
        Rot0::Identity => *v,
        Rot0::XPos => Vector3::new(v.x, v.z, -v.y),
        Rot0::XNeg => Vector3::new(v.x, -v.z, v.y),
        Rot0::General => b.rot0.tr_mul(v),
    };
    let (c, s) = cs;
    Vector3::new(c * w.x + s * w.y, c * w.y - s * w.x, w.z)
}

/// `R M R^T` for a symmetric `M`, see [`rot_mul`].
#[inline(always)]
pub(crate) fn rot_sandwich(b: &Body, cs: (f64, f64), m: &Matrix3<f64>) -> Matrix3<f64> {
    let (c, s) = cs;
    let [m00, m01, m02, m11, m12, m22] = sym6(m);
    // Rz M Rz^T
    let (cc, ss, cs2) = (c * c, s * s, c * s);
    let a00 = cc * m00 - 2.0 * cs2 * m01 + ss * m11;
    let a11 = ss * m00 + 2.0 * cs2 * m01 + cc * m11;
    let a01 = cs2 * (m00 - m11) + (cc - ss) * m01;
    let a02 = c * m02 - s * m12;
    let a12 = s * m02 + c * m12;
    let a22 = m22;
    match b.rot0_kind {
        Rot0::Identity => Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
        // P A P^T with P a signed permutation: entry (i, j) = sg_i sg_j A[p_i, p_j]
        // XPos: p = (0, 2, 1), sg = (1, -1, 1)
        Rot0::XPos => Matrix3::new(a00, -a02, a01, -a02, a22, -a12, a01, -a12, a11),
        // XNeg: p = (0, 2, 1), sg = (1, 1, -1)
        Rot0::XNeg => Matrix3::new(a00, a02, -a01, a02, a22, -a12, -a01, -a12, a11),
        Rot0::General => sandwich_sym(
            &b.rot0,
            &Matrix3::new(a00, a01, a02, a01, a11, a12, a02, a12, a22),
        ),
    }
}

/// Joint transforms parent <- child at `q` (rot, pos, and `cs` for the
/// structured products), exploiting the internal z axis: R = R0 Rz(q).
#[inline(always)]
pub(crate) fn joint_transforms(robot: &Robot, ws: &mut Workspace, q: &[f64]) {
    zfd_math::cos_sin_all(&q[..robot.bodies.len()], &mut ws.cs);
    for (i, b) in robot.bodies.iter().enumerate() {
        match b.kind {
            JointType::Revolute => {
                let (c, s) = ws.cs[i];
                let c0 = b.rot0.column(0);
                let c1 = b.rot0.column(1);
                let r = &mut ws.rot[i];
                r.set_column(0, &(c0 * c + c1 * s));
                r.set_column(1, &(c1 * c - c0 * s));
                r.set_column(2, &b.rot0.column(2));
                ws.pos[i] = b.pos0;
            }
            JointType::Prismatic => {
                ws.cs[i] = (1.0, 0.0);
                ws.rot[i] = b.rot0;
                ws.pos[i] = b.pos0 + b.rot0.column(2) * q[i];
            }
        }
    }
}

/// [`joint_transforms`] without the full rotation matrices: `cs` and `pos`
/// only, all that the body-frame recursions (RNEA, CRBA, gravity, the
/// compensator) need.
#[inline(always)]
pub(crate) fn joint_transforms_local(robot: &Robot, ws: &mut Workspace, q: &[f64]) {
    zfd_math::cos_sin_all(&q[..robot.bodies.len()], &mut ws.cs);
    for (i, b) in robot.bodies.iter().enumerate() {
        match b.kind {
            JointType::Revolute => {
                ws.pos[i] = b.pos0;
            }
            JointType::Prismatic => {
                ws.cs[i] = (1.0, 0.0);
                ws.pos[i] = b.pos0 + b.rot0.column(2) * q[i];
            }
        }
    }
}

/// `R^T (0, 0, v)` (child <- parent) for `R = R0 Rz(q)`, see [`rot_tr_mul`]:
/// the base body's angular velocity seen from its child.
#[inline(always)]
pub(super) fn rot_tr_z(b: &Body, cs: (f64, f64), v: f64) -> Vector3<f64> {
    let (c, s) = cs;
    match b.rot0_kind {
        Rot0::Identity => Vector3::new(0.0, 0.0, v),
        // R0^T (0, 0, v) = (0, v, 0), then Rz^T
        Rot0::XPos => Vector3::new(s * v, c * v, 0.0),
        // R0^T (0, 0, v) = (0, -v, 0), then Rz^T
        Rot0::XNeg => Vector3::new(-(s * v), -(c * v), 0.0),
        Rot0::General => rot_tr_mul(b, cs, &Vector3::new(0.0, 0.0, v)),
    }
}
