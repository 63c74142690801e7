//! `zfd model show | export | export-urdf`: print or write the robot model
//! (any `--robot`, with `--drives` and `--lock`).

use std::path::PathBuf;

use clap::{Subcommand, ValueEnum};
use zfd_core::Robot;

use crate::cli::{load, write_atomically};
use crate::cli::{Error, RobotArgs};

#[derive(Subcommand, Debug)]
pub(crate) enum ModelAction {
    /// Print the model: joints, limits, friction, drive trains (with where
    /// each came from), motors, mass.
    Show {
        #[command(flatten)]
        robot: RobotArgs,
    },
    /// Write the model as a JSON model file (reads back with --robot
    /// FILE.json to the same model, bit for bit) or as URDF.
    Export {
        #[command(flatten)]
        robot: RobotArgs,
        /// Output format (default: from the --out extension, .json or .urdf).
        #[arg(long, value_enum)]
        format: Option<Format>,
        /// Output file (default: stdout; the line saying what was written
        /// then goes to stderr).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write the model as URDF (the same as `export --format urdf`).
    ExportUrdf {
        #[command(flatten)]
        robot: RobotArgs,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// What `model export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    /// The JSON model file (MDH form for an MDH arm, tree form otherwise).
    Json,
    /// URDF.
    Urdf,
}

/// `zfd model ...`.
pub(crate) fn model(action: ModelAction) -> Result<(), Error> {
    match action {
        ModelAction::Show { robot } => {
            show(&load(&robot)?);
            Ok(())
        }
        ModelAction::Export { robot, format, out } => {
            let format = match (format, &out) {
                (Some(f), _) => f,
                (None, Some(p)) => match p
                    .extension()
                    .and_then(|e| e.to_str())
                    .map(str::to_ascii_lowercase)
                    .as_deref()
                {
                    Some("json") => Format::Json,
                    Some("urdf") | Some("xml") => Format::Urdf,
                    _ => {
                        return Err(format!(
                            "--out {}: say the format with --format json|urdf",
                            p.display()
                        )
                        .into())
                    }
                },
                (None, None) => {
                    return Err(
                        "model export: give --format json|urdf (or --out FILE.json|FILE.urdf)"
                            .into(),
                    )
                }
            };
            export(&load(&robot)?, format, out)
        }
        ModelAction::ExportUrdf { robot, out } => export(&load(&robot)?, Format::Urdf, out),
    }
}

fn export(r: &Robot, format: Format, out: Option<PathBuf>) -> Result<(), Error> {
    let (text, name) = match format {
        Format::Json => {
            let mut t = r.to_model_file().to_json_string();
            t.push('\n');
            (t, "json")
        }
        Format::Urdf => (r.to_urdf(), "urdf"),
    };
    let line = |dest: &str| {
        format!(
            "zfd model export: wrote {dest} ({name}, model {}, {} moving joints, {} bytes)",
            r.name(),
            r.dof(),
            text.len()
        )
    };
    match out {
        None => {
            print!("{text}");
            eprintln!("{}", line("to stdout"));
        }
        Some(p) => {
            write_atomically(&p, text.as_bytes())?;
            println!("{}", line(&p.display().to_string()));
        }
    }
    Ok(())
}

/// `zfd model show`: columns sized to the longest joint and motor names.
fn show(r: &Robot) {
    println!(
        "model {} : {} joints, moving mass {:.3} kg, gravity {:?} m/s^2",
        r.name(),
        r.dof(),
        r.total_mass(),
        r.gravity()
    );
    let wj = r
        .joint_names()
        .iter()
        .map(String::len)
        .max()
        .unwrap_or(0)
        .max(5);
    let wm = r
        .drive()
        .iter()
        .filter_map(|d| d.motor.as_ref().map(String::len))
        .max()
        .unwrap_or(0)
        .max(5);
    println!(
        "  {:<wj$} {:>9} {:>17} {:>8} {:>8} {:>8} {:>8} {:>7} {:>8}  {:<wm$}  drive from",
        "joint", "type", "limits [rad]", "v [r/s]", "tau[Nm]", "Fv", "Fc", "r", "Jm", "motor",
    );
    let types = r.joint_types();
    // the friction's load term, where the model has one
    let loads: Vec<(usize, f64)> = (0..r.dof())
        .map(|j| (j, r.friction()[j].load))
        .filter(|&(_, mu)| mu != 0.0)
        .collect();
    for (j, name) in r.joint_names().iter().enumerate() {
        let l = r.limits()[j];
        let f = r.friction()[j];
        let d = &r.drive()[j];
        println!(
            "  {:<wj$} {:>9} {:>8.3} {:>8.3} {:>8.2} {:>8.1} {:>8.3} {:>8.3} {:>7.1} {:>8.1e}  {:<wm$}  {}",
            name,
            format!("{:?}", types[j]).to_lowercase(),
            l.lower,
            l.upper,
            l.velocity,
            l.effort,
            f.viscous,
            f.coulomb_positive,
            d.gear_ratio,
            d.rotor_inertia,
            d.motor.as_deref().unwrap_or("-"),
            r.drive_source()[j].name()
        );
    }
    if !loads.is_empty() {
        let list: Vec<String> = loads
            .iter()
            .map(|&(j, mu)| format!("{} {}", r.joint_names()[j], short(mu)))
            .collect();
        println!(
            "  friction load term mu (Coulomb level Fc + mu |G_j(q)|): {}",
            list.join(", ")
        );
    }
    for (name, m) in r.motors() {
        println!(
            "  motor {name}: {} pole pairs, Rs {} ohm, Ld {} H, Lq {} H, psi {} Wb, rated {} A, max {} A, bus {} V",
            m.pole_pairs,
            short(m.rs),
            short(m.ld),
            short(m.lq),
            short(m.flux_linkage),
            short(m.rated_current),
            short(m.max_current),
            short(m.dc_bus_voltage)
        );
    }
}

/// A value as given when that is short (`0.26`), else to 4 significant
/// digits (what `--drives auto` computes).
fn short(x: f64) -> String {
    let s = format!("{x}");
    if s.len() <= 8 {
        s
    } else {
        format!("{x:.4e}")
    }
}
