//! The scenario's side of a tick: what the operator's hand does to the true
//! arm ([`Operator`]) and what the controller is asked to do ([`Task`]:
//! compensate for the hand's drag, or track a reference — the friction
//! sweep, the excitation trajectory, teach-replay's return and replay).

use nalgebra::{DMatrix, Vector3};
use zfd_core::{fk, jacobian, Robot, Workspace};

use super::teach::{ReplayError, TeachReplay};
use super::{SimConfig, SimError};
use crate::scenario::{FourierTrajectory, Hand, Scenario, ScenarioKind};
use zfd_control::HardwareError;
use zfd_control::{JointArray, MAX_JOINTS};
use zfd_control::{Reference, Telemetry};

/// What the hand did in one tick.
#[derive(Clone, Copy, Debug)]
pub(super) struct HandAction {
    /// Joint torque the hand applies at the handle \[N*m or N\]: what the
    /// arm feels, and what the efforts measure.
    pub(super) tau: JointArray,
    /// Joint torque that drives the hand and the arm it holds, the hand's
    /// spring-damper \[N*m or N\]: `tau` plus what accelerates the
    /// operator's own arm (equal to `tau` for a massless hand).
    pub(super) drive: JointArray,
    /// Force at the flange (Cartesian hand) \[N\].
    pub(super) force: [f64; 3],
    /// The hand's effort and its target error, while it touches the arm.
    pub(super) effort: Option<(f64, f64)>,
    /// Joint torque of the world's obstacle (the collision scenario's
    /// wall) \[N*m or N\].
    pub(super) tau_env: JointArray,
    /// Whether the flange is in contact with the obstacle.
    pub(super) contact: bool,
    /// Whether the hand is on the arm (and holds the guiding button).
    pub(super) touching: bool,
    /// Whether the operator's arm's inertia rides on the joints the hand
    /// drives ([`super::SimConfig::hand_inertia`]): while it touches, from
    /// [`HAND_TAKES_HOLD`] on.
    pub(super) held: bool,
    /// The speed of the motion the hand drives, while it touches: the
    /// fastest of its joints \[rad/s or m/s\], or the flange's \[m/s\].
    pub(super) speed: f64,
}

/// The operator's hand: a spring-damper toward the scenario's moving
/// target, in joint space or at the flange.
#[derive(Debug)]
pub(super) struct Operator<'a> {
    robot: &'a Robot,
    ws: Workspace,
    flange: usize,
    /// The flange's Jacobian at the last state asked for.
    jac: DMatrix<f64>,
    /// When the flange first touched the scenario's wall.
    contact_at: Option<f64>,
    /// The inertia of the operator's arm about each joint the hand drives
    /// \[kg*m^2\] ([`super::SimConfig::hand_inertia`]).
    hand_inertia: f64,
    /// The period \[s\] and the true velocities at the last tick, for the
    /// acceleration of the operator's arm (kept only when it has inertia).
    dt: f64,
    qd_last: Option<JointArray>,
}

/// When the operator's arm's inertia starts to ride on the joints \[s\]:
/// 5 ms in, once the drives hold the arm. Before, the virtual drives'
/// currents rise from zero and the arm sags for about 2 ms (11 rad/s^2 at
/// the first tick on the paper arm's joint 2, under 0.2 rad/s^2 from 2 ms
/// on), a start no real arm has: its brakes hold until its drives do.
pub(super) const HAND_TAKES_HOLD: f64 = 0.005;

/// How long the operator's hand keeps pulling after the flange hits the
/// collision scenario's wall before it lets go \[s\] (a human's reaction).
pub(super) const LET_GO_AFTER_CONTACT: f64 = 0.3;

impl<'a> Operator<'a> {
    /// The hand on `robot`; a Cartesian hand takes the flange's start
    /// position into `scen.x0`.
    pub(super) fn new(
        robot: &'a Robot,
        scen: &mut Scenario,
        hand_inertia: f64,
        dt: f64,
    ) -> Result<Self, SimError> {
        let mut op = Self {
            robot,
            ws: Workspace::new(robot),
            flange: robot.dof() - 1,
            jac: DMatrix::zeros(6, robot.dof()),
            contact_at: None,
            hand_inertia,
            dt,
            qd_last: None,
        };
        if matches!(scen.hand, Hand::Cartesian { .. }) {
            scen.x0 = op.flange_position(&scen.q0)?;
        }
        Ok(op)
    }

    /// The flange position at `q` \[m\].
    pub(super) fn flange_position(&mut self, q: &[f64]) -> Result<Vector3<f64>, SimError> {
        Ok(fk(self.robot, &mut self.ws, q).map_err(HardwareError::from)?[self.flange].translation)
    }

    /// What the hand does at `t` on the true arm at (`q`, `qd`); nothing
    /// unless `active`.
    #[inline]
    pub(super) fn act(
        &mut self,
        scen: &Scenario,
        t: f64,
        q: &JointArray,
        qd: &JointArray,
        active: bool,
    ) -> Result<HandAction, SimError> {
        // after hitting the wall the operator lets go
        let active = active && self.contact_at.is_none_or(|c| t < c + LET_GO_AFTER_CONTACT);
        // the joints' mean acceleration over the last tick: the operator's
        // arm's, while the hand holds them (the torque it takes is known a
        // tick late, 0.1 ms: for the efforts only, the plant's is exact)
        let mut acc = [0.0; MAX_JOINTS];
        if self.hand_inertia > 0.0 {
            if let Some(last) = &self.qd_last {
                for (a, (v, v0)) in acc.iter_mut().zip(qd.iter().zip(last)) {
                    *a = (v - v0) / self.dt;
                }
            }
            self.qd_last = Some(*qd);
        }
        let mut out = HandAction {
            tau: [0.0; MAX_JOINTS],
            drive: [0.0; MAX_JOINTS],
            force: [0.0; 3],
            effort: None,
            tau_env: [0.0; MAX_JOINTS],
            contact: false,
            touching: active,
            held: active && self.hand_inertia > 0.0 && t >= HAND_TAKES_HOLD,
            speed: 0.0,
        };
        let inertia = if out.held { self.hand_inertia } else { 0.0 };
        let tau_op = &mut out.tau;
        match &scen.hand {
            Hand::Joint {
                joints,
                stiffness,
                damping,
                ..
            } if active => {
                let (qt, qdt) = scen.joint_target(t);
                let mut e2 = 0.0;
                let mut f2 = 0.0;
                for &j in joints {
                    let e = qt[j] - q[j];
                    let drive = stiffness * e + damping * (qdt[j] - qd[j]);
                    out.drive[j] = drive;
                    tau_op[j] = drive - inertia * acc[j];
                    e2 += e * e;
                    f2 += tau_op[j] * tau_op[j];
                    out.speed = out.speed.max(qd[j].abs());
                }
                out.effort = Some((f2.sqrt(), e2.sqrt()));
            }
            Hand::Cartesian { stiffness, damping } if active => {
                let (x, xd) = self.flange_state(q, qd)?;
                let (xt, xdt) = scen.cartesian_target(t);
                let f = (xt - x) * *stiffness + (xdt - xd) * *damping;
                self.to_joints(&f, tau_op);
                out.force = [f.x, f.y, f.z];
                out.effort = Some((f.norm(), (xt - x).norm()));
                out.speed = xd.norm();
                out.drive = out.tau;
            }
            _ => {}
        }
        if let Some(wall) = &scen.wall {
            let (x, xd) = self.flange_state(q, qd)?;
            let f = wall.force(&scen.x0, &scen.dx, &x, &xd);
            out.contact = f != Vector3::zeros();
            if out.contact && self.contact_at.is_none() {
                self.contact_at = Some(t);
            }
            self.to_joints(&f, &mut out.tau_env);
        }
        Ok(out)
    }

    /// The flange's position and velocity at (`q`, `qd`), and its Jacobian
    /// into the workspace (for [`Operator::to_joints`]).
    fn flange_state(
        &mut self,
        q: &JointArray,
        qd: &JointArray,
    ) -> Result<(Vector3<f64>, Vector3<f64>), SimError> {
        let n = self.robot.dof();
        let x = self.flange_position(&q[..n])?;
        let jac = jacobian(self.robot, &mut self.ws, &q[..n], self.flange)
            .map_err(HardwareError::from)?;
        self.jac.copy_from(jac);
        let mut xd = Vector3::zeros();
        for j in 0..n {
            for a in 0..3 {
                xd[a] += self.jac[(a, j)] * qd[j];
            }
        }
        Ok((x, xd))
    }

    /// `J^T f`, the joint torque of a force `f` at the flange (the Jacobian
    /// of the last [`Operator::flange_state`]), into `tau`.
    fn to_joints(&self, f: &Vector3<f64>, tau: &mut JointArray) {
        for (j, t) in tau.iter_mut().enumerate().take(self.robot.dof()) {
            *t = (0..3).map(|a| self.jac[(a, j)] * f[a]).sum();
        }
    }
}

/// What the controller is asked to do in a scenario.
#[derive(Debug)]
pub(super) enum Task {
    /// Compensate while the hand drags (or holds still with no hand).
    Drag,
    /// Track the friction sweep's reference.
    Sweep,
    /// Track the excitation trajectory.
    Excitation(FourierTrajectory),
    /// Compensate while the hand teaches, then track the return and replay.
    TeachReplay(TeachReplay),
}

impl Task {
    /// The task of `cfg`'s scenario; the excitation trajectory is checked
    /// (default: [`FourierTrajectory::paper_arm`] fitted to the arm).
    pub(super) fn new(cfg: &SimConfig, scen: &Scenario) -> Result<Self, SimError> {
        Ok(match cfg.scenario {
            ScenarioKind::FrictionSweep | ScenarioKind::FrictionSweepLoad => Task::Sweep,
            ScenarioKind::TeachReplay => {
                Task::TeachReplay(TeachReplay::new(cfg.robot.dof(), cfg.rate_hz))
            }
            ScenarioKind::Excitation => Task::Excitation(match &cfg.excitation {
                Some(f) if !f.is_valid() => return Err(SimError::InvalidExcitation),
                Some(f) => f.clone(),
                None => FourierTrajectory::paper_arm().fitted(&cfg.robot, &scen.q0),
            }),
            _ => Task::Drag,
        })
    }

    /// Whether the metrics count the joints the hand does not drive as
    /// holding the start pose (not while a reference moves them).
    pub(super) fn holds_start_pose(&self) -> bool {
        matches!(self, Task::Drag)
    }

    /// Whether the hand may touch the arm at `t`.
    #[inline]
    pub(super) fn hand_may_act(&self, t: f64) -> bool {
        match self {
            Task::TeachReplay(_) => TeachReplay::hand_may_act(t),
            _ => true,
        }
    }

    /// The tracking reference at `t`, into `r`; `false` when the controller
    /// compensates instead. `q_est` is the controller's last estimate.
    #[inline]
    pub(super) fn reference(
        &mut self,
        scen: &Scenario,
        t: f64,
        q_est: &JointArray,
        r: &mut Reference,
    ) -> bool {
        match self {
            Task::Drag => false,
            Task::Sweep => {
                let (q, qd, qdd) = scen.sweep_reference(t);
                *r = Reference { q, qd, qdd };
                true
            }
            Task::Excitation(f) => {
                let (q, qd, qdd) = f.reference(&scen.q0, t);
                *r = Reference { q, qd, qdd };
                true
            }
            Task::TeachReplay(tr) => tr.reference(t, q_est, r),
        }
    }

    /// After the controller's step: teach-replay records and compares.
    #[inline]
    pub(super) fn observe(&mut self, t: f64, tel: &Telemetry, q: &JointArray) {
        if let Task::TeachReplay(tr) = self {
            tr.observe(t, tel, q);
        }
    }

    /// The replay error (zero unless teach-replay).
    pub(super) fn replay_error(&self) -> ReplayError {
        match self {
            Task::TeachReplay(tr) => tr.error(),
            _ => ReplayError::default(),
        }
    }
}
