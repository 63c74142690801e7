//! [`read_log`]: a log written by [`McapLogger`](super::McapLogger) read
//! back into [`TickRecord`]s: protobuf (prost) or JSON (serde_json) logs
//! of Foxglove's and zfd's schemas, and the JSON logs of zfd before 0.2
//! (`zfd.JointStates` with a `tick` in every message).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mcap::records::Record;
use mcap::McapError;
use prost::Message as _;
use serde_json::Value;

use super::proto::{foxglove as fg, zfd as pb};
use super::schema::Kind;
use super::{LogError, RUN_METADATA, SUMMARY_METADATA, TOPIC_JOINT_STATES, URDF_ATTACHMENT};
use zfd_control::{JointArray, Message, TickRecord, MAX_JOINTS};

/// A log read back by [`read_log`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoggedRun {
    /// Joint names (from `/joint_states`).
    pub joint_names: Vec<String>,
    /// One record per logged tick, in file order, rebuilt from the
    /// per-tick channels. Every logged field comes back exactly (NaN and
    /// infinities too in protobuf logs; as NaN in JSON logs); the fields of
    /// a channel that did not log that tick (a decimated one) are NaN;
    /// entries past `n` are zero. `t` is exact where `/compensator` logged
    /// the tick, else the log time's (to the ns).
    pub records: Vec<TickRecord>,
    /// Per record: whether every per-tick channel of the file logged its
    /// tick (`false` where a decimated channel's fields are NaN).
    pub complete: Vec<bool>,
    /// The `zfd.run` metadata (empty if absent).
    pub run: BTreeMap<String, String>,
    /// The `zfd.summary` metadata's `json` value, if present.
    pub summary_json: Option<String>,
    /// The `robot.urdf` attachment, if present.
    pub urdf: Option<String>,
}

/// How a log's messages are encoded, from its `/joint_states` schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Encoding {
    Protobuf,
    Json,
    /// zfd's logs before the Foxglove schemas: JSON, `zfd.JointStates`.
    LegacyJson,
}

/// Reads a log written by [`McapLogger`](super::McapLogger) (a finished file, or one closed by
/// the logger's drop).
///
/// Errors: [`LogError::Io`] if the file cannot be read, [`LogError::Mcap`]
/// if it is not a valid MCAP file, [`LogError::MissingChannel`] if it has no
/// `/joint_states` channel, [`LogError::Malformed`] if a message is not
/// what its schema says, or the schema is none zfd wrote.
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
    let schemas = read_other_records(&data, &mut out).map_err(mcap_err)?;
    let Some((js_schema, js_encoding)) = schemas.get(TOPIC_JOINT_STATES) else {
        return Err(LogError::MissingChannel {
            path: path.to_path_buf(),
            topic: TOPIC_JOINT_STATES.into(),
        });
    };
    let encoding = match (js_schema.as_str(), js_encoding.as_str()) {
        ("foxglove.JointStates", "protobuf") => Encoding::Protobuf,
        ("foxglove.JointStates", "json") => Encoding::Json,
        ("zfd.JointStates", "json") => Encoding::LegacyJson,
        (s, e) => {
            return Err(malformed(format!(
                "/joint_states has schema {s} in {e}: not a log zfd wrote \
                 (zfd writes foxglove.JointStates in protobuf or json)"
            )))
        }
    };
    let decimate: u64 = out
        .run
        .get("decimate")
        .and_then(|d| d.parse().ok())
        .filter(|&d| d > 0)
        .unwrap_or(1);
    let start_ns: u64 = out
        .run
        .get("log_start_ns")
        .and_then(|d| d.parse().ok())
        .unwrap_or(0);
    let period: Option<f64> = out
        .run
        .get("tick_period_s")
        .and_then(|d| d.parse().ok())
        .filter(|p: &f64| p.is_finite() && *p > 0.0);
    let mut rb = Rebuild {
        decimate,
        start_ns,
        period,
        ..Rebuild::default()
    };
    for msg in mcap::MessageStream::new(&data).map_err(mcap_err)? {
        let msg = msg.map_err(mcap_err)?;
        let topic = msg.channel.topic.as_str();
        let Some(kind) = Kind::of_topic(topic) else {
            continue;
        };
        if matches!(kind, Kind::Tf | Kind::RobotDescription) {
            continue;
        }
        let ctx = |e: String| malformed(format!("{topic} (sequence {}): {e}", msg.sequence));
        let slot = rb.slot(msg.log_time);
        let r = &mut rb.records[slot];
        let got = match encoding {
            Encoding::Protobuf => read_protobuf(kind, &msg.data, r, &mut out.joint_names),
            Encoding::Json | Encoding::LegacyJson => {
                let v: Value = serde_json::from_slice(&msg.data).map_err(|e| ctx(e.to_string()))?;
                read_json(kind, &v, r, &mut out.joint_names)
            }
        };
        let tick = got.map_err(ctx)?;
        rb.seen(slot, kind, tick, msg.log_time);
    }
    let logged = Message::ALL
        .iter()
        .enumerate()
        .filter(|(_, &m)| schemas.contains_key(Kind::of_message(m).topic().0))
        .fold(0u8, |bits, (i, _)| bits | 1 << i);
    (out.records, out.complete) = rb.finish(logged);
    Ok(out)
}

/// The records being rebuilt: one per log time, with the messages each has
/// had.
#[derive(Default)]
struct Rebuild {
    records: Vec<TickRecord>,
    by_time: HashMap<u64, usize>,
    /// Per record: which of [`Message::ALL`] it had (bit i), and whether
    /// its tick and `t` came from a message.
    had: Vec<(u8, bool, bool)>,
    joint_states: u64,
    /// `/joint_states`' decimation, the log's start \[ns\] and the tick
    /// period \[s\] (from `zfd.run`), for the ticks no message numbers.
    decimate: u64,
    start_ns: u64,
    period: Option<f64>,
}

impl Rebuild {
    fn slot(&mut self, log_time: u64) -> usize {
        *self.by_time.entry(log_time).or_insert_with(|| {
            self.records.push(TickRecord::default());
            self.had.push((0, false, false));
            self.records.len() - 1
        })
    }

    /// Message `kind` of record `slot` was read; `tick`: the tick and `t`
    /// it carried, if any.
    fn seen(&mut self, slot: usize, kind: Kind, tick: Carried, log_time: u64) {
        let Some(m) = kind.message() else {
            return;
        };
        let bit = Message::ALL.iter().position(|&x| x == m).unwrap_or(0);
        let (had, has_tick, has_t) = &mut self.had[slot];
        *had |= 1 << bit;
        let r = &mut self.records[slot];
        if let Some(k) = tick.tick {
            r.tick = k;
            *has_tick = true;
        }
        if let Some(t) = tick.t {
            r.t = t;
            *has_t = true;
        }
        if kind == Kind::JointStates {
            let t = log_time.saturating_sub(self.start_ns) as f64 * 1e-9;
            if !*has_tick {
                r.tick = match self.period {
                    Some(p) => (t / p).round() as u64,
                    // /joint_states is logged at every `decimate`-th tick
                    // from 0 (a log without the period: none dropped)
                    None => self.joint_states * self.decimate,
                };
            }
            if !*has_t {
                r.t = t;
            }
            self.joint_states += 1;
        }
    }

    /// The records, each channel of a message it did not have set to NaN
    /// (not logged at that tick: a decimated channel), and whether each had
    /// every message of `logged` (bits of [`Message::ALL`]: the file's
    /// channels).
    fn finish(self, logged: u8) -> (Vec<TickRecord>, Vec<bool>) {
        let mut records = self.records;
        let complete = self
            .had
            .iter()
            .map(|&(h, _, _)| h & logged == logged)
            .collect();
        for (r, &(had, _, _)) in records.iter_mut().zip(&self.had) {
            let n = r.n;
            for (bit, m) in Message::ALL.into_iter().enumerate() {
                if had & (1 << bit) != 0 {
                    continue;
                }
                for c in m.channels() {
                    c.get_mut(r)[..n].fill(f64::NAN);
                }
                if m == Message::Operator {
                    r.force_operator = [f64::NAN; 3];
                }
            }
        }
        (records, complete)
    }
}

/// What a message carried of its tick.
#[derive(Default)]
struct Carried {
    tick: Option<u64>,
    t: Option<f64>,
}

/// The records other than messages: `zfd.run` and `zfd.summary` into
/// `out`, the URDF attachment; returns each channel's schema name and
/// message encoding by topic.
fn read_other_records(
    data: &[u8],
    out: &mut LoggedRun,
) -> Result<BTreeMap<String, (String, String)>, McapError> {
    let mut schemas = BTreeMap::new();
    let mut names = BTreeMap::new();
    for rec in mcap::read::LinearReader::new(data)? {
        match rec? {
            Record::Metadata(m) if m.name == RUN_METADATA => out.run = m.metadata,
            Record::Metadata(mut m) if m.name == SUMMARY_METADATA => {
                out.summary_json = m.metadata.remove("json");
            }
            Record::Attachment { header, data, .. } if header.name == URDF_ATTACHMENT => {
                out.urdf = Some(String::from_utf8_lossy(&data).into_owned());
            }
            Record::Schema { header, .. } => {
                names.insert(header.id, header.name);
            }
            Record::Channel(c) => {
                let schema = names.get(&c.schema_id).cloned().unwrap_or_default();
                schemas.insert(c.topic, (schema, c.message_encoding));
            }
            _ => {}
        }
    }
    Ok(schemas)
}

// ---------------------------------------------------------------------------
// Protobuf
// ---------------------------------------------------------------------------

/// Copies `v` into `dst` (at most its length; longer is an error).
fn copy_into(v: &[f64], field: &str, dst: &mut JointArray) -> Result<usize, String> {
    if v.len() > dst.len() {
        let (found, most) = (v.len(), dst.len());
        return Err(format!("\"{field}\": {found} entries, at most {most}"));
    }
    dst[..v.len()].copy_from_slice(v);
    Ok(v.len())
}

/// The protobuf message `data` of `kind` into `r`; returns the tick and
/// `t` it carried.
fn read_protobuf(
    kind: Kind,
    data: &[u8],
    r: &mut TickRecord,
    names: &mut Vec<String>,
) -> Result<Carried, String> {
    let e = |e: prost::DecodeError| e.to_string();
    match kind {
        Kind::JointStates => {
            let m = fg::JointStates::decode(data).map_err(e)?;
            if m.joints.len() > MAX_JOINTS {
                return Err(format!("{} joints, at most {MAX_JOINTS}", m.joints.len()));
            }
            r.n = m.joints.len();
            let nan = f64::NAN;
            for (j, s) in m.joints.iter().enumerate() {
                r.q[j] = s.position.unwrap_or(nan);
                r.qd[j] = s.velocity.unwrap_or(nan);
                r.tau_joint[j] = s.effort.unwrap_or(nan);
            }
            if names.is_empty() {
                *names = m.joints.into_iter().map(|s| s.name).collect();
            }
            Ok(Carried::default())
        }
        Kind::Zfd(Message::JointEstimate) => {
            let m = pb::JointEstimate::decode(data).map_err(e)?;
            copy_into(&m.position, "position", &mut r.q_est)?;
            copy_into(&m.velocity, "velocity", &mut r.qd_est)?;
            copy_into(&m.acceleration, "acceleration", &mut r.qdd_est)?;
            copy_into(&m.external_torque, "external_torque", &mut r.tau_ext_est)?;
            Ok(Carried {
                tick: Some(m.tick),
                t: None,
            })
        }
        Kind::Zfd(Message::Compensator) => {
            let m = pb::Compensator::decode(data).map_err(e)?;
            let t = &mut r.terms;
            copy_into(&m.gravity, "gravity", &mut t.gravity)?;
            copy_into(&m.coulomb, "coulomb", &mut t.coulomb)?;
            copy_into(&m.viscous, "viscous", &mut t.viscous)?;
            copy_into(&m.inertial, "inertial", &mut t.inertial)?;
            copy_into(&m.coriolis, "coriolis", &mut t.coriolis)?;
            copy_into(&m.rotor, "rotor", &mut t.rotor)?;
            copy_into(&m.tau_motor_cmd, "tau_motor_cmd", &mut r.tau_motor_cmd)?;
            r.safety = m.safety;
            Ok(Carried {
                tick: Some(m.tick),
                t: Some(m.t),
            })
        }
        Kind::Zfd(Message::Motors) => {
            let m = pb::Motors::decode(data).map_err(e)?;
            copy_into(&m.i_d, "i_d", &mut r.i_d)?;
            copy_into(&m.i_q, "i_q", &mut r.i_q)?;
            copy_into(&m.i_d_ref, "i_d_ref", &mut r.i_d_ref)?;
            copy_into(&m.i_q_ref, "i_q_ref", &mut r.i_q_ref)?;
            copy_into(&m.u_d, "u_d", &mut r.u_d)?;
            copy_into(&m.u_q, "u_q", &mut r.u_q)?;
            Ok(Carried {
                tick: Some(m.tick),
                t: None,
            })
        }
        Kind::Zfd(Message::Operator) => {
            let m = pb::Operator::decode(data).map_err(e)?;
            copy_into(&m.tau_operator, "tau_operator", &mut r.tau_operator)?;
            if m.force_operator.len() != 3 {
                return Err("\"force_operator\" must have 3 entries".into());
            }
            r.force_operator.copy_from_slice(&m.force_operator);
            Ok(Carried {
                tick: Some(m.tick),
                t: None,
            })
        }
        _ => Ok(Carried::default()),
    }
}

// ---------------------------------------------------------------------------
// JSON (this version's and the legacy one)
// ---------------------------------------------------------------------------

/// The JSON message `v` of `kind` into `r` (this version's shape, or the
/// legacy one: `/joint_states` with `tick`, `t`, `name` and arrays).
fn read_json(
    kind: Kind,
    v: &Value,
    r: &mut TickRecord,
    names: &mut Vec<String>,
) -> Result<Carried, String> {
    let tick = v.get("tick").and_then(Value::as_u64);
    let t = v.get("t").and_then(number);
    let message = match kind {
        Kind::JointStates if v.get("joints").is_some() => {
            let joints = v["joints"].as_array().ok_or("\"joints\": not an array")?;
            if joints.len() > MAX_JOINTS {
                return Err(format!("{} joints, at most {MAX_JOINTS}", joints.len()));
            }
            r.n = joints.len();
            for (j, s) in joints.iter().enumerate() {
                let get = |k: &str| s.get(k).and_then(number).unwrap_or(f64::NAN);
                r.q[j] = get("position");
                r.qd[j] = get("velocity");
                r.tau_joint[j] = get("effort");
            }
            if names.is_empty() {
                *names = joints
                    .iter()
                    .map(|s| s["name"].as_str().unwrap_or_default().to_string())
                    .collect();
            }
            return Ok(Carried { tick, t });
        }
        k => match k.message() {
            Some(m) => m,
            None => return Ok(Carried::default()),
        },
    };
    if tick.is_none() {
        return Err("no integer \"tick\"".into());
    }
    for (k, c) in message.channels().enumerate() {
        let len = floats_into(v, c.field, c.get_mut(r))?;
        if message == Message::JointStates && k == 0 {
            r.n = len;
        }
    }
    match message {
        Message::JointStates => {
            if t.is_none() {
                return Err("no number \"t\"".into());
            }
            if names.is_empty() {
                *names = joint_names(v);
            }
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
    Ok(Carried { tick, t })
}

/// `name` of a legacy `/joint_states` message (a name that is not a string
/// reads as empty; no array, no names).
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
