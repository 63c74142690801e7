//! The encoding of a logged tick's [`TickRecord`] into the messages of the
//! per-tick channels, in protobuf (prost, the types of `proto/`) or JSON
//! (serde_json, the same fields).
//!
//! The protobuf messages are kept in the encoder and refilled each tick, so
//! that encoding allocates nothing once the buffers have grown.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use prost::Message as _;
use prost_types::Timestamp;
use serde_json::{json, Value};
use zfd_core::{Pose, Robot};

use super::proto::{foxglove as fg, zfd as pb};
use super::schema::{ChannelSpec, Kind};
use super::LogFormat;
use zfd_control::{Message, TickRecord};

/// One `/tf` transform: a joint of the description, from its parent link's
/// frame to its child link's (indices in [`Robot::frames`]).
struct TfPair {
    parent: usize,
    child: usize,
}

/// zfd's own messages, refilled each tick.
#[derive(Default)]
struct ZfdMessages {
    estimate: pb::JointEstimate,
    compensator: pb::Compensator,
    motors: pb::Motors,
    operator: pb::Operator,
}

impl ZfdMessages {
    /// The field of message `m` that carries channel field `field` (the
    /// `field` of a [`JOINT_CHANNELS`](zfd_control::JOINT_CHANNELS) entry);
    /// `None` for a pair the `.proto` files do not have (a test checks
    /// every channel).
    fn field_mut(&mut self, m: Message, field: &str) -> Option<&mut Vec<f64>> {
        let (e, c, mo, o) = (
            &mut self.estimate,
            &mut self.compensator,
            &mut self.motors,
            &mut self.operator,
        );
        Some(match (m, field) {
            (Message::JointEstimate, "position") => &mut e.position,
            (Message::JointEstimate, "velocity") => &mut e.velocity,
            (Message::JointEstimate, "acceleration") => &mut e.acceleration,
            (Message::JointEstimate, "external_torque") => &mut e.external_torque,
            (Message::Compensator, "gravity") => &mut c.gravity,
            (Message::Compensator, "coulomb") => &mut c.coulomb,
            (Message::Compensator, "viscous") => &mut c.viscous,
            (Message::Compensator, "inertial") => &mut c.inertial,
            (Message::Compensator, "coriolis") => &mut c.coriolis,
            (Message::Compensator, "rotor") => &mut c.rotor,
            (Message::Compensator, "tau_motor_cmd") => &mut c.tau_motor_cmd,
            (Message::Motors, "i_d") => &mut mo.i_d,
            (Message::Motors, "i_q") => &mut mo.i_q,
            (Message::Motors, "i_d_ref") => &mut mo.i_d_ref,
            (Message::Motors, "i_q_ref") => &mut mo.i_q_ref,
            (Message::Motors, "u_d") => &mut mo.u_d,
            (Message::Motors, "u_q") => &mut mo.u_q,
            (Message::Operator, "tau_operator") => &mut o.tau_operator,
            _ => return None,
        })
    }

    /// Fills message `m` from `r` and encodes it into `buf` (cleared first).
    fn encode(&mut self, m: Message, r: &TickRecord, ts: Timestamp, buf: &mut Vec<u8>) {
        for c in m.channels() {
            if let Some(v) = self.field_mut(m, c.field) {
                v.clear();
                v.extend_from_slice(&c.get(r)[..r.n]);
            }
        }
        buf.clear();
        // encoding into a Vec cannot fail (it grows)
        let _ = match m {
            Message::JointEstimate => {
                let e = &mut self.estimate;
                (e.timestamp, e.tick) = (Some(ts), r.tick);
                e.encode(buf)
            }
            Message::Compensator => {
                let c = &mut self.compensator;
                (c.timestamp, c.tick, c.t, c.safety) = (Some(ts), r.tick, r.t, r.safety);
                c.encode(buf)
            }
            Message::Motors => {
                let mo = &mut self.motors;
                (mo.timestamp, mo.tick) = (Some(ts), r.tick);
                mo.encode(buf)
            }
            Message::Operator => {
                let o = &mut self.operator;
                (o.timestamp, o.tick) = (Some(ts), r.tick);
                o.force_operator.clear();
                o.force_operator.extend_from_slice(&r.force_operator);
                o.encode(buf)
            }
            Message::JointStates => Ok(()),
        };
    }
}

/// Encodes the messages of each logged tick, with what they carry besides
/// the record (the channels, the joint and frame names).
pub(crate) struct TickEncoder {
    format: LogFormat,
    channels: Vec<ChannelSpec>,
    /// Each channel's next sequence number.
    seq: Vec<u32>,
    joint_names: Vec<String>,
    frame_names: Vec<String>,
    tf: Vec<TfPair>,
    joint_states: fg::JointStates,
    transforms: fg::FrameTransforms,
    zfd: ZfdMessages,
    buf: Vec<u8>,
}

impl TickEncoder {
    /// The encoder of `robot`'s ticks onto `channels` (as
    /// [`channel_specs`](super::schema::channel_specs) lists them).
    /// `/tf` carries one transform per joint of the description whose
    /// parent and child links are frames of the model.
    pub(crate) fn new(channels: Vec<ChannelSpec>, robot: &Robot, format: LogFormat) -> Self {
        let frame_names: Vec<String> = robot.frames().iter().map(|f| f.name.clone()).collect();
        let link = |name: &str| robot.frame_index(name).ok().filter(|&i| i >= robot.dof());
        let tf: Vec<TfPair> = robot
            .link_pairs()
            .filter_map(|(p, c)| {
                Some(TfPair {
                    parent: link(p)?,
                    child: link(c)?,
                })
            })
            .collect();
        let joints = robot
            .joint_names()
            .iter()
            .map(|name| fg::JointState {
                name: name.clone(),
                ..Default::default()
            })
            .collect();
        let transforms = tf
            .iter()
            .map(|p| fg::FrameTransform {
                parent_frame_id: frame_names[p.parent].clone(),
                child_frame_id: frame_names[p.child].clone(),
                ..Default::default()
            })
            .collect();
        Self {
            format,
            seq: vec![0; channels.len()],
            channels,
            joint_names: robot.joint_names().to_vec(),
            frame_names,
            tf,
            joint_states: fg::JointStates {
                timestamp: None,
                joints,
            },
            transforms: fg::FrameTransforms { transforms },
            zfd: ZfdMessages::default(),
            buf: Vec::with_capacity(4096),
        }
    }

    /// The (parent, child) frame names of `/tf`'s transforms, in message
    /// order.
    pub(crate) fn tf_pairs(&self) -> Vec<(String, String)> {
        let names = &self.frame_names;
        self.tf
            .iter()
            .map(|p| (names[p.parent].clone(), names[p.child].clone()))
            .collect()
    }

    /// Whether `/tf` logs tick `tick` (so that the poses are computed only
    /// then).
    pub(crate) fn wants_tf(&self, tick: u64) -> bool {
        self.channels
            .iter()
            .any(|c| c.kind == Kind::Tf && tick.is_multiple_of(c.decimate))
    }

    /// Encodes the messages of one tick at log time `ns` and hands each to
    /// `emit(channel index, sequence, bytes)`: every channel that logs this
    /// tick, in the file's order; `/tf` from `poses` (the poses of
    /// [`Robot::frames`]; `None` if they could not be computed: NaN). Stops
    /// at the first error.
    pub(crate) fn encode<E>(
        &mut self,
        rec: &TickRecord,
        ns: u64,
        poses: Option<&[Pose]>,
        mut emit: impl FnMut(usize, u32, &[u8]) -> Result<(), E>,
    ) -> Result<(), E> {
        let ts = timestamp(ns);
        for k in 0..self.channels.len() {
            let (kind, every) = {
                let c = &self.channels[k];
                (c.kind, c.decimate)
            };
            if every == 0 || !rec.tick.is_multiple_of(every) {
                continue;
            }
            match self.format {
                LogFormat::Protobuf => self.encode_protobuf(kind, rec, ts, poses),
                LogFormat::Json => self.encode_json(kind, rec, ts, poses),
            }
            let seq = self.seq[k];
            self.seq[k] = seq.wrapping_add(1);
            emit(k, seq, &self.buf)?;
        }
        Ok(())
    }

    fn encode_protobuf(
        &mut self,
        kind: Kind,
        rec: &TickRecord,
        ts: Timestamp,
        poses: Option<&[Pose]>,
    ) {
        let buf = &mut self.buf;
        match kind {
            Kind::JointStates => {
                let js = &mut self.joint_states;
                js.timestamp = Some(ts);
                for (j, s) in js.joints.iter_mut().enumerate() {
                    s.position = Some(rec.q[j]);
                    s.velocity = Some(rec.qd[j]);
                    s.effort = Some(rec.tau_joint[j]);
                }
                buf.clear();
                let _ = js.encode(buf);
            }
            Kind::Zfd(m) => self.zfd.encode(m, rec, ts, buf),
            Kind::Tf => {
                for (t, p) in self.transforms.transforms.iter_mut().zip(&self.tf) {
                    let (x, q) = relative_pose(poses, p);
                    t.timestamp = Some(ts);
                    t.translation = Some(fg::Vector3 {
                        x: x[0],
                        y: x[1],
                        z: x[2],
                    });
                    t.rotation = Some(fg::Quaternion {
                        x: q[0],
                        y: q[1],
                        z: q[2],
                        w: q[3],
                    });
                }
                buf.clear();
                let _ = self.transforms.encode(buf);
            }
            Kind::RobotDescription => {}
        }
    }

    fn encode_json(&mut self, kind: Kind, rec: &TickRecord, ts: Timestamp, poses: Option<&[Pose]>) {
        let time = json!({"sec": ts.seconds, "nsec": ts.nanos});
        let n = rec.n;
        let v = match kind {
            Kind::JointStates => {
                let joints: Vec<Value> = (0..n)
                    .map(|j| {
                        json!({
                            "name": self.joint_names[j],
                            "position": rec.q[j],
                            "velocity": rec.qd[j],
                            "effort": rec.tau_joint[j],
                        })
                    })
                    .collect();
                json!({"timestamp": time, "joints": joints})
            }
            Kind::Zfd(m) => {
                let mut o = serde_json::Map::new();
                o.insert("timestamp".into(), time);
                o.insert("tick".into(), rec.tick.into());
                if m == Message::Compensator {
                    o.insert("t".into(), json!(rec.t));
                }
                for c in m.channels() {
                    o.insert(c.field.into(), json!(&c.get(rec)[..n]));
                }
                match m {
                    Message::Compensator => {
                        o.insert("safety".into(), rec.safety.into());
                    }
                    Message::Operator => {
                        o.insert("force_operator".into(), json!(rec.force_operator));
                    }
                    _ => {}
                }
                Value::Object(o)
            }
            Kind::Tf => {
                let names = &self.frame_names;
                let transforms: Vec<Value> = self
                    .tf
                    .iter()
                    .map(|p| {
                        let (x, q) = relative_pose(poses, p);
                        json!({
                            "timestamp": time,
                            "parent_frame_id": names[p.parent],
                            "child_frame_id": names[p.child],
                            "translation": {"x": x[0], "y": x[1], "z": x[2]},
                            "rotation": {"x": q[0], "y": q[1], "z": q[2], "w": q[3]},
                        })
                    })
                    .collect();
                json!({ "transforms": transforms })
            }
            Kind::RobotDescription => Value::Null,
        };
        self.buf.clear();
        // writing a Value into a Vec cannot fail
        let _ = serde_json::to_writer(&mut self.buf, &v);
    }
}

/// The `/robot_description` message of `urdf` in `format`.
pub(crate) fn robot_description(urdf: &str, format: LogFormat) -> Vec<u8> {
    match format {
        LogFormat::Protobuf => fg::RobotDescription {
            url: String::new(),
            format: "urdf".into(),
            data: urdf.as_bytes().to_vec(),
        }
        .encode_to_vec(),
        LogFormat::Json => {
            use base64::Engine as _;
            let data = base64::engine::general_purpose::STANDARD.encode(urdf);
            json!({"url": "", "format": "urdf", "data": data})
                .to_string()
                .into_bytes()
        }
    }
}

/// A log time in ns as a `Timestamp`.
pub(crate) fn timestamp(ns: u64) -> Timestamp {
    Timestamp {
        seconds: (ns / 1_000_000_000) as i64,
        nanos: (ns % 1_000_000_000) as i32,
    }
}

/// The child link's pose in the parent link's frame: translation and unit
/// quaternion `[x, y, z, w]` (NaN without poses).
fn relative_pose(poses: Option<&[Pose]>, p: &TfPair) -> ([f64; 3], [f64; 4]) {
    let Some(poses) = poses else {
        return ([f64::NAN; 3], [f64::NAN; 4]);
    };
    let (a, b) = (&poses[p.parent], &poses[p.child]);
    let rt = a.rotation.transpose();
    let r: Matrix3<f64> = rt * b.rotation;
    let x: Vector3<f64> = rt * (b.translation - a.translation);
    ([x.x, x.y, x.z], quaternion(&r))
}

/// Unit quaternion `[x, y, z, w]` (`w >= 0`) of a rotation matrix
/// (nalgebra's, renormalised with the sign that makes `w >= 0`).
fn quaternion(m: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*m));
    let (x, y, z, w) = (q.i, q.j, q.k, q.w);
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    let k = if w < 0.0 { -1.0 / norm } else { 1.0 / norm };
    [x * k, y * k, z * k, w * k]
}

#[cfg(test)]
mod tests {
    use super::*;
    use zfd_control::JOINT_CHANNELS;

    /// Every channel of zfd's own messages has its field in the protobuf
    /// messages.
    #[test]
    fn every_channel_has_its_field() {
        let mut m = ZfdMessages::default();
        for c in JOINT_CHANNELS.iter() {
            if c.message != Message::JointStates {
                assert!(m.field_mut(c.message, c.field).is_some(), "{}", c.name);
            }
        }
    }
}
