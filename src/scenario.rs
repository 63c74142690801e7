//! Operator scenarios: what the hand does (or the reference a tracking
//! controller follows) over a run.

use nalgebra::Vector3;
use zfd_core::{ModelError, Robot, UnknownName};

use crate::fit;

mod sweep;
use sweep::{sweep_pass, sweep_scale};
pub use sweep::{LOAD_MOVE, SWEEP_LEVELS, SWEEP_SEGMENT};
use zfd_control::MAX_JOINTS;

/// A scenario by name.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, strum::IntoStaticStr, strum::EnumString, strum::VariantNames,
)]
#[strum(
    serialize_all = "kebab-case",
    parse_err_ty = UnknownName,
    parse_err_fn = unknown_scenario
)]
pub enum ScenarioKind {
    /// The paper's experiment: the second joint dragged 30 degrees, the
    /// other joints free (on any arm: [`Scenario::for_robot`]).
    DragJ2,
    /// No hand: the arm released at a pose must stay put.
    Hold,
    /// Drag the second joint, then let go: does it stop where released?
    DragRelease,
    /// Move the flange along a line (0.2 m along base y on the paper arm)
    /// by a hand at the flange.
    CartesianDrag,
    /// Constant-velocity moves of each joint in turn (tracking control), for identification.
    FrictionSweep,
    /// Drag through waypoints while recording, then replay with computed-torque tracking.
    TeachReplay,
    /// Tracking control along a finite Fourier series in every joint at
    /// once (identification of inertial and friction parameters; see
    /// [`FourierTrajectory`]).
    Excitation,
    /// The Cartesian drag into a stiff wall a quarter of the way along
    /// the line: the controller must detect the contact (within 20 ms)
    /// and stop.
    Collision,
    /// The friction sweep at the tracking pose, a 2 s move to a second pose
    /// with other gravity loads (the paper arm's shoulder raised:
    /// `fit::LOAD_POSE`), the sweep again there: identification of the
    /// load-dependent friction (`--friction-model load`).
    FrictionSweepLoad,
    /// A warm-up: the hand drags the second joint back and forth by the
    /// drag's 30 deg, a 4 s cosine cycle (0.41 rad/s peak on the paper
    /// arm), for ten minutes by default; with `--thermal` the joint warms
    /// and its friction falls (how the feel drifts).
    DragCycle,
}

/// Where a scenario's hand acts: [`Hand::Joint`], [`Hand::Cartesian`] or
/// [`Hand::None`] ([`ScenarioKind::hand_place`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HandPlace {
    /// No hand.
    None,
    /// A spring-damper on joints.
    Joints,
    /// A spring-damper at the flange.
    Flange,
}

impl ScenarioKind {
    /// Every scenario.
    pub const ALL: [ScenarioKind; 10] = [
        ScenarioKind::DragJ2,
        ScenarioKind::Hold,
        ScenarioKind::DragRelease,
        ScenarioKind::CartesianDrag,
        ScenarioKind::FrictionSweep,
        ScenarioKind::TeachReplay,
        ScenarioKind::Excitation,
        ScenarioKind::Collision,
        ScenarioKind::FrictionSweepLoad,
        ScenarioKind::DragCycle,
    ];

    /// CLI name.
    pub fn name(&self) -> &'static str {
        self.into()
    }

    /// One line describing it.
    pub fn description(&self) -> &'static str {
        match self {
            ScenarioKind::DragJ2 => "the paper's experiment: a hand drags the second joint 30 deg (0.5-2.5 s), other joints free",
            ScenarioKind::Hold => "no hand: the arm is released at a pose and must stay put",
            ScenarioKind::DragRelease => "drag the second joint 30 deg, hold, let go at 2.5 s: drift in the second after release",
            ScenarioKind::CartesianDrag => "a hand at the flange pulls it along a line (paper arm: 0.2 m along base y; Jacobian transpose)",
            ScenarioKind::FrictionSweep => "tracking control moves each joint in turn at +-0.05..0.8 rad/s (identification data)",
            ScenarioKind::TeachReplay => "drag joints 1-3 through waypoints while recording, return, replay with computed torque",
            ScenarioKind::Excitation => "tracking control along a finite Fourier series in all joints at once (identification data)",
            ScenarioKind::Collision => "the Cartesian drag into a stiff wall a quarter of the way along: detect the contact, stop",
            ScenarioKind::FrictionSweepLoad => "the friction sweep at two poses with different gravity loads (identification of load-dependent friction)",
            ScenarioKind::DragCycle => "a hand drags the second joint 30 deg back and forth (4 s cycles) for 10 min: a warm-up (--thermal)",
        }
    }

    /// Where its operator's hand acts ([`Scenario::hand`] on any arm).
    pub fn hand_place(&self) -> HandPlace {
        match self {
            ScenarioKind::DragJ2
            | ScenarioKind::DragRelease
            | ScenarioKind::TeachReplay
            | ScenarioKind::DragCycle => HandPlace::Joints,
            ScenarioKind::CartesianDrag | ScenarioKind::Collision => HandPlace::Flange,
            ScenarioKind::Hold
            | ScenarioKind::FrictionSweep
            | ScenarioKind::FrictionSweepLoad
            | ScenarioKind::Excitation => HandPlace::None,
        }
    }

    /// Default duration \[s\].
    pub fn default_duration(&self) -> f64 {
        match self {
            ScenarioKind::DragJ2 => 3.5,
            ScenarioKind::Hold => 5.0,
            ScenarioKind::DragRelease => 3.5,
            ScenarioKind::CartesianDrag | ScenarioKind::Collision => 3.5,
            ScenarioKind::FrictionSweep => SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT * 6.0,
            ScenarioKind::FrictionSweepLoad => {
                2.0 * SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT * 6.0 + LOAD_MOVE
            }
            ScenarioKind::DragCycle => 600.0,
            ScenarioKind::TeachReplay => {
                TEACH_START
                    + TEACH_SEGMENTS as f64 * TEACH_SEGMENT
                    + RETURN_TIME
                    + TEACH_SEGMENTS as f64 * TEACH_SEGMENT
                    + 0.5
            }
            ScenarioKind::Excitation => FourierTrajectory::paper_arm().duration(),
        }
    }

    /// The pose the run starts from on `robot` \[rad or m\]: the paper
    /// arm's pose of the scenario fitted to the arm's ranges
    /// ([`crate::fit::fitted_pose`]; docs/scenarios.md).
    pub fn initial_q(&self, robot: &Robot) -> Vec<f64> {
        fit::fitted_pose(robot, self.nominal_pose())
    }

    /// The paper arm's start pose of the scenario (joints 1-6) \[rad\].
    pub fn nominal_pose(&self) -> &'static [f64; 6] {
        match self {
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease | ScenarioKind::DragCycle => {
                &fit::DRAG_POSE
            }
            ScenarioKind::Hold => &fit::HOLD_POSE,
            ScenarioKind::CartesianDrag | ScenarioKind::Collision => &fit::CARTESIAN_POSE,
            ScenarioKind::FrictionSweep
            | ScenarioKind::FrictionSweepLoad
            | ScenarioKind::TeachReplay
            | ScenarioKind::Excitation => &fit::TRACKING_POSE,
        }
    }

    /// Whether it tracks the friction sweep's reference.
    pub fn is_sweep(&self) -> bool {
        matches!(
            self,
            ScenarioKind::FrictionSweep | ScenarioKind::FrictionSweepLoad
        )
    }
}

fn unknown_scenario(s: &str) -> UnknownName {
    UnknownName::new(
        "scenario",
        s,
        <ScenarioKind as strum::VariantNames>::VARIANTS,
    )
}

/// `drag-cycle`'s period \[s\].
pub const DRAG_CYCLE_PERIOD: f64 = 4.0;
const TEACH_START: f64 = 0.5;
const TEACH_SEGMENT: f64 = 1.5;
const TEACH_SEGMENTS: usize = 3;
const RETURN_TIME: f64 = 1.5;

/// Minimum-jerk blend s(x) for x in \[0, 1\], with ds/dx and d2s/dx2.
pub fn min_jerk(x: f64) -> (f64, f64, f64) {
    let x = x.clamp(0.0, 1.0);
    let x2 = x * x;
    let x3 = x2 * x;
    (
        x3 * (10.0 - 15.0 * x + 6.0 * x2),
        30.0 * x2 * (1.0 - x) * (1.0 - x),
        60.0 * x * (1.0 - 3.0 * x + 2.0 * x2),
    )
}

/// A min-jerk move from `a` to `b` over \[t0, t1\]: value, rate, acceleration.
pub fn move_between(a: f64, b: f64, t0: f64, t1: f64, t: f64) -> (f64, f64, f64) {
    let d = t1 - t0;
    let (s, sd, sdd) = min_jerk((t - t0) / d);
    let inside = t > t0 && t < t1;
    (
        a + (b - a) * s,
        if inside { (b - a) * sd / d } else { 0.0 },
        if inside { (b - a) * sdd / (d * d) } else { 0.0 },
    )
}

/// The hand: where it pulls and how stiffly.
#[derive(Clone, Debug, PartialEq)]
pub enum Hand {
    /// No hand.
    None,
    /// A spring-damper toward a joint-space target on some joints.
    Joint {
        /// Which joints the hand acts on.
        joints: Vec<usize>,
        /// Stiffness \[N*m/rad\].
        stiffness: f64,
        /// Damping relative to the target's velocity \[N*m*s/rad\].
        damping: f64,
        /// Time the hand lets go (`None`: never) \[s\].
        release: Option<f64>,
    },
    /// A spring-damper at the flange toward a moving point (position only).
    Cartesian {
        /// Stiffness \[N/m\].
        stiffness: f64,
        /// Damping relative to the target's velocity \[N*s/m\].
        damping: f64,
    },
}

/// A scenario instance for a robot: initial pose, hand, targets, all
/// fitted to the arm ([`Scenario::for_robot`]).
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Which one.
    pub kind: ScenarioKind,
    /// Number of joints.
    pub n: usize,
    /// Initial pose \[rad or m\].
    pub q0: Vec<f64>,
    /// The hand.
    pub hand: Hand,
    /// Flange start position (Cartesian), set by the runner from FK.
    pub x0: Vector3<f64>,
    /// Flange displacement of the Cartesian drag \[m\] (zero for the others).
    pub dx: Vector3<f64>,
    /// The joint `drag-j2` and `drag-release` drag: the second moving joint
    /// (the first on a one-joint arm).
    pub drag_joint: usize,
    /// Signed move of the dragged joint \[rad or m\] ([`fit::drag_move`]).
    pub drag_move: f64,
    /// Teach-replay's waypoints for joints 1-3 (first: the start pose).
    pub waypoints: [[f64; 3]; TEACH_SEGMENTS + 1],
    /// Per joint, the factor on the sweep's speed levels (1 unless the joint's
    /// velocity limit or range is too small for the paper's speeds).
    pub sweep_scale: Vec<f64>,
    /// `friction-sweep-load`'s second pose (empty for the others) \[rad or m\].
    pub load_pose: Vec<f64>,
    /// The sweep's speed factors at `load_pose`.
    pub load_sweep_scale: Vec<f64>,
    /// The obstacle of [`ScenarioKind::Collision`] (in the plant: the
    /// controller knows nothing of it).
    pub wall: Option<Wall>,
}

/// A stiff wall across the Cartesian drag's line, in the true world: a
/// one-sided spring-damper on the flange's origin, `F = -max(0, k d + c
/// d_dot) u` with `d` how far the flange is past the plane along the
/// line's direction `u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// Where along the line the plane is (0 start, 1 end).
    pub at: f64,
    /// Stiffness \[N/m\]: 20 times the hand's.
    pub stiffness: f64,
    /// Damping \[N*s/m\]: twice the hand's.
    pub damping: f64,
}

/// Where [`ScenarioKind::Collision`]'s wall stands along the line.
pub const WALL_AT: f64 = 0.25;

impl Wall {
    /// The force on the flange at `x` moving at `xd` \[N, base frame\], for
    /// the line from `x0` by `dx`; zero out of contact.
    pub fn force(
        &self,
        x0: &Vector3<f64>,
        dx: &Vector3<f64>,
        x: &Vector3<f64>,
        xd: &Vector3<f64>,
    ) -> Vector3<f64> {
        let len = dx.norm();
        if len <= 0.0 {
            return Vector3::zeros();
        }
        let u = dx / len;
        let depth = (x - (x0 + dx * self.at)).dot(&u);
        if depth <= 0.0 {
            return Vector3::zeros();
        }
        let push = (self.stiffness * depth + self.damping * xd.dot(&u)).max(0.0);
        -u * push
    }
}

/// The paper arm's figures the hand and the line are scaled from.
struct PaperReference {
    drag_inertia: f64,
    teach_inertia: f64,
    cartesian_mass: f64,
    reach: f64,
}

impl PaperReference {
    fn get() -> Result<Self, ModelError> {
        let p = Robot::paper_arm();
        let qd = ScenarioKind::DragJ2.initial_q(&p);
        let qt = ScenarioKind::TeachReplay.initial_q(&p);
        let qc = ScenarioKind::CartesianDrag.initial_q(&p);
        Ok(Self {
            drag_inertia: fit::apparent_inertia(&p, &qd, 1)?,
            teach_inertia: teach_inertia(&p, &qt)?,
            cartesian_mass: fit::apparent_mass(&p, &qc, &Vector3::y())?,
            reach: fit::reach(&p, &qc)?,
        })
    }
}

/// Largest apparent inertia of the joints teach-replay's hand drags.
fn teach_inertia(robot: &Robot, q0: &[f64]) -> Result<f64, ModelError> {
    let mut m = 0.0f64;
    for j in 0..robot.dof().min(3) {
        m = m.max(fit::apparent_inertia(robot, q0, j)?);
    }
    Ok(m)
}

/// A joint hand: the paper's stiffness and damping times `ratio` (the arm's
/// inertia over the paper arm's), two significant digits.
fn joint_hand(joints: Vec<usize>, ratio: f64, release: Option<f64>) -> Hand {
    Hand::Joint {
        joints,
        stiffness: fit::round2(fit::JOINT_HAND.0 * ratio),
        damping: fit::round2(fit::JOINT_HAND.1 * ratio),
        release,
    }
}

/// Why a scenario does not fit an arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The dynamics refused the model at the start pose.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The dragged joints have no inertia to scale the hand by.
    #[error(
        "{scenario}: joint {joint} has no inertia at the start pose (apparent inertia {value:e})"
    )]
    NoInertia {
        /// Scenario name.
        scenario: &'static str,
        /// Joint name.
        joint: String,
        /// Its apparent inertia.
        value: f64,
    },
    /// The flange can follow no base axis from the start pose.
    #[error("cartesian-drag: from the start pose the flange ({joint}) cannot follow a {length} m line along any base axis inside the joint limits")]
    NoCartesianLine {
        /// The flange's joint.
        joint: String,
        /// The line's length \[m\].
        length: f64,
    },
}

/// Phases of teach-replay.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TeachPhase {
    /// Before the hand starts.
    Settle,
    /// Dragging and recording.
    Teach,
    /// Moving back to the recorded start.
    Return,
    /// Replaying the recording.
    Replay,
    /// After the replay.
    Done,
}

impl Scenario {
    /// The scenario fitted to `robot`: its start pose, the dragged joint
    /// and how far, teach-replay's waypoints, the sweep's speeds, the
    /// Cartesian line and the hand, from the arm's limits, reach and
    /// inertia; the paper arm gets the paper's numbers exactly (the rule:
    /// docs/scenarios.md and the `fit` functions it names).
    pub fn for_robot(kind: ScenarioKind, robot: &Robot) -> Result<Self, ScenarioError> {
        let n = robot.dof();
        let q0 = kind.initial_q(robot);
        let drag_joint = 1.min(n - 1);
        let limits = robot.limits();
        let name = |j: usize| robot.joint_names()[j].clone();
        let ratio = |value: f64, reference: f64, joint: usize| {
            if value.is_finite() && value > 0.0 {
                Ok(value / reference)
            } else {
                Err(ScenarioError::NoInertia {
                    scenario: kind.name(),
                    joint: name(joint),
                    value,
                })
            }
        };
        let mut dx = Vector3::zeros();
        let hand = match kind {
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease | ScenarioKind::DragCycle => {
                let i = fit::apparent_inertia(robot, &q0, drag_joint)?;
                let r = ratio(i, PaperReference::get()?.drag_inertia, drag_joint)?;
                let release = (kind == ScenarioKind::DragRelease).then_some(2.5);
                joint_hand(vec![drag_joint], r, release)
            }
            ScenarioKind::TeachReplay => {
                let reference = PaperReference::get()?.teach_inertia;
                let r = ratio(teach_inertia(robot, &q0)?, reference, 0)?;
                joint_hand((0..n.min(3)).collect(), r, Some(Self::teach_end()))
            }
            ScenarioKind::CartesianDrag | ScenarioKind::Collision => {
                let p = PaperReference::get()?;
                let Some(line) = fit::cartesian_line(robot, &q0, p.reach)? else {
                    let len = fit::CARTESIAN_LENGTH * fit::reach(robot, &q0)? / p.reach;
                    return Err(ScenarioError::NoCartesianLine {
                        joint: name(n - 1),
                        length: fit::round2(len),
                    });
                };
                let m = fit::apparent_mass(robot, &q0, &line.normalize())?;
                let r = ratio(m, p.cartesian_mass, n - 1)?;
                dx = line;
                Hand::Cartesian {
                    stiffness: fit::round2(fit::CARTESIAN_HAND.0 * r),
                    damping: fit::round2(fit::CARTESIAN_HAND.1 * r),
                }
            }
            ScenarioKind::Hold
            | ScenarioKind::FrictionSweep
            | ScenarioKind::FrictionSweepLoad
            | ScenarioKind::Excitation => Hand::None,
        };
        let drag_move = fit::drag_move(robot, drag_joint, q0[drag_joint]);
        let mut waypoints = Self::paper_waypoints(&q0);
        for w in waypoints.iter_mut() {
            for (j, x) in w.iter_mut().enumerate().take(n) {
                *x = fit::clamp_in(&limits[j], *x);
            }
        }
        let wall = match (&hand, kind) {
            (Hand::Cartesian { stiffness, damping }, ScenarioKind::Collision) => Some(Wall {
                at: WALL_AT,
                stiffness: 20.0 * stiffness,
                damping: 2.0 * damping,
            }),
            _ => None,
        };
        let scales = |q0: &[f64]| -> Vec<f64> {
            limits
                .iter()
                .zip(q0)
                .map(|(l, &q)| sweep_scale(l, q))
                .collect()
        };
        let sweep_scale = scales(&q0);
        let load_pose = if kind == ScenarioKind::FrictionSweepLoad {
            fit::fitted_pose(robot, &fit::LOAD_POSE)
        } else {
            Vec::new()
        };
        let load_sweep_scale = scales(&load_pose);
        Ok(Self {
            kind,
            n,
            q0,
            hand,
            x0: Vector3::zeros(),
            dx,
            drag_joint,
            drag_move,
            waypoints,
            sweep_scale,
            load_pose,
            load_sweep_scale,
            wall,
        })
    }

    /// End of the teach phase \[s\].
    pub fn teach_end() -> f64 {
        TEACH_START + TEACH_SEGMENTS as f64 * TEACH_SEGMENT
    }

    /// Start of the replay \[s\].
    pub fn replay_start() -> f64 {
        Self::teach_end() + RETURN_TIME
    }

    /// The teach-replay phase at `t`.
    pub fn teach_phase(t: f64) -> TeachPhase {
        if t < TEACH_START {
            TeachPhase::Settle
        } else if t < Self::teach_end() {
            TeachPhase::Teach
        } else if t < Self::replay_start() {
            TeachPhase::Return
        } else if t < Self::replay_start() + (Self::teach_end() - TEACH_START) {
            TeachPhase::Replay
        } else {
            TeachPhase::Done
        }
    }

    /// Whether the hand touches the arm at `t`.
    pub fn hand_active(&self, t: f64) -> bool {
        match &self.hand {
            Hand::None => false,
            Hand::Joint { release, .. } => release.is_none_or(|r| t < r),
            Hand::Cartesian { .. } => true,
        }
    }

    /// The joint-space target at `t` for the hand's joints: (q, qd).
    pub fn joint_target(&self, t: f64) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let mut q = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        q[..self.n].copy_from_slice(&self.q0);
        match self.kind {
            ScenarioKind::DragCycle => {
                // 1 - cos: starts at rest at q0, out by drag_move and back
                let j = self.drag_joint;
                let w = core::f64::consts::TAU / DRAG_CYCLE_PERIOD;
                let h = 0.5 * self.drag_move;
                q[j] = self.q0[j] + h * (1.0 - (w * t).cos());
                qd[j] = h * w * (w * t).sin();
            }
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease => {
                let j = self.drag_joint;
                let t1 = if self.kind == ScenarioKind::DragJ2 {
                    2.5
                } else {
                    2.0
                };
                let (p, v, _) = move_between(self.q0[j], self.q0[j] + self.drag_move, 0.5, t1, t);
                q[j] = p;
                qd[j] = v;
            }
            ScenarioKind::TeachReplay => {
                let w = &self.waypoints;
                let k = (((t - TEACH_START) / TEACH_SEGMENT).floor().max(0.0) as usize)
                    .min(TEACH_SEGMENTS - 1);
                let t0 = TEACH_START + k as f64 * TEACH_SEGMENT;
                for j in 0..self.n.min(3) {
                    let (p, v, _) = move_between(w[k][j], w[k + 1][j], t0, t0 + TEACH_SEGMENT, t);
                    q[j] = p;
                    qd[j] = v;
                }
            }
            _ => {}
        }
        (q, qd)
    }

    /// The paper's waypoints of the teach phase (joints 1-3), starting at
    /// q0 (before they are fitted into the joints' ranges).
    fn paper_waypoints(q0: &[f64]) -> [[f64; 3]; TEACH_SEGMENTS + 1] {
        let b = [
            q0[0],
            q0.get(1).copied().unwrap_or(0.0),
            q0.get(2).copied().unwrap_or(0.0),
        ];
        [
            b,
            [b[0] + 0.4, b[1] + 0.3, b[2] - 0.3],
            [b[0] - 0.2, b[1] + 0.5, b[2] - 0.6],
            [b[0] + 0.1, b[1] + 0.1, b[2] + 0.2],
        ]
    }

    /// The flange target at `t`: (x, xd).
    pub fn cartesian_target(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (s, sd, _) = move_between(0.0, 1.0, 0.5, 2.5, t);
        (self.x0 + self.dx * s, self.dx * sd)
    }

    /// The tracking reference of the friction sweep at `t` (stateless: the
    /// position is the closed-form integral of the velocity profile); for
    /// `friction-sweep-load`, the sweep at `q0`, the move to `load_pose`
    /// over `LOAD_MOVE`, the sweep at `load_pose`.
    pub fn sweep_reference(
        &self,
        t: f64,
    ) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let pass = self.n as f64 * SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT;
        if self.load_pose.is_empty() || t < pass {
            return sweep_pass(&self.q0, &self.sweep_scale, t);
        }
        if t < pass + LOAD_MOVE {
            let mut q = [0.0; MAX_JOINTS];
            let mut qd = [0.0; MAX_JOINTS];
            let mut qdd = [0.0; MAX_JOINTS];
            for j in 0..self.n {
                let (a, b) = (self.q0[j], self.load_pose[j]);
                (q[j], qd[j], qdd[j]) = move_between(a, b, pass, pass + LOAD_MOVE, t);
            }
            return (q, qd, qdd);
        }
        sweep_pass(
            &self.load_pose,
            &self.load_sweep_scale,
            t - pass - LOAD_MOVE,
        )
    }
}

/// An excitation trajectory for identification: per joint a finite Fourier
/// series about the start pose, faded in and out so that it starts and ends
/// at rest,
///
/// ```text
/// F_j(t) = sum_l [ a_jl / (w l) sin(w l t) - b_jl / (w l) cos(w l t) ],  w = 2 pi base_hz
/// q_j(t) = q0_j + e(t) F_j(t)
/// ```
///
/// `a`, `b` are velocity amplitudes \[rad/s\] (`F_j' = sum a cos + b sin`);
/// `e(t)` rises from 0 to 1 over `fade` seconds by a min-jerk blend, stays 1
/// for `periods` periods of the base frequency and falls back to 0 over
/// `fade`, so `q`, `qd`, `qdd` are continuous and zero-velocity at both ends.
/// The coefficients of [`FourierTrajectory::paper_arm`] come from
/// `zfd::optimise_excitation` (a search that minimises the condition number
/// of the identification regressor along the trajectory).
#[derive(Clone, Debug, PartialEq)]
pub struct FourierTrajectory {
    /// Base frequency \[Hz\].
    pub base_hz: f64,
    /// Full periods at full amplitude.
    pub periods: u32,
    /// Fade-in and fade-out time \[s\].
    pub fade: f64,
    /// Cosine velocity amplitudes `a\[joint\]\[harmonic\]` \[rad/s\].
    pub a: Vec<Vec<f64>>,
    /// Sine velocity amplitudes `b\[joint\]\[harmonic\]` \[rad/s\].
    pub b: Vec<Vec<f64>>,
}

/// Velocity amplitudes of the built-in excitation (6 joints x 4 harmonics),
/// `zfd calibrate excitation --seed 1` on the paper arm (condition number 28.0).
const EXCITATION_A: [[f64; 4]; 6] = [
    [-0.308377, -0.030628, -0.109493, -0.122808],
    [0.526210, 0.029230, 0.141991, 0.077012],
    [-0.110940, -0.692263, 0.064977, -0.496675],
    [-0.179998, 0.153250, -0.359771, 0.367819],
    [0.637444, 0.321020, 0.401670, 0.046044],
    [0.389522, -0.125123, -0.241824, 0.018463],
];
const EXCITATION_B: [[f64; 4]; 6] = [
    [-0.078428, -0.081463, -0.383476, 0.615095],
    [-1.010003, -0.016127, -0.043239, 0.274360],
    [-0.250793, 0.299808, -0.074632, 0.134244],
    [-0.333542, -0.256942, 0.381027, -0.509694],
    [0.277925, -0.672592, -0.433733, 0.329066],
    [0.881913, -0.166979, 0.310841, -0.120044],
];

impl FourierTrajectory {
    /// The built-in excitation, optimised for the paper arm (base 0.2 Hz,
    /// 4 harmonics, 2 periods, 0.5 s fades: 11 s).
    pub fn paper_arm() -> Self {
        Self {
            base_hz: 0.2,
            periods: 2,
            fade: 0.5,
            a: EXCITATION_A.iter().map(|r| r.to_vec()).collect(),
            b: EXCITATION_B.iter().map(|r| r.to_vec()).collect(),
        }
    }

    /// Number of joints it drives (rows of `a`).
    pub fn joints(&self) -> usize {
        self.a.len()
    }

    /// Total duration: both fades and the periods \[s\].
    pub fn duration(&self) -> f64 {
        2.0 * self.fade + self.periods as f64 / self.base_hz
    }

    /// Whether the settings are usable: positive finite frequency, fade and
    /// periods, `a` and `b` of the same shape with finite entries.
    pub fn is_valid(&self) -> bool {
        self.base_hz.is_finite()
            && self.base_hz > 0.0
            && self.fade.is_finite()
            && self.fade > 0.0
            && self.periods > 0
            && self.a.len() == self.b.len()
            && self
                .a
                .iter()
                .zip(&self.b)
                .all(|(a, b)| a.len() == b.len() && a.iter().chain(b).all(|v| v.is_finite()))
    }

    /// The envelope e(t) and its first two derivatives.
    fn envelope(&self, t: f64) -> (f64, f64, f64) {
        let end = self.duration();
        if t <= 0.0 || t >= end {
            (0.0, 0.0, 0.0)
        } else if t < self.fade {
            let (s, sd, sdd) = min_jerk(t / self.fade);
            (s, sd / self.fade, sdd / (self.fade * self.fade))
        } else if t > end - self.fade {
            let (s, sd, sdd) = min_jerk((end - t) / self.fade);
            (s, -sd / self.fade, sdd / (self.fade * self.fade))
        } else {
            (1.0, 0.0, 0.0)
        }
    }

    /// Position offset from the start pose, velocity and acceleration of
    /// joint `j` at `t` (zero for joints past the trajectory's rows).
    pub fn eval_joint(&self, j: usize, t: f64) -> (f64, f64, f64) {
        if j >= self.a.len() {
            return (0.0, 0.0, 0.0);
        }
        let w = core::f64::consts::TAU * self.base_hz;
        let (mut f, mut fd, mut fdd) = (0.0, 0.0, 0.0);
        for (l, (&a, &b)) in self.a[j].iter().zip(&self.b[j]).enumerate() {
            let wl = w * (l + 1) as f64;
            let (s, c) = (wl * t).sin_cos();
            f += (a * s - b * c) / wl;
            fd += a * c + b * s;
            fdd += wl * (b * c - a * s);
        }
        let (e, ed, edd) = self.envelope(t);
        (e * f, ed * f + e * fd, edd * f + 2.0 * ed * fd + e * fdd)
    }

    /// The trajectory fitted to `robot` starting at `q0`: each joint's
    /// coefficients scaled down (never up) so that its excursion stays
    /// inside the range with [`fit::pose_margin`] on both sides and its
    /// speed within 1.25 times the velocity limit (peaks found on 2000
    /// samples over the run, plus 2 % for what falls between them). Rows
    /// past the arm's joints are dropped. The speed bound is loose because
    /// the built-in trajectory itself reaches 3.81 rad/s on the paper arm's
    /// joint 2, 1.21 times its 3.14 rad/s limit (tracking applies no
    /// velocity damping), and the paper arm's run must stay as it is.
    pub fn fitted(&self, robot: &Robot, q0: &[f64]) -> Self {
        let mut out = self.clone();
        out.a.truncate(robot.dof());
        out.b.truncate(robot.dof());
        let samples = 2000;
        for j in 0..out.a.len() {
            let (mut p, mut v) = (0.0f64, 0.0f64);
            for k in 0..=samples {
                let (dp, dv, _) = self.eval_joint(j, self.duration() * k as f64 / samples as f64);
                p = p.max(dp.abs());
                v = v.max(dv.abs());
            }
            let l = robot.limits()[j];
            let m = fit::pose_margin(&l);
            let room = ((l.upper - m) - q0[j]).min(q0[j] - (l.lower + m));
            let s = (room / (1.02 * p))
                .min(1.25 * l.velocity / (1.02 * v))
                .clamp(0.0, 1.0);
            if s < 1.0 {
                for c in out.a[j].iter_mut().chain(out.b[j].iter_mut()) {
                    *c *= s;
                }
            }
        }
        out
    }

    /// The tracking reference at `t` for an `n`-joint arm starting at `q0`:
    /// (q, qd, qdd).
    pub fn reference(
        &self,
        q0: &[f64],
        t: f64,
    ) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let mut q = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        let mut qdd = [0.0; MAX_JOINTS];
        for (j, &q0j) in q0.iter().enumerate().take(MAX_JOINTS) {
            let (p, v, a) = self.eval_joint(j, t);
            q[j] = q0j + p;
            qd[j] = v;
            qdd[j] = a;
        }
        (q, qd, qdd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each scenario's hand is where `hand_place` says.
    #[test]
    fn hand_place_matches_the_scenarios_hand() {
        for kind in ScenarioKind::ALL {
            let s = Scenario::for_robot(kind, &Robot::paper_arm()).unwrap();
            let place = match s.hand {
                Hand::None => HandPlace::None,
                Hand::Joint { .. } => HandPlace::Joints,
                Hand::Cartesian { .. } => HandPlace::Flange,
            };
            assert_eq!(kind.hand_place(), place, "{}", kind.name());
        }
    }

    /// The sweep's position is the integral of its velocity, and each level
    /// returns to the start.
    #[test]
    fn sweep_reference_is_consistent() {
        let s = Scenario::for_robot(ScenarioKind::FrictionSweep, &Robot::paper_arm()).unwrap();
        let dt = 1e-5;
        let mut q = s.q0[0];
        let per_joint = SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT;
        let mut t = 0.0;
        let mut max_err = 0.0f64;
        while t < per_joint - dt {
            let (_, v0, _) = s.sweep_reference(t);
            let (_, v1, _) = s.sweep_reference(t + dt);
            q += 0.5 * dt * (v0[0] + v1[0]);
            t += dt;
            let (qr, _, _) = s.sweep_reference(t);
            max_err = max_err.max((qr[0] - q).abs());
        }
        assert!(max_err < 1e-4, "{max_err}");
        let (qe, _, _) = s.sweep_reference(per_joint - 1e-9);
        assert!((qe[0] - s.q0[0]).abs() < 1e-6);
    }

    /// The excitation's velocity and acceleration are the derivatives of
    /// its position (central differences, step 1e-5 s: error ~1e-9), and it
    /// starts and ends at rest.
    #[test]
    fn excitation_is_consistent() {
        let f = FourierTrajectory {
            base_hz: 0.3,
            periods: 1,
            fade: 0.4,
            a: vec![vec![0.3, -0.2], vec![0.1, 0.4]],
            b: vec![vec![-0.1, 0.25], vec![0.2, 0.0]],
        };
        assert!(f.is_valid());
        let h = 1e-5;
        let mut t = 0.01;
        while t < f.duration() {
            for j in 0..2 {
                let (p0, v0, _) = f.eval_joint(j, t - h);
                let (_, v, a) = f.eval_joint(j, t);
                let (p1, v1, _) = f.eval_joint(j, t + h);
                assert!(((p1 - p0) / (2.0 * h) - v).abs() < 1e-6, "{t}");
                assert!(((v1 - v0) / (2.0 * h) - a).abs() < 1e-5, "{t}");
            }
            t += 0.0137;
        }
        for j in 0..2 {
            assert_eq!(f.eval_joint(j, 0.0), (0.0, 0.0, 0.0));
            assert_eq!(f.eval_joint(j, f.duration()), (0.0, 0.0, 0.0));
        }
        assert_eq!(
            "excitation".parse::<ScenarioKind>().unwrap(),
            ScenarioKind::Excitation
        );
    }

    /// On the paper arm the fitted scenarios are the paper's: poses, the
    /// 30 deg drag of joint 2, the hands, the 0.2 m line along +y, the
    /// sweep's speeds and the built-in excitation, all bit for bit.
    #[test]
    fn paper_arm_gets_the_paper_numbers() {
        let p = Robot::paper_arm();
        let nominal = |k: ScenarioKind| k.nominal_pose().to_vec();
        for k in ScenarioKind::ALL {
            let s = Scenario::for_robot(k, &p).unwrap();
            assert_eq!(s.q0, nominal(k), "{}", k.name());
            assert_eq!(s.drag_joint, 1);
            assert_eq!(s.drag_move, 30f64.to_radians());
            assert!(s.sweep_scale.iter().all(|&x| x == 1.0));
            assert_eq!(s.waypoints, Scenario::paper_waypoints(&s.q0));
            match (k, &s.hand) {
                (
                    _,
                    Hand::Joint {
                        stiffness, damping, ..
                    },
                ) => {
                    assert_eq!((*stiffness, *damping), (300.0, 20.0), "{}", k.name())
                }
                (_, Hand::Cartesian { stiffness, damping }) => {
                    assert_eq!((*stiffness, *damping), (3000.0, 100.0));
                    assert_eq!(s.dx, Vector3::new(0.0, 0.2, 0.0));
                }
                (_, Hand::None) => {}
            }
        }
        let q0 = ScenarioKind::Excitation.initial_q(&p);
        assert_eq!(
            FourierTrajectory::paper_arm().fitted(&p, &q0),
            FourierTrajectory::paper_arm()
        );
    }

    #[test]
    fn names_round_trip() {
        for k in ScenarioKind::ALL {
            assert_eq!(k.name().parse::<ScenarioKind>().unwrap(), k);
        }
        assert!("nope".parse::<ScenarioKind>().is_err());
    }
}
