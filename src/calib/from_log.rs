//! Identification from a run's MCAP log: reading its records and checking
//! them against the model (joints, channels), and the state source that
//! follows the run.

use std::path::Path;

use serde::Serialize;
use zfd_core::Robot;

use super::identify::{identify, Identification, IdentifyOptions, StateSource};
use super::CalibError;
use crate::log::read_log;
use zfd_control::TickRecord;

/// Reads a log and identifies from it ([`identify`]). With `state = None`
/// the state source follows the run: the true state for an
/// `--ideal-sensors` run (as the log's `zfd.run` options say), the
/// estimates otherwise.
///
/// Errors, besides those of [`identify`]: [`CalibError::Log`] if the file is
/// not a readable zfd MCAP log, [`CalibError::MissingChannel`] if it lacks
/// `/joint_estimate` (estimated state) or `/operator`, and
/// [`CalibError::JointMismatch`] if its joints are not the model's.
pub fn identify_log(
    path: &Path,
    robot: &Robot,
    opts: &IdentifyOptions,
    state: Option<StateSource>,
) -> Result<(Identification, LoggedRunInfo), CalibError> {
    let (recs, info) = read_records(path, robot)?;
    let mut o = opts.clone();
    o.state = state.unwrap_or(if info.ideal_sensors {
        StateSource::True
    } else {
        StateSource::Estimated
    });
    if o.state != StateSource::True && !info.topics.iter().any(|t| t == "/joint_estimate") {
        return Err(CalibError::MissingChannel {
            path: path.to_path_buf(),
            topic: "/joint_estimate".into(),
            why: "the estimated state",
        });
    }
    Ok((identify(&recs, robot, &o)?, info))
}

/// What [`read_records`] learnt about a log besides its records.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LoggedRunInfo {
    /// Scenario of the run.
    pub scenario: String,
    /// Whether the run had ideal sensors.
    pub ideal_sensors: bool,
    /// Channels (topics) in the file.
    pub topics: Vec<String>,
    /// Records read that have every channel (the ticks identification uses).
    pub records: usize,
}

/// Reads a log's records for identification and checks them against the
/// model: the joints must be the model's, and the file must have the
/// `/joint_states` and `/operator` channels.
pub fn read_records(
    path: &Path,
    robot: &Robot,
) -> Result<(Vec<TickRecord>, LoggedRunInfo), CalibError> {
    let run = read_log(path)?;
    let topics = channel_topics(path);
    for (topic, why) in [
        ("/joint_states", "positions, velocities and joint torques"),
        ("/operator", "the hand's torque"),
    ] {
        if !topics.iter().any(|t| t == topic) {
            return Err(CalibError::MissingChannel {
                path: path.to_path_buf(),
                topic: topic.into(),
                why,
            });
        }
    }
    if run.joint_names != robot.joint_names() {
        return Err(CalibError::JointMismatch {
            log: run.joint_names.clone(),
            model: robot.joint_names().to_vec(),
        });
    }
    let ideal = run
        .run
        .get("options_json")
        .and_then(|s| serde_json::from_str::<serde_json::Value>(s).ok())
        .and_then(|v| v.get("ideal_sensors").and_then(|b| b.as_bool()))
        .unwrap_or(false);
    // a log whose own channels are decimated (the CLI's default, 1 kHz)
    // identifies from the ticks that have every channel
    let records: Vec<TickRecord> = run
        .records
        .into_iter()
        .zip(&run.complete)
        .filter_map(|(r, &c)| c.then_some(r))
        .collect();
    let info = LoggedRunInfo {
        scenario: run.run.get("scenario").cloned().unwrap_or_default(),
        ideal_sensors: ideal,
        topics,
        records: records.len(),
    };
    Ok((records, info))
}

/// Topics of an MCAP file's channels (from its summary section; empty if it
/// cannot be read, which [`read_log`] reports first).
fn channel_topics(path: &Path) -> Vec<String> {
    let Ok(data) = std::fs::read(path) else {
        return Vec::new();
    };
    let mut topics = Vec::new();
    if let Ok(Some(summary)) = mcap::Summary::read(&data) {
        for c in summary.channels.values() {
            topics.push(c.topic.clone());
        }
    }
    topics.sort();
    topics.dedup();
    topics
}
