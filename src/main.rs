//! The `zfd` command line: simulate zero-force drag, list scenarios, show or
//! export the robot model. Bad input prints one line on stderr and exits 2.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

mod cli_model;
use cli_model::ModelAction;
use zfd::RobotSpec;
use zfd::{
    run, LogOptions, McapLogger, RunInfo, ScenarioKind, SensorNoise, SimOptions, Summary,
    TickRecord, TickSink,
};
use zfd_core::{Mode, Robot};

// The doc comments of the CLI's types are its help texts, which clap prints
// as written: no rustdoc escapes in them (`\[s\]` would print the
// backslashes). Units go in brackets when rustdoc cannot take them for an
// intra-doc link (`[rad/s]`, `[N*m]`), in words otherwise ("in seconds");
// tests/cli_help.rs checks every --help for backslashes.

/// Zero-force drag (hand-guiding) of a collaborative arm, simulated at 10 kHz:
/// arm dynamics, friction, gearbox, PMSM current loops and an operator's hand.
#[derive(Parser, Debug)]
#[command(name = "zfd", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a drag scenario on the virtual hardware and print its metrics.
    Simulate(SimulateArgs),
    /// List the scenarios, one line each.
    Scenarios,
    /// Inspect or export the robot model.
    Model {
        #[command(subcommand)]
        action: ModelAction,
    },
    /// Calibrate friction compensation (the paper's sweep) or identify
    /// friction and inertial parameters from a logged run.
    Calibrate {
        #[command(subcommand)]
        action: CalibrateAction,
    },
}

#[derive(Subcommand, Debug)]
enum CalibrateAction {
    /// The paper's section 4: sweep one joint's Coulomb and viscous
    /// compensation over a grid, run drag-j2 and drag-release for every pair
    /// (in parallel), score effort, target, runaway and jamming.
    Sweep(SweepArgs),
    /// Identify friction (and base inertial parameters, if the run excites
    /// them) from an MCAP log; write the identified model file.
    Identify(IdentifyArgs),
    /// Design an excitation trajectory (finite Fourier series minimising the
    /// regressor's condition number) and print its coefficients.
    Excitation(ExcitationArgs),
    /// Drag-j2 with the true model and with another (e.g. identified) model
    /// as the controller's, on the same plant: compare the operator's effort.
    Check(CheckArgs),
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct SweepArgs {
    /// Joint whose compensation is swept, numbered from 1 as in the paper.
    #[arg(long, default_value_t = 2)]
    joint: usize,
    /// Coulomb compensation: A:B:STEP (gains, 1 = the model's level; with
    /// --absolute in N*m).
    #[arg(long, default_value = "0:2:0.25", value_name = "A:B:STEP")]
    coulomb: String,
    /// Viscous compensation: A:B:STEP (gains; with --absolute in N*m*s/rad).
    #[arg(long, default_value = "0:2:0.25", value_name = "A:B:STEP")]
    viscous: String,
    /// The ranges are absolute values for the joint, not gains.
    #[arg(long)]
    absolute: bool,
    /// Compensation mode: gravity-friction | full (gravity works but has no
    /// friction compensation to sweep).
    #[arg(long, default_value = "full")]
    mode: String,
    /// The arm swept (model and true arm).
    #[command(flatten)]
    robot: RobotArgs,
    /// No sensor noise.
    #[arg(long)]
    ideal_sensors: bool,
    /// Seed of the runs.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the sweep as CSV.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Print the sweep as JSON on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct IdentifyArgs {
    /// The run's MCAP log (e.g. `zfd simulate --scenario friction-sweep --out sweep.mcap`).
    #[arg(long, value_name = "RUN.mcap")]
    from: PathBuf,
    /// Write the identified model file (JSON, schema of paper-arm.json).
    #[arg(long, value_name = "MODEL.json")]
    out: Option<PathBuf>,
    /// The run's model (with the drives and locks of the run).
    #[command(flatten)]
    robot: RobotArgs,
    /// State source: auto (true state for --ideal-sensors runs, else
    /// estimated) | estimated | estimated-raw | true.
    #[arg(long, default_value = "auto")]
    state: String,
    /// Parameters: auto | friction | full.
    #[arg(long, default_value = "auto")]
    params: String,
    /// Smallest joint speed used [rad/s].
    #[arg(long, default_value_t = 0.04, value_name = "RAD_S")]
    min_speed: f64,
    /// One Coulomb level for both directions.
    #[arg(long)]
    symmetric: bool,
    /// Also fit a Stribeck excess with this Stribeck velocity [rad/s].
    #[arg(long, value_name = "RAD_S")]
    stribeck_velocity: Option<f64>,
    /// Predict the torques of another run's log with the identified model.
    #[arg(long, value_name = "OTHER.mcap")]
    validate: Option<PathBuf>,
    /// Print the identification as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct ExcitationArgs {
    /// The arm to excite.
    #[command(flatten)]
    robot: RobotArgs,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Search iterations.
    #[arg(long, default_value_t = 1500)]
    iterations: usize,
    /// Harmonics per joint.
    #[arg(long, default_value_t = 4)]
    harmonics: usize,
}

#[derive(Args, Debug)]
struct CheckArgs {
    /// The controller's model to try (e.g. an identified model file).
    #[arg(long, value_name = "MODEL.json")]
    model: String,
    /// The true arm: `paper-arm`, or a model file.
    #[arg(long, default_value = "paper-arm")]
    robot: String,
    /// Compensation mode.
    #[arg(long, default_value = "full")]
    mode: String,
    /// No sensor noise.
    #[arg(long)]
    ideal_sensors: bool,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Examples:\n  zfd simulate --scenario hold\n  zfd simulate --robot panda.urdf --drives auto --lock panda_finger_joint1=0,panda_finger_joint2=0\n\nEvery scenario fits the arm it runs on: its start pose, the joint drag-j2 drags (the second\nmoving joint), how far, the Cartesian line and the hand's stiffness come from the arm's limits,\nreach and inertia (docs/scenarios.md). A model the loop cannot simulate (no mass, a singular mass\nmatrix at the start pose) is refused before the run; a run whose state turns non-finite stops\nwith an error (exit 2)."
)]
struct SimulateArgs {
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
    /// Pace the loop to the wall clock (10 kHz) and report jitter.
    #[arg(long)]
    realtime: bool,
    /// Print the metrics as JSON on stdout.
    #[arg(long)]
    json: bool,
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
    /// Coulomb compensation gain (1 = the model's friction).
    #[arg(long, value_name = "X")]
    coulomb_gain: Option<f64>,
    /// Viscous compensation gain.
    #[arg(long, value_name = "X")]
    viscous_gain: Option<f64>,
    /// Gravity compensation gain.
    #[arg(long, value_name = "X")]
    gravity_gain: Option<f64>,
    /// Inertial (incl. Coriolis and rotor) compensation gain (full mode default 0.6).
    #[arg(long, value_name = "X")]
    inertia_gain: Option<f64>,
    /// Mismatch: the true arm's masses and inertias are the model's times X.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    mass_scale: f64,
    /// Mismatch: the true arm's friction is the model's times X.
    #[arg(long, default_value_t = 1.0, value_name = "X")]
    friction_scale: f64,
    /// Mismatch: random per-joint friction scale in 1 +- X (from the seed).
    #[arg(long, default_value_t = 0.0, value_name = "X")]
    friction_spread: f64,
    /// RK4 substeps per 100 us period of the coupled arm + motor plant.
    #[arg(long, default_value_t = 1, value_name = "N")]
    substeps: u32,
}

fn fail(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("zfd: error: {msg}");
    ExitCode::from(2)
}

/// The robot options shared by `simulate` and `model`.
#[derive(Args, Debug, Clone)]
pub(crate) struct RobotArgs {
    /// The controller's model: `paper-arm` (built in), or a `.json` / `.urdf`
    /// model file (e.g. one written by `zfd calibrate identify`).
    #[arg(long, default_value = "paper-arm")]
    robot: String,
    /// Drive data (gear ratio, rotor inertia, friction, motor, limits) per
    /// joint: a drives file (JSON keyed by joint name; it overrides the
    /// model), or `auto` to size each joint that has none from the robot
    /// itself (its table goes to stderr). See docs/drives.md.
    #[arg(long, value_name = "FILE|auto")]
    drives: Option<String>,
    /// Joints fixed at a position [rad or m], their links merged into the
    /// parent's, applied before the joint-count limit of 16, e.g. a Panda's
    /// fingers: `--lock panda_finger_joint1=0,panda_finger_joint2=0`.
    #[arg(long, value_name = "NAME=VALUE,...", value_parser = parse_locks)]
    lock: Option<Locks>,
}

/// `--lock`'s parsed list (a newtype: clap reads `Vec` fields as repeated flags).
#[derive(Clone, Debug)]
struct Locks(Vec<(String, f64)>);

fn parse_locks(s: &str) -> Result<Locks, String> {
    zfd::parse_lock(s).map(Locks)
}

impl RobotArgs {
    /// The robot as the flags named it, for a log's options:
    /// `--robot` alone when nothing else was given.
    fn describe(&self) -> String {
        let mut s = self.robot.clone();
        if let Some(d) = &self.drives {
            s.push_str(&format!(" --drives {d}"));
        }
        if let Some(Locks(l)) = &self.lock {
            let l: Vec<String> = l.iter().map(|(n, v)| format!("{n}={v}")).collect();
            s.push_str(&format!(" --lock {}", l.join(",")));
        }
        s
    }

    pub(crate) fn spec(&self) -> RobotSpec {
        RobotSpec {
            model: self.robot.clone(),
            drives: self.drives.clone(),
            lock: self.lock.clone().map(|l| l.0).unwrap_or_default(),
        }
    }
}

fn load_robot(spec: &str) -> Result<Robot, String> {
    load(&RobotSpec::new(spec))
}

/// [`zfd::load_robot`], printing what the loader accepted with a remark as
/// `zfd: warning: ...` lines on stderr.
fn load(spec: &RobotSpec) -> Result<Robot, String> {
    let robot = zfd::load_robot(spec)?;
    for w in robot.warnings() {
        eprintln!("zfd: warning: {}: {w}", spec.model);
    }
    Ok(robot)
}

struct Logger(Option<McapLogger>);

impl TickSink for Logger {
    fn tick(&mut self, rec: &TickRecord) -> Result<(), String> {
        match self.0.as_mut() {
            Some(l) => l.log(rec).map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    fn wants(&self, tick: u64) -> bool {
        self.0.as_ref().is_some_and(|l| l.wants(tick))
    }
}

fn simulate(a: SimulateArgs) -> Result<(), String> {
    let opts = SimOptions {
        scenario: a.scenario.clone(),
        mode: a.mode.clone(),
        duration: a.duration,
        seed: a.seed,
        ideal_sensors: a.ideal_sensors,
        coulomb_gain: a.coulomb_gain,
        viscous_gain: a.viscous_gain,
        gravity_gain: a.gravity_gain,
        inertia_gain: a.inertia_gain,
        mass_scale: a.mass_scale,
        friction_scale: a.friction_scale,
        friction_spread: a.friction_spread,
        substeps: a.substeps,
        realtime: a.realtime,
        decimate: a.decimate,
    };
    if let Some(path) = &a.out {
        check_log_path(path)?;
    }
    let robot = cli_model::load(&a.robot)?;
    zfd::check_model(&robot).map_err(|e| e.to_string())?;
    let plant = match &a.plant {
        Some(p) => {
            let plant = load_robot(p)?;
            if plant.dof() != robot.dof() {
                return Err(format!(
                    "--plant {p} has {} joints, --robot has {}",
                    plant.dof(),
                    robot.dof()
                ));
            }
            Some(plant.friction().to_vec())
        }
        None => None,
    };
    let mut cfg = opts.to_config(robot)?;
    // the CLI keeps no trace in memory: the log (if any) gets every tick
    cfg.trace_decimate = 0;
    cfg.plant_friction = plant;
    zfd::check_start(&cfg).map_err(|e| e.to_string())?;
    let (scenario, mode) = (cfg.scenario, cfg.mode);
    let mut logger = Logger(None);
    if let Some(path) = &a.out {
        let info = RunInfo {
            scenario: scenario.name().into(),
            mode: mode.name().into(),
            seed: a.seed,
            duration_s: cfg.duration,
            options_json: opts.options_json(&cfg, &a.robot.describe()),
        };
        let opts = LogOptions {
            decimate: a.decimate,
            ..LogOptions::default()
        };
        logger.0 =
            Some(McapLogger::create(path, &cfg.robot, &info, opts).map_err(|e| e.to_string())?);
    }
    let ticks = (cfg.duration * cfg.rate_hz).round() as u64;
    let bar = (std::io::stderr().is_terminal() && ticks > 20_000).then(|| {
        let pb = indicatif::ProgressBar::new(1000);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb.set_message(format!("{} / {}", scenario.name(), mode.name()));
        pb
    });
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
    let out = match result {
        Ok(o) => o,
        Err(e) => {
            // the logger's drop completes the file with what was written
            drop(logger);
            return Err(e.to_string());
        }
    };
    if let Some(l) = logger.0.take() {
        // the log's summary is the one printed (`--json`), wall-clock figures
        // included: the same seed gives the same messages, and the same
        // metadata but for the wall time, real-time factor and jitter
        let js = serde_json::to_string(&out.summary).map_err(|e| e.to_string())?;
        l.finish(Some(&js)).map_err(|e| e.to_string())?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&out.summary).map_err(|e| e.to_string())?
        );
    } else {
        let prismatic: Vec<bool> = cfg
            .robot
            .joint_types()
            .iter()
            .map(|k| *k == zfd_core::JointType::Prismatic)
            .collect();
        print_summary(&out.summary, &out.joint_names, &prismatic, a.out.as_deref());
    }
    Ok(())
}

/// `simulate --out`'s checks before the run: the log is MCAP, so its name
/// ends in `.mcap` (a `run.txt` would hold binary MCAP under a text name),
/// and its directory exists (said under the user's path, before a long run).
fn check_log_path(path: &std::path::Path) -> Result<(), String> {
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
        _ => std::path::Path::new("."),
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

fn print_summary(s: &Summary, names: &[String], prismatic: &[bool], out: Option<&std::path::Path>) {
    println!(
        "zfd simulate: {} in {} mode, {:.3} s simulated ({} ticks)",
        s.scenario, s.mode, s.duration_s, s.ticks
    );
    println!(
        "  reached target        {}",
        if s.reached_target { "yes" } else { "NO" }
    );
    println!(
        "  operator effort       rms {:.3} {u}, peak {:.3} {u}",
        s.effort_rms,
        s.effort_peak,
        u = s.effort_unit
    );
    println!("  operator energy       {:.4} J", s.operator_energy_j);
    println!(
        "  target error          rms {:.2e}, max {:.2e}",
        s.target_error_rms, s.target_error_max
    );
    println!(
        "  max hold error        {:.2e} rad (joints the hand does not drive)",
        s.max_hold_error
    );
    if s.scenario == "drag-release" {
        println!(
            "  drift after release   speed {:.2e} rad/s, displacement {:.2e} rad",
            s.drift_speed, s.drift_displacement
        );
    }
    if s.scenario == "teach-replay" {
        println!(
            "  replay error          max {:.2e} rad, rms {:.2e} rad",
            s.replay_error_max, s.replay_error_rms
        );
    }
    println!(
        "  runaway               {}   safety events {}   saturated ticks {}   deadline misses {}",
        if s.runaway { "DETECTED" } else { "no" },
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
        println!("  log                   {}", p.display());
    }
}

fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse()
        .map_err(|_| format!("unknown mode {s:?} (one of: gravity, gravity-friction, full)"))
}

fn calibrate(action: CalibrateAction) -> Result<(), String> {
    let noise = |ideal: bool| (!ideal).then(SensorNoise::default);
    match action {
        CalibrateAction::Sweep(a) => {
            let robot = cli_model::load(&a.robot)?;
            zfd::check_model(&robot).map_err(|e| e.to_string())?;
            let mode = parse_mode(&a.mode)?;
            if a.joint == 0 || a.joint > robot.dof() {
                return Err(format!(
                    "--joint {} does not exist (joints are numbered 1..{})",
                    a.joint,
                    robot.dof()
                ));
            }
            let mut opts = zfd::SweepOptions::new(mode);
            opts.joint = a.joint - 1;
            opts.noise = noise(a.ideal_sensors);
            opts.seed = a.seed;
            let f = robot.friction()[opts.joint];
            let to_gain = |v: Vec<f64>, model: f64, what: &str| -> Result<Vec<f64>, String> {
                if !a.absolute {
                    return Ok(v);
                }
                if model <= 0.0 {
                    return Err(format!(
                        "--absolute: the model's {what} of joint {} is 0, gains are undefined",
                        a.joint
                    ));
                }
                Ok(v.into_iter().map(|x| x / model).collect())
            };
            opts.coulomb_gains = to_gain(
                zfd::parse_range(&a.coulomb).map_err(|e| format!("--coulomb: {e}"))?,
                f.coulomb_positive,
                "Coulomb level",
            )?;
            opts.viscous_gains = to_gain(
                zfd::parse_range(&a.viscous).map_err(|e| format!("--viscous: {e}"))?,
                f.viscous,
                "viscous coefficient",
            )?;
            let total = opts.coulomb_gains.len() * opts.viscous_gains.len();
            let bar = std::io::stderr().is_terminal().then(|| {
                let pb = indicatif::ProgressBar::new(total as u64);
                pb.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} sweep {pos}/{len} pairs [{bar:40}] eta {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                pb
            });
            let tick = |d: usize, _t: usize| {
                if let Some(pb) = &bar {
                    pb.set_position(d as u64);
                }
            };
            let res = zfd::sweep(&robot, &opts, Some(&tick));
            if let Some(pb) = &bar {
                pb.finish_and_clear();
            }
            let res = res.map_err(|e| e.to_string())?;
            if let Some(p) = &a.out {
                zfd::write_atomically(p, res.to_csv().as_bytes()).map_err(|e| e.to_string())?;
            }
            if a.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&res).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", res.summary_text());
                if let Some(p) = &a.out {
                    println!("  csv: {}", p.display());
                }
            }
            Ok(())
        }
        CalibrateAction::Identify(a) => {
            let robot = cli_model::load(&a.robot)?;
            let state = match a.state.as_str() {
                "auto" => None,
                s => Some(s.parse::<zfd::StateSource>()?),
            };
            let opts = zfd::IdentifyOptions {
                parameters: a.params.parse()?,
                min_speed: a.min_speed,
                asymmetric_coulomb: !a.symmetric,
                stribeck_velocity: a.stribeck_velocity,
                ..zfd::IdentifyOptions::default()
            };
            let (ident, info) =
                zfd::identify_log(&a.from, &robot, &opts, state).map_err(|e| e.to_string())?;
            let validation = match &a.validate {
                Some(p) => {
                    let (recs, _) = zfd::read_records(p, &robot).map_err(|e| e.to_string())?;
                    Some(ident.validate(&recs, &robot).map_err(|e| e.to_string())?)
                }
                None => None,
            };
            if let Some(out) = &a.out {
                let mf = ident.model_file(&robot).map_err(|e| e.to_string())?;
                zfd::write_atomically(out, mf.to_json_string().as_bytes())
                    .map_err(|e| e.to_string())?;
            }
            if a.json {
                let mut v = zfd::identification_json(&ident, &robot);
                if let (serde_json::Value::Object(m), Some(val)) = (&mut v, &validation) {
                    m.insert(
                        "validation".into(),
                        serde_json::to_value(val).map_err(|e| e.to_string())?,
                    );
                }
                println!(
                    "{}",
                    serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?
                );
            } else {
                println!(
                    "zfd calibrate identify: {} ({} scenario, {} records)",
                    a.from.display(),
                    if info.scenario.is_empty() {
                        "?"
                    } else {
                        &info.scenario
                    },
                    info.records
                );
                print!("{}", ident.report());
                if let Some(v) = &validation {
                    println!(
                        "  validation on {}: torque error rms {:.4} N*m of {:.3} N*m ({:.2} %), {} equations",
                        a.validate.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
                        v.error_rms,
                        v.torque_rms,
                        100.0 * v.relative,
                        v.equations
                    );
                }
                if let Some(out) = &a.out {
                    println!("  model file: {} (use it with --robot)", out.display());
                }
            }
            Ok(())
        }
        CalibrateAction::Excitation(a) => {
            let robot = cli_model::load(&a.robot)?;
            let opts = zfd::ExcitationOptions {
                seed: a.seed,
                iterations: a.iterations,
                harmonics: a.harmonics,
                ..zfd::ExcitationOptions::default()
            };
            let (traj, cond) =
                zfd::optimise_excitation(&robot, &opts).map_err(|e| e.to_string())?;
            println!(
                "excitation for {}: base {} Hz, {} harmonics, {} periods, fade {} s ({} s); condition number {:.1}",
                robot.name(),
                traj.base_hz,
                a.harmonics,
                traj.periods,
                traj.fade,
                traj.duration(),
                cond
            );
            let row = |v: &[f64]| {
                v.iter()
                    .map(|x| format!("{x:.6}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            println!("a (cosine velocity amplitudes, rad/s):");
            for r in &traj.a {
                println!("    [{}],", row(r));
            }
            println!("b (sine velocity amplitudes, rad/s):");
            for r in &traj.b {
                println!("    [{}],", row(r));
            }
            Ok(())
        }
        CalibrateAction::Check(a) => {
            let plant = load_robot(&a.robot)?;
            let model = load_robot(&a.model)?;
            let mode = parse_mode(&a.mode)?;
            let (t, m) = zfd::compare_drag(&plant, &model, mode, noise(a.ideal_sensors), a.seed)
                .map_err(|e| e.to_string())?;
            println!(
                "zfd calibrate check: drag-j2 in {} mode on {}",
                mode.name(),
                a.robot
            );
            for (name, s) in [("true model", &t), (a.model.as_str(), &m)] {
                println!(
                    "  {:<28} effort rms {:.4} N*m, peak {:.3} N*m, reached {}, runaway {}",
                    name,
                    s.effort_rms,
                    s.effort_peak,
                    if s.reached_target { "yes" } else { "NO" },
                    if s.runaway { "DETECTED" } else { "no" }
                );
            }
            println!(
                "  effort ratio {:.4}",
                m.effort_rms / t.effort_rms.max(1e-300)
            );
            Ok(())
        }
    }
}

/// Writes via a temporary file and a rename, so an error never leaves a
/// half-written file behind.
fn write_atomically(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).map_err(|e| format!("{}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: {e}", path.display())
    })
}

/// A closed stdout (`zfd ... | head`) ends the program quietly, as for
/// other command-line tools, instead of a panic on the next print.
#[allow(unsafe_code)]
fn default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any
    // thread starts; no handler is installed.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    default_sigpipe();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                };
            }
            let text = e.render().to_string();
            let line = text
                .lines()
                .next()
                .unwrap_or("invalid arguments")
                .trim_start_matches("error: ");
            return fail(format!("{line} (see zfd --help)"));
        }
    };
    let r = match cli.command {
        Command::Simulate(a) => simulate(a),
        Command::Scenarios => {
            for k in ScenarioKind::ALL {
                println!(
                    "{:<16} {:>5.1} s  {}",
                    k.name(),
                    k.default_duration(),
                    k.description()
                );
            }
            Ok(())
        }
        Command::Model { action } => cli_model::model(action),
        Command::Calibrate { action } => calibrate(action),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(e),
    }
}
