//! The log's protobuf messages, as Rust types (prost's, generated from the
//! repository's `proto/` files at build time), to decode a log's messages
//! with `prost::Message::decode`: `/joint_states` is
//! [`foxglove::JointStates`], `/tf` [`foxglove::FrameTransforms`],
//! `/robot_description` [`foxglove::RobotDescription`], and zfd's own
//! channels [`zfd::JointEstimate`], [`zfd::Compensator`], [`zfd::Motors`]
//! and [`zfd::Operator`]. `google.protobuf.Timestamp` is
//! [`prost_types::Timestamp`].

#![allow(clippy::doc_lazy_continuation, clippy::doc_overindented_list_items)]

/// Foxglove's schemas (`proto/foxglove/`).
#[allow(missing_docs)]
pub mod foxglove {
    include!(concat!(env!("OUT_DIR"), "/foxglove.rs"));
}

/// zfd's own messages (`proto/zfd/`).
#[allow(missing_docs)]
pub mod zfd {
    include!(concat!(env!("OUT_DIR"), "/zfd.rs"));
}

/// A logged message's schema: its full name and its `FileDescriptorSet`
/// (the message's file and every file it imports, serialized), as MCAP's
/// protobuf profile asks for.
pub(crate) fn schema(name: &str) -> Option<&'static [u8]> {
    macro_rules! fds {
        ($($name:literal),*) => {
            match name {
                $($name => Some(include_bytes!(concat!(env!("OUT_DIR"), "/", $name, ".fds")).as_slice()),)*
                _ => None,
            }
        };
    }
    fds!(
        "foxglove.JointStates",
        "foxglove.FrameTransforms",
        "foxglove.RobotDescription",
        "zfd.JointEstimate",
        "zfd.Compensator",
        "zfd.Motors",
        "zfd.Operator"
    )
}
