//! The live view: a [Foxglove WebSocket](https://github.com/foxglove/ws-protocol)
//! server (subprotocol `foxglove.websocket.v1`) that streams the log's
//! messages while the run goes (`zfd simulate --live`; cargo feature
//! `live`, on by default).
//!
//! `LiveServer` knows nothing of what the messages hold: it is given, per
//! channel, the topic, the message encoding and the schema
//! ([`LiveChannel`]), and per message the channel, the log time and the
//! payload. It speaks the part of the protocol a viewer needs: `serverInfo`
//! and `advertise` on connection, `subscribe` and `unsubscribe` from the
//! client, binary `messageData` frames to it (opcode 1, `u32` subscription
//! id, `u64` log time in ns, little-endian, then the payload), and a
//! WebSocket close (code 1000) when the run ends.
//!
//! # Threads
//!
//! One thread accepts connections; each client has a thread of its own
//! that does the handshake, reads the client's requests and writes its
//! frames. `LiveServer::send` (called on the log's writer thread, never on
//! the control loop's) copies the payload once and puts it on the queue of
//! each client subscribed to the channel, without waiting: a client whose
//! queue is full (it reads slower than the run writes) loses the message,
//! and `LiveServer::dropped` counts it. With no client connected `send` is
//! one atomic load.

#[cfg(feature = "live")]
mod server;

#[cfg(feature = "live")]
pub use server::{parse_addr, LiveError, LiveServer, SUBPROTOCOL};

/// A channel of the log as the live view advertises it (and as the log's
/// writer registers it in the file).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveChannel {
    /// Topic, e.g. `/joint_states`.
    pub topic: String,
    /// Message encoding, e.g. `json` or `protobuf`.
    pub message_encoding: String,
    /// Schema name, e.g. `foxglove.JointStates`.
    pub schema_name: String,
    /// Schema encoding, e.g. `jsonschema` or `protobuf`.
    pub schema_encoding: String,
    /// The schema: text for the text encodings (`jsonschema`, `ros2msg`,
    /// ...), bytes for the binary ones (`protobuf`: a `FileDescriptorSet`;
    /// `flatbuffer`), which the protocol sends base64-encoded.
    pub schema: Vec<u8>,
}

/// What the live view did, from `LiveServer::close` (and in
/// [`LogStats::live`](super::LogStats::live)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LiveStats {
    /// Clients that connected (handshake done).
    pub clients: u64,
    /// Messages queued for clients (one per subscribed client).
    pub sent: u64,
    /// Messages lost: a client's queue was full.
    pub dropped: u64,
}
