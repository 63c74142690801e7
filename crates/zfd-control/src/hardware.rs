//! The boundary between the controller and the drives: what the drives
//! measure ([`Sensors`]), what the controller commands ([`DriveCommand`]),
//! the [`Hardware`] trait a drive bus or a simulator implements, and the
//! checks that a model can be driven at all.

use crate::prelude::*;
use zfd_core::{ModelError, Robot, UnknownName};
use zfd_pmsm::{Abc, CurrentController, CurrentStrategy, Dq, FocConfig, MotorParams, Pmsm};

use crate::record::{JointArray, MAX_JOINTS};

/// What the drives measure each period.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sensors {
    /// Motor encoder counts (motor side, absolute, multi-turn).
    pub encoder_counts: [i64; MAX_JOINTS],
    /// Measured phase currents \[A\].
    pub i_abc: [Abc; MAX_JOINTS],
    /// The guiding (enabling) button on the flange is held: a drive's
    /// digital input (CiA 402 0x60FD) on a real arm. Read only with
    /// [`Guiding::Button`](crate::Guiding).
    pub guide_button: bool,
}

/// What the drives take each period: the two ways a controller meets a
/// servo drive.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    strum::IntoStaticStr,
    strum::EnumString,
    strum::VariantNames,
)]
#[strum(
    serialize_all = "kebab-case",
    parse_err_ty = UnknownName,
    parse_err_fn = unknown_drive_mode
)]
pub enum DriveMode {
    /// dq voltages: the controller runs every motor's FOC current loop at
    /// its own rate, the drive only modulates (the paper's structure, and
    /// the default: the whole chain from model to voltage is the
    /// controller's, so every current-loop effect is in its telemetry).
    #[default]
    Voltage,
    /// Motor torque set-points: each drive turns its set-point into a
    /// current reference and closes its own current loop, faster than the
    /// controller's period. What a CiA 402 drive in cyclic synchronous
    /// torque mode (0x6060 = 10, target torque 0x6071) takes over EtherCAT
    /// or CANopen: most real drives.
    Torque,
}

impl DriveMode {
    /// The name the CLI and Python use (`"voltage"`, `"torque"`).
    pub fn name(self) -> &'static str {
        self.into()
    }
}

fn unknown_drive_mode(s: &str) -> UnknownName {
    UnknownName::new(
        "drive mode",
        s,
        <DriveMode as strum::VariantNames>::VARIANTS,
    )
}

/// What the controller commands each period, for the drives to hold until
/// the next (zero-order hold).
#[derive(Clone, Copy, Debug, Default)]
pub struct DriveCommand {
    /// Which of the set-points below the drives act on.
    pub mode: DriveMode,
    /// [`DriveMode::Voltage`]: the dq voltage per motor \[V\], in the rotor
    /// frame of the angle the controller sampled; zero in torque mode.
    pub u_dq: [Dq; MAX_JOINTS],
    /// The motor torque the controller asks of each motor, after safety and
    /// saturation \[N*m, motor side\]: the set-point of
    /// [`DriveMode::Torque`] (a CiA 402 backend scales it to per mille of
    /// the rated torque 0x6076 for 0x6071), for information in voltage mode.
    pub tau_motor: JointArray,
    /// Engage the holding brakes (a safe stop): joints are locked.
    pub brake: bool,
}

/// One set of drives, virtual or real: the controller talks to the arm only
/// through this trait, so a real drive bus can replace the simulator's
/// virtual hardware (`zfd::VirtualHardware`)
/// without touching the controller.
pub trait Hardware {
    /// Number of joints (drives).
    fn dof(&self) -> usize;
    /// Encoder resolution \[counts per motor revolution\].
    fn encoder_counts_per_rev(&self) -> u64;
    /// Whether the drives take commands of `mode` (checked once, before a
    /// run: a CiA 402 bus in torque mode refuses voltages).
    fn supports(&self, mode: DriveMode) -> bool;
    /// Reads the sensors of the current period.
    fn read(&mut self, out: &mut Sensors);
    /// Applies the command for one period (a real bus sends it; the virtual
    /// hardware also advances its plant by one period).
    fn write(&mut self, cmd: &DriveCommand);
}

/// Motor parameters of a joint: its motor type from the model's `motors`
/// (the rotor inertia from its drive; the viscous loss
/// [`zfd_pmsm::PRESET_VISCOUS_LOSS`] where the motor gives none).
///
/// # Errors
/// [`ModelError::NoMotor`] when the joint has no motor or names one the
/// model does not list: never a silent stand-in.
pub fn motor_params_for(robot: &Robot, joint: usize) -> Result<MotorParams, ModelError> {
    let d = &robot.drive()[joint];
    let no_motor = |detail: String| ModelError::NoMotor {
        joint: robot.joint_names()[joint].clone(),
        detail,
        drive_source: robot.drive_source()[joint].name(),
        gear_ratio: d.gear_ratio,
    };
    let s = match d.motor.as_deref() {
        None => return Err(no_motor(String::new())),
        Some(m) => robot
            .motors()
            .get(m)
            .ok_or_else(|| no_motor(format!(" (motor type {m:?} is not in the model's motors)")))?,
    };
    let base = MotorParams {
        pole_pairs: s.pole_pairs,
        rs: s.rs,
        ld: s.ld,
        lq: s.lq,
        flux_linkage: s.flux_linkage,
        rotor_inertia: d.rotor_inertia,
        viscous_loss: s.viscous_damping.unwrap_or(zfd_pmsm::PRESET_VISCOUS_LOSS),
        rated_current: s.rated_current,
        max_current: s.max_current,
        dc_bus_voltage: s.dc_bus_voltage,
    };
    Ok(if d.rotor_inertia > 0.0 {
        base.with_rotor_inertia(d.rotor_inertia)
    } else {
        base
    })
}

/// The current loop of `motor` (joint `joint`) sampled at `rate` \[Hz\]:
/// `zfd_pmsm`'s FOC with a bandwidth of
/// [`zfd_pmsm::DEFAULT_BANDWIDTH_DIVISOR`] of the rate, and its current
/// strategy (MTPA on a salient motor, `id = 0` otherwise). What the
/// controller runs in [`DriveMode::Voltage`] and a drive runs in
/// [`DriveMode::Torque`].
pub fn current_loop(
    motor: &Pmsm,
    joint: usize,
    rate: f64,
) -> Result<(CurrentController, CurrentStrategy), HardwareError> {
    let p = motor.params();
    let err = |source| HardwareError::Motor { joint, source };
    let wc = core::f64::consts::TAU * rate / zfd_pmsm::DEFAULT_BANDWIDTH_DIVISOR;
    let cfg = FocConfig::from_bandwidth(p, rate, wc).map_err(err)?;
    let foc = CurrentController::new(motor, cfg).map_err(err)?;
    let strategy = if p.is_salient() {
        CurrentStrategy::Mtpa
    } else {
        CurrentStrategy::ZeroD
    };
    Ok((foc, strategy))
}

/// Errors of building the virtual hardware or the loop.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HardwareError {
    /// The robot model was refused.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A motor's parameters were refused.
    #[error("motor of joint {joint}: {source}")]
    Motor {
        /// Joint index.
        joint: usize,
        /// What the motor crate said.
        source: zfd_pmsm::PmsmError,
    },
    /// More joints than the loop supports.
    #[error("the control loop supports at most {max} joints, the model has {found}")]
    TooManyJoints {
        /// Joints in the model.
        found: usize,
        /// The limit.
        max: usize,
    },
    /// The model has no mass at all.
    #[error("robot {model}: no link has mass (all {joints} moving bodies are massless, a kinematics-only model?): the loop cannot simulate it; add <inertial> elements (URDF) or link masses")]
    NoMass {
        /// Model name.
        model: String,
        /// Its moving joints.
        joints: usize,
    },
    /// The drives do not take commands of this mode.
    #[error("these drives do not take {mode} commands")]
    UnsupportedDriveMode {
        /// The mode's name (`"torque"`, `"voltage"`).
        mode: &'static str,
    },
    /// A setting out of range.
    #[error("{what} = {value} is invalid: {reason}")]
    InvalidSetting {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        reason: &'static str,
    },
}

/// Refuses a robot without any mass: every moving body's mass is zero (a
/// URDF without `<inertial>` elements).
pub fn check_has_mass(robot: &Robot) -> Result<(), HardwareError> {
    let m = robot.total_mass();
    if m > 0.0 && m.is_finite() {
        return Ok(());
    }
    Err(HardwareError::NoMass {
        model: robot.name().to_string(),
        joints: robot.dof(),
    })
}
