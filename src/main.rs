//! The `zfd` command line: simulate zero-force drag, list scenarios, show or
//! export the robot model, calibrate. Bad input prints one line on stderr and
//! exits 2. The subcommands live in `cli/` (one file each); this file holds
//! the top level and the dispatch.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;
use cli::calibrate::CalibrateAction;
use cli::log::LogAction;
use cli::model::ModelAction;
use cli::simulate::SimulateArgs;
use zfd::ScenarioKind;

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
    /// How a drag feels to the hand: the run of `zfd simulate` with the
    /// same options, as a table of start-up, RMS and peak effort and the
    /// apparent inertia and damping per joint the hand drives.
    #[command(
        after_help = "Examples:\n  zfd feel\n  zfd feel --mode gravity-friction --startup-comp\n  zfd feel --robot ur10.urdf --drives ur10.drives.json --json"
    )]
    Feel(SimulateArgs),
    /// Run many simulations: a grid, a list or random draws over any
    /// simulate option (gains, payload, mismatch, seed, robot, mode), in
    /// parallel; one CSV row per run with its options and summary.
    Sweep(cli::sweep::SweepArgs),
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
    /// Work on MCAP logs: recover one cut short (FILE.mcap.partial).
    Log {
        #[command(subcommand)]
        action: LogAction,
    },
}

fn fail(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("zfd: error: {msg}");
    ExitCode::from(2)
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

/// A clap error in one line: its first paragraph (the message and, for a
/// missing argument, the indented names under it), without "error: ".
fn clap_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let line = text
        .lines()
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ");
    match line.trim_start_matches("error: ") {
        "" => "invalid arguments".to_string(),
        l => l.to_string(),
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
            return fail(format!("{} (see zfd --help)", clap_line(&e)));
        }
    };
    let r = match cli.command {
        Command::Simulate(a) => match cli::simulate::simulate(a) {
            Ok(outcome) => return outcome.exit_code(),
            Err(e) => Err(e),
        },
        Command::Feel(a) => match cli::simulate::feel(a) {
            Ok(outcome) => return outcome.exit_code(),
            Err(e) => Err(e),
        },
        Command::Sweep(a) => cli::sweep::sweep(a),
        Command::Scenarios => {
            for k in ScenarioKind::ALL {
                println!(
                    "{:<19} {:>5.1} s  {}",
                    k.name(),
                    k.default_duration(),
                    k.description()
                );
            }
            Ok(())
        }
        Command::Model { action } => cli::model::model(action),
        Command::Calibrate { action } => cli::calibrate::calibrate(action),
        Command::Log { action } => cli::log::log(action),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => cli::interrupt::exit_for(&e).unwrap_or_else(|| fail(e)),
    }
}
