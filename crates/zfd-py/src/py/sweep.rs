//! `zfd.sweep`'s native side: prepared runs (py/simulate.rs) run for their
//! summaries only, no trace kept, as the JSON rows of `zfd::summary_row`
//! (the summary without its wall-clock figures). `run_summaries` runs many
//! on all cores with the GIL released; `run_summary` one, where an
//! executor's worker calls it (`zfd._sweep_one`). Both give the same text
//! for the same configuration, so the rows are the same bits whatever ran
//! them.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Duration;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::errors::{sim_err, SimulationError};
use super::simulate::PyPreparedRun;

/// The row of a summary (JSON text).
fn row(s: &zfd::Summary) -> PyResult<String> {
    serde_json::to_string(&zfd::summary_row(s)).map_err(|e| SimulationError::new_err(e.to_string()))
}

/// `run`'s configuration for a sweep: no trace; refused if it asks for
/// real-time pacing.
fn sweep_config(run: &PyPreparedRun) -> PyResult<zfd::SimConfig> {
    if run.cfg.realtime {
        return Err(PyValueError::new_err(
            "realtime=True: a sweep does not pace its runs to the wall clock",
        ));
    }
    let mut cfg = run.cfg.clone();
    cfg.trace_decimate = 0;
    Ok(cfg)
}

/// `err` with `prefix` before its message, of the same exception type.
fn prefixed(py: Python<'_>, err: PyErr, prefix: &str) -> PyErr {
    let msg = format!("{prefix}{}", err.value(py));
    PyErr::from_type(err.get_type(py), msg)
}

/// One prepared run's summary row (JSON). Releases the GIL.
#[pyfunction]
pub(super) fn run_summary(py: Python<'_>, run: &Bound<'_, PyPreparedRun>) -> PyResult<String> {
    let cfg = sweep_config(run.get())?;
    let out = py.detach(|| zfd::run(&cfg, None, None)).map_err(sim_err)?;
    row(&out.summary)
}

/// Every prepared run's summary row (JSON), in order, run on all cores
/// with the GIL released. `progress(done, total)` is called from the
/// calling thread as runs finish (at most every 50 ms); Ctrl-C (or an
/// exception in `progress`) cancels the runs not yet started and raises.
/// A run that fails raises its error, `configs[i]: ` before its message.
#[pyfunction]
#[pyo3(signature = (runs, progress = None))]
pub(super) fn run_summaries(
    py: Python<'_>,
    runs: Vec<Bound<'_, PyPreparedRun>>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<Vec<String>> {
    let mut configs = Vec::with_capacity(runs.len());
    for (i, r) in runs.iter().enumerate() {
        configs
            .push(sweep_config(r.get()).map_err(|e| prefixed(py, e, &format!("configs[{i}]: ")))?);
    }
    drop(runs);
    let n = configs.len();
    let done = AtomicUsize::new(0);
    let cancel = AtomicBool::new(false);
    let tick = |d: usize, _n: usize| {
        done.fetch_max(d, Ordering::Relaxed);
    };
    let joined = std::thread::scope(|s| {
        let worker = s.spawn(|| zfd::run_summaries(&configs, None, Some(&tick), Some(&cancel)));
        let mut shown = usize::MAX;
        let mut failure: Option<PyErr> = None;
        loop {
            let finished = worker.is_finished();
            let d = done.load(Ordering::Relaxed);
            let step = py.check_signals().and_then(|()| match &progress {
                Some(f) if d != shown => f.call1((d, n)).map(|_| ()),
                _ => Ok(()),
            });
            shown = d;
            if let Err(e) = step {
                cancel.store(true, Ordering::Relaxed);
                failure = Some(e);
                break;
            }
            if finished {
                break;
            }
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
        }
        let res = py.detach(|| worker.join());
        (res, failure)
    });
    match joined {
        (_, Some(e)) => Err(e),
        (Err(_), None) => Err(SimulationError::new_err("a sweep's worker panicked")),
        (Ok(Err(zfd::SweepError::Run { index, source })), None) => Err(prefixed(
            py,
            sim_err(source),
            &format!("configs[{index}]: "),
        )),
        (Ok(Err(e)), None) => Err(SimulationError::new_err(e.to_string())),
        (Ok(Ok(summaries)), None) => summaries.iter().map(row).collect(),
    }
}
