//! `zfd calibrate payload`: the payload wizard on the virtual arm
//! (`zfd::identify_payload`), its summary or JSON, and the tool file
//! `--tool` reads back.

use std::path::PathBuf;

use clap::Args;
use zfd::{PayloadIdentification, PayloadOptions};

use crate::cli::interrupt::{Interrupted, Signals};
use crate::cli::{self, Error, RobotArgs};

#[derive(Args, Debug)]
#[command(
    allow_negative_numbers = true,
    after_help = "Examples:\n  zfd calibrate payload --payload 2.0@0,0,0.05 --out tool.json\n  zfd calibrate payload --payload 2.0@0,0,0.05 --log wizard.mcap\n  zfd calibrate payload --from wizard.mcap --json\n  zfd calibrate payload --payload 2.0@0,0,0.05@0.01,0,0,0.01,0,0.005 --inertia --out tool.json\n  zfd simulate --scenario drag-release --payload 2.0@0,0,0.05 --tool tool.json\n\nThe true arm carries --payload; the controller does not know it (or knows --tool as a prior).\nThe wizard visits --poses poses chosen for what they tell of the mass and centre of mass\n(different wrist orientations), sweeps every joint slowly through +-0.06 rad and back at each\n(a sliding joint's friction has a known sign and cancels between the two passes, a joint at rest\nholds anything within its static friction), and fits the torques the model does not explain to\nthe gravity of a point mass at the flange, with standard errors from the fit's residuals. The\ncentre of mass is in the flange frame: the last joint's child link. The inertia is identified\nonly with --inertia (null otherwise): the wrist then follows a finite Fourier trajectory within\nits ranges and velocity limits, and the wrist's torques are fitted to the last body's ten\ninertial parameters (plus friction corrections); the inertia about the COM, in the flange frame\n(ixx, ixy, ixz, iyy, iyz, izz), is written to --out; --from does not identify it. --log records the wizard's run as an MCAP log (every 5th tick, the wizard's\noptions in its metadata); --from identifies from such a log instead of running the wizard (the arm\nis the log's URDF unless --robot names another; the state is the logged estimate, the torque from\nthe logged motor currents). A log that is not a wizard's is refused. docs/payload.md."
)]
pub(crate) struct PayloadArgs {
    /// The arm (the controller's model, without the payload).
    #[command(flatten)]
    robot: RobotArgs,
    /// The load the virtual arm carries: MASS@X,Y,Z (kg; centre of mass in
    /// m, flange frame) or MASS@X,Y,Z@IXX,IXY,IXZ,IYY,IYZ,IZZ.
    #[arg(long, value_name = "MASS@X,Y,Z", allow_hyphen_values = true)]
    payload: Option<zfd_core::Payload>,
    /// The controller's prior model of the load during the wizard (a tool
    /// file); the result is the whole payload either way.
    #[arg(long, value_name = "FILE.json")]
    tool: Option<PathBuf>,
    /// Poses the wizard visits (3 to 64).
    #[arg(long, default_value_t = 8, value_name = "N")]
    poses: usize,
    /// No sensor noise (encoders are still quantised).
    #[arg(long)]
    ideal_sensors: bool,
    /// Seed of the sensor noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Print the identification as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Write the identification as a tool file (JSON; --tool reads it).
    #[arg(long, value_name = "FILE.json")]
    out: Option<PathBuf>,
    /// Also identify the inertia about the COM: after the static poses the
    /// wrist follows an exciting Fourier trajectory (about 11 s more).
    #[arg(long, conflicts_with = "from")]
    inertia: bool,
    /// Record the wizard's run as an MCAP log (--from replays it).
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "from")]
    log: Option<PathBuf>,
    /// Identify from the log of a wizard's run (written by --log) instead
    /// of running the wizard.
    #[arg(
        long,
        value_name = "FILE.mcap",
        conflicts_with_all = ["payload", "tool", "poses", "ideal_sensors", "seed"]
    )]
    from: Option<PathBuf>,
}

/// `zfd calibrate payload`.
pub(crate) fn payload(a: PayloadArgs) -> Result<(), Error> {
    let id = match &a.from {
        Some(path) => from_log(&a, path)?,
        None => wizard(&a)?,
    };
    let js = serde_json::to_string_pretty(&id)?;
    if let Some(path) = &a.out {
        cli::write_atomically(path, format!("{js}\n").as_bytes())?;
    }
    if a.json {
        println!("{js}");
    } else {
        print_summary(&id, a.out.as_deref());
    }
    Ok(())
}

/// `--from`: the arm is the log's URDF unless `--robot` (or `--drives`,
/// `--lock`) names another.
fn from_log(a: &PayloadArgs, path: &std::path::Path) -> Result<PayloadIdentification, Error> {
    let robot = if a.robot.describe() == "paper-arm" {
        None
    } else {
        let r = cli::load(&a.robot)?;
        zfd::check_model(&r)?;
        Some(r)
    };
    Ok(zfd::identify_payload_from_log(path, robot.as_ref())?)
}

/// The live wizard (`--log`: recorded).
fn wizard(a: &PayloadArgs) -> Result<PayloadIdentification, Error> {
    if let Some(p) = &a.log {
        if p.extension().and_then(|e| e.to_str()) != Some("mcap") {
            return Err(format!(
                "--log {}: the log is an MCAP file and its name must end in .mcap",
                p.display()
            )
            .into());
        }
    }
    let robot = cli::load(&a.robot)?;
    zfd::check_model(&robot)?;
    let signals = Signals::install()?;
    let prior = match &a.tool {
        Some(p) => zfd::load_tool(p)?,
        None => zfd_core::Payload::default(),
    };
    let opts = PayloadOptions {
        payload: a.payload.unwrap_or_default(),
        prior,
        poses: a.poses,
        noise: (!a.ideal_sensors).then(zfd::SensorNoise::default),
        seed: a.seed,
        log: a.log.clone(),
        inertia: a.inertia,
        // Ctrl-C stops the wizard and finishes its log
        stop: Some(signals.stop.clone()),
        ..PayloadOptions::default()
    };
    match zfd::identify_payload(&robot, &opts) {
        Err(zfd::CalibError::Interrupted { t }) => {
            let what = match &a.log {
                Some(p) => format!("the log {} holds the run so far", p.display()),
                None => "nothing identified".into(),
            };
            Err(Interrupted(format!(
                "zfd: interrupted by {} at t = {t:.3} s; {what}",
                signals.name()
            ))
            .into())
        }
        r => Ok(r?),
    }
}

fn print_summary(id: &PayloadIdentification, out: Option<&std::path::Path>) {
    let r = &id.identification;
    let from = if r.method == "wizard-log" {
        " (from its log)"
    } else {
        ""
    };
    if r.complete {
        println!(
            "zfd calibrate payload: {} poses, {:.1} s simulated{from}, joints {}",
            r.poses.len(),
            r.duration_s,
            r.joints.join(", ")
        );
    } else {
        println!(
            "zfd calibrate payload: from the log of a run cut short at {:.1} s: {} of its {} poses measured and fitted, joints {}",
            r.duration_s,
            r.poses_measured,
            r.poses.len(),
            r.joints.join(", ")
        );
    }
    println!(
        "  mass                  {:.4} +- {:.4} kg",
        id.mass, id.mass_std
    );
    let c = id.com.map(|x| format!("{:.4}", x)).join(", ");
    let s = id.com_std.map(|x| format!("{:.4}", x)).join(", ");
    println!("  centre of mass        ({c}) +- ({s}) m, flange frame");
    match (id.inertia, id.inertia_std) {
        (Some(i), Some(s)) => {
            let i = i.map(|x| format!("{x:.5}")).join(", ");
            let s = s.map(|x| format!("{x:.5}")).join(", ");
            println!("  inertia about the COM ({i}) +- ({s}) kg*m^2, ixx ixy ixz iyy iyz izz");
        }
        _ => println!("  inertia               not identified (--inertia)"),
    }
    let res: Vec<String> = r.residual_rms.iter().map(|x| format!("{x:.2e}")).collect();
    println!("  residual rms [N*m]    {}", res.join(", "));
    if let Some(p) = out {
        println!("  tool file             {}", p.display());
    }
}
