//! What the control loop records each tick: a fixed-size, `Copy` value, so
//! that recording allocates nothing and a logger can serialise it elsewhere.

/// Largest number of joints the control loop handles: the model's limit
/// ([`zfd_core::MAX_DOF`]), so that every model zfd builds can be simulated.
pub const MAX_JOINTS: usize = zfd_core::MAX_DOF;

/// A per-joint vector of the loop (only the first `n` entries are used).
pub type JointArray = [f64; MAX_JOINTS];

/// The compensator's terms for one tick, joint side \[N*m\], gains applied
/// (see `zfd_core::Terms`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TermsRecord {
    /// Gravity.
    pub gravity: JointArray,
    /// Coulomb (and Stribeck).
    pub coulomb: JointArray,
    /// Viscous.
    pub viscous: JointArray,
    /// Inertial `H qdd`.
    pub inertial: JointArray,
    /// Coriolis and centrifugal `C qd`.
    pub coriolis: JointArray,
    /// Rotor `Jm r^2 qdd`.
    pub rotor: JointArray,
}

/// One control tick: the true plant state (the simulator knows it), what the
/// controller estimated and commanded, and the motors' dq quantities.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TickRecord {
    /// Tick index from 0.
    pub tick: u64,
    /// Simulated time at the start of the tick \[s\].
    pub t: f64,
    /// Number of joints in use.
    pub n: usize,
    /// True joint positions \[rad\].
    pub q: JointArray,
    /// True joint velocities \[rad/s\].
    pub qd: JointArray,
    /// Estimated joint positions (from the encoders) \[rad\].
    pub q_est: JointArray,
    /// Estimated joint velocities \[rad/s\].
    pub qd_est: JointArray,
    /// Estimated joint accelerations \[rad/s^2\].
    pub qdd_est: JointArray,
    /// External joint torque the controller's momentum observer estimates
    /// (what the model does not explain: the hand, a collision, a model
    /// error) \[N*m\].
    pub tau_ext_est: JointArray,
    /// Torque the operator's hand applies, joint side \[N*m\].
    pub tau_operator: JointArray,
    /// Joint torque the motors deliver through the gears, `r Te` \[N*m\].
    pub tau_joint: JointArray,
    /// Motor torque the controller requested (after safety and saturation) \[N*m, motor side\].
    pub tau_motor_cmd: JointArray,
    /// The compensator's breakdown.
    pub terms: TermsRecord,
    /// Motor d-axis currents \[A\].
    pub i_d: JointArray,
    /// Motor q-axis currents \[A\].
    pub i_q: JointArray,
    /// Current references, d axis \[A\].
    pub i_d_ref: JointArray,
    /// Current references, q axis \[A\].
    pub i_q_ref: JointArray,
    /// Commanded d-axis voltages \[V\].
    pub u_d: JointArray,
    /// Commanded q-axis voltages \[V\].
    pub u_q: JointArray,
    /// Operator force at the flange, base frame \[N\] (Cartesian scenarios; zero otherwise).
    pub force_operator: [f64; 3],
    /// Safety state bits of the tick ([`crate::SafetyFlags`]).
    pub safety: u32,
}

/// The message of a log that carries a channel (the log's topic is
/// `/` and the snake-case name: `/joint_states`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Message {
    /// The true joint states (`position`, `velocity`, `effort`).
    JointStates,
    /// The controller's estimate from the encoders.
    JointEstimate,
    /// The compensator's terms and the motor torque command.
    Compensator,
    /// The motors' dq currents, references and voltages.
    Motors,
    /// What the operator's hand applies.
    Operator,
}

impl Message {
    /// Every per-tick message, in the log's channel order.
    pub const ALL: [Message; 5] = [
        Message::JointStates,
        Message::JointEstimate,
        Message::Compensator,
        Message::Motors,
        Message::Operator,
    ];

    /// The channels it carries, in the order of its fields.
    pub fn channels(self) -> impl Iterator<Item = &'static JointChannel> {
        JOINT_CHANNELS.iter().filter(move |c| c.message == self)
    }
}

/// One per-joint channel of a tick: the one declaration of its name, where
/// a log carries it, its unit and meaning, and its place in a
/// [`TickRecord`], from which the log's writer, schemas and reader and
/// Python's trace all take it.
#[derive(Clone, Copy, Debug)]
pub struct JointChannel {
    /// The field of [`TickRecord`] (and of Python's `Trace`): `q_est`.
    pub name: &'static str,
    /// The log message that carries it.
    pub message: Message,
    /// Its field in that message: `position` of `/joint_estimate`.
    pub field: &'static str,
    /// Its description in the log's JSON Schema, unit in brackets.
    pub description: &'static str,
    /// A compensator term ([`TermsRecord`]; Python's `trace.terms`).
    pub term: bool,
    get: fn(&TickRecord) -> &JointArray,
    get_mut: fn(&mut TickRecord) -> &mut JointArray,
}

impl JointChannel {
    /// The channel's values in `r`.
    #[inline]
    pub fn get<'r>(&self, r: &'r TickRecord) -> &'r JointArray {
        (self.get)(r)
    }

    /// The channel's values in `r`, to write.
    #[inline]
    pub fn get_mut<'r>(&self, r: &'r mut TickRecord) -> &'r mut JointArray {
        (self.get_mut)(r)
    }

    /// The channel of a name (see [`JointChannel::name`]).
    pub fn by_name(name: &str) -> Option<&'static JointChannel> {
        JOINT_CHANNELS.iter().find(|c| c.name == name)
    }
}

macro_rules! channel {
    ($name:literal, $message:ident . $field:literal, $description:literal, $($path:ident).+) => {
        JointChannel {
            name: $name,
            message: Message::$message,
            field: $field,
            description: $description,
            term: false,
            get: |r| &r.$($path).+,
            get_mut: |r| &mut r.$($path).+,
        }
    };
    (term $name:ident, $description:literal) => {
        JointChannel {
            name: stringify!($name),
            message: Message::Compensator,
            field: stringify!($name),
            description: $description,
            term: true,
            get: |r| &r.terms.$name,
            get_mut: |r| &mut r.terms.$name,
        }
    };
}

/// Every per-joint channel of a [`TickRecord`], within a message in the
/// order of the message's fields.
pub const JOINT_CHANNELS: [JointChannel; 21] = [
    channel!("q", JointStates."position", "True joint positions [rad]", q),
    channel!("qd", JointStates."velocity", "True joint velocities [rad/s]", qd),
    channel!("q_est", JointEstimate."position", "Estimated joint positions [rad]", q_est),
    channel!("qd_est", JointEstimate."velocity", "Estimated joint velocities [rad/s]", qd_est),
    channel!("qdd_est", JointEstimate."acceleration", "Estimated joint accelerations [rad/s^2]", qdd_est),
    channel!("tau_ext_est", JointEstimate."external_torque", "External joint torque by the momentum observer [N*m]", tau_ext_est),
    channel!("tau_operator", Operator."tau_operator", "Operator torque, joint side [N*m]", tau_operator),
    channel!("tau_joint", JointStates."effort", "Joint torque the motors deliver through the gears [N*m]", tau_joint),
    channel!(term gravity, "Gravity term [N*m]"),
    channel!(term coulomb, "Coulomb (and Stribeck) friction term [N*m]"),
    channel!(term viscous, "Viscous friction term [N*m]"),
    channel!(term inertial, "Inertial term H qdd [N*m]"),
    channel!(term coriolis, "Coriolis and centrifugal term C qd [N*m]"),
    channel!(term rotor, "Rotor inertia term Jm r^2 qdd [N*m]"),
    channel!("tau_motor_cmd", Compensator."tau_motor_cmd", "Motor torque requested after safety and saturation [N*m, motor side]", tau_motor_cmd),
    channel!("i_d", Motors."i_d", "d-axis currents [A]", i_d),
    channel!("i_q", Motors."i_q", "q-axis currents [A]", i_q),
    channel!("i_d_ref", Motors."i_d_ref", "d-axis current references [A]", i_d_ref),
    channel!("i_q_ref", Motors."i_q_ref", "q-axis current references [A]", i_q_ref),
    channel!("u_d", Motors."u_d", "Commanded d-axis voltages [V]", u_d),
    channel!("u_q", Motors."u_q", "Commanded q-axis voltages [V]", u_q),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_channel_is_its_own_field_and_named_once() {
        // writing channel k only changes what channel k reads
        for (k, c) in JOINT_CHANNELS.iter().enumerate() {
            let mut r = TickRecord::default();
            c.get_mut(&mut r)[0] = 1.0;
            for (m, d) in JOINT_CHANNELS.iter().enumerate() {
                assert_eq!(d.get(&r)[0] == 1.0, k == m, "{} and {}", c.name, d.name);
            }
            assert_eq!(JointChannel::by_name(c.name).map(|x| x.name), Some(c.name));
            let same_field = JOINT_CHANNELS
                .iter()
                .filter(|d| d.message == c.message && d.field == c.field)
                .count();
            assert_eq!(same_field, 1, "{}", c.field);
        }
        let per_message: usize = Message::ALL.iter().map(|m| m.channels().count()).sum();
        assert_eq!(per_message, JOINT_CHANNELS.len());
    }
}
