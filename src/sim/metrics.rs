//! The metrics of a run, gathered tick by tick on the true arm
//! ([`Metrics::observe`]) and turned into its [`Summary`] at the end
//! ([`Metrics::finish`]).

use nalgebra::Vector3;

use super::operator::{HandAction, Task};
use super::realtime::JitterStats;
use super::teach::ReplayError;
use super::{SimConfig, Summary, WARM_WINDOW};
use crate::scenario::{Hand, Scenario, ScenarioKind};
use zfd_control::{FallCause, Reference, SafetyEvent, SafetyFlags, Telemetry};

/// The collision scenario's budget from first contact to detection \[ms\].
pub const COLLISION_DETECTION_BUDGET_MS: f64 = 20.0;

/// The speed of the hand's motion (the fastest joint it drives, or the
/// flange) that ends the start-up \[rad/s, or m/s\]: `startup_effort` is
/// the peak effort before it (1 cm/s at the flange), `effort_rms_moving`
/// and `effort_peak_moving` the effort from then on.
pub const STARTUP_SPEED: f64 = 0.01;

use super::feel::{feel_joints, FeelFit};
use zfd_control::{JointArray, MAX_JOINTS};

/// The running statistics of a run.
#[derive(Clone, Debug)]
pub(super) struct Metrics {
    n: usize,
    dt: f64,
    /// The start pose.
    q0: JointArray,
    /// Per joint, whether its deviation from the start pose is the hold
    /// error (the joints the hand does not drive, while no reference moves
    /// them).
    holds: [bool; MAX_JOINTS],
    /// When the hand lets go, if the drift after it is a metric.
    release_time: Option<f64>,
    effort_sq: f64,
    effort_n: u64,
    effort_peak: f64,
    /// Whether the hand's motion has exceeded [`STARTUP_SPEED`] yet ...
    started: bool,
    /// ... and the peak effort before it did.
    startup_peak: f64,
    /// The apparent inertia and damping the hand feels.
    feel: FeelFit,
    /// The effort's statistics from then on (the drag without its
    /// start-up breakaway).
    moving_sq: f64,
    moving_n: u64,
    moving_peak: f64,
    /// `drag-cycle`'s effort (squares, count) in its first and last
    /// [`WARM_WINDOW`], and when the last begins (`None`: not drag-cycle).
    window_first: (f64, u64),
    window_last: (f64, u64),
    last_window_at: Option<f64>,
    energy: f64,
    terr_sq: f64,
    terr_n: u64,
    terr_max: f64,
    hold_err: f64,
    /// Each held joint's largest deviation from its start \[rad or m\].
    hold_err_j: [f64; MAX_JOINTS],
    release_q: Option<JointArray>,
    drift_speed: f64,
    drift_disp: f64,
    events: u64,
    saturations: u64,
    prev_flags: SafetyFlags,
    /// Every flag raised in the run.
    seen: SafetyFlags,
    /// When the first runaway, fall or collision reaction began.
    reaction_at: Option<f64>,
    /// Saturated ticks before it (after it, the reaction is the result).
    saturations_before: u64,
    /// When the flange first touched the collision scenario's wall.
    contact_at: Option<f64>,
    /// When the collision detector first fired.
    collision_at: Option<f64>,
    /// The momentum observer's error against the true external torque
    /// (squares summed over joints and ticks, and the count of terms),
    /// while the controller compensates ...
    obs_sq: f64,
    obs_n: u64,
    /// ... and the filtered estimate's the runaway detector reads.
    est_sq: f64,
    /// Whether the tracking error is a metric (friction-sweep, excitation).
    tracks: bool,
    track_sq: f64,
    track_n: u64,
    track_max: f64,
}

/// How a run ended: what [`Metrics::finish`] needs besides the statistics.
pub(super) struct RunEnd {
    /// Ticks run.
    pub(super) ticks: u64,
    /// Final true joint positions.
    pub(super) final_q: Vec<f64>,
    /// Final flange position (Cartesian drag only).
    pub(super) final_x: Option<Vector3<f64>>,
    /// Whether the runaway detector fired.
    pub(super) runaway: bool,
    /// The controller's first safety reaction.
    pub(super) event: Option<SafetyEvent>,
    /// Teach-replay's replay error (zero otherwise).
    pub(super) replay: ReplayError,
    /// Wall-clock time of the run \[s\].
    pub(super) wall: f64,
    /// Missed deadlines (real-time mode).
    pub(super) deadline_misses: u64,
    /// Jitter statistics (real-time mode).
    pub(super) realtime: Option<JitterStats>,
}

impl Metrics {
    /// Empty statistics for `cfg`'s run of `scen` with `task`, one tick per `dt`.
    pub(super) fn new(cfg: &SimConfig, scen: &Scenario, task: &Task, dt: f64) -> Self {
        let n = cfg.robot.dof();
        let mut q0 = [0.0; MAX_JOINTS];
        q0[..n].copy_from_slice(&scen.q0[..n]);
        let mut holds = [false; MAX_JOINTS];
        let mut driven = [false; MAX_JOINTS];
        for (j, h) in holds.iter_mut().enumerate().take(n) {
            driven[j] = match &scen.hand {
                Hand::Joint { joints, .. } => joints.contains(&j),
                Hand::Cartesian { .. } => true,
                Hand::None => false,
            };
            *h = !driven[j] && task.holds_start_pose();
        }
        // drift after release is a metric of drag-release only (teach-replay's
        // hand lets go to hand over to the tracking controller)
        let release_time = match &scen.hand {
            Hand::Joint { release, .. } if cfg.scenario == ScenarioKind::DragRelease => *release,
            _ => None,
        };
        Self {
            n,
            dt,
            q0,
            holds,
            release_time,
            effort_sq: 0.0,
            effort_n: 0,
            effort_peak: 0.0,
            started: false,
            startup_peak: 0.0,
            feel: FeelFit::new(n, &feel_joints(cfg, scen), dt),
            moving_sq: 0.0,
            moving_n: 0,
            moving_peak: 0.0,
            window_first: (0.0, 0),
            window_last: (0.0, 0),
            last_window_at: (cfg.scenario == ScenarioKind::DragCycle)
                .then(|| (cfg.duration - WARM_WINDOW).max(0.0)),
            energy: 0.0,
            terr_sq: 0.0,
            terr_n: 0,
            terr_max: 0.0,
            hold_err: 0.0,
            hold_err_j: [0.0; MAX_JOINTS],
            release_q: None,
            drift_speed: 0.0,
            drift_disp: 0.0,
            events: 0,
            saturations: 0,
            seen: SafetyFlags::empty(),
            reaction_at: None,
            saturations_before: 0,
            contact_at: None,
            collision_at: None,
            obs_sq: 0.0,
            obs_n: 0,
            est_sq: 0.0,
            tracks: cfg.scenario.is_sweep() || cfg.scenario == ScenarioKind::Excitation,
            track_sq: 0.0,
            track_n: 0,
            track_max: 0.0,
            prev_flags: SafetyFlags::empty(),
        }
    }

    /// One tick at `t`: the true state (`q`, `qd`), what the hand (and
    /// the world) did, what the controller did.
    #[inline]
    pub(super) fn observe(
        &mut self,
        t: f64,
        q: &JointArray,
        qd: &JointArray,
        hand: &HandAction,
        tel: &Telemetry,
        reference: Option<&Reference>,
    ) {
        let n = self.n;
        let flags = tel.flags;
        // while the controller compensates with the brakes off (a brake's
        // torque is external to the observer too)
        if reference.is_none() && !flags.contains(SafetyFlags::BRAKED) {
            for j in 0..n {
                let truth = hand.tau[j] + hand.tau_env[j];
                let (eo, ee) = (tel.tau_obs[j] - truth, tel.tau_ext[j] - truth);
                self.obs_sq += eo * eo;
                self.est_sq += ee * ee;
            }
            self.obs_n += n as u64;
        }
        if hand.contact && self.contact_at.is_none() {
            self.contact_at = Some(t);
        }
        if flags.contains(SafetyFlags::COLLISION) && self.collision_at.is_none() {
            self.collision_at = Some(t);
        }
        if let (true, Some(r)) = (self.tracks, reference) {
            let e = (0..n).map(|j| (q[j] - r.q[j]).abs()).fold(0.0, f64::max);
            self.track_sq += e * e;
            self.track_n += 1;
            self.track_max = self.track_max.max(e);
        }
        self.seen |= flags;
        let reactions = SafetyFlags::RUNAWAY | SafetyFlags::FALL | SafetyFlags::COLLISION;
        if self.reaction_at.is_none() && flags.intersects(reactions) {
            self.reaction_at = Some(t);
        }
        if let Some((effort, target_err)) = hand.effort {
            self.effort_sq += effort * effort;
            self.effort_n += 1;
            self.effort_peak = self.effort_peak.max(effort);
            if !self.started {
                self.startup_peak = self.startup_peak.max(effort);
                self.started = hand.speed > STARTUP_SPEED;
            }
            if self.started {
                self.moving_sq += effort * effort;
                self.moving_n += 1;
                self.moving_peak = self.moving_peak.max(effort);
            }
            if let Some(last) = self.last_window_at {
                if t < WARM_WINDOW {
                    self.window_first.0 += effort * effort;
                    self.window_first.1 += 1;
                }
                if t >= last {
                    self.window_last.0 += effort * effort;
                    self.window_last.1 += 1;
                }
            }
            self.terr_sq += target_err * target_err;
            self.terr_n += 1;
            self.terr_max = self.terr_max.max(target_err);
        }
        for j in 0..n {
            self.energy += hand.tau[j] * qd[j] * self.dt;
        }
        self.feel
            .observe(qd, &hand.tau, hand.effort.is_some() && reference.is_none());
        for j in 0..n {
            if self.holds[j] {
                let e = (q[j] - self.q0[j]).abs();
                self.hold_err = self.hold_err.max(e);
                self.hold_err_j[j] = self.hold_err_j[j].max(e);
            }
        }
        if let Some(rel) = self.release_time {
            if t >= rel && t < rel + 1.0 {
                let rq = *self.release_q.get_or_insert(*q);
                for j in 0..n {
                    self.drift_speed = self.drift_speed.max(qd[j].abs());
                    self.drift_disp = self.drift_disp.max((q[j] - rq[j]).abs());
                }
            }
        }
        if flags.intersects(SafetyFlags::SATURATIONS) {
            self.saturations += 1;
            if self.reaction_at.is_none() {
                self.saturations_before += 1;
            }
        }
        self.events += (flags & !self.prev_flags & SafetyFlags::EVENTS)
            .bits()
            .count_ones() as u64;
        self.prev_flags = flags;
    }

    /// Why the run's result does not count, if a safety reaction stopped
    /// the arm or the drives saturated on more than 1 % of the ticks.
    fn stopped_by(&self, end: &RunEnd, names: &[String], kind: ScenarioKind) -> Option<String> {
        let share = self.saturations_before as f64 / end.ticks.max(1) as f64;
        // the collision scenario's stop is its goal, not a reason
        let expected = |e: &SafetyEvent| {
            kind == ScenarioKind::Collision && matches!(e, SafetyEvent::Collision { .. })
        };
        if let Some(e) = end.event.filter(|e| !expected(e)) {
            Some(describe(e, names))
        } else if end.runaway || self.seen.contains(SafetyFlags::RUNAWAY) {
            Some("runaway detector".into())
        } else if self.seen.contains(SafetyFlags::SENSOR_FAULT) {
            Some("sensor fault".into())
        } else if self.seen.contains(SafetyFlags::WALL) {
            Some("virtual wall (a joint limit)".into())
        } else if share > 0.01 {
            Some(format!(
                "drive saturation on {:.1} % of the ticks",
                100.0 * share
            ))
        } else {
            None
        }
    }

    /// The summary of `cfg`'s run of `scen`.
    pub(super) fn finish(self, cfg: &SimConfig, scen: &Scenario, end: RunEnd) -> Summary {
        let dt = self.dt;
        let ticks = end.ticks;
        let stopped_by = self.stopped_by(&end, cfg.robot.joint_names(), cfg.scenario);
        let detection_ms = match (self.contact_at, self.collision_at) {
            (Some(c), Some(d)) if cfg.scenario == ScenarioKind::Collision => Some(1e3 * (d - c)),
            _ => None,
        };
        let final_q = end.final_q;
        let replay = end.replay;
        // the goal missed, and why (`None`: reached)
        let missed_because: Option<String> = match cfg.scenario {
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease => {
                let j = scen.drag_joint;
                let types = cfg.robot.joint_types();
                let names = cfg.robot.joint_names();
                drag_missed(j, scen, &final_q, &self.hold_err_j[..self.n], &types, names)
            }
            ScenarioKind::Hold => {
                let e = self.hold_err;
                (e > 1e-3).then(|| {
                    format!(
                        "the arm moved {e:.2e} rad from where it was released (more than 1e-3 rad)"
                    )
                })
            }
            ScenarioKind::CartesianDrag => {
                match end.final_x.map(|x| (x - (scen.x0 + scen.dx)).norm()) {
                    Some(d) if d <= 0.01 => None,
                    Some(d) => Some(format!(
                        "the flange ended {d:.3} m from its target (more than 1 cm)"
                    )),
                    None => Some("the flange's end position is not known".into()),
                }
            }
            ScenarioKind::FrictionSweep
            | ScenarioKind::FrictionSweepLoad
            | ScenarioKind::Excitation
            | ScenarioKind::DragCycle => {
                if end.runaway {
                    Some("the runaway detector fired".into())
                } else {
                    (self.events > 0).then(|| {
                        format!(
                            "{} safety events (walls, velocity limit, sensor faults)",
                            self.events
                        )
                    })
                }
            }
            ScenarioKind::TeachReplay if replay.n == 0 => Some("the replay did not run".into()),
            ScenarioKind::TeachReplay => (replay.max > 0.01).then(|| {
                format!(
                    "the replay strayed {:.4} from the taught path (more than 0.01 rad or m)",
                    replay.max
                )
            }),
            ScenarioKind::Collision => match detection_ms {
                Some(ms) if (0.0..=COLLISION_DETECTION_BUDGET_MS).contains(&ms) => None,
                Some(ms) => Some(format!(
                    "the collision was detected {ms:.1} ms after contact (more than {COLLISION_DETECTION_BUDGET_MS} ms)"
                )),
                None => Some("the collision was not detected".into()),
            },
        };
        let reached = missed_because.is_none();
        let rms = |sq: f64, n: u64| (n > 0).then(|| (sq / n as f64).sqrt());
        let touched = self.effort_n > 0;

        let replays = cfg.scenario == ScenarioKind::TeachReplay;
        Summary {
            scenario: cfg.scenario.name().into(),
            mode: cfg.mode.name().into(),
            drive_mode: cfg.drive_mode.name().into(),
            guiding: cfg.guiding.name().into(),
            duration_s: ticks as f64 * dt,
            reached_target: reached && stopped_by.is_none(),
            missed_because: missed_because.filter(|_| stopped_by.is_none()),
            stopped_by,
            effort_rms: rms(self.effort_sq, self.effort_n),
            effort_rms_first: rms(self.window_first.0, self.window_first.1),
            effort_rms_last: rms(self.window_last.0, self.window_last.1),
            friction_factor: None,
            effort_peak: touched.then_some(self.effort_peak),
            startup_effort: touched.then_some(self.startup_peak),
            apparent_inertia: touched.then(|| self.feel.inertia()),
            apparent_damping: touched.then(|| self.feel.damping()),
            effort_rms_moving: rms(self.moving_sq, self.moving_n),
            effort_peak_moving: (self.moving_n > 0).then_some(self.moving_peak),
            effort_unit: if matches!(scen.hand, Hand::Cartesian { .. }) {
                "N"
            } else {
                "N*m"
            }
            .into(),
            operator_energy_j: touched.then_some(self.energy),
            target_error_rms: rms(self.terr_sq, self.terr_n),
            target_error_max: (self.terr_n > 0).then_some(self.terr_max),
            tracking_error_rms: rms(self.track_sq, self.track_n),
            tracking_error_max: (self.track_n > 0).then_some(self.track_max),
            final_q,
            max_hold_error: self.holds[..self.n]
                .iter()
                .any(|&h| h)
                .then_some(self.hold_err),
            drift_speed: self.release_q.is_some().then_some(self.drift_speed),
            drift_displacement: self.release_q.is_some().then_some(self.drift_disp),
            runaway: end.runaway,
            fall_detected: matches!(end.event, Some(SafetyEvent::Fall(_))),
            collision_detected: self.collision_at.is_some(),
            collision_detection_ms: detection_ms,
            observer_error_rms: rms(self.obs_sq, self.obs_n),
            estimate_error_rms: rms(self.est_sq, self.obs_n),
            stopped_at_s: self.reaction_at,
            safety_events: self.events,
            saturations: self.saturations,
            deadline_misses: end.deadline_misses,
            ticks,
            wall_time_s: end.wall,
            realtime_factor: ticks as f64 * dt / end.wall.max(1e-12),
            replay_error_max: (replays && replay.n > 0).then_some(replay.max),
            replay_error_rms: (replays && replay.n > 0).then(|| replay.rms()),
            log_dropped_ticks: None,
            realtime: end.realtime,
            interrupted: false,
        }
    }
}

/// Why a drag missed its goal, if it did: the dragged joint `j` more than
/// [`DRAG_TOLERANCE`] from its target at the end, or a joint the hand does
/// not drive more than that from where it was at any time (the arm fell
/// or slid while the hand dragged another joint). Joints numbered from 1.
fn drag_missed(
    j: usize,
    scen: &Scenario,
    final_q: &[f64],
    hold_err: &[f64],
    types: &[zfd_core::JointType],
    names: &[String],
) -> Option<String> {
    let tol = |k: usize| match types[k] {
        zfd_core::JointType::Revolute => DRAG_TOLERANCE.0,
        zfd_core::JointType::Prismatic => DRAG_TOLERANCE.1,
    };
    let unit = |k: usize| match types[k] {
        zfd_core::JointType::Revolute => ("rad", "1 deg"),
        zfd_core::JointType::Prismatic => ("m", "1 cm"),
    };
    let name = |k: usize| match names.get(k) {
        Some(n) => format!("joint {} ({n})", k + 1),
        None => format!("joint {}", k + 1),
    };
    let off = (final_q[j] - scen.q0[j]) - scen.drag_move;
    // each failure with its size against its tolerance; the worse first
    let mut failures: Vec<(f64, String)> = Vec::new();
    if off.abs() > tol(j) {
        let (u, t) = unit(j);
        failures.push((
            off.abs() / tol(j),
            format!(
                "{} ended {:.3} {u} from its target (more than {t})",
                name(j),
                off.abs()
            ),
        ));
    }
    // the free joint that moved most against its tolerance
    let worst = (0..hold_err.len())
        .filter(|&k| hold_err[k] > tol(k))
        .max_by(|&a, &b| (hold_err[a] / tol(a)).total_cmp(&(hold_err[b] / tol(b))));
    if let Some(w) = worst {
        let (u, t) = unit(w);
        failures.push((
            hold_err[w] / tol(w),
            format!(
                "{}, which the hand does not drive, moved {:.3} {u} from where it was (more than {t})",
                name(w),
                hold_err[w]
            ),
        ));
    }
    failures.sort_by(|a, b| b.0.total_cmp(&a.0));
    let words: Vec<String> = failures.into_iter().map(|(_, w)| w).collect();
    (!words.is_empty()).then(|| words.join("; and "))
}

/// A drag's tolerance (revolute \[rad\], prismatic \[m\]): the dragged
/// joint's target, and how far a joint the hand does not drive may move
/// (1 deg or 1 cm; in the built-in drags of the paper arm, the UR10 and
/// the Panda those move at most 6e-4 rad with the right model, and a
/// fall or slide moves them tenths of a radian).
const DRAG_TOLERANCE: (f64, f64) = (0.017_453_292_519_943_295, 0.01);

/// The safety reaction `e` in words, joints numbered from 1 with their
/// names: "runaway on joint 2 (joint2)", "fall: unmodelled load of about
/// 2.1 kg at the flange".
fn describe(e: SafetyEvent, names: &[String]) -> String {
    let joint = |j: usize| match names.get(j) {
        Some(n) => format!("joint {} ({n})", j + 1),
        None => format!("joint {}", j + 1),
    };
    match e {
        SafetyEvent::Runaway { joint: j } => format!("runaway on {}", joint(j)),
        SafetyEvent::Fall(FallCause::Load { mass, .. }) if mass >= 0.0 => {
            format!("fall: unmodelled load of about {mass:.1} kg at the flange")
        }
        SafetyEvent::Fall(FallCause::Load { mass, .. }) => format!(
            "fall: the model carries about {:.1} kg at the flange that the arm does not",
            -mass
        ),
        SafetyEvent::Fall(FallCause::MassError {
            scale,
            held: Some(k),
        }) => format!(
            "fall: the joints but {} (which a hand holds) carry about {:.0} % {} than the model says",
            joint(k),
            100.0 * (scale - 1.0).abs(),
            if scale >= 1.0 { "more" } else { "less" }
        ),
        SafetyEvent::Fall(FallCause::MassError { scale, .. }) if scale >= 1.0 => format!(
            "fall: the arm is about {:.0} % heavier than its model",
            100.0 * (scale - 1.0)
        ),
        SafetyEvent::Fall(FallCause::MassError { scale, .. }) => format!(
            "fall: the arm is about {:.0} % lighter than its model",
            100.0 * (1.0 - scale)
        ),
        SafetyEvent::Collision { joint: j } => format!("collision, seen first on {}", joint(j)),
    }
}
