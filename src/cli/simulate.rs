//! `zfd simulate`: run a scenario on the virtual hardware, print its
//! metrics (text or `--json`), write its MCAP log (`--out`).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::Args;
use zfd::{run, McapLogger, RunInfo, SimConfig, SimOptions, Summary, TickRecord, TickSink};

use crate::cli::interrupt::{self, Outcome, Signals};
use crate::cli::{self, Error, RobotArgs};

#[derive(Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Examples:\n  zfd simulate --scenario hold\n  zfd simulate --robot panda.urdf --drives auto --lock panda_finger_joint1=0,panda_finger_joint2=0\n\nEvery scenario fits the arm it runs on: its start pose, the joint drag-j2 drags (the second\nmoving joint), how far, the Cartesian line and the hand's stiffness come from the arm's limits,\nreach and inertia (docs/scenarios.md). A model the loop cannot simulate (no mass, a singular mass\nmatrix at the start pose) is refused before the run; a run whose state turns non-finite stops\nwith an error (exit 2)."
)]
pub(crate) struct SimulateArgs {
    /// Scenario (see `zfd scenarios`).
    #[arg(long, default_value = "drag-j2")]
    scenario: String,
    /// Compensation mode: gravity | gravity-friction | full.
    #[arg(long, default_value = "full")]
    mode: String,
    /// Simulated duration in seconds (default: the scenario's).
    #[arg(long, value_name = "SECONDS")]
    duration: Option<f64>,
    /// Write an MCAP log (Foxglove opens it) to FILE.mcap (the name must end
    /// in .mcap, in a directory that exists).
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Log every K-th tick.
    #[arg(long, default_value_t = 1, value_name = "K")]
    decimate: u32,
    #[command(flatten)]
    log: super::log_options::LogArgs,
    /// Pace the loop to the wall clock (10 kHz) and report jitter.
    #[arg(long)]
    realtime: bool,
    /// Print the metrics as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Exit 3 (after printing the metrics and writing the log) when the
    /// run reports a safety event or an unreached target; without it a
    /// completed run exits 0 whatever its result. For scripts.
    #[arg(long)]
    strict: bool,
    /// Seed of sensor noise and random mismatch.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    robot: RobotArgs,
    /// The true arm's friction from this model instead of --robot's (to
    /// drag the true arm with an identified or deliberately wrong model).
    #[arg(long, value_name = "MODEL")]
    plant: Option<String>,
    /// No sensor noise (encoders are still quantised).
    #[arg(long)]
    ideal_sensors: bool,
    /// Start-up (breakaway) compensation: a dither of the Coulomb level on
    /// joints at rest, latched to the direction a joint slips in, so that
    /// the operator need not pull the whole static friction (modes that
    /// compensate friction; off by default: it cuts each joint's hold
    /// margin: a model error the arm at rest would have held by friction
    /// can move it, see docs/scenarios.md, Start-up compensation).
    #[arg(long, overrides_with = "no_startup_comp")]
    startup_comp: bool,
    /// No start-up compensation (the default; the last of --startup-comp
    /// and --no-startup-comp counts).
    #[arg(long, overrides_with = "startup_comp")]
    no_startup_comp: bool,
    /// The start-up dither's amplitude, a multiple of the model's Coulomb
    /// level (0 to 3): the share of the static friction the operator no
    /// longer pulls, and the share of each joint's hold margin the arm
    /// loses (with --startup-comp).
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "X",
        requires = "startup_comp"
    )]
    startup_amplitude: f64,
    /// Coulomb compensation gain (1 = the model's friction): one value for
    /// every joint, or a comma list with one per joint (1,1.5,1,1,1,1).
    #[arg(long, value_name = "X|X1,X2,...")]
    coulomb_gain: Option<zfd::PerJoint>,
    /// Viscous compensation gain (one value, or one per joint).
    #[arg(long, value_name = "X|X1,X2,...")]
    viscous_gain: Option<zfd::PerJoint>,
    /// Gravity compensation gain (one value, or one per joint).
    #[arg(long, value_name = "X|X1,X2,...")]
    gravity_gain: Option<zfd::PerJoint>,
    /// Inertial (incl. Coriolis and rotor) compensation gain (full mode
    /// default 0.6; one value, or one per joint). The paper's is 1: stable
    /// only with the operator's own inertia in the loop (--hand-inertia);
    /// above 0.6 the fall detector misses a 20 % mass error.
    #[arg(long, value_name = "X|X1,X2,...")]
    inertia_gain: Option<zfd::PerJoint>,
    /// Mismatch: the true arm's masses and inertias are the model's times X.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    mass_scale: f64,
    /// Mismatch: the true arm's friction is the model's times X.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    friction_scale: f64,
    /// Mismatch: random per-joint friction scale in 1 +- X (from the seed).
    #[arg(long, default_value_t = 0.0, value_name = "X")]
    friction_spread: f64,
    /// The true arm's breakaway (static) friction as a multiple of its
    /// Coulomb level, where the model has no Stribeck term: 1 (none) to 3
    /// (real actuators: 2-4). More substeps are taken as it grows.
    #[arg(long, default_value_t = 1.2, value_name = "X")]
    stribeck_ratio: f64,
    /// The inertia of the operator's own arm about each joint the hand
    /// drives, carried by the true arm while the hand holds it (kg*m^2, 0
    /// to 100; 0, the default: a massless hand). A forearm and hand of
    /// 1.2-2 kg at the handle: 0.3 on the paper arm's joint 2 (0.45 m), 0.5
    /// on the Panda's, 2 on the UR10's. Efforts are then the torque at the
    /// handle. Hands on joints only (drag-j2, drag-release, teach-replay,
    /// drag-cycle). With enough of it full mode is stable at the paper's
    /// --inertia-gain 1 (on the paper arm from about 0.1; 0.02-0.05 still
    /// oscillate; docs/architecture.md, The operator's inertia).
    #[arg(long, default_value_t = 0.0, value_name = "KG_M2")]
    hand_inertia: f64,
    /// Mismatch: the true arm's Coulomb friction grows with the joint's
    /// gravity load, Fc + MU |G_j(q)| (MU in 0..=1, about 0.1 on some
    /// strain-wave joints), whatever the model says (default: the model's
    /// friction.load, none on the built-in arms; 0 turns it off).
    #[arg(long, value_name = "MU")]
    load_friction: Option<f64>,
    /// The true friction falls as the joints warm (friction power heats
    /// each joint, first order; friction x (1 - 0.01/K x T), at least
    /// x 0.5; or the model file's friction.thermal): about -20 % after the
    /// 10 min drag-cycle. docs/calibration.md. Default: as the model file
    /// says (none on the built-in arms).
    #[arg(long, conflicts_with = "no_thermal")]
    thermal: bool,
    /// The true friction stays cold, whatever the model file's
    /// friction.thermal says.
    #[arg(long)]
    no_thermal: bool,
    /// Run the thermal model K times faster (time constant and heat
    /// capacity divided by K; implies --thermal): the drift of K times the
    /// run's duration in a short run (--duration 60 --thermal-speedup 10:
    /// about the 10 min warm-up).
    #[arg(long, value_name = "K")]
    thermal_speedup: Option<f64>,
    /// RK4 substeps per 100 us period of the coupled arm + motor plant.
    #[arg(long, default_value_t = 1, value_name = "N")]
    substeps: u32,
    /// What the controller sends the drives: voltage (dq voltages from its
    /// own FOC current loops at 10 kHz, the paper's structure; the default)
    /// or torque (motor torque set-points, as a CiA 402 drive in cyclic
    /// synchronous torque mode takes: each drive runs its own current loop
    /// at --drive-loop-rate). docs/architecture.md has both.
    #[arg(long, default_value = "voltage", value_name = "torque|voltage")]
    drive_mode: String,
    /// Torque mode: rate of the drives' own current loops, a whole multiple
    /// of the 10 kHz control rate.
    #[arg(long, default_value_t = 20_000.0, value_name = "HZ")]
    drive_loop_rate: f64,
    /// When the controller compensates: always (the paper's behaviour, the
    /// default) or button (only while the hand holds the flange's guiding
    /// button; released, the arm holds the pose where it was let go, with
    /// the brakes after 2 s, whatever the model's error).
    #[arg(long, default_value = "always", value_name = "always|button")]
    guiding: String,
    /// The state estimator: model (the acceleration the model gives the
    /// measured motor torques, corrected from the encoders: one tick of
    /// lag), kinematic (a tracking differentiator of the encoder angle:
    /// 12 ms of lag) or auto (model in full mode up to an inertia gain of
    /// 0.9, kinematic above it, where the model's loop is not stable, and
    /// in the other modes).
    #[arg(long, default_value = "auto", value_name = "auto|model|kinematic")]
    estimator: String,
    /// Mismatch: the true arm carries a load at its flange that the
    /// controller's model does not have: MASS@X,Y,Z (kg; its centre of
    /// mass in m in the flange frame, the last joint's child link), or
    /// MASS@X,Y,Z@IXX,IXY,IXZ,IYY,IYZ,IZZ with its inertia about the centre
    /// of mass (kg*m^2, flange axes; default a point mass). docs/payload.md.
    #[arg(long, value_name = "MASS@X,Y,Z", allow_hyphen_values = true, value_parser = parse_payload)]
    payload: Option<Box<zfd_core::Payload>>,
    /// The controller's model of the tool at the flange: a JSON file with
    /// mass (kg), com (three numbers, m, flange frame) and optionally
    /// inertia ([ixx, ixy, ixz, iyy, iyz, izz] about the COM, kg*m^2),
    /// e.g. the file `zfd calibrate payload --out` writes.
    #[arg(long, value_name = "FILE.json")]
    tool: Option<PathBuf>,
}

/// `--payload`, boxed (the arguments stay small beside the other subcommands').
fn parse_payload(s: &str) -> Result<Box<zfd_core::Payload>, zfd_core::PayloadError> {
    s.parse().map(Box::new)
}

/// The run's MCAP log, if `--out` asked for one, as the loop's tick sink.
struct Logger(Option<McapLogger>);

impl TickSink for Logger {
    fn tick(&mut self, rec: &TickRecord) -> Result<(), zfd::SinkError> {
        match self.0.as_mut() {
            Some(l) => Ok(l.log(rec)?),
            None => Ok(()),
        }
    }

    fn wants(&self, tick: u64) -> bool {
        self.0.as_ref().is_some_and(|l| l.wants(tick))
    }
}

/// `zfd simulate`: checks the options and the model, runs the scenario
/// (with a progress bar on a terminal for long runs, the MCAP log if asked),
/// prints the metrics.
///
/// [`Outcome::Refused`]: the run completed but `--strict` refuses its
/// result (a safety event or an unreached target); the binary exits 3.
/// [`Outcome::Interrupted`]: SIGINT or SIGTERM stopped it (exit 130).
pub(crate) fn simulate(a: SimulateArgs) -> Result<Outcome, Error> {
    let (cfg, out, live) = execute(&a)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out.summary)?);
        if let Some(l) = live.filter(|l| l.dropped > 0) {
            eprintln!(
                "zfd: live view: {} messages lost by slow clients",
                l.dropped
            );
        }
    } else {
        let prismatic: Vec<bool> = cfg
            .robot
            .joint_types()
            .iter()
            .map(|k| *k == zfd_core::JointType::Prismatic)
            .collect();
        println!(
            "zfd simulate: {} in {} mode, {:.3} s simulated ({} ticks)",
            out.summary.scenario, out.summary.mode, out.summary.duration_s, out.summary.ticks
        );
        println!("  drives                {}", drives_line(&cfg));
        print_summary(
            &out.summary,
            &out.joint_names,
            &prismatic,
            a.out.as_deref(),
            cfg.hand_inertia,
        );
        if let Some(l) = live {
            println!(
                "  live view             {} clients, {} messages sent, {} lost (slow clients)",
                l.clients, l.sent, l.dropped
            );
        }
    }
    Ok(outcome(&a, &out.summary))
}

/// `zfd feel`: the run of `zfd simulate` with the same options, its feel
/// as a table (or `--json`): start-up, RMS and peak effort, and the
/// apparent inertia and damping per joint the hand drives.
pub(crate) fn feel(a: SimulateArgs) -> Result<Outcome, Error> {
    let (cfg, out, _) = execute(&a)?;
    let s = &out.summary;
    if a.json {
        let js = serde_json::json!({
            "scenario": s.scenario,
            "mode": s.mode,
            "startup_comp": cfg.startup.enabled,
            "effort_unit": s.effort_unit,
            "startup_effort": s.startup_effort,
            "effort_rms": s.effort_rms,
            "effort_peak": s.effort_peak,
            "joints": out.joint_names,
            "apparent_inertia": s.apparent_inertia,
            "apparent_damping": s.apparent_damping,
            "reached_target": s.reached_target,
            "stopped_by": s.stopped_by,
            "missed_because": s.missed_because,
            "interrupted": s.interrupted,
        });
        println!("{}", serde_json::to_string_pretty(&js)?);
    } else {
        print!("{}", super::feel::table(&cfg, &out));
    }
    Ok(outcome(&a, s))
}

/// How the run ends for the exit code: interrupted, refused by `--strict`, done.
fn outcome(a: &SimulateArgs, s: &Summary) -> Outcome {
    if s.interrupted {
        Outcome::Interrupted
    } else if strict_ok(a, s) {
        Outcome::Done
    } else {
        Outcome::Refused
    }
}

/// What an inertia gain above full mode's costs, on stderr
/// (docs/architecture.md, "The inertia term" and "The operator's inertia").
fn inertia_gain_note(cfg: &SimConfig) {
    let ki = cfg.max_inertia_gain();
    if ki <= zfd::FULL_MODE_INERTIA_GAIN {
        return;
    }
    let estimator = cfg.estimator.unwrap_or_else(|| cfg.auto_estimator()).kind;
    let place = cfg.scenario.hand_place();
    let stability = if estimator == zfd_control::EstimatorKind::Model && ki > 0.92 {
        "; the model's estimator is not stable above about 0.92 (--estimator auto takes the \
         kinematic one above 0.9)"
    } else if ki < 0.97 {
        ""
    } else if place == zfd::HandPlace::Joints && cfg.hand_inertia == 0.0 {
        "; near 1 the drag needs the operator's own inertia to be stable: give it with \
         --hand-inertia (0.1 kg*m^2 or more on the paper arm's joint 2; 0.3 is a forearm and \
         hand of 1.5 kg at 0.45 m)"
    } else if place == zfd::HandPlace::Flange {
        "; near 1 this scenario's hand, massless at the flange (--hand-inertia takes hands on \
         joints), is not stable"
    } else {
        ""
    };
    eprintln!(
        "zfd: note: at an inertia gain of {ki} (full mode's is {}) the fall detector no longer \
         catches a 20 % mass error{stability} (docs/architecture.md, The inertia term)",
        zfd::FULL_MODE_INERTIA_GAIN,
    );
}

/// Whether the run passes `--strict` (always without it); says why not.
fn strict_ok(a: &SimulateArgs, s: &Summary) -> bool {
    // the collision scenario's collision is its goal, not an event to report
    let expected = u64::from(s.scenario == "collision" && s.collision_detected);
    if a.strict && (!s.reached_target || s.safety_events > expected || s.runaway || s.fall_detected)
    {
        eprintln!(
            "zfd: --strict: {}",
            match &s.stopped_by {
                Some(why) => format!("stopped: {why}"),
                None if !s.reached_target => match &s.missed_because {
                    Some(why) => format!("the target was not reached: {why}"),
                    None => "the target was not reached".to_string(),
                },
                None => format!("{} safety events", s.safety_events - expected),
            }
        );
        return false;
    }
    true
}

/// The run of `a`: its config and output (its log written, if asked for).
/// What the live view did (`--live`), if the run had one.
type LiveStats = Option<zfd::live::LiveStats>;

fn execute(a: &SimulateArgs) -> Result<(SimConfig, zfd::RunOutput, LiveStats), Error> {
    let mut opts = sim_options(a);
    if let Some(path) = &a.tool {
        opts.tool = Some(zfd::load_tool(path)?);
    }
    if let Some(path) = &a.out {
        check_log_path(path)?;
    }
    let robot = cli::load(&a.robot)?;
    zfd::check_model(&robot)?;
    let plant = match &a.plant {
        Some(p) => {
            let plant = cli::load_robot(p)?;
            if plant.dof() != robot.dof() {
                return Err(format!(
                    "--plant {p} has {} joints, --robot has {}",
                    plant.dof(),
                    robot.dof()
                )
                .into());
            }
            Some(plant.friction().to_vec())
        }
        None => None,
    };
    let mut cfg = opts.to_config(robot)?;
    // the CLI keeps no trace in memory: the log (if any) gets every tick
    cfg.trace_decimate = 0;
    cfg.plant_friction = plant;
    zfd::check_start(&cfg)?;
    inertia_gain_note(&cfg);
    // Ctrl-C from here on stops the run and finishes its log
    let signals = Signals::install()?;
    cfg.stop = Some(signals.stop.clone());
    let info = RunInfo {
        scenario: cfg.scenario.name().into(),
        mode: cfg.mode.name().into(),
        seed: a.seed,
        duration_s: cfg.duration,
        options_json: opts.options_json(&cfg, &a.robot.describe()),
    };
    let log_opts = a.log.options(cfg.rate_hz, a.decimate, a.realtime)?;
    let mut logger = Logger(a.log.open(a.out.as_deref(), &cfg.robot, &info, log_opts)?);
    let bar = progress_bar(&cfg);
    let mut progress = |f: f64| {
        if let Some(pb) = &bar {
            pb.set_position((f * 1000.0) as u64);
        }
    };
    let sink: Option<&mut dyn TickSink> = if logger.0.is_some() {
        Some(&mut logger)
    } else {
        None
    };
    let result = run(&cfg, sink, Some(&mut progress));
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    let mut live = None;
    let mut out = match result {
        Ok(o) => o,
        Err(e) => {
            // the logger's drop completes the file with what was written
            drop(logger);
            return Err(e.into());
        }
    };
    if let Some(l) = logger.0.take() {
        // the log's summary is the one printed (`--json`), wall-clock figures
        // included: the same seed gives the same messages, and the same
        // metadata but for the wall time, real-time factor and jitter
        out.summary.log_dropped_ticks = Some(l.dropped());
        let js = serde_json::to_string(&out.summary)?;
        let stats = if out.summary.interrupted {
            l.finish_interrupted(Some(&js))?
        } else {
            l.finish(Some(&js))?
        };
        live = stats.live;
    }
    if out.summary.interrupted {
        eprintln!(
            "{}",
            interrupt::message(&signals, &out.summary, a.out.as_deref())
        );
    }
    Ok((cfg, out, live))
}

/// The options of the run as the library takes them (the mapping shared
/// with the Python bindings).
fn sim_options(a: &SimulateArgs) -> SimOptions {
    SimOptions {
        scenario: a.scenario.clone(),
        mode: a.mode.clone(),
        duration: a.duration,
        seed: a.seed,
        ideal_sensors: a.ideal_sensors,
        coulomb_gain: a.coulomb_gain.clone(),
        viscous_gain: a.viscous_gain.clone(),
        gravity_gain: a.gravity_gain.clone(),
        inertia_gain: a.inertia_gain.clone(),
        mass_scale: a.mass_scale,
        friction_scale: a.friction_scale,
        friction_spread: a.friction_spread,
        substeps: a.substeps,
        realtime: a.realtime,
        decimate: a.decimate,
        drive_mode: a.drive_mode.clone(),
        drive_loop_hz: a.drive_loop_rate,
        guiding: a.guiding.clone(),
        payload: a.payload.as_deref().copied(),
        tool: None,
        startup_comp: a.startup_comp,
        startup_amplitude: a.startup_amplitude,
        estimator: a.estimator.clone(),
        stribeck_ratio: a.stribeck_ratio,
        hand_inertia: a.hand_inertia,
        load_friction: a.load_friction,
        thermal: match (a.thermal, a.no_thermal) {
            (true, _) => Some(true),
            (_, true) => Some(false),
            _ => None,
        },
        thermal_speedup: a.thermal_speedup,
    }
}

/// A progress bar on stderr for a run of more than 2 s on a terminal.
fn progress_bar(cfg: &SimConfig) -> Option<indicatif::ProgressBar> {
    let ticks = (cfg.duration * cfg.rate_hz).round() as u64;
    (std::io::stderr().is_terminal() && ticks > 20_000).then(|| {
        let pb = indicatif::ProgressBar::new(1000);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb.set_message(format!("{} / {}", cfg.scenario.name(), cfg.mode.name()));
        pb
    })
}

/// `simulate --out`'s checks before the run: the log is MCAP, so its name
/// ends in `.mcap` (a `run.txt` would hold binary MCAP under a text name),
/// and its directory exists (said under the user's path, before a long run).
fn check_log_path(path: &Path) -> Result<(), String> {
    let is_mcap = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
    if !is_mcap {
        let stem = path
            .file_stem()
            .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
        return Err(format!(
            "--out {}: the log is an MCAP file and its name must end in .mcap (e.g. {stem}.mcap)",
            path.display()
        ));
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(format!(
            "--out {}: the directory {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    Ok(())
}

/// How the controller met the drives, for the text summary.
fn drives_line(cfg: &SimConfig) -> String {
    match cfg.drive_mode {
        zfd::DriveMode::Voltage => format!(
            "voltage commands (the controller's FOC current loops at {} Hz)",
            cfg.rate_hz
        ),
        zfd::DriveMode::Torque => format!(
            "torque set-points (each drive's own current loop at {} Hz)",
            cfg.drive_loop_hz
        ),
    }
}

/// The run's metrics as text (`zfd simulate` without `--json`).
fn print_summary(
    s: &Summary,
    names: &[String],
    prismatic: &[bool],
    out: Option<&Path>,
    hand_inertia: f64,
) {
    match (&s.stopped_by, s.reached_target) {
        (_, true) => println!("  reached target        yes"),
        (Some(why), false) => println!("  reached target        NO (stopped: {why})"),
        (None, false) => match &s.missed_because {
            Some(why) => println!("  reached target        NO ({why})"),
            None => println!("  reached target        NO"),
        },
    }
    let e = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    let g = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.2e}"));
    if s.effort_rms.is_some() {
        println!(
            "  operator effort       rms {} {u}, peak {} {u}{}",
            e(s.effort_rms),
            e(s.effort_peak),
            if hand_inertia > 0.0 {
                format!(" (at the handle; the operator's arm: {hand_inertia} kg*m^2)")
            } else {
                String::new()
            },
            u = s.effort_unit
        );
        println!(
            "  start-up effort       {} {u} (peak before the hand's motion first exceeds 0.01 rad/s or m/s)",
            e(s.startup_effort),
            u = s.effort_unit
        );
        println!(
            "  operator energy       {} J",
            s.operator_energy_j
                .map_or("n/a".into(), |v| format!("{v:.4}"))
        );
        println!(
            "  target error          rms {}, max {}",
            g(s.target_error_rms),
            g(s.target_error_max)
        );
    } else {
        println!("  operator effort       n/a (no hand touches the arm)");
    }
    if s.tracking_error_rms.is_some() {
        println!(
            "  tracking error        rms {}, max {} (largest joint error against the reference)",
            g(s.tracking_error_rms),
            g(s.tracking_error_max)
        );
    }
    if s.max_hold_error.is_some() {
        println!(
            "  max hold error        {} rad (joints the hand does not drive)",
            g(s.max_hold_error)
        );
    }
    if s.drift_speed.is_some() {
        println!(
            "  drift after release   speed {} rad/s, displacement {} rad",
            g(s.drift_speed),
            g(s.drift_displacement)
        );
    }
    if s.replay_error_max.is_some() {
        println!(
            "  replay error          max {} rad, rms {} rad",
            g(s.replay_error_max),
            g(s.replay_error_rms)
        );
    }
    if s.scenario == "collision" {
        match s.collision_detection_ms {
            Some(ms) => {
                println!("  collision             detected {ms:.1} ms after the first contact")
            }
            None if s.collision_detected => {
                println!("  collision             detected, with no contact")
            }
            None => println!("  collision             NOT detected"),
        }
    }
    if let (Some(o), Some(e)) = (s.observer_error_rms, s.estimate_error_rms) {
        println!(
            "  external torque       momentum observer error rms {o:.3} N*m (filtered estimate {e:.3})"
        );
    }
    let yes_no = |b: bool| if b { "DETECTED" } else { "no" };
    println!(
        "  runaway               {}   fall {}   collision {}   safety events {}   saturated ticks {}   deadline misses {}",
        yes_no(s.runaway),
        yes_no(s.fall_detected),
        yes_no(s.collision_detected),
        s.safety_events,
        s.saturations,
        s.deadline_misses
    );
    let q: Vec<String> = s
        .final_q
        .iter()
        .zip(names)
        .zip(prismatic)
        .map(|((q, n), &p)| {
            if p {
                format!("{n} {q:.4} m")
            } else {
                format!("{n} {:.2}", q.to_degrees())
            }
        })
        .collect();
    println!("  final q [deg]         {}", q.join(", "));
    println!(
        "  wall time             {:.3} s ({:.1}x real time)",
        s.wall_time_s, s.realtime_factor
    );
    if let Some(rt) = &s.realtime {
        println!(
            "  real time             SCHED_FIFO {}, memory locked {}",
            if rt.sched_fifo { "yes" } else { "no" },
            if rt.memory_locked { "yes" } else { "no" }
        );
        if let Some(why) = &rt.sched_fifo_refused {
            println!("    SCHED_FIFO refused: {why}");
        }
        if let Some(why) = &rt.memory_lock_refused {
            println!("    memory locking refused: {why}");
        }
        let f = |v: &[f64; 4]| {
            format!(
                "p50 {:.1}  p99 {:.1}  p99.9 {:.1}  max {:.1} us",
                v[0], v[1], v[2], v[3]
            )
        };
        println!("  compute per tick      {}", f(&rt.compute_us));
        println!("  period jitter         {}", f(&rt.period_jitter_us));
        let rows = zfd::jitter_rows(&rt.jitter_histogram, rt.period_jitter_us[3]);
        let total: u64 = rows.iter().map(|(_, c)| c).sum();
        let width = rows.iter().map(|(l, _)| l.len()).max().unwrap_or(0);
        println!("  period jitter histogram (ticks per bin)");
        for (label, c) in &rows {
            let w = (*c as f64 / total.max(1) as f64 * 40.0).ceil() as usize;
            println!("    {label:>width$} {c:>8} {}", "#".repeat(w));
        }
    }
    if let Some(p) = out {
        match s.log_dropped_ticks {
            Some(n) if n > 0 => println!(
                "  log                   {} ({n} ticks dropped: the writer fell behind; \
                 --log-when-full wait, or lower --diag-rate / --tf-rate)",
                p.display()
            ),
            _ => println!("  log                   {}", p.display()),
        }
    }
}
