//! Operator scenarios: what the hand does (or the reference a tracking
//! controller follows) over a run.

use nalgebra::Vector3;

use crate::record::MAX_JOINTS;

/// A scenario by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioKind {
    /// The paper's experiment: joint 2 dragged from 0 to 30 degrees, the other joints free.
    DragJ2,
    /// No hand: the arm released at a pose must stay put.
    Hold,
    /// Drag joint 2, then let go: does it stop where released?
    DragRelease,
    /// Move the flange 0.2 m along a line by a hand at the flange.
    CartesianDrag,
    /// Constant-velocity moves of each joint in turn (tracking control), for identification.
    FrictionSweep,
    /// Drag through waypoints while recording, then replay with computed-torque tracking.
    TeachReplay,
}

impl ScenarioKind {
    /// Every scenario.
    pub const ALL: [ScenarioKind; 6] = [
        ScenarioKind::DragJ2,
        ScenarioKind::Hold,
        ScenarioKind::DragRelease,
        ScenarioKind::CartesianDrag,
        ScenarioKind::FrictionSweep,
        ScenarioKind::TeachReplay,
    ];

    /// CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            ScenarioKind::DragJ2 => "drag-j2",
            ScenarioKind::Hold => "hold",
            ScenarioKind::DragRelease => "drag-release",
            ScenarioKind::CartesianDrag => "cartesian-drag",
            ScenarioKind::FrictionSweep => "friction-sweep",
            ScenarioKind::TeachReplay => "teach-replay",
        }
    }

    /// One line describing it.
    pub fn description(&self) -> &'static str {
        match self {
            ScenarioKind::DragJ2 => "the paper's experiment: a hand drags joint 2 from 0 to 30 deg (0.5-2.5 s), other joints free",
            ScenarioKind::Hold => "no hand: the arm is released at a pose and must stay put",
            ScenarioKind::DragRelease => "drag joint 2 to 30 deg, hold, let go at 2.5 s: drift in the second after release",
            ScenarioKind::CartesianDrag => "a hand at the flange pulls it 0.2 m along the base y axis (Jacobian transpose)",
            ScenarioKind::FrictionSweep => "tracking control moves each joint in turn at +-0.05..0.8 rad/s (identification data)",
            ScenarioKind::TeachReplay => "drag joints 1-3 through waypoints while recording, return, replay with computed torque",
        }
    }

    /// Default duration \[s\].
    pub fn default_duration(&self) -> f64 {
        match self {
            ScenarioKind::DragJ2 => 3.5,
            ScenarioKind::Hold => 5.0,
            ScenarioKind::DragRelease => 3.5,
            ScenarioKind::CartesianDrag => 3.5,
            ScenarioKind::FrictionSweep => SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT * 6.0,
            ScenarioKind::TeachReplay => {
                TEACH_START
                    + TEACH_SEGMENTS as f64 * TEACH_SEGMENT
                    + RETURN_TIME
                    + TEACH_SEGMENTS as f64 * TEACH_SEGMENT
                    + 0.5
            }
        }
    }

    /// The pose the run starts from \[rad\] (first `n` used).
    pub fn initial_q(&self, n: usize) -> Vec<f64> {
        let base: [f64; MAX_JOINTS] = match self {
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease => [0.0; MAX_JOINTS],
            ScenarioKind::Hold => [0.3, 0.6, -0.9, 0.3, 1.2, 0.4, 0.0, 0.0],
            ScenarioKind::CartesianDrag => [0.2, 0.6, -1.2, 0.4, 1.3, 0.0, 0.0, 0.0],
            ScenarioKind::FrictionSweep | ScenarioKind::TeachReplay => {
                [0.0, 0.5, -0.8, 0.3, 1.0, 0.0, 0.0, 0.0]
            }
        };
        base[..n].to_vec()
    }
}

impl core::str::FromStr for ScenarioKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        ScenarioKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = ScenarioKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown scenario {s:?} (one of: {})", names.join(", "))
            })
    }
}

/// Speed levels of the friction sweep \[rad/s\].
pub const SWEEP_LEVELS: [f64; 5] = [0.05, 0.1, 0.2, 0.4, 0.8];
/// Time per direction per level \[s\].
pub const SWEEP_SEGMENT: f64 = 0.5;
const SWEEP_RAMP: f64 = 0.05;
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

/// A scenario instance for a robot: initial pose, hand, targets.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Which one.
    pub kind: ScenarioKind,
    /// Number of joints.
    pub n: usize,
    /// Initial pose.
    pub q0: Vec<f64>,
    /// The hand.
    pub hand: Hand,
    /// Flange start position (Cartesian), set by the runner from FK.
    pub x0: Vector3<f64>,
    /// Flange displacement of the Cartesian drag \[m\].
    pub dx: Vector3<f64>,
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
    /// The scenario for an `n`-joint arm.
    pub fn new(kind: ScenarioKind, n: usize) -> Self {
        let joint2 = 1.min(n - 1);
        let hand = match kind {
            ScenarioKind::DragJ2 => Hand::Joint {
                joints: vec![joint2],
                stiffness: 300.0,
                damping: 20.0,
                release: None,
            },
            ScenarioKind::DragRelease => Hand::Joint {
                joints: vec![joint2],
                stiffness: 300.0,
                damping: 20.0,
                release: Some(2.5),
            },
            ScenarioKind::TeachReplay => Hand::Joint {
                joints: (0..n.min(3)).collect(),
                stiffness: 300.0,
                damping: 20.0,
                release: Some(Self::teach_end()),
            },
            ScenarioKind::CartesianDrag => Hand::Cartesian {
                stiffness: 3000.0,
                damping: 100.0,
            },
            ScenarioKind::Hold | ScenarioKind::FrictionSweep => Hand::None,
        };
        Self {
            kind,
            n,
            q0: kind.initial_q(n),
            hand,
            x0: Vector3::zeros(),
            dx: Vector3::new(0.0, 0.2, 0.0),
        }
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
            ScenarioKind::DragJ2 | ScenarioKind::DragRelease => {
                let j = 1.min(self.n - 1);
                let t1 = if self.kind == ScenarioKind::DragJ2 {
                    2.5
                } else {
                    2.0
                };
                let (p, v, _) =
                    move_between(self.q0[j], self.q0[j] + 30f64.to_radians(), 0.5, t1, t);
                q[j] = p;
                qd[j] = v;
            }
            ScenarioKind::TeachReplay => {
                let w = Self::waypoints(&self.q0);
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

    /// Waypoints of the teach phase (joints 1-3), starting at q0.
    fn waypoints(q0: &[f64]) -> [[f64; 3]; TEACH_SEGMENTS + 1] {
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
    /// position is the closed-form integral of the velocity profile).
    pub fn sweep_reference(
        &self,
        t: f64,
    ) -> ([f64; MAX_JOINTS], [f64; MAX_JOINTS], [f64; MAX_JOINTS]) {
        let mut q = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        let mut qdd = [0.0; MAX_JOINTS];
        q[..self.n].copy_from_slice(&self.q0);
        let per_joint = SWEEP_LEVELS.len() as f64 * 2.0 * SWEEP_SEGMENT;
        let j = (t / per_joint).floor() as usize;
        if j >= self.n {
            return (q, qd, qdd);
        }
        let tj = t - j as f64 * per_joint;
        let seg = (tj / SWEEP_SEGMENT).floor() as usize;
        let level = SWEEP_LEVELS[(seg / 2).min(SWEEP_LEVELS.len() - 1)];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The sweep's position is the integral of its velocity, and each level
    /// returns to the start.
    #[test]
    fn sweep_reference_is_consistent() {
        let s = Scenario::new(ScenarioKind::FrictionSweep, 6);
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

    #[test]
    fn names_round_trip() {
        for k in ScenarioKind::ALL {
            assert_eq!(k.name().parse::<ScenarioKind>().unwrap(), k);
        }
        assert!("nope".parse::<ScenarioKind>().is_err());
    }
}
