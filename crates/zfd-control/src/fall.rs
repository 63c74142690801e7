//! The fall detector: the arm accelerating with no operator because the
//! model's gravity is wrong (a mass error, an unmodelled tool or payload),
//! seen from what a real controller has: the momentum observer's external
//! torque `r`, the model's gravity and the flange's Jacobian.
//!
//! A hand and a load both show in `r`. What tells them apart is the shape:
//! a gravity error is a torque that gravity could make. Every evaluation
//! fits `r` by two hypotheses and keeps the better:
//!
//! * **mass error**: `r = -beta G(q)` (the arm is `1 + beta` times as heavy
//!   as its model says; one parameter);
//! * the same **mass error while a hand holds one joint** (the fit on the
//!   other joints, the one that leaves least unexplained);
//! * **load at the flange**: the gravity wrench of a point mass `m` at the
//!   flange with first moment `s` (world frame, across gravity):
//!   `r = J_v^T (m g) + J_w^T (s x g)` (three parameters: `m` and the two
//!   components of `s` across `g`; along `g` it makes no torque).
//!
//! The detector fires when, for [`FallConfig::time`] without a break (the
//! last half of it without fading), the better fit leaves at most [`FallConfig::fit_tolerance`] of `r`
//! unexplained and does not fade by more than [`FallConfig::steadiness`]
//! from its peak, the explained torque is at least
//! [`FallConfig::min_share`] of the model's `|G|` (and above the noise,
//! [`FallConfig::min_torque`]) beyond the friction the compensator leaves
//! to the hand (a Coulomb gain under 1: the calibration sweep's case), `r` drives the motion (`r . qd > 0`) and
//! the arm moves faster than [`FallConfig::min_speed`] and is speeding up;
//! and the window began within [`FallConfig::onset_time`] of the arm's
//! being at rest: a load's torque is all there when the arm starts to move
//! (the run's start, the hand letting go), a hand's builds up as it drags;
//! and `|r|` rose to its size within [`FallConfig::rise_time`].
//! The controller then holds the pose where this began (the guiding
//! button's hold), then brakes.
//!
//! What it cannot tell: a hand that pushes the flange straight down (or
//! lifts it) with a steady force, from rest, looks like a load for as long
//! as it does so, and is stopped. A drag of one joint, a pull across
//! gravity and the runaway of over-compensated friction do not fit.

use crate::math::{ceil, hypot, norm, sqrt};
use crate::record::{JointArray, MAX_JOINTS};

/// Settings of the fall detector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FallConfig {
    /// Whether it runs (in [`Guiding::Always`](crate::Guiding) drags).
    pub enabled: bool,
    /// Largest unexplained share of `|r|` for a fit to count (default
    /// 0.2: a 20 % mass error on the paper arm leaves 0.10-0.16 of `r`
    /// unexplained while it falls, the inertia's share of the error; a
    /// hand's push on its joint 2 at the drag pose leaves 0.24).
    pub fit_tolerance: f64,
    /// Smallest explained torque as a share of `|G(q)|` (default 0.05: a
    /// 5 % mass error).
    pub min_share: f64,
    /// Largest fall of the fitted mass error or load below its peak in
    /// the window, relative to it (default 0.15): a load does not fade,
    /// the burst of a joint breaking away from static friction under a
    /// hand does (by 20 % in 30 ms on the paper arm).
    pub steadiness: f64,
    /// Smallest explained torque \[N*m\] (default 0.3, 15 times the
    /// observer's noise on the paper arm).
    pub min_torque: f64,
    /// Farthest a load's centre of mass may be from the flange, across
    /// gravity, for the load fit to count \[m\] (default 0.25: a tool, not
    /// a push on the arm).
    pub max_load_offset: f64,
    /// Smallest speed of the fastest joint \[rad/s\] (default 0.01).
    pub min_speed: f64,
    /// The shortest window, for the largest residuals \[s\] (default
    /// 0.04: a hand's breakaway burst on the Panda reaches 0.7 |G| and
    /// fades by 15 % in 30 ms).
    pub min_time: f64,
    /// Speed under which every joint counts as at rest \[rad/s\] (default
    /// 0.005).
    pub rest_speed: f64,
    /// Longest time from rest to the start of a fall's window \[s\]
    /// (default 0.03): a fall starts from rest with its whole torque at
    /// once (the run's start, the hand letting go), while a hand's torque
    /// builds up as it drags.
    pub onset_time: f64,
    /// Longest rise of `|r|` from a fifth of its size to its size at the
    /// start of an episode \[s\] (default 0.025): a load or mass error
    /// shows at once (the observer's 4 ms, or static friction letting go:
    /// 12-18 ms for a 20 % mass error on the paper arm), while a hand
    /// pushing against friction builds up over 50 ms or more.
    pub rise_time: f64,
    /// How long the conditions must hold \[s\] for a residual of a fifth
    /// of `|G|` (default 0.05; a 20 % mass error on the paper arm falls
    /// 0.01 rad in the first 0.08 s); a larger one falls faster and is
    /// given `time sqrt(0.2 |G| / |r|)`, [`FallConfig::min_time`] at least.
    pub time: f64,
}

impl Default for FallConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            fit_tolerance: 0.2,
            min_share: 0.05,
            steadiness: 0.15,
            max_load_offset: 0.25,
            rest_speed: 0.005,
            onset_time: 0.03,
            rise_time: 0.025,
            min_time: 0.04,
            min_torque: 0.3,
            min_speed: 0.01,
            time: 0.05,
        }
    }
}

/// What the fall detector found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FallCause {
    /// The arm is `scale` times as heavy as its model (1.2: 20 % heavier).
    MassError {
        /// True mass over the model's.
        scale: f64,
        /// The joint a hand holds, left out of the fit (`scale` is then
        /// that of the weight the other joints carry).
        held: Option<usize>,
    },
    /// A load of `mass` kg at the flange the model does not have (negative:
    /// the model has a load the arm does not carry).
    Load {
        /// Mass \[kg\].
        mass: f64,
        /// The joint a hand holds, left out of the fit.
        held: Option<usize>,
    },
}

/// The evaluation's inputs at the estimate.
pub(crate) struct FallInputs<'a> {
    pub(crate) r: &'a JointArray,
    pub(crate) gravity_model: &'a JointArray,
    /// The flange's Jacobian, 6 x n, world frame (rows 0-2 linear).
    pub(crate) jacobian: &'a [JointArray; 6],
    /// Gravity \[m/s^2\], world frame.
    pub(crate) g: [f64; 3],
    /// Size of the friction the compensator leaves to the hand at this
    /// speed (`(1 - kc) Fc + (1 - kv) Fv |qd|` per joint, under-compensated
    /// joints only) \[N*m\]: a hand pushing against it shows in `r` as much.
    pub(crate) hand_budget: f64,
    pub(crate) n: usize,
}

/// The detector's state.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FallDetector {
    timer: f64,
    start: JointArray,
    first: Option<FallCause>,
    /// Time since every joint was at rest \[s\] ...
    since_rest: f64,
    /// ... and since every joint but `k` was.
    since_rest_but: JointArray,
    /// Whether the conditions (steadiness aside) have held on every
    /// evaluation since a window began near rest.
    episode: bool,
    /// How long they have \[s\].
    episode_timer: f64,
    /// `|r|` every [`RISE_STEP`] ticks, the last [`RISE_SLOTS`] of them.
    r_history: [f64; RISE_SLOTS],
    tick: usize,
}

/// Slots of the `|r|` history (32 ms at 10 kHz).
const RISE_SLOTS: usize = 32;
/// Ticks between two slots.
const RISE_STEP: usize = 10;

impl FallDetector {
    pub(crate) fn new() -> Self {
        Self {
            timer: 0.0,
            start: [0.0; MAX_JOINTS],
            first: None,
            since_rest: 0.0,
            since_rest_but: [0.0; MAX_JOINTS],
            episode: false,
            episode_timer: 0.0,
            r_history: [0.0; RISE_SLOTS],
            tick: 0,
        }
    }

    /// Every tick: the residual's size into the history.
    pub(crate) fn track_residual(&mut self, r: &JointArray, n: usize) {
        if self.tick.is_multiple_of(RISE_STEP) {
            let size = norm(&r[..n]);
            self.r_history[(self.tick / RISE_STEP) % RISE_SLOTS] = size;
        }
        self.tick = self.tick.wrapping_add(1);
    }

    /// Whether `|r|` was under a fifth of `size` within the last `within`
    /// seconds (`dt` a tick).
    fn rose_quickly(&self, size: f64, within: f64, dt: f64) -> bool {
        let slots = (ceil(within / (dt * RISE_STEP as f64)) as usize).clamp(1, RISE_SLOTS);
        let now = self.tick / RISE_STEP;
        (0..slots).any(|k| {
            let i = (now + RISE_SLOTS - k) % RISE_SLOTS;
            self.tick / RISE_STEP >= k && self.r_history[i] < 0.2 * size
        })
    }

    /// Every tick, `dt` after the last: whether the arm is at rest.
    pub(crate) fn track_rest(&mut self, cfg: &FallConfig, qd: &JointArray, n: usize, dt: f64) {
        let (mut moving, mut which) = (0, 0);
        for (j, v) in qd[..n].iter().enumerate() {
            if v.abs() >= cfg.rest_speed {
                moving += 1;
                which = j;
            }
        }
        self.since_rest = if moving == 0 {
            0.0
        } else {
            self.since_rest + dt
        };
        for k in 0..n {
            let rest_but_k = moving == 0 || (moving == 1 && which == k);
            self.since_rest_but[k] = if rest_but_k {
                0.0
            } else {
                self.since_rest_but[k] + dt
            };
        }
    }

    /// Whether the cheap conditions hold (motion driven by `r`, speeding
    /// up): only then is the fit worth its Jacobian.
    pub(crate) fn may_be_falling(
        cfg: &FallConfig,
        r: &JointArray,
        qd: &JointArray,
        qdd: &JointArray,
        n: usize,
    ) -> bool {
        let (mut power, mut accel, mut vmax) = (0.0, 0.0, 0.0f64);
        for j in 0..n {
            power += r[j] * qd[j];
            accel += qd[j] * qdd[j];
            vmax = vmax.max(qd[j].abs());
        }
        power > 0.0 && accel > 0.0 && vmax > cfg.min_speed
    }

    /// The conditions did not hold this evaluation.
    pub(crate) fn clear(&mut self) {
        self.timer = 0.0;
        self.first = None;
        self.episode = false;
        self.episode_timer = 0.0;
    }

    /// One evaluation, `dt` after the last, at pose `q`: the cause once the
    /// conditions have held for [`FallConfig::time`], with the pose where
    /// they began.
    pub(crate) fn evaluate(
        &mut self,
        cfg: &FallConfig,
        x: &FallInputs<'_>,
        q: &JointArray,
        dt: f64,
    ) -> Option<(FallCause, JointArray)> {
        let Some((cause, held)) = fit(cfg, x) else {
            self.clear();
            return None;
        };
        let since_rest = held.map_or(self.since_rest, |k| self.since_rest_but[k]);
        let steady = self
            .first
            .is_some_and(|f| holds_up(f, cause, cfg.steadiness));
        if steady {
            // the window's peak
            if self
                .first
                .is_some_and(|f| size_of(cause).abs() > size_of(f).abs())
            {
                self.first = Some(cause);
            }
        } else {
            // a new window begins here: at the start of an episode, if the
            // arm was at rest just before; within one, when the fit moved
            if !self.episode {
                let size = norm(&x.r[..x.n]);
                if since_rest > cfg.onset_time || !self.rose_quickly(size, cfg.rise_time, dt) {
                    return None;
                }
            }
            self.episode = true;
            self.first = Some(cause);
            self.start = *q;
            self.timer = 0.0;
        }
        self.timer += dt;
        self.episode_timer += dt;
        // a larger error falls faster: the window shortens as
        // sqrt(ref / size), from `time` at a 20 % mass error down to
        // `min_time`
        let gsize = norm(&x.gravity_model[..x.n]);
        let rsize = norm(&x.r[..x.n]);
        let window = if rsize > 0.0 {
            (cfg.time * sqrt(0.2 * gsize / rsize)).clamp(cfg.min_time, cfg.time)
        } else {
            cfg.time
        };
        // the whole window since the episode began, the last half of it
        // steady (a fall's residual may overshoot as it rises, then holds)
        (self.episode_timer >= window && self.timer >= 0.5 * window).then_some((cause, self.start))
    }
}

/// The cause's size with its sign: `scale - 1` or the mass.
fn size_of(c: FallCause) -> f64 {
    match c {
        FallCause::MassError { scale, .. } => scale - 1.0,
        FallCause::Load { mass, .. } => mass,
    }
}

/// Whether `b` is the same kind of cause as the window's peak `a`, of the
/// same sign and no more than `tol` below it: a load or a mass error may
/// show gradually (static friction letting go), but does not fade.
fn holds_up(a: FallCause, b: FallCause, tol: f64) -> bool {
    let same_kind = matches!(
        (a, b),
        (
            FallCause::MassError { held: h, .. },
            FallCause::MassError { held: k, .. }
        ) if h == k
    ) || matches!((a, b), (FallCause::Load { .. }, FallCause::Load { .. }));
    let (x, y) = (size_of(a), size_of(b));
    same_kind && x * y > 0.0 && y.abs() >= (1.0 - tol) * x.abs()
}

/// The fit of `kind`'s hypothesis, whatever its quality (`None` when `r`
/// or `G` is zero): the cause's estimate once the arm is held at rest,
/// where `r` is the gravity error alone.
pub(crate) fn refit(kind: FallCause, x: &FallInputs<'_>) -> Option<FallCause> {
    let n = x.n;
    let dot = |a: &JointArray, b: &JointArray| (0..n).map(|j| a[j] * b[j]).sum::<f64>();
    let (rr, gg) = (dot(x.r, x.r), dot(x.gravity_model, x.gravity_model));
    if rr <= 0.0 || gg <= 0.0 {
        return None;
    }
    Some(match kind {
        FallCause::MassError { held: None, .. } => FallCause::MassError {
            scale: 1.0 - dot(x.r, x.gravity_model) / gg,
            held: None,
        },
        FallCause::MassError { held: Some(k), .. } => {
            let (rg, gk) = (dot(x.r, x.gravity_model), x.gravity_model[k]);
            let gg_k = gg - gk * gk;
            if gg_k <= 0.0 {
                return None;
            }
            FallCause::MassError {
                scale: 1.0 - (rg - x.r[k] * gk) / gg_k,
                held: Some(k),
            }
        }
        FallCause::Load { held, .. } => {
            let rr_k = held.map_or(rr, |k| rr - x.r[k] * x.r[k]);
            FallCause::Load {
                mass: fit_load(x, rr_k, held).0,
                held,
            }
        }
    })
}

/// The best fit that explains `r` well enough, with the joint a hand
/// holds if the fit leaves one out.
fn fit(cfg: &FallConfig, x: &FallInputs<'_>) -> Option<(FallCause, Option<usize>)> {
    let n = x.n;
    let dot = |a: &JointArray, b: &JointArray| (0..n).map(|j| a[j] * b[j]).sum::<f64>();
    let (r, gm) = (x.r, x.gravity_model);
    let rr = dot(r, r);
    let gg = dot(gm, gm);
    let rg = dot(r, gm);
    if rr <= 0.0 || gg <= 0.0 {
        return None;
    }
    // whether a fit leaving `res` of `rr` (squares) explains enough of a
    // gravity torque of size^2 `gg`
    let good = |rr: f64, res: f64, gg: f64| {
        let size = sqrt((rr - res).max(0.0));
        sqrt(res) <= cfg.fit_tolerance * sqrt(rr)
            && size >= cfg.min_share * sqrt(gg) + x.hand_budget
            && size >= cfg.min_torque + x.hand_budget
    };
    // mass error: r = -beta G
    let beta = -rg / gg;
    let res_mass = (rr - beta * beta * gg).max(0.0);
    // load: r = m J_v^T g + J_w^T (s x g), s across g
    let (load, offset, res_load) = fit_load(x, rr, None);
    let res_load = if offset <= cfg.max_load_offset * load.abs() {
        res_load
    } else {
        rr
    };
    let (cause, res) = if res_load < res_mass {
        (
            FallCause::Load {
                mass: load,
                held: None,
            },
            res_load,
        )
    } else {
        (
            FallCause::MassError {
                scale: 1.0 + beta,
                held: None,
            },
            res_mass,
        )
    };
    if good(rr, res, gg) {
        return Some((cause, None));
    }
    // a mass error while a hand holds one joint k (which then shows the
    // hand's torque, not the error): the fit on the other joints
    let mut best: Option<(f64, f64, usize)> = None; // (share left, beta, k)
    for k in 0..n {
        let (rr_k, gg_k, rg_k) = (rr - r[k] * r[k], gg - gm[k] * gm[k], rg - r[k] * gm[k]);
        if rr_k <= 0.0 || gg_k <= 1e-12 * gg {
            continue;
        }
        // the joints fitted must carry a tenth of the arm's gravity torque
        if gg_k < 0.01 * gg {
            continue;
        }
        let res_k = (rr_k - rg_k * rg_k / gg_k).max(0.0);
        let share = res_k / rr_k;
        if best.is_none_or(|b| share < b.0) && good(rr_k, res_k, gg_k) {
            best = Some((share, -rg_k / gg_k, k));
        }
    }
    if let Some((_, beta, k)) = best {
        let cause = FallCause::MassError {
            scale: 1.0 + beta,
            held: Some(k),
        };
        return Some((cause, Some(k)));
    }
    // a load while a hand holds joint k: on the other joints, where at
    // least four carry the load (three parameters, one row to spare)
    let mut best: Option<(f64, f64, usize)> = None; // (share left, mass, k)
    for k in 0..n {
        let rr_k = rr - r[k] * r[k];
        if rr_k <= 0.0 || load_rows(x, k) < 4 {
            continue;
        }
        let (mass, offset, res_k) = fit_load(x, rr_k, Some(k));
        let share = res_k / rr_k;
        let plausible = offset <= cfg.max_load_offset * mass.abs();
        if plausible && best.is_none_or(|b| share < b.0) && good(rr_k, res_k, gg) {
            best = Some((share, mass, k));
        }
    }
    best.map(|(_, mass, k)| {
        (
            FallCause::Load {
                mass,
                held: Some(k),
            },
            Some(k),
        )
    })
}

/// How many joints but `k` a load at the flange pulls on (whose
/// `J_v^T g` is over 1 % of the largest).
fn load_rows(x: &FallInputs<'_>, k: usize) -> usize {
    let col = |j: usize| (0..3).map(|a| x.jacobian[a][j] * x.g[a]).sum::<f64>().abs();
    let top = (0..x.n).map(col).fold(0.0, f64::max);
    (0..x.n).filter(|&j| j != k && col(j) > 0.01 * top).count()
}

/// The load fit: its mass, the size of its first moment across gravity
/// \[kg*m\] and the squared residual (`rr` = `|r|^2`).
fn fit_load(x: &FallInputs<'_>, rr: f64, skip: Option<usize>) -> (f64, f64, f64) {
    let n = x.n;
    let r = |j: usize| if Some(j) == skip { 0.0 } else { x.r[j] };
    let g = nalgebra::Vector3::from(x.g);
    let gn = g.norm();
    if gn <= 0.0 {
        return (0.0, 0.0, rr);
    }
    // two directions across gravity
    let gu = g / gn;
    let a = if gu.x.abs() < 0.9 {
        nalgebra::Vector3::x()
    } else {
        nalgebra::Vector3::y()
    };
    let u1 = (a - gu * gu.dot(&a)).normalize();
    let u2 = gu.cross(&u1);
    let m1 = u1.cross(&g);
    let m2 = u2.cross(&g);
    let jac = x.jacobian;
    let mut basis = [[0.0; MAX_JOINTS]; 3];
    for j in 0..n {
        let lin = (0..3).map(|a| jac[a][j] * g[a]).sum::<f64>();
        let w1 = (0..3).map(|a| jac[3 + a][j] * m1[a]).sum::<f64>();
        let w2 = (0..3).map(|a| jac[3 + a][j] * m2[a]).sum::<f64>();
        let keep = if Some(j) == skip { 0.0 } else { 1.0 };
        basis[0][j] = keep * lin;
        basis[1][j] = keep * w1;
        basis[2][j] = keep * w2;
    }
    let mut ata = nalgebra::Matrix3::zeros();
    let mut atb = nalgebra::Vector3::zeros();
    for p in 0..3 {
        for q in 0..3 {
            ata[(p, q)] = (0..n).map(|j| basis[p][j] * basis[q][j]).sum::<f64>();
        }
        atb[p] = (0..n).map(|j| basis[p][j] * r(j)).sum::<f64>();
    }
    // a pose where the three do not separate (the moment directions
    // vanish) falls back to the mass alone
    let coef = match ata.cholesky() {
        Some(c) => c.solve(&atb),
        None if ata[(0, 0)] > 0.0 => nalgebra::Vector3::new(atb[0] / ata[(0, 0)], 0.0, 0.0),
        None => return (0.0, 0.0, rr),
    };
    let res = (rr - coef.dot(&atb)).max(0.0);
    (coef[0], hypot(coef[1], coef[2]), res)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs<'a>(
        r: &'a JointArray,
        gm: &'a JointArray,
        jac: &'a [JointArray; 6],
    ) -> FallInputs<'a> {
        FallInputs {
            r,
            gravity_model: gm,
            jacobian: jac,
            g: [0.0, 0.0, -9.81],
            hand_budget: 0.0,
            n: 3,
        }
    }

    #[test]
    fn a_mass_error_fits_and_a_single_joint_push_does_not() {
        let mut gm = [0.0; MAX_JOINTS];
        gm[..3].copy_from_slice(&[0.0, 10.0, 3.0]);
        let zero = [[0.0; MAX_JOINTS]; 6];
        let mut r = [0.0; MAX_JOINTS];
        for j in 0..3 {
            r[j] = -0.2 * gm[j];
        }
        let c = fit(&FallConfig::default(), &inputs(&r, &gm, &zero));
        match c {
            Some((FallCause::MassError { scale, .. }, None)) => {
                assert!((scale - 1.2).abs() < 1e-12)
            }
            other => panic!("{other:?}"),
        }
        // a push on a joint that carries no weight (an arm's base yaw)
        let mut push = [0.0; MAX_JOINTS];
        push[0] = -2.0;
        assert_eq!(
            fit(&FallConfig::default(), &inputs(&push, &gm, &zero)),
            None
        );
    }
}
