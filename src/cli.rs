//! The `zfd` command line's subcommands, one file each (`simulate`,
//! `calibrate`, `model`), and what they share: the robot options and the
//! loading of the robot, the subcommands' error, the writing of an output
//! file.

use std::io::{IsTerminal as _, Write as _};
use std::path::Path;

use clap::Args;
use zfd::RobotSpec;
use zfd_core::{AutoDriveReport, Robot};

pub(crate) mod calibrate;
pub(crate) mod feel;
pub(crate) mod interrupt;
pub(crate) mod log;
pub(crate) mod log_options;
pub(crate) mod model;
pub(crate) mod payload;
pub(crate) mod simulate;
pub(crate) mod sweep;

// The doc comments of the CLI's types are its help texts (see main.rs): no
// rustdoc escapes in them; tests/cli_help.rs checks every --help.

/// A subcommand's error: `main` prints its one line as `zfd: error: ...`
/// and exits with code 2. Every error of the library converts into it with
/// `?`, and so does a `String` (the CLI's own messages).
pub(crate) type Error = Box<dyn std::error::Error>;

/// The robot options shared by `simulate`, `model` and `calibrate`.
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

fn parse_locks(s: &str) -> Result<Locks, zfd::LoadError> {
    zfd::parse_lock(s).map(Locks)
}

impl RobotArgs {
    /// The robot as the flags named it, for a log's options:
    /// `--robot` alone when nothing else was given.
    pub(crate) fn describe(&self) -> String {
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

/// The robot of a bare `--robot`-like option (`--plant`, `calibrate check`).
pub(crate) fn load_robot(spec: &str) -> Result<Robot, zfd::LoadError> {
    load_spec(&RobotSpec::new(spec))
}

/// Loads the robot of `args`.
pub(crate) fn load(args: &RobotArgs) -> Result<Robot, zfd::LoadError> {
    load_spec(&args.spec())
}

/// [`zfd::load_robot_with_report`], printing what the loader accepted with
/// a remark as `zfd: warning: ...` lines and what `--drives auto` chose, on
/// stderr (stdout stays the command's output).
pub(crate) fn load_spec(spec: &RobotSpec) -> Result<Robot, zfd::LoadError> {
    let (robot, report) = zfd::load_robot_with_report(spec)?;
    for w in robot.warnings() {
        eprintln!("zfd: warning: {}: {w}", spec.model);
    }
    if let Some(r) = report {
        print_auto(&r);
    }
    Ok(robot)
}

/// A progress bar of `total` `what` on stderr, on a terminal only (`None`
/// elsewhere: a sweep piped or logged prints no bar).
pub(crate) fn progress_bar(total: usize, template: &str) -> Option<indicatif::ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let pb = indicatif::ProgressBar::new(total as u64);
        pb.set_style(
            indicatif::ProgressStyle::with_template(template)
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb
    })
}

/// The `--drives auto` table, on stderr.
fn print_auto(r: &AutoDriveReport) {
    eprint!("{}", r.table());
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a
/// rename over `path` ([`tempfile::NamedTempFile::persist`]), so that an
/// error never leaves a half-written file (the temporary file is removed).
/// Errors name `path`, the user's name, never the temporary file's. The
/// file's mode is what [`std::fs::File::create`] gives (0666 less the umask).
pub(crate) fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let named = |e: std::io::Error| format!("{}: {}", path.display(), without_path(e));
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".zfd-").suffix(".partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir).map_err(named)?;
    tmp.as_file_mut().write_all(bytes).map_err(named)?;
    tmp.as_file().sync_all().map_err(named)?;
    tmp.persist(path).map_err(|e| named(e.error))?;
    Ok(())
}

/// An I/O error without the temporary file's path that `tempfile` appends
/// to its errors (`... at path "/dir/.zfd-XXXXXX.partial"`).
fn without_path(e: std::io::Error) -> String {
    let text = e.to_string();
    match text.find(" at path ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}
