//! The friction sweep's reference: its speed levels, one pass about a
//! pose, the speed factors that fit a joint, the ramped velocity profile
//! and its exact integral.

use super::min_jerk;
use crate::fit;
use zfd_control::MAX_JOINTS;

/// Speed levels of the friction sweep \[rad/s\].
pub const SWEEP_LEVELS: [f64; 5] = [0.05, 0.1, 0.2, 0.4, 0.8];
/// Time per direction per level \[s\].
pub const SWEEP_SEGMENT: f64 = 0.5;
const SWEEP_RAMP: f64 = 0.05;
/// `friction-sweep-load`'s move from the first pose to the second \[s\].
pub const LOAD_MOVE: f64 = 2.0;

/// One pass of the friction sweep about `q0` at `t` from its start: each
/// joint in turn, every level out and back (speed factors `scale`).
pub(super) fn sweep_pass(
    q0: &[f64],
    scale: &[f64],
    t: f64,
) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
    let n = q0.len();
    let mut q = [0.0; MAX_JOINTS];
    let mut qd = [0.0; MAX_JOINTS];
    let mut qdd = [0.0; MAX_JOINTS];
    q[..n].copy_from_slice(q0);
    let per_joint = SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT;
    let j = (t / per_joint).floor() as usize;
    if j >= n {
        return (q, qd, qdd);
    }
    let tj = t - j as f64 * per_joint;
    let seg = (tj / SWEEP_SEGMENT).floor() as usize;
    let level = SWEEP_LEVELS[(seg / 2).min(SWEEP_LEVELS.len() - 1)] * scale[j];
    let dir = if seg.is_multiple_of(2) { 1.0 } else { -1.0 };
    let ts = tj - seg as f64 * SWEEP_SEGMENT;
    // velocity: min-jerk ramps of SWEEP_RAMP at both ends; the out and
    // back segments of a level cancel, so each level returns to q0
    let (v, a) = ramped(ts, SWEEP_SEGMENT, SWEEP_RAMP);
    qd[j] = dir * level * v;
    qdd[j] = dir * level * a;
    // position: the out segment's integral so far, or (on the way back)
    // the full out displacement minus the back segment's integral
    let full = ramped_integral(SWEEP_SEGMENT, SWEEP_SEGMENT, SWEEP_RAMP);
    let part = ramped_integral(ts, SWEEP_SEGMENT, SWEEP_RAMP);
    q[j] += level * if dir > 0.0 { part } else { full - part };
    (q, qd, qdd)
}

/// The factor on `SWEEP_LEVELS` for a joint starting at `q0`: 1, or less
/// so that the fastest level stays within 80 % of the velocity limit (the
/// controller's damping threshold) and its outward move within the range
/// with [`fit::pose_margin`].
pub(super) fn sweep_scale(l: &zfd_core::JointLimits, q0: f64) -> f64 {
    let top = SWEEP_LEVELS[SWEEP_LEVELS.len() - 1];
    let travel = top * ramped_integral(SWEEP_SEGMENT, SWEEP_SEGMENT, SWEEP_RAMP);
    let room = (l.upper - fit::pose_margin(l)) - q0;
    (0.8 * l.velocity / top).min(room / travel).clamp(0.0, 1.0)
}

/// Unit velocity profile with min-jerk ramps: value and derivative at `t` in \[0, len\].
fn ramped(t: f64, len: f64, ramp: f64) -> (f64, f64) {
    if t < ramp {
        let (s, sd, _) = min_jerk(t / ramp);
        (s, sd / ramp)
    } else if t > len - ramp {
        let (s, sd, _) = min_jerk((len - t) / ramp);
        (s, -sd / ramp)
    } else {
        (1.0, 0.0)
    }
}

/// Integral of [`ramped`] from 0 to `t` (exact: the min-jerk ramp integrates
/// to `ramp * (x^4 (5/2 - 3x + x^2))`).
fn ramped_integral(t: f64, len: f64, ramp: f64) -> f64 {
    let ramp_area = |x: f64| {
        let x = x.clamp(0.0, 1.0);
        ramp * x.powi(4) * (2.5 - 3.0 * x + x * x)
    };
    let t = t.clamp(0.0, len);
    if t < ramp {
        ramp_area(t / ramp)
    } else if t <= len - ramp {
        ramp_area(1.0) + (t - ramp)
    } else {
        let total = 2.0 * ramp_area(1.0) + (len - 2.0 * ramp);
        total - ramp_area((len - t) / ramp)
    }
}
