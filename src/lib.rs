//! # zfd: zero-force drag of a collaborative arm, in simulation
//!
//! The root crate joins the arm ([`zfd_core`]) and its motors
//! ([`zfd_pmsm`]) into a 10 kHz virtual-hardware control loop.
#![deny(missing_docs)]

mod mcap_log;
mod record;

pub use mcap_log::{read_log, LogError, LogOptions, LogStats, LoggedRun, McapLogger, RunInfo};
pub use record::{JointArray, TermsRecord, TickRecord, MAX_JOINTS};
