//! `zfd calibrate sweep | identify | excitation | check`: the paper's gain
//! sweep, identification from a log, excitation design and the comparison
//! of two controller models (the library's `zfd::sweep`, `zfd::identify_log`,
//! `zfd::optimise_excitation`, `zfd::compare_drag`), with the sweep's
//! `A:B:STEP` ranges.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use zfd::SensorNoise;
use zfd_core::Mode;

use crate::cli::{self, Error, RobotArgs};

#[derive(Subcommand, Debug)]
pub(crate) enum CalibrateAction {
    /// The paper's section 4: sweep one joint's Coulomb and viscous
    /// compensation over a grid, run drag-j2 and drag-release for every pair
    /// (in parallel), score effort, target, runaway and jamming. A preset
    /// of the engine `zfd sweep` runs on (docs/sweeps.md), which sweeps any
    /// simulate option.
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
    /// The payload wizard: identify the mass and centre of mass of a load
    /// at the flange on the virtual arm from a few poses, with standard
    /// errors; write a tool file for `zfd simulate --tool`.
    Payload(crate::cli::payload::PayloadArgs),
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
pub(crate) struct SweepArgs {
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
    #[command(flatten)]
    runs: RunArgs,
    /// Write the sweep as CSV.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Print the sweep as JSON on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct IdentifyArgs {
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
    /// Friction model: standard (viscous + Coulomb) | load (also the load
    /// coefficient mu of each joint: Coulomb levels Fc + mu |G_j(q)|, G_j
    /// the model's gravity torque; written into --out as friction.load, and
    /// the compensator uses it). Needs a run whose gravity loads vary, e.g.
    /// `--scenario friction-sweep-load`.
    #[arg(long, default_value = "standard", value_name = "MODEL")]
    friction_model: String,
    /// Predict the torques of another run's log with the identified model.
    #[arg(long, value_name = "OTHER.mcap")]
    validate: Option<PathBuf>,
    /// Print the identification as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct ExcitationArgs {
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
#[command(mut_arg("seed", |a| a.help("Seed")))]
pub(crate) struct CheckArgs {
    /// The controller's model to try (e.g. an identified model file).
    #[arg(long, value_name = "MODEL.json")]
    model: String,
    /// The true arm: `paper-arm`, or a model file.
    #[arg(long, default_value = "paper-arm")]
    robot: String,
    /// Compensation mode.
    #[arg(long, default_value = "full")]
    mode: String,
    #[command(flatten)]
    runs: RunArgs,
}

/// `zfd calibrate ...`.
pub(crate) fn calibrate(action: CalibrateAction) -> Result<(), Error> {
    match action {
        CalibrateAction::Sweep(a) => sweep(a),
        CalibrateAction::Identify(a) => identify(a),
        CalibrateAction::Excitation(a) => excitation(a),
        CalibrateAction::Check(a) => check(a),
        CalibrateAction::Payload(a) => crate::cli::payload::payload(a),
    }
}

/// The noise and seed of the runs of `sweep` and `check`.
#[derive(Args, Debug)]
pub(crate) struct RunArgs {
    /// No sensor noise.
    #[arg(long)]
    ideal_sensors: bool,
    /// Seed of the runs.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

impl RunArgs {
    /// The runs' sensor noise: none with `--ideal-sensors`.
    fn noise(&self) -> Option<SensorNoise> {
        (!self.ideal_sensors).then(SensorNoise::default)
    }
}

fn parse_mode(s: &str) -> Result<Mode, zfd_core::UnknownName> {
    s.parse()
}

/// `zfd calibrate sweep`: the grid of gains, the sweep (with a progress bar
/// on a terminal), its CSV and its summary or JSON.
fn sweep(a: SweepArgs) -> Result<(), Error> {
    let robot = cli::load(&a.robot)?;
    zfd::check_model(&robot)?;
    let mode = parse_mode(&a.mode)?;
    if a.joint == 0 || a.joint > robot.dof() {
        return Err(format!(
            "--joint {} does not exist (joints are numbered 1..{})",
            a.joint,
            robot.dof()
        )
        .into());
    }
    let mut opts = zfd::SweepOptions::new(mode);
    opts.joint = a.joint - 1;
    opts.noise = a.runs.noise();
    opts.seed = a.runs.seed;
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
        parse_range(&a.coulomb).map_err(|e| format!("--coulomb: {e}"))?,
        f.coulomb_positive,
        "Coulomb level",
    )?;
    opts.viscous_gains = to_gain(
        parse_range(&a.viscous).map_err(|e| format!("--viscous: {e}"))?,
        f.viscous,
        "viscous coefficient",
    )?;
    let total = opts.coulomb_gains.len() * opts.viscous_gains.len();
    let bar = cli::progress_bar(
        total,
        "{spinner} sweep {pos}/{len} pairs [{bar:40}] eta {eta}",
    );
    let tick = |d: usize, _t: usize| {
        if let Some(pb) = &bar {
            pb.set_position(d as u64);
        }
    };
    let res = zfd::sweep(&robot, &opts, Some(&tick));
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    let res = res?;
    if let Some(p) = &a.out {
        cli::write_atomically(p, res.to_csv().as_bytes())?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&res)?);
    } else {
        print!("{}", res.summary_text());
        if let Some(p) = &a.out {
            println!("  csv: {}", p.display());
        }
    }
    Ok(())
}

/// `zfd calibrate identify`: the fit from the log, its validation on
/// another log, the identified model file, the report or JSON.
fn identify(a: IdentifyArgs) -> Result<(), Error> {
    let robot = cli::load(&a.robot)?;
    let state = match a.state.as_str() {
        "auto" => None,
        s => Some(s.parse::<zfd::StateSource>()?),
    };
    let opts = zfd::IdentifyOptions {
        parameters: a.params.parse()?,
        min_speed: a.min_speed,
        asymmetric_coulomb: !a.symmetric,
        stribeck_velocity: a.stribeck_velocity,
        friction_model: a.friction_model.parse()?,
        ..zfd::IdentifyOptions::default()
    };
    let (ident, info) = zfd::identify_log(&a.from, &robot, &opts, state)?;
    let validation = match &a.validate {
        Some(p) => {
            let (recs, _) = zfd::read_records(p, &robot)?;
            Some(ident.validate(&recs, &robot)?)
        }
        None => None,
    };
    if let Some(out) = &a.out {
        let mf = ident.model_file(&robot)?;
        cli::write_atomically(out, mf.to_json_string().as_bytes())?;
    }
    if a.json {
        let mut v = zfd::identification_json(&ident, &robot);
        if let (serde_json::Value::Object(m), Some(val)) = (&mut v, &validation) {
            m.insert("validation".into(), serde_json::to_value(val)?);
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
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

/// `zfd calibrate excitation`: the designed trajectory's coefficients.
fn excitation(a: ExcitationArgs) -> Result<(), Error> {
    let robot = cli::load(&a.robot)?;
    let opts = zfd::ExcitationOptions {
        seed: a.seed,
        iterations: a.iterations,
        harmonics: a.harmonics,
        ..zfd::ExcitationOptions::default()
    };
    let (traj, cond) = zfd::optimise_excitation(&robot, &opts)?;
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

/// `zfd calibrate check`: drag-j2's effort with the true and the other model.
fn check(a: CheckArgs) -> Result<(), Error> {
    let plant = cli::load_robot(&a.robot)?;
    let model = cli::load_robot(&a.model)?;
    let mode = parse_mode(&a.mode)?;
    let (t, m) = zfd::compare_drag(&plant, &model, mode, a.runs.noise(), a.runs.seed)?;
    println!(
        "zfd calibrate check: drag-j2 in {} mode on {}",
        mode.name(),
        a.robot
    );
    for (name, s) in [("true model", &t), (a.model.as_str(), &m)] {
        println!(
            "  {:<28} effort rms {:.4} N*m, peak {:.3} N*m, reached {}, runaway {}",
            name,
            s.effort_rms.unwrap_or(f64::NAN),
            s.effort_peak.unwrap_or(f64::NAN),
            if s.reached_target { "yes" } else { "NO" },
            if s.runaway { "DETECTED" } else { "no" }
        );
    }
    println!(
        "  effort ratio {:.4}",
        m.effort_rms.unwrap_or(f64::NAN) / t.effort_rms.unwrap_or(f64::NAN).max(1e-300)
    );
    Ok(())
}

/// Gains of a `A:B:STEP` range, inclusive of `B` within rounding.
pub fn parse_range(spec: &str) -> Result<Vec<f64>, String> {
    let parts: Vec<&str> = spec.split(':').collect();
    let num = |s: &str| -> Result<f64, String> {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("range {spec:?}: {s:?} is not a number"))
    };
    match parts.as_slice() {
        [a] => Ok(vec![num(a)?]),
        [a, b, st] => {
            let (a, b, st) = (num(a)?, num(b)?, num(st)?);
            if st <= 0.0 || b < a {
                return Err(format!("range {spec:?}: need A <= B and STEP > 0"));
            }
            let k = ((b - a) / st + 1e-9).floor() as usize;
            if k > 10_000 {
                return Err(format!("range {spec:?}: more than 10000 values"));
            }
            Ok((0..=k).map(|i| a + st * i as f64).collect())
        }
        _ => Err(format!(
            "range {spec:?}: expected A:B:STEP or a single value"
        )),
    }
}
