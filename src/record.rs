//! What the control loop records each tick: a fixed-size, `Copy` value, so
//! that recording allocates nothing and a logger can serialise it elsewhere.

/// Largest number of joints the control loop handles.
pub const MAX_JOINTS: usize = 8;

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
