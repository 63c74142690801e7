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

/// Size of a [`TickRecord`] as 64-bit words (see `TickRecord::store_words`).
pub const RECORD_WORDS: usize = 4 + 20 * MAX_JOINTS + 3;

impl TickRecord {
    /// The per-joint arrays in a fixed order (the word layout's).
    fn arrays(&self) -> [&JointArray; 20] {
        let t = &self.terms;
        [
            &self.q,
            &self.qd,
            &self.q_est,
            &self.qd_est,
            &self.qdd_est,
            &self.tau_operator,
            &self.tau_joint,
            &self.tau_motor_cmd,
            &t.gravity,
            &t.coulomb,
            &t.viscous,
            &t.inertial,
            &t.coriolis,
            &t.rotor,
            &self.i_d,
            &self.i_q,
            &self.i_d_ref,
            &self.i_q_ref,
            &self.u_d,
            &self.u_q,
        ]
    }

    fn arrays_mut(&mut self) -> [&mut JointArray; 20] {
        let t = &mut self.terms;
        [
            &mut self.q,
            &mut self.qd,
            &mut self.q_est,
            &mut self.qd_est,
            &mut self.qdd_est,
            &mut self.tau_operator,
            &mut self.tau_joint,
            &mut self.tau_motor_cmd,
            &mut t.gravity,
            &mut t.coulomb,
            &mut t.viscous,
            &mut t.inertial,
            &mut t.coriolis,
            &mut t.rotor,
            &mut self.i_d,
            &mut self.i_q,
            &mut self.i_d_ref,
            &mut self.i_q_ref,
            &mut self.u_d,
            &mut self.u_q,
        ]
    }

    /// Gives the record's words to `put`, every field bit for bit (floats by
    /// `f64::to_bits`), in a fixed order of [`RECORD_WORDS`] words, so that
    /// the record can cross a queue of atomics.
    #[inline]
    pub fn store_words(&self, mut put: impl FnMut(usize, u64)) {
        put(0, self.tick);
        put(1, self.t.to_bits());
        put(2, self.n as u64);
        put(3, u64::from(self.safety));
        let mut i = 4;
        for a in self.arrays() {
            for &x in a {
                put(i, x.to_bits());
                i += 1;
            }
        }
        for &x in &self.force_operator {
            put(i, x.to_bits());
            i += 1;
        }
    }

    /// The inverse of [`store_words`](Self::store_words): `get(i)` is the
    /// word `i`.
    #[inline]
    pub fn load_words(&mut self, mut get: impl FnMut(usize) -> u64) {
        self.tick = get(0);
        self.t = f64::from_bits(get(1));
        self.n = get(2) as usize;
        self.safety = get(3) as u32;
        let mut i = 4;
        for a in self.arrays_mut() {
            for x in a.iter_mut() {
                *x = f64::from_bits(get(i));
                i += 1;
            }
        }
        for x in &mut self.force_operator {
            *x = f64::from_bits(get(i));
            i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip_bit_for_bit() {
        let mut r = TickRecord {
            tick: u64::MAX - 3,
            t: -0.0,
            n: 6,
            safety: u32::MAX,
            force_operator: [1.0, f64::NAN, f64::NEG_INFINITY],
            ..Default::default()
        };
        let mut k = 0.0;
        for a in r.arrays_mut() {
            for x in a.iter_mut() {
                k += 1.0;
                *x = k * 1.1e-300;
            }
        }
        let mut w = [0; RECORD_WORDS];
        let mut count = 0;
        r.store_words(|i, x| {
            w[i] = x;
            count += 1;
        });
        assert_eq!(count, RECORD_WORDS);
        let mut back = TickRecord::default();
        back.load_words(|i| w[i]);
        let mut w2 = [0; RECORD_WORDS];
        back.store_words(|i, x| w2[i] = x);
        assert_eq!(w, w2);
        assert!(back.t.is_sign_negative() && back.force_operator[1].is_nan());
        assert_eq!(back.tick, r.tick);
        assert_eq!(back.safety, r.safety);
        assert_eq!(back.q, r.q);
        assert_eq!(back.u_q, r.u_q);
    }
}
