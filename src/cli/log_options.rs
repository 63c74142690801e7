//! The log options of `zfd simulate` besides `--out` and `--decimate`:
//! encoding, compression, the rates of the other channels, the log's start
//! time, the live view; their translation into [`LogOptions`], and the
//! opening of the run's logger.

use std::path::Path;

use clap::Args;
use zfd::{LogCompression, LogFormat, LogOptions, McapLogger, RunInfo, WhenFull};
use zfd_core::Robot;

use super::Error;

/// Default rate of zfd's own channels \[Hz\]: every channel at every tick
/// is about 11 MB per simulated second, this keeps a default log near 3.
const DIAG_RATE_HZ: f64 = 1000.0;

/// Default rate of `/tf` \[Hz\]: enough to view.
const TF_RATE_HZ: f64 = 100.0;

/// How the log is written (with `--out`).
#[derive(Args, Debug, Clone)]
pub(crate) struct LogArgs {
    /// Message encoding of the log: protobuf (Foxglove's own schemas,
    /// compact) or json (the same fields as text, about 2x larger).
    #[arg(long, default_value = "protobuf", value_name = "protobuf|json", value_parser = parse_format)]
    log_format: LogFormat,
    /// Chunk compression of the log: lz4 (fast to read), zstd (about 13 %
    /// smaller, slower to read) or none.
    #[arg(long, default_value = "lz4", value_name = "lz4|zstd|none", value_parser = parse_compression)]
    compression: LogCompression,
    /// Rate of the link poses on /tf [Hz] (for viewing; 0 leaves /tf out,
    /// Foxglove then poses the arm from /joint_states and the URDF). It
    /// must divide the logged rate (10 kHz / --decimate), e.g. 50, 100 or
    /// 1000. Default: 100, or the next lower rate that divides the logged
    /// rate.
    #[arg(long, value_name = "HZ")]
    tf_rate: Option<f64>,
    /// Rate of zfd's own channels (/joint_estimate, /compensator, /motors,
    /// /operator) [Hz], or `all` for every logged tick (about 11 MB per
    /// simulated second instead of 3); 0 leaves them out. It must divide the
    /// logged rate. Default: 1000, or the next lower rate that divides the
    /// logged rate. /joint_states is logged at every logged tick whatever
    /// this is.
    #[arg(long, value_name = "HZ|all")]
    diag_rate: Option<String>,
    /// Log time of the run's start, RFC 3339 (e.g.
    /// 2026-01-01T00:00:00Z): each message's log time is this plus its
    /// simulated time, so the same seed gives the same file. Default: the
    /// wall clock when the run starts.
    #[arg(long, value_name = "RFC3339", value_parser = parse_start)]
    log_start: Option<u64>,
    /// When the log's writer falls behind and its queue (0.2 s of ticks) is
    /// full: drop the ticks and count them (the loop never waits; the
    /// summary's log_dropped_ticks says how many), or wait for room
    /// (nothing lost, the run slows down). Default: drop with --realtime,
    /// wait without (a run off the wall clock loses only time by waiting).
    #[arg(long, value_name = "drop|wait", value_parser = parse_when_full)]
    log_when_full: Option<WhenFull>,
    /// Serve the run live, as it goes, to Foxglove (Open connection,
    /// Foxglove WebSocket, ws://ADDR) on ADDR (default 127.0.0.1:8765; port
    /// 0 picks a free one): the channels of the log, with or without --out.
    /// Best with --realtime (a faster run streams what a viewer can take:
    /// the rest is dropped and counted). docs/logs.md, Live view.
    #[cfg(feature = "live")]
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = "127.0.0.1:8765")]
    live: Option<String>,
    /// With --live: wait up to SECONDS for a first client (e.g. Foxglove)
    /// to connect before the run starts (the run starts anyway then).
    #[cfg(feature = "live")]
    #[arg(long, value_name = "SECONDS")]
    live_wait: Option<f64>,
}

fn parse_when_full(s: &str) -> Result<WhenFull, String> {
    s.parse()
        .map_err(|_| format!("{s:?}: expected drop or wait"))
}

fn parse_format(s: &str) -> Result<LogFormat, String> {
    s.parse()
        .map_err(|_| format!("{s:?}: expected protobuf or json"))
}

fn parse_compression(s: &str) -> Result<LogCompression, String> {
    s.parse()
        .map_err(|_| format!("{s:?}: expected lz4, zstd or none"))
}

/// An RFC 3339 time as ns since the Unix epoch (1970 or later).
fn parse_start(s: &str) -> Result<u64, String> {
    let t = time::OffsetDateTime::parse(s, &time::format_description::well_known::Rfc3339)
        .map_err(|e| format!("{s:?}: not an RFC 3339 time such as 2026-01-01T00:00:00Z ({e})"))?;
    u64::try_from(t.unix_timestamp_nanos())
        .map_err(|_| format!("{s:?}: before 1970, which a log time cannot hold"))
}

impl LogArgs {
    /// The run's logger: the MCAP file `out`, the live view of `--live`,
    /// both, or none. The live view starts first (a bad address or a port
    /// in use leaves no file), says where it is on stderr, and waits for a
    /// first client if `--live-wait` asks.
    pub(crate) fn open(
        &self,
        out: Option<&Path>,
        robot: &Robot,
        info: &RunInfo,
        opts: LogOptions,
    ) -> Result<Option<McapLogger>, Error> {
        #[cfg(feature = "live")]
        if self.live.is_none() && self.live_wait.is_some() {
            return Err("--live-wait waits for a client of the live view: it needs --live".into());
        }
        #[cfg(feature = "live")]
        if let Some(addr) = &self.live {
            let wait =
                match self.live_wait {
                    Some(w) => Some(std::time::Duration::try_from_secs_f64(w).map_err(|_| {
                        format!("--live-wait {w}: expected a number of seconds >= 0")
                    })?),
                    None => None,
                };
            let l = McapLogger::create_live(out, addr, robot, info, opts)?;
            if let Some(server) = l.live() {
                eprintln!(
                    "zfd: live view on ws://{} (Foxglove: Open connection)",
                    server.local_addr()
                );
                if let Some(w) = wait {
                    if !server.wait_for_client(w) {
                        eprintln!(
                            "zfd: live view: no client after {} s, running",
                            w.as_secs_f64()
                        );
                    }
                }
            }
            return Ok(Some(l));
        }
        match out {
            Some(path) => Ok(Some(McapLogger::create(path, robot, info, opts)?)),
            None => Ok(None),
        }
    }

    /// The log options for a loop at `rate_hz` logging every `decimate`-th
    /// tick (`realtime`: paced to the wall clock); an error names the option
    /// and says what would do.
    pub(crate) fn options(
        &self,
        rate_hz: f64,
        decimate: u32,
        realtime: bool,
    ) -> Result<LogOptions, String> {
        let logged = rate_hz / f64::from(decimate.max(1));
        let every = |name: &str, hz: f64| -> Result<u32, String> {
            if hz == 0.0 {
                return Ok(0);
            }
            let k = logged / hz;
            let ok = hz.is_finite() && hz > 0.0 && k >= 1.0 && (k - k.round()).abs() < 1e-9;
            if !ok {
                return Err(format!(
                    "--{name} {hz}: must divide the logged rate {} Hz (the control rate / \
                     --decimate) and be at most it, e.g. {} or {}",
                    short(logged),
                    short(logged / 100.0),
                    short(logged / 10.0)
                ));
            }
            Ok(k.round() as u32 * decimate.max(1))
        };
        // a default rate: the highest rate up to `hz` that divides the logged one
        let default = |hz: f64| (logged / hz).ceil().max(1.0) as u32 * decimate.max(1);
        let diag_decimate = match self.diag_rate.as_deref() {
            None => default(DIAG_RATE_HZ),
            Some(s) if s.eq_ignore_ascii_case("all") => decimate,
            Some(s) => {
                let hz: f64 = s
                    .parse()
                    .map_err(|_| format!("--diag-rate {s:?}: expected a rate in Hz or `all`"))?;
                every("diag-rate", hz)?
            }
        };
        let tf_decimate = match self.tf_rate {
            None => default(TF_RATE_HZ),
            Some(hz) => every("tf-rate", hz)?,
        };
        Ok(LogOptions {
            decimate,
            diag_decimate,
            tf_decimate,
            format: self.log_format,
            compression: self.compression,
            start_ns: self.log_start,
            when_full: self.log_when_full.unwrap_or(if realtime {
                WhenFull::Drop
            } else {
                WhenFull::Wait
            }),
        })
    }
}

/// A rate for a message: at most three decimals, no trailing zeros.
fn short(hz: f64) -> String {
    let s = format!("{hz:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
