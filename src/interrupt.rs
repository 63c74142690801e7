//! Stopping a run early: [`StopFlag`], the request that a signal handler
//! (the CLI's SIGINT and SIGTERM) or Python's signal check (`zfd.simulate`
//! on Ctrl-C) raises and the run's loop reads.
//!
//! A run given a flag ([`SimConfig::stop`](crate::SimConfig::stop)) reads it
//! every 16th tick (one relaxed atomic load: 1.6 ms of a real-time run);
//! once it is raised, the run stops there and returns what it has so far,
//! its summary marked
//! [`interrupted`](crate::Summary::interrupted) (and never
//! [`reached_target`](crate::Summary::reached_target)).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// What [`Summary::stopped_by`](crate::Summary::stopped_by) says of a run
/// stopped by its [`StopFlag`] (unless a safety reaction stopped it first).
pub const STOPPED_BY_INTERRUPT: &str = "interrupted";

/// A shared request to stop a run: clones share one flag. Raising it is
/// one atomic store, safe from a signal handler
/// ([`StopFlag::as_atomic`] hands the flag to `signal-hook`-style
/// registrations).
#[derive(Clone, Debug, Default)]
pub struct StopFlag(Arc<AtomicBool>);

/// Two flags are equal when they are one flag (clones of each other).
impl PartialEq for StopFlag {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl StopFlag {
    /// A flag not raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the runs that hold this flag to stop.
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether a stop was asked for.
    #[inline]
    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// The flag itself, for a signal handler that stores `true` into it.
    pub fn as_atomic(&self) -> &Arc<AtomicBool> {
        &self.0
    }
}
