//! What a zfd log's messages are: each channel's JSON Schema, and the
//! encoding of a logged tick's [`TickRecord`] into the messages of the
//! per-tick channels (JSON, written by serde_json).
//!
//! The writer registers the channels with [`Channels::add`] and hands each
//! logged record to [`encode_tick`]; a change of message encoding (e.g.
//! protobuf with Foxglove's schemas) replaces this file on the writing side
//! (and the decoding in `reader`).

use std::collections::BTreeMap;
use std::io::{self, Seek, Write};

use mcap::{McapError, Writer};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use serde::Serialize;
use serde_json::ser::{CharEscape, CompactFormatter, Formatter, Serializer};
use zfd_core::{Pose, Robot};

use super::{
    TOPIC_COMPENSATOR, TOPIC_JOINT_ESTIMATE, TOPIC_JOINT_STATES, TOPIC_MOTORS, TOPIC_OPERATOR,
    TOPIC_ROBOT_DESCRIPTION, TOPIC_TF,
};
use zfd_control::{Message, TickRecord};

/// Schema encoding of every channel.
const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
const MESSAGE_ENCODING: &str = "json";

// ---------------------------------------------------------------------------
// Channels
// ---------------------------------------------------------------------------

/// Channel ids of the per-tick topics: one per [`Message`] (in
/// [`Message::ALL`]'s order), and `/tf`.
pub(super) struct Channels {
    messages: [u16; Message::ALL.len()],
    tf: u16,
}

/// A message's topic and schema name.
pub(super) fn topic(m: Message) -> (&'static str, &'static str) {
    match m {
        Message::JointStates => (TOPIC_JOINT_STATES, "zfd.JointStates"),
        Message::JointEstimate => (TOPIC_JOINT_ESTIMATE, "zfd.JointEstimate"),
        Message::Compensator => (TOPIC_COMPENSATOR, "zfd.Compensator"),
        Message::Motors => (TOPIC_MOTORS, "zfd.Motors"),
        Message::Operator => (TOPIC_OPERATOR, "zfd.Operator"),
    }
}

impl Channels {
    /// Adds the schemas and channels to `w`, in the file's order: the
    /// per-tick topics, then `/robot_description`, whose channel id is
    /// returned with them.
    pub(super) fn add<W: Write + Seek>(w: &mut Writer<W>) -> Result<(Self, u16), McapError> {
        let no_meta = BTreeMap::new();
        let mut channel = |topic: &str, schema: &str, text: String| {
            let sid = w.add_schema(schema, SCHEMA_ENCODING, text.as_bytes())?;
            w.add_channel(sid, topic, MESSAGE_ENCODING, &no_meta)
        };
        let mut messages = [0; Message::ALL.len()];
        for (id, m) in messages.iter_mut().zip(Message::ALL) {
            let (topic, schema) = topic(m);
            *id = channel(topic, schema, message_schema(m))?;
        }
        let ch = Channels {
            messages,
            tf: channel(
                TOPIC_TF,
                "foxglove.FrameTransform",
                schema_frame_transform(),
            )?,
        };
        let desc = channel(
            TOPIC_ROBOT_DESCRIPTION,
            "zfd.RobotDescription",
            schema_robot_description(),
        )?;
        Ok((ch, desc))
    }
}

// ---------------------------------------------------------------------------
// Messages
// ---------------------------------------------------------------------------

/// A link frame published on `/tf`: its index in [`Robot::frames`] and its
/// name (the child frame; the parent is the base link).
struct TfFrame {
    index: usize,
    name: String,
}

/// Encodes the messages of each logged tick, with what they carry besides
/// the record (the channel ids, the joint and frame names).
pub(super) struct TickEncoder {
    ch: Channels,
    joint_names: Vec<String>,
    /// The base link: the first frame that moves with no joint.
    base: String,
    tf: Vec<TfFrame>,
    buf: Vec<u8>,
}

impl TickEncoder {
    /// The encoder of `robot`'s ticks onto the channels `ch`. `/tf` carries
    /// every link frame that moves with a joint (the joint frames left out).
    pub(super) fn new(ch: Channels, robot: &Robot) -> Self {
        let base = robot
            .frames()
            .iter()
            .find(|f| f.joint().is_none())
            .map(|f| f.name.clone())
            .unwrap_or_else(|| "base_link".to_string());
        let tf = robot
            .frames()
            .iter()
            .enumerate()
            .skip(robot.dof())
            .filter(|(_, f)| f.joint().is_some())
            .map(|(index, f)| TfFrame {
                index,
                name: f.name.clone(),
            })
            .collect();
        Self {
            ch,
            joint_names: robot.joint_names().to_vec(),
            base,
            tf,
            buf: Vec::with_capacity(4096),
        }
    }

    /// Name of the base link (the parent frame of `/tf`).
    pub(super) fn base(&self) -> &str {
        &self.base
    }

    /// Names of the `/tf` child frames, in message order.
    pub(super) fn tf_names(&self) -> Vec<String> {
        self.tf.iter().map(|f| f.name.clone()).collect()
    }

    /// Messages per logged tick.
    pub(super) fn messages_per_tick(&self) -> u64 {
        Message::ALL.len() as u64 + self.tf.len() as u64
    }

    /// Encodes the messages of one logged tick (simulated time `ns`) and
    /// hands each to `emit` with its channel id: the five per-tick
    /// channels, then one `/tf` message per frame, from `poses` (the poses
    /// of [`Robot::frames`]; `None` if they could not be computed: nulls).
    /// Stops at the first error.
    pub(super) fn encode(
        &mut self,
        rec: &TickRecord,
        ns: u64,
        poses: Option<&[Pose]>,
        mut emit: impl FnMut(u16, &[u8]) -> Result<(), McapError>,
    ) -> Result<(), McapError> {
        let timestamp = Time {
            sec: ns / 1_000_000_000,
            nsec: ns % 1_000_000_000,
        };
        for (&id, message) in self.ch.messages.iter().zip(Message::ALL) {
            let msg = TickMessage {
                message,
                timestamp,
                rec,
                joint_names: &self.joint_names,
            };
            encode(&mut self.buf, &msg)?;
            emit(id, &self.buf)?;
        }
        self.encode_tf(timestamp, poses, &mut emit)
    }

    /// The `/tf` messages of a tick: see [`encode`](Self::encode).
    fn encode_tf(
        &mut self,
        timestamp: Time,
        poses: Option<&[Pose]>,
        emit: &mut impl FnMut(u16, &[u8]) -> Result<(), McapError>,
    ) -> Result<(), McapError> {
        let (ch, buf) = (&self.ch, &mut self.buf);
        for f in &self.tf {
            let (p, q) = match poses {
                Some(poses) => {
                    let pose = &poses[f.index];
                    let p = &pose.translation;
                    ([p.x, p.y, p.z], quaternion(&pose.rotation))
                }
                None => ([f64::NAN; 3], [f64::NAN; 4]),
            };
            let (p, q) = (p.map(|x| x as f32), q.map(|x| x as f32));
            encode(
                buf,
                &FrameTransform {
                    timestamp,
                    parent_frame_id: &self.base,
                    child_frame_id: &f.name,
                    translation: Translation {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    rotation: Rotation {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    },
                },
            )?;
            emit(ch.tf, buf)?;
        }
        Ok(())
    }
}

/// `timestamp` of every per-tick message: the simulated time.
#[derive(Clone, Copy, Serialize)]
struct Time {
    sec: u64,
    nsec: u64,
}

/// A per-tick message: `timestamp`, `tick`, what only this message has
/// before its channels (`/joint_states`: `t`, `name`), its channels of
/// [`JOINT_CHANNELS`](zfd_control::JOINT_CHANNELS) in their order (the first `n` joints), and what it
/// has after them (`/compensator`: `safety`; `/operator`:
/// `force_operator`).
struct TickMessage<'a> {
    message: Message,
    timestamp: Time,
    rec: &'a TickRecord,
    joint_names: &'a [String],
}

impl Serialize for TickMessage<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let r = self.rec;
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("timestamp", &self.timestamp)?;
        m.serialize_entry("tick", &r.tick)?;
        if self.message == Message::JointStates {
            m.serialize_entry("t", &r.t)?;
            m.serialize_entry("name", self.joint_names)?;
        }
        for c in self.message.channels() {
            m.serialize_entry(c.field, &c.get(r)[..r.n])?;
        }
        match self.message {
            Message::Compensator => m.serialize_entry("safety", &r.safety)?,
            Message::Operator => m.serialize_entry("force_operator", &r.force_operator)?,
            _ => {}
        }
        m.end()
    }
}

/// `/tf` (`foxglove.FrameTransform`; its timestamp has no `tick`). The
/// poses are derived display data, written in single precision (shortest
/// `f32` text): half the text of an `f64`, and cheaper to format.
#[derive(Serialize)]
struct FrameTransform<'a> {
    timestamp: Time,
    parent_frame_id: &'a str,
    child_frame_id: &'a str,
    translation: Translation,
    rotation: Rotation,
}

/// `foxglove.Vector3` \[m\].
#[derive(Serialize)]
struct Translation {
    x: f32,
    y: f32,
    z: f32,
}

/// `foxglove.Quaternion` (unit, `w >= 0`).
#[derive(Serialize)]
struct Rotation {
    x: f32,
    y: f32,
    z: f32,
    w: f32,
}

/// `/robot_description`.
#[derive(Serialize)]
struct RobotDescription<'a> {
    data: &'a str,
}

/// serde_json's compact output, except that U+0008 and U+000C are written
/// `\u0008` and `\u000c` rather than `\b` and `\f` (all valid JSON): the
/// text zfd's logs have always had, so every string gives the same bytes
/// as before serde_json wrote them. Numbers are serde_json's as they are:
/// `zmij`'s shortest text that parses back to the same float (e.g. `0.1`,
/// `-0.0`, `1e-7`, `1.5e+300`), and `null` for NaN and infinities.
struct LogFormatter;

impl Formatter for LogFormatter {
    fn write_char_escape<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        escape: CharEscape,
    ) -> io::Result<()> {
        match escape {
            CharEscape::Backspace => w.write_all(b"\\u0008"),
            CharEscape::FormFeed => w.write_all(b"\\u000c"),
            other => CompactFormatter.write_char_escape(w, other),
        }
    }
}

/// `msg` as JSON in `buf` (cleared first).
fn encode(buf: &mut Vec<u8>, msg: &impl Serialize) -> Result<(), McapError> {
    buf.clear();
    // writing into a Vec of these types cannot fail; an error is kept typed
    msg.serialize(&mut Serializer::with_formatter(&mut *buf, LogFormatter))
        .map_err(|e| McapError::Io(e.into()))
}

/// The `/robot_description` message of `urdf` in `buf`.
pub(super) fn encode_robot_description(buf: &mut Vec<u8>, urdf: &str) -> Result<(), McapError> {
    encode(buf, &RobotDescription { data: urdf })
}

/// Unit quaternion `[x, y, z, w]` (`w >= 0`) of a rotation matrix:
/// nalgebra's (Shepperd's branch on the largest diagonal term), then
/// renormalised with the sign making `w >= 0` (the squares summed x, y, z,
/// w, each coordinate multiplied by `±1 / norm`: the logged bytes of the
/// hand-written version this replaces).
fn quaternion(m: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
    let (x, y, z, w) = (q.i, q.j, q.k, q.w);
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    let k = if w < 0.0 { -1.0 / norm } else { 1.0 / norm };
    [x * k, y * k, z * k, w * k]
}

// ---------------------------------------------------------------------------
// JSON Schemas
// ---------------------------------------------------------------------------

fn time_schema(description: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

fn number_array(description: &str) -> serde_json::Value {
    serde_json::json!({
        "type": "array",
        "description": description,
        "items": {"type": ["number", "null"]}
    })
}

/// A per-tick message schema: timestamp, tick, then the given fields.
fn tick_schema(
    title: &str,
    description: &str,
    arrays: &[(&str, &str)],
    extra: &[(&str, serde_json::Value)],
) -> String {
    let mut props = serde_json::Map::new();
    props.insert(
        "timestamp".into(),
        time_schema("Simulated time of the tick"),
    );
    props.insert(
        "tick".into(),
        serde_json::json!({"type": "integer", "minimum": 0, "description": "Control tick index from 0"}),
    );
    let mut required: Vec<&str> = vec!["timestamp", "tick"];
    for (k, v) in extra {
        props.insert((*k).into(), v.clone());
        required.push(k);
    }
    for (k, d) in arrays {
        props.insert((*k).into(), number_array(d));
        required.push(k);
    }
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": required,
    })
    .to_string()
}

/// The JSON Schema of a per-tick message: its channels' fields and
/// descriptions from [`JOINT_CHANNELS`](zfd_control::JOINT_CHANNELS), and what only it has.
fn message_schema(m: Message) -> String {
    let mut arrays: Vec<(&str, &str)> = m.channels().map(|c| (c.field, c.description)).collect();
    let mut extra = Vec::new();
    let description = match m {
        Message::JointStates => {
            extra.push((
                "t",
                serde_json::json!({"type": ["number", "null"], "description": "Simulated time [s]"}),
            ));
            extra.push((
                "name",
                serde_json::json!({"type": "array", "items": {"type": "string"}, "description": "Joint names"}),
            ));
            "True joint states of the simulated arm (sensor_msgs/JointState style)"
        }
        Message::JointEstimate => "The controller's joint-state estimate from the encoders",
        Message::Compensator => {
            extra.push((
                "safety",
                serde_json::json!({"type": "integer", "minimum": 0, "description": "Safety state bits of the tick"}),
            ));
            "Zero-force-drag compensator terms (joint side, gains applied) and the motor command"
        }
        Message::Motors => "PMSM dq currents, references and voltages per joint",
        Message::Operator => {
            arrays.push((
                "force_operator",
                "Operator force at the flange, base frame, x y z [N]",
            ));
            "What the operator's hand applies"
        }
    };
    tick_schema(topic(m).1, description, &arrays, &extra)
}

fn schema_robot_description() -> String {
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "zfd.RobotDescription",
        "description": "The robot's URDF (std_msgs/String style)",
        "type": "object",
        "properties": {"data": {"type": "string", "description": "URDF text"}},
        "required": ["data"],
    })
    .to_string()
}

fn schema_frame_transform() -> String {
    let number = |d: &str| serde_json::json!({"type": "number", "description": d});
    serde_json::json!({
        "title": "foxglove.FrameTransform",
        "description": "A transform between two reference frames in 3D space",
        "$comment": "Foxglove schema foxglove.FrameTransform",
        "type": "object",
        "properties": {
            "timestamp": time_schema("Timestamp of transform"),
            "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
            "child_frame_id": {"type": "string", "description": "Name of the child frame"},
            "translation": {
                "title": "foxglove.Vector3",
                "description": "Translation component of the transform",
                "type": "object",
                "properties": {
                    "x": number("x coordinate length"),
                    "y": number("y coordinate length"),
                    "z": number("z coordinate length")
                }
            },
            "rotation": {
                "title": "foxglove.Quaternion",
                "description": "Rotation component of the transform",
                "type": "object",
                "properties": {
                    "x": number("x value"),
                    "y": number("y value"),
                    "z": number("z value"),
                    "w": number("w value")
                }
            }
        }
    })
    .to_string()
}
