//! Ctrl-C during a run: SIGINT and SIGTERM raise the run's stop flag (the
//! handler does one atomic store, `signal-hook`), the run stops at its next
//! tick, its log is finished (status `interrupted`, with the summary) and
//! the binary exits with [`EXIT_INTERRUPTED`]. A second signal exits at
//! once (the log then stays `FILE.mcap.partial`: `zfd log recover`).

use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use signal_hook::consts::{SIGINT, SIGTERM};
use signal_hook::flag;
use zfd::StopFlag;

/// Exit code of an interrupted run: 128 + SIGINT, what a shell reports for
/// a command Ctrl-C ended (for SIGTERM too: the run ended the same way).
pub(crate) const EXIT_INTERRUPTED: u8 = 130;

/// How a run of `zfd simulate` (or `zfd feel`) ended, for the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// It ran to the end (exit 0).
    Done,
    /// It ran to the end but `--strict` refuses its result (exit 3).
    Refused,
    /// A signal stopped it; its output so far is written (exit 130).
    Interrupted,
}

impl Outcome {
    /// The binary's exit code.
    pub(crate) fn exit_code(self) -> ExitCode {
        match self {
            Outcome::Done => ExitCode::SUCCESS,
            Outcome::Refused => ExitCode::from(3),
            Outcome::Interrupted => ExitCode::from(EXIT_INTERRUPTED),
        }
    }
}

/// A subcommand's end by a signal, as its error: `main` prints its line
/// (`zfd: interrupted by ...`) as it is and exits with [`EXIT_INTERRUPTED`].
#[derive(Debug)]
pub(crate) struct Interrupted(pub(crate) String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The exit of a subcommand's error: 130 with its line for
/// [`Interrupted`], else `fail`'s.
pub(crate) fn exit_for(e: &crate::cli::Error) -> Option<ExitCode> {
    let i = e.downcast_ref::<Interrupted>()?;
    eprintln!("{i}");
    Some(ExitCode::from(EXIT_INTERRUPTED))
}

/// The handlers of SIGINT and SIGTERM, installed for a run.
pub(crate) struct Signals {
    /// Raised by the first signal.
    pub(crate) stop: StopFlag,
    /// The signal that raised it (0: none yet).
    signal: Arc<AtomicUsize>,
}

impl Signals {
    /// Installs the handlers: the first SIGINT or SIGTERM raises `stop`
    /// (and notes which signal it was), a second one exits with code 130
    /// at once.
    pub(crate) fn install() -> Result<Self, String> {
        let stop = StopFlag::new();
        let signal = Arc::new(AtomicUsize::new(0));
        for sig in [SIGINT, SIGTERM] {
            let failed = |e: std::io::Error| format!("cannot handle signal {sig}: {e}");
            // the exit goes first: it fires only once the flag is raised,
            // i.e. on the second signal
            flag::register_conditional_shutdown(
                sig,
                i32::from(EXIT_INTERRUPTED),
                Arc::clone(stop.as_atomic()),
            )
            .map_err(failed)?;
            flag::register_usize(sig, Arc::clone(&signal), sig as usize).map_err(failed)?;
            flag::register(sig, Arc::clone(stop.as_atomic())).map_err(failed)?;
        }
        Ok(Self { stop, signal })
    }

    /// The name of the signal that stopped the run (`"signal"` if none did).
    pub(crate) fn name(&self) -> &'static str {
        match self.signal.load(Ordering::Relaxed) as i32 {
            SIGINT => "SIGINT",
            SIGTERM => "SIGTERM",
            _ => "signal",
        }
    }
}

/// The line on stderr for a run that `signals` stopped: when, and where
/// its output is.
pub(crate) fn message(
    signals: &Signals,
    s: &zfd::Summary,
    log: Option<&std::path::Path>,
) -> String {
    let what = match log {
        Some(p) => format!("the log {} holds the run so far", p.display()),
        None => "the metrics cover the run so far".into(),
    };
    format!(
        "zfd: interrupted by {} at t = {:.3} s ({} ticks); {what}",
        signals.name(),
        s.duration_s,
        s.ticks
    )
}
