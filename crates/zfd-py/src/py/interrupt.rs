//! Ctrl-C during a long call: [`interruptible`] runs the work on a worker
//! thread with the GIL released while the calling thread checks Python's
//! signals every [`POLL`]; a pending exception (KeyboardInterrupt from
//! SIGINT) raises the work's [`StopFlag`], the work ends at its next step,
//! and the exception is raised in place of its result.
//!
//! The check must run on the thread that called (Python runs signal
//! handlers on the main thread only), and that thread must not hold the GIL
//! while the work runs: hence the worker thread, rather than a check from
//! the work's own loop.

use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use pyo3::prelude::*;
use zfd::StopFlag;

/// How often the calling thread looks for a pending signal: the bound of
/// the time from Ctrl-C to KeyboardInterrupt, less the work's own time to
/// stop (one tick of a run, one record of a log). Reattaching the GIL to
/// check costs about a microsecond.
const POLL: Duration = Duration::from_millis(10);

/// Runs `work` on a worker thread, the GIL released, checking Python's
/// signals every [`POLL`] meanwhile. On a pending exception (e.g.
/// KeyboardInterrupt), raises `stop` (which `work` must read to end
/// early), waits for `work` and returns the exception; else `work`'s
/// result. A panic of `work` resumes on the calling thread (pyo3 turns it
/// into a `PanicException`).
pub(super) fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &StopFlag,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let mut pending: Option<PyErr> = None;
    let result = py.detach(|| {
        std::thread::scope(|s| {
            let (done, finished) = channel::<()>();
            let worker = std::thread::Builder::new()
                .name("zfd-run".into())
                .spawn_scoped(s, move || {
                    let r = work();
                    let _ = done.send(());
                    r
                })
                .expect("a thread for the run");
            loop {
                match finished.recv_timeout(POLL) {
                    Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                    Err(RecvTimeoutError::Timeout) if pending.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            pending = Some(e);
                            stop.request();
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                }
            }
            worker.join()
        })
    });
    let result = result.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
    match pending {
        Some(e) => Err(e),
        None => Ok(result),
    }
}
