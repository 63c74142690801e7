//! What a zfd log's channels are: each channel's topic, schema and rate,
//! their registration in the file, and each schema's text for the JSON
//! format (a JSON Schema derived from the same `.proto` descriptors).
//!
//! The encoding of a tick into messages is `encode`'s; reading them back is
//! `reader`'s.

use prost::Message as _;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FileDescriptorSet};
use serde_json::{json, Map, Value};

use super::proto;
use super::{
    LogFormat, TOPIC_COMPENSATOR, TOPIC_JOINT_ESTIMATE, TOPIC_JOINT_STATES, TOPIC_MOTORS,
    TOPIC_OPERATOR, TOPIC_ROBOT_DESCRIPTION, TOPIC_TF,
};
use zfd_control::Message;

/// What a channel carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// `/joint_states`: `foxglove.JointStates`, the true joint states.
    JointStates,
    /// One of zfd's own per-tick messages (`Message::JointStates` is never
    /// one: it is [`Kind::JointStates`]).
    Zfd(Message),
    /// `/tf`: `foxglove.FrameTransforms`, the link tree's poses.
    Tf,
    /// `/robot_description`: `foxglove.RobotDescription`, the URDF.
    RobotDescription,
}

impl Kind {
    /// Every channel, in the file's order.
    pub(crate) const ALL: [Kind; 7] = [
        Kind::JointStates,
        Kind::Zfd(Message::JointEstimate),
        Kind::Zfd(Message::Compensator),
        Kind::Zfd(Message::Motors),
        Kind::Zfd(Message::Operator),
        Kind::Tf,
        Kind::RobotDescription,
    ];

    /// The channel's topic and its schema's full name.
    pub(crate) fn topic(self) -> (&'static str, &'static str) {
        match self {
            Kind::JointStates | Kind::Zfd(Message::JointStates) => {
                (TOPIC_JOINT_STATES, "foxglove.JointStates")
            }
            Kind::Zfd(Message::JointEstimate) => (TOPIC_JOINT_ESTIMATE, "zfd.JointEstimate"),
            Kind::Zfd(Message::Compensator) => (TOPIC_COMPENSATOR, "zfd.Compensator"),
            Kind::Zfd(Message::Motors) => (TOPIC_MOTORS, "zfd.Motors"),
            Kind::Zfd(Message::Operator) => (TOPIC_OPERATOR, "zfd.Operator"),
            Kind::Tf => (TOPIC_TF, "foxglove.FrameTransforms"),
            Kind::RobotDescription => (TOPIC_ROBOT_DESCRIPTION, "foxglove.RobotDescription"),
        }
    }

    /// The channel of a topic.
    pub(crate) fn of_topic(topic: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.topic().0 == topic)
    }

    /// The channel of a per-tick message.
    pub(crate) fn of_message(m: Message) -> Kind {
        match m {
            Message::JointStates => Kind::JointStates,
            m => Kind::Zfd(m),
        }
    }

    /// The per-tick message the channel carries (`None`: `/tf`,
    /// `/robot_description`).
    pub(crate) fn message(self) -> Option<Message> {
        match self {
            Kind::JointStates => Some(Message::JointStates),
            Kind::Zfd(m) => Some(m),
            Kind::Tf | Kind::RobotDescription => None,
        }
    }
}

/// A channel of the log: what it carries, how often, and its schema, as
/// the file registers it and the live view advertises it. The logger and
/// its encoder name a channel by its index in the list
/// [`channel_specs`] gives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ChannelSpec {
    /// What it carries.
    pub kind: Kind,
    /// Ticks between its messages (`tick % decimate == 0` is logged); 0 for
    /// `/robot_description` (one message).
    pub decimate: u64,
    /// Its schema's full name.
    pub schema_name: &'static str,
    /// `protobuf` or `jsonschema`.
    pub schema_encoding: &'static str,
    /// A `FileDescriptorSet` (protobuf) or a JSON Schema's text.
    pub schema: Vec<u8>,
    /// `protobuf` or `json`.
    pub message_encoding: &'static str,
}

impl ChannelSpec {
    /// Its topic.
    pub(crate) fn topic(&self) -> &'static str {
        self.kind.topic().0
    }
}

/// The schema of `kind` in `format`: its encoding, data and the message
/// encoding.
pub(crate) fn schema_of(kind: Kind, format: LogFormat) -> (&'static str, Vec<u8>, &'static str) {
    let name = kind.topic().1;
    let fds = proto::schema(name).unwrap_or_default();
    match format {
        LogFormat::Protobuf => ("protobuf", fds.to_vec(), "protobuf"),
        LogFormat::Json => ("jsonschema", json_schema(fds, name).into_bytes(), "json"),
    }
}

/// The log's channels in [`Kind::ALL`]'s order; `decimate(kind)` gives each
/// per-tick channel's rate in ticks (0: the channel is left out).
pub(crate) fn channel_specs(format: LogFormat, decimate: impl Fn(Kind) -> u64) -> Vec<ChannelSpec> {
    let mut out = Vec::new();
    for kind in Kind::ALL {
        let every = decimate(kind);
        if every == 0 && kind != Kind::RobotDescription {
            continue;
        }
        let (schema_encoding, schema, message_encoding) = schema_of(kind, format);
        out.push(ChannelSpec {
            kind,
            decimate: if kind == Kind::RobotDescription {
                0
            } else {
                every
            },
            schema_name: kind.topic().1,
            schema_encoding,
            schema,
            message_encoding,
        });
    }
    out
}

// ---------------------------------------------------------------------------
// JSON Schemas from the descriptors
// ---------------------------------------------------------------------------

/// The JSON Schema of message `name` (full name) of `fds`, as Foxglove's
/// JSON schemas have it: `google.protobuf.Timestamp` is `{sec, nsec}`,
/// `bytes` a base64 string, a double may be `null` (a NaN or infinity).
pub(crate) fn json_schema(fds: &[u8], name: &str) -> String {
    let set = FileDescriptorSet::decode(fds).unwrap_or_default();
    let mut v = message_schema(&set, name);
    if let Value::Object(m) = &mut v {
        m.insert(
            "$schema".into(),
            "https://json-schema.org/draft/2020-12/schema".into(),
        );
    }
    v.to_string()
}

/// The message `full` (without a leading dot) of `set`, with its package.
fn find<'a>(set: &'a FileDescriptorSet, full: &str) -> Option<&'a DescriptorProto> {
    set.file.iter().find_map(|f| {
        let rest = full.strip_prefix(f.package())?.strip_prefix('.')?;
        f.message_type.iter().find(|m| m.name() == rest)
    })
}

fn message_schema(set: &FileDescriptorSet, full: &str) -> Value {
    if full == "google.protobuf.Timestamp" {
        return json!({
            "type": "object",
            "title": "time",
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
            }
        });
    }
    let Some(m) = find(set, full) else {
        return json!({"type": "object", "title": full});
    };
    let mut props = Map::new();
    for f in &m.field {
        let item = match f.r#type() {
            Type::Double | Type::Float => json!({"type": ["number", "null"]}),
            Type::String => json!({"type": "string"}),
            Type::Bytes => json!({"type": "string", "contentEncoding": "base64"}),
            Type::Bool => json!({"type": "boolean"}),
            Type::Message => message_schema(set, f.type_name().trim_start_matches('.')),
            _ => json!({"type": "integer"}),
        };
        let v = if f.label() == Label::Repeated {
            json!({"type": "array", "items": item})
        } else {
            item
        };
        props.insert(f.name().to_string(), v);
    }
    json!({"type": "object", "title": full, "properties": props})
}

#[cfg(test)]
mod tests {
    use super::*;
    use zfd_control::JOINT_CHANNELS;

    /// Every channel of zfd's own messages is a `repeated double` field of
    /// its message's descriptor (`proto/zfd/`), and `/joint_states`'
    /// channels are `foxglove.JointState`'s fields: the `.proto` files and
    /// `JOINT_CHANNELS` say the same.
    #[test]
    fn the_descriptors_hold_every_channel() {
        for c in &JOINT_CHANNELS {
            let (msg, field) = match c.message {
                Message::JointStates => ("foxglove.JointState", c.field),
                m => (Kind::of_message(m).topic().1, c.field),
            };
            let top = match c.message {
                Message::JointStates => "foxglove.JointStates",
                _ => msg,
            };
            let set = FileDescriptorSet::decode(proto::schema(top).unwrap()).unwrap();
            let d = find(&set, msg).unwrap_or_else(|| panic!("{msg}"));
            let f = d
                .field
                .iter()
                .find(|f| f.name() == field)
                .unwrap_or_else(|| panic!("{msg}.{field}"));
            assert_eq!(f.r#type(), Type::Double, "{msg}.{field}");
            let want = if c.message == Message::JointStates {
                Label::Optional
            } else {
                Label::Repeated
            };
            assert_eq!(f.label(), want, "{msg}.{field}");
        }
    }

    #[test]
    fn json_schemas_name_their_fields() {
        let (enc, s, menc) = schema_of(Kind::JointStates, LogFormat::Json);
        assert_eq!((enc, menc), ("jsonschema", "json"));
        let v: Value = serde_json::from_slice(&s).unwrap();
        assert_eq!(v["title"], "foxglove.JointStates");
        let joint = &v["properties"]["joints"]["items"];
        assert_eq!(joint["properties"]["position"]["type"][0], "number");
        assert_eq!(
            v["properties"]["timestamp"]["properties"]["nsec"]["maximum"],
            999_999_999
        );
    }
}
