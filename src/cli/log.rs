//! `zfd log`: what to do with a log file. `zfd log recover` makes a log cut
//! short (`FILE.mcap.partial`, left by a crash or a kill) a readable MCAP
//! file again.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};

use crate::cli::Error;

#[derive(Subcommand, Debug)]
pub(crate) enum LogAction {
    /// Make a log cut short (FILE.mcap.partial) a valid MCAP file again.
    ///
    /// A log left by a crash, a kill or a full disk becomes a file that
    /// Foxglove and zfd read: every complete chunk kept, the chunk it was
    /// cut inside dropped.
    #[command(
        after_help = "Examples:\n  zfd log recover run.mcap.partial                 # writes run.mcap\n  zfd log recover run.mcap.partial --out fixed.mcap\n\nA run that zfd simulate stops itself (the end, an error, Ctrl-C) finishes its log; only a\nprocess killed outright (a second Ctrl-C, SIGKILL, a crash, a power cut) leaves FILE.mcap.partial.\nThe header, schemas, channels, attachments, metadata and every complete chunk are kept as\nthey were (ids, message bytes, log times, sequence numbers); the summary section and the\nindexes are written anew, and a metadata record zfd.recovered says what was kept and dropped.\nThe output is written to a temporary file and renamed when complete: an error writes nothing."
    )]
    Recover(RecoverArgs),
}

#[derive(Args, Debug)]
pub(crate) struct RecoverArgs {
    /// The log cut short (e.g. run.mcap.partial; any MCAP file will do).
    #[arg(value_name = "FILE.partial")]
    input: PathBuf,
    /// Where to write the recovered log (default: the input's name without
    /// .partial).
    #[arg(long, value_name = "FILE.mcap")]
    out: Option<PathBuf>,
    /// Replace the output file if it exists.
    #[arg(long)]
    force: bool,
}

/// Runs a `zfd log` subcommand.
pub(crate) fn log(action: LogAction) -> Result<(), Error> {
    match action {
        LogAction::Recover(a) => recover(&a),
    }
}

/// `zfd log recover`: the recovered file written, one line on what was
/// kept and dropped.
fn recover(a: &RecoverArgs) -> Result<(), Error> {
    let out = match &a.out {
        Some(p) => p.clone(),
        None => default_output(&a.input)?,
    };
    if !a.force && out.exists() {
        return Err(format!(
            "{} exists: give --force to replace it, or --out another name",
            out.display()
        )
        .into());
    }
    let s = zfd::recover_log(&a.input, &out, a.force)?;
    let plural = |n: u64, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    let mut dropped = vec![plural(s.chunks_dropped, "chunk")];
    if s.messages_dropped > 0 {
        dropped.push(format!(
            "{} of channels lost with them",
            plural(s.messages_dropped, "message")
        ));
    }
    println!(
        "zfd log recover: {} -> {}: kept {} ({}), {} metadata, {}; dropped {} ({} bytes; the input {})",
        a.input.display(),
        s.path.display(),
        plural(s.chunks_kept, "chunk"),
        plural(s.messages, "message"),
        s.metadata,
        plural(s.attachments, "attachment"),
        dropped.join(", "),
        s.bytes_dropped,
        s.end,
    );
    Ok(())
}

/// `run.mcap.partial` -> `run.mcap`; an input not named `.partial` needs `--out`.
fn default_output(input: &Path) -> Result<PathBuf, String> {
    let name = input.as_os_str().to_string_lossy();
    match name.strip_suffix(".partial") {
        Some(stem) if !stem.is_empty() && !stem.ends_with('/') => Ok(PathBuf::from(stem)),
        _ => Err(format!(
            "{}: the name does not end in .partial: give --out for the recovered file",
            input.display()
        )),
    }
}
