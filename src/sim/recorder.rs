//! The record of a tick ([`TickRecord`]): assembled from the true plant, the
//! controller's telemetry and the hand, for the sink (a logger) and the
//! returned trace, only on the ticks either wants.

use super::operator::HandAction;
use super::{SimError, TickSink};
use crate::hardware::PlantTruth;
use zfd_control::Telemetry;
use zfd_control::{JointArray, TickRecord};

/// Where the records of a run go: the sink, and every `decimate`-th into
/// the trace.
pub(super) struct Recorder<'s> {
    /// The record's storage, reused tick after tick.
    rec: TickRecord,
    trace: Vec<TickRecord>,
    decimate: u32,
    sink: Option<&'s mut dyn TickSink>,
}

impl<'s> Recorder<'s> {
    /// A recorder for `n` joints and a run of `ticks`, its trace reserved.
    pub(super) fn new(
        n: usize,
        ticks: u64,
        decimate: u32,
        sink: Option<&'s mut dyn TickSink>,
    ) -> Self {
        let mut trace = Vec::new();
        if decimate > 0 {
            trace.reserve((ticks / decimate as u64 + 1) as usize);
        }
        Self {
            rec: TickRecord {
                n,
                ..TickRecord::default()
            },
            trace,
            decimate,
            sink,
        }
    }

    /// Tick `k` at `t`: the true state (`q`, `qd`, the rest read from
    /// `plant`), the controller's telemetry and the hand's action, recorded
    /// if the sink or the trace wants it.
    #[inline]
    pub(super) fn record<P: PlantTruth>(
        &mut self,
        k: u64,
        t: f64,
        (q, qd): (&JointArray, &JointArray),
        tel: &Telemetry,
        hand: &HandAction,
        plant: &P,
    ) -> Result<(), SimError> {
        let to_sink = self.sink.as_ref().is_some_and(|s| s.wants(k));
        let to_trace = self.decimate > 0 && k.is_multiple_of(self.decimate as u64);
        if !(to_sink || to_trace) {
            return Ok(());
        }
        let rec = &mut self.rec;
        fill(rec, k, t, (&q[..], &qd[..]), tel, plant);
        rec.tau_operator = hand.tau;
        rec.force_operator = hand.force;
        if let (true, Some(s)) = (to_sink, self.sink.as_mut()) {
            s.tick(&self.rec).map_err(SimError::Sink)?;
        }
        if to_trace {
            self.trace.push(self.rec);
        }
        Ok(())
    }

    /// The trace.
    pub(super) fn into_trace(self) -> Vec<TickRecord> {
        self.trace
    }
}

/// `rec` for tick `k` at `t`: the true state (`q`, `qd`, the rest read from
/// `plant`) and the controller's telemetry; the hand's fields are left as
/// they are. The simulator's recorder and the payload wizard's log share it.
#[inline]
pub(crate) fn fill<P: PlantTruth>(
    rec: &mut TickRecord,
    k: u64,
    t: f64,
    (q, qd): (&[f64], &[f64]),
    tel: &Telemetry,
    plant: &P,
) {
    let n = rec.n;
    rec.tick = k;
    rec.t = t;
    rec.q[..n].copy_from_slice(&q[..n]);
    rec.qd[..n].copy_from_slice(&qd[..n]);
    rec.q_est = tel.q;
    rec.qd_est = tel.qd;
    rec.qdd_est = tel.qdd;
    rec.tau_ext_est = tel.tau_obs;
    rec.tau_motor_cmd = tel.tau_motor;
    rec.terms = tel.terms;
    for j in 0..n {
        let i = plant.currents(j);
        rec.i_d[j] = i.d;
        rec.i_q[j] = i.q;
        // the current loop's reference and voltage: the controller's, or in
        // torque mode the drive's own
        let (i_ref, u) = plant.drive_loop(j).unwrap_or((tel.i_ref[j], tel.u[j]));
        rec.i_d_ref[j] = i_ref.d;
        rec.i_q_ref[j] = i_ref.q;
        rec.u_d[j] = u.d;
        rec.u_q[j] = u.q;
        rec.tau_joint[j] = plant.joint_torque(j);
    }
    rec.safety = tel.flags.bits();
}
