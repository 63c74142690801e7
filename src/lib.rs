//! # zfd: zero-force drag of a collaborative arm, in simulation
//!
//! The root crate joins the arm ([`zfd_core`]) and its motors
//! ([`zfd_pmsm`]) into a 10 kHz virtual-hardware control loop:
//!
//! ```text
//! encoders -> estimator (q, qd, qdd) -> compensator (joint torque)
//!   -> safety (walls, velocity limit, runaway, saturation) -> motor torque
//!   -> current reference (MTPA / id = 0) -> FOC -> dq voltages
//!   -> plant: RK4 on arm + motor currents (true friction, operator's hand)
//! ```
//!
//! The controller meets the drives at one trait, [`Hardware`];
//! [`VirtualHardware`] implements it. [`run`] runs a [`ScenarioKind`] and
//! returns its [`Summary`].
#![deny(missing_docs)]

mod calib;
mod drive_loops;
pub mod fit;
mod hardware;
pub mod interrupt;
mod log;
mod log_ring;
mod options;
pub mod plant_friction;
mod preflight;
mod rng;
mod robot_spec;
mod rt;
mod scenario;
mod sim;
mod sweep;

pub use calib::{
    compare_drag, excitation_condition, identification_json, identify, identify_log,
    identify_payload, identify_payload_from_log, optimise_excitation, read_records, record_run,
    sweep, CalibError, ExcitationOptions, ExcitationReport, FrictionModel, Identification,
    IdentifyOptions, JamCriteria, LoggedRunInfo, Parameter, ParameterSet, PayloadIdentification,
    PayloadOptions, PayloadReport, StateSource, SweepOptions, SweepPoint, SweepResult, Validation,
    LOAD_MIN_SPREAD,
};
pub use hardware::PlantTruth;
pub use hardware::{
    stiff_substeps, Mismatch, PlantOptions, SensorNoise, VirtualHardware, STIFF_STEP_LIMIT,
};
pub use interrupt::StopFlag;
pub use log::live;
pub use log::proto;
pub use log::{
    read_log, LogCompression, LogError, LogFormat, LogOptions, LogStats, LoggedRun, McapLogger,
    RunInfo, WhenFull,
};
pub use log::{recover_log, RecoverStats, RECOVERED_METADATA};
pub use options::{load_tool, OptionsError, PerJoint, SimOptions};
pub use plant_friction::{FrictionEffects, Thermal, ThermalSetting, MAX_STRIBECK_RATIO};
pub use preflight::{check_inertia_at, PIVOT_TOLERANCE};
pub use rng::Rng;
pub use robot_spec::{load_robot, load_robot_with_report, parse_lock, LoadError, RobotSpec};
pub use rt::{jitter_rows, FIFO_PRIORITY};
pub use scenario::FourierTrajectory;
pub use scenario::{
    min_jerk, move_between, Hand, HandPlace, Scenario, ScenarioError, ScenarioKind, TeachPhase,
};
pub use sim::{
    check_config, check_start, run, JitterStats, RunOutput, SimConfig, SimError, SinkError,
    Summary, TickSink, TRACE_LIMIT_BYTES, WARM_WINDOW,
};
pub use sweep::{
    csv_table, run_ordered, run_summaries, summary_row, Grid, GridError, GridRun, RunSpec,
    SweepError, MAX_RUNS, OPTION_KEYS, WALL_CLOCK_KEYS,
};
pub use zfd_control::{
    check_has_mass, motor_params_for, DriveCommand, DriveMode, GuideHoldConfig, Guiding, Hardware,
    HardwareError, JointArray, JointChannel, Message, Sensors, TermsRecord, TickRecord,
    JOINT_CHANNELS, MAX_JOINTS,
};
pub use zfd_control::{
    check_model, loop_gains, Controller, ControllerConfig, Estimator, EstimatorKind, Reference,
    SafetyConfig, SafetyFlags, StartupConfig, Telemetry, FULL_MODE_INERTIA_GAIN,
};
