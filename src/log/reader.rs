//! [`read_log`]: a log written by [`McapLogger`](super::McapLogger) read back into
//! [`TickRecord`]s (the messages parsed by serde_json).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

use mcap::records::Record;
use mcap::McapError;
use serde_json::Value;

use super::schema;
use super::{
    LogError, RUN_METADATA, SUMMARY_METADATA, TOPIC_JOINT_STATES, TOPIC_ROBOT_DESCRIPTION,
    TOPIC_TF, URDF_ATTACHMENT,
};
use zfd_control::{JointArray, Message, TickRecord, MAX_JOINTS};

/// A log read back by [`read_log`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoggedRun {
    /// Joint names (from `/joint_states`).
    pub joint_names: Vec<String>,
    /// One record per logged tick, in file order, rebuilt from the
    /// per-tick channels. Every logged field comes back exactly; NaN and
    /// infinities come back as NaN; entries past `n` are zero.
    pub records: Vec<TickRecord>,
    /// The `zfd.run` metadata (empty if absent).
    pub run: BTreeMap<String, String>,
    /// The `zfd.summary` metadata's `json` value, if present.
    pub summary_json: Option<String>,
    /// The `robot.urdf` attachment, if present.
    pub urdf: Option<String>,
}

/// Reads a log written by [`McapLogger`](super::McapLogger) (a finished file, or one closed by
/// the logger's drop).
///
/// Errors: [`LogError::Io`] if the file cannot be read, [`LogError::Mcap`]
/// if it is not a valid MCAP file, [`LogError::MissingChannel`] if it has no
/// `/joint_states` channel, [`LogError::Malformed`] if a message is not the
/// JSON expected.
pub fn read_log(path: &Path) -> Result<LoggedRun, LogError> {
    let data = std::fs::read(path).map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mcap_err = |source| LogError::Mcap {
        path: path.to_path_buf(),
        source,
    };
    let malformed = |reason: String| LogError::Malformed {
        path: path.to_path_buf(),
        reason,
    };
    let mut out = LoggedRun::default();
    let topics = read_other_records(&data, &mut out).map_err(mcap_err)?;
    if !topics.contains(TOPIC_JOINT_STATES) {
        return Err(LogError::MissingChannel {
            path: path.to_path_buf(),
            topic: TOPIC_JOINT_STATES.into(),
        });
    }
    let mut index: HashMap<u64, usize> = HashMap::new();
    for msg in mcap::MessageStream::new(&data).map_err(mcap_err)? {
        let msg = msg.map_err(mcap_err)?;
        let topic = msg.channel.topic.as_str();
        if topic == TOPIC_TF || topic == TOPIC_ROBOT_DESCRIPTION {
            continue;
        }
        let v: Value =
            serde_json::from_slice(&msg.data).map_err(|e| malformed(format!("{topic}: {e}")))?;
        let ctx = |e: String| malformed(format!("{topic} (sequence {}): {e}", msg.sequence));
        let tick = v
            .get("tick")
            .and_then(Value::as_u64)
            .ok_or_else(|| ctx("no integer \"tick\"".into()))?;
        let slot = *index.entry(tick).or_insert_with(|| {
            out.records.push(TickRecord {
                tick,
                ..Default::default()
            });
            out.records.len() - 1
        });
        let r = &mut out.records[slot];
        if topic == TOPIC_JOINT_STATES && out.joint_names.is_empty() {
            out.joint_names = joint_names(&v);
        }
        read_message(topic, &v, r).map_err(ctx)?;
    }
    Ok(out)
}

/// The records other than messages: `zfd.run` and `zfd.summary` into
/// `out`, the URDF attachment; returns the channels' topics.
fn read_other_records(data: &[u8], out: &mut LoggedRun) -> Result<BTreeSet<String>, McapError> {
    let mut topics = BTreeSet::new();
    for rec in mcap::read::LinearReader::new(data)? {
        match rec? {
            Record::Metadata(m) if m.name == RUN_METADATA => out.run = m.metadata,
            Record::Metadata(mut m) if m.name == SUMMARY_METADATA => {
                out.summary_json = m.metadata.remove("json");
            }
            Record::Attachment { header, data, .. } if header.name == URDF_ATTACHMENT => {
                out.urdf = Some(String::from_utf8_lossy(&data).into_owned());
            }
            Record::Channel(c) => {
                topics.insert(c.topic);
            }
            _ => {}
        }
    }
    Ok(topics)
}

/// The fields of one per-tick message `v` of `topic` into `r` (other
/// topics are ignored): its channels of [`JOINT_CHANNELS`](zfd_control::JOINT_CHANNELS), and what only
/// it has.
fn read_message(topic: &str, v: &Value, r: &mut TickRecord) -> Result<(), String> {
    let Some(message) = Message::ALL
        .into_iter()
        .find(|&m| schema::topic(m).0 == topic)
    else {
        return Ok(());
    };
    for (k, c) in message.channels().enumerate() {
        let len = floats_into(v, c.field, c.get_mut(r))?;
        if message == Message::JointStates && k == 0 {
            r.n = len;
        }
    }
    match message {
        Message::JointStates => {
            r.t = v.get("t").and_then(number).ok_or("no number \"t\"")?;
        }
        Message::Compensator => {
            r.safety = v
                .get("safety")
                .and_then(Value::as_u64)
                .and_then(|s| u32::try_from(s).ok())
                .ok_or("no u32 \"safety\"")?;
        }
        Message::Operator => {
            let mut f = [0.0; MAX_JOINTS];
            if floats_into(v, "force_operator", &mut f)? != 3 {
                return Err("\"force_operator\" must have 3 entries".into());
            }
            r.force_operator.copy_from_slice(&f[..3]);
        }
        Message::JointEstimate | Message::Motors => {}
    }
    Ok(())
}

/// `name` of a `/joint_states` message (a name that is not a string reads
/// as empty; no array, no names).
fn joint_names(v: &Value) -> Vec<String> {
    match v.get("name") {
        Some(Value::Array(names)) => names
            .iter()
            .map(|n| n.as_str().unwrap_or_default().to_string())
            .collect(),
        _ => Vec::new(),
    }
}

/// A number (exact: serde_json parses with `float_roundtrip`), or NaN for
/// `null`.
fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Null => Some(f64::NAN),
        v => v.as_f64(),
    }
}

/// The array of numbers or nulls `v[key]` into `dst`; returns its length.
fn floats_into(v: &Value, key: &str, dst: &mut JointArray) -> Result<usize, String> {
    let items = v
        .get(key)
        .ok_or_else(|| format!("no field \"{key}\""))?
        .as_array()
        .ok_or_else(|| format!("\"{key}\": not an array"))?;
    if items.len() > dst.len() {
        let (found, most) = (items.len(), dst.len());
        return Err(format!("\"{key}\": {found} entries, at most {most}"));
    }
    for (d, item) in dst.iter_mut().zip(items) {
        *d = number(item).ok_or_else(|| format!("\"{key}\": not a number"))?;
    }
    Ok(items.len())
}
