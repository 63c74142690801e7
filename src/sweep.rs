//! Sweeps: many runs of the simulator, each a whole [`SimConfig`], on all
//! cores, their results in the order of their configurations.
//!
//! * [`run_ordered`] is the engine: a job per index on rayon's threads (or
//!   a pool of `threads`), results in index order, progress counted as
//!   jobs finish. `zfd sweep`, `zfd.sweep` and the paper's calibration sweep
//!   ([`crate::sweep()`], `zfd calibrate sweep`, a preset: its grid of two
//!   gains, two runs a cell and its scoring) run on it.
//! * [`run_summaries`] runs configurations and gives their summaries; a
//!   run that fails fails the sweep with its index ([`SweepError::Run`]).
//! * [`summary_row`] is a summary without its wall-clock figures: what a
//!   sweep reports per run, the same bits whatever ran it (the runs are
//!   deterministic per seed; their wall time is not).
//! * [`Grid`] reads a `zfd sweep` GRID file (TOML or JSON) and expands it
//!   into runs; [`Grid::configs`] builds and checks their configurations
//!   before any runs; [`csv_table`] writes the CSV of `zfd sweep`.
//!
//! The GRID format is in docs/sweeps.md.

mod apply;
mod grid;
mod table;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::sim::{run, SimConfig, SimError, Summary};

pub use apply::{RunSpec, OPTION_KEYS};
pub use grid::{Grid, GridError, GridRun, MAX_RUNS};
pub use table::csv_table;

/// The keys of a run's summary that a sweep leaves out of its rows: the
/// wall-clock figures, which differ from one execution to the next.
pub const WALL_CLOCK_KEYS: [&str; 3] = ["wall_time_s", "realtime_factor", "realtime"];

/// Errors of [`run_summaries`] and [`run_ordered`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// Run `index` (from 0, the configuration's position) failed.
    #[error("run {index}: {source}")]
    Run {
        /// The configuration's index.
        index: usize,
        /// Its error.
        #[source]
        source: SimError,
    },
    /// The sweep was cancelled before every run was done.
    #[error("the sweep was cancelled")]
    Cancelled,
    /// The thread pool could not be built.
    #[error("threads: {0}")]
    Threads(String),
}

/// Runs `job(i)` for every `i` in `0..n`, in parallel, and returns the
/// results in index order. `threads`: the size of the pool (`None`:
/// rayon's global pool, one thread per core). `progress(done, n)` is
/// called from the worker threads as jobs finish. A job whose turn comes
/// after `cancel` was set is not run (`None` in its place).
pub fn run_ordered<T: Send>(
    n: usize,
    threads: Option<usize>,
    job: impl Fn(usize) -> T + Sync,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Option<T>>, SweepError> {
    let done = AtomicUsize::new(0);
    let work = || {
        (0..n)
            .into_par_iter()
            .map(|i| {
                if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                    return None;
                }
                let r = job(i);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(f) = progress {
                    f(d, n);
                }
                Some(r)
            })
            .collect::<Vec<_>>()
    };
    match threads {
        None => Ok(work()),
        Some(t) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t.max(1))
                .build()
                .map_err(|e| SweepError::Threads(e.to_string()))?;
            Ok(pool.install(work))
        }
    }
}

/// Runs every configuration (without sink, its trace kept only if its
/// `trace_decimate` asks) and returns the summaries in order. Errors: the
/// first run, by index, that failed ([`SweepError::Run`]); cancelled runs
/// ([`SweepError::Cancelled`]).
pub fn run_summaries(
    configs: &[SimConfig],
    threads: Option<usize>,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Summary>, SweepError> {
    let out = run_ordered(
        configs.len(),
        threads,
        |i| run(&configs[i], None, None).map(|o| o.summary),
        progress,
        cancel,
    )?;
    out.into_iter()
        .enumerate()
        .map(|(index, r)| match r {
            None => Err(SweepError::Cancelled),
            Some(r) => r.map_err(|source| SweepError::Run { index, source }),
        })
        .collect()
}

/// A run's summary as a sweep reports it: its JSON object (the CLI's
/// `simulate --json`) without [`WALL_CLOCK_KEYS`].
pub fn summary_row(s: &Summary) -> serde_json::Map<String, serde_json::Value> {
    let mut m = match serde_json::to_value(s) {
        Ok(serde_json::Value::Object(m)) => m,
        // a struct of plain fields serialises to an object
        _ => serde_json::Map::new(),
    };
    for k in WALL_CLOCK_KEYS {
        m.remove(k);
    }
    m
}
