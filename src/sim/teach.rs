//! Teach and replay: the recording of the motion the hand teaches, the
//! return to its start, its replay as the tracking reference, and the
//! replay error on the true arm.

use crate::scenario::{move_between, Scenario, TeachPhase};
use zfd_control::JointArray;
use zfd_control::{Reference, Telemetry};

/// The replay error of a run: max |q - q_recorded| over the joints, per
/// replayed tick, gathered on the true positions.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct ReplayError {
    /// Sum of the squared per-tick errors.
    pub(super) sq: f64,
    /// Ticks compared.
    pub(super) n: u64,
    /// Largest per-tick error \[rad\].
    pub(super) max: f64,
}

impl ReplayError {
    /// RMS of the per-tick errors (0 when nothing was replayed).
    pub(super) fn rms(&self) -> f64 {
        (self.sq / self.n.max(1) as f64).sqrt()
    }
}

/// The teach-replay task: what was taught, where the return started, how
/// well the replay follows.
#[derive(Debug)]
pub(super) struct TeachReplay {
    n: usize,
    rate_hz: f64,
    /// The estimated (q, qd, qdd) of every teach tick.
    recording: Vec<(JointArray, JointArray, JointArray)>,
    /// The estimated pose the return to the recording's start began at.
    return_from: Option<JointArray>,
    error: ReplayError,
}

impl TeachReplay {
    /// An empty recording for `n` joints at `rate_hz`, its storage reserved.
    pub(super) fn new(n: usize, rate_hz: f64) -> Self {
        Self {
            n,
            rate_hz,
            recording: Vec::with_capacity(((Scenario::teach_end() - 0.5) * rate_hz) as usize + 2),
            return_from: None,
            error: ReplayError::default(),
        }
    }

    /// Whether the hand may touch the arm at `t`: only while it teaches.
    #[inline]
    pub(super) fn hand_may_act(t: f64) -> bool {
        Scenario::teach_phase(t) == TeachPhase::Teach
    }

    /// The tracking reference at `t`, written into `r` (its first `n`
    /// entries): a minimum-jerk return from the estimated pose `q_est` to
    /// the recording's start, then the recording. `false` (no reference)
    /// before anything was recorded.
    #[inline]
    pub(super) fn reference(&mut self, t: f64, q_est: &JointArray, r: &mut Reference) -> bool {
        match Scenario::teach_phase(t) {
            TeachPhase::Return | TeachPhase::Replay | TeachPhase::Done
                if !self.recording.is_empty() =>
            {
                let start = Scenario::teach_end();
                let rs = Scenario::replay_start();
                let from = *self.return_from.get_or_insert(*q_est);
                if t < rs {
                    let (q_rec0, _, _) = self.recording[0];
                    for j in 0..self.n {
                        let (p, v, a) = move_between(from[j], q_rec0[j], start, rs, t);
                        r.q[j] = p;
                        r.qd[j] = v;
                        r.qdd[j] = a;
                    }
                } else {
                    let idx =
                        (((t - rs) * self.rate_hz).round() as usize).min(self.recording.len() - 1);
                    let (q, qd, qdd) = self.recording[idx];
                    *r = Reference { q, qd, qdd };
                }
                true
            }
            _ => false,
        }
    }

    /// After the controller's step at `t`: records its estimate while the
    /// hand teaches; compares the true positions `q` with the recording
    /// while it replays.
    #[inline]
    pub(super) fn observe(&mut self, t: f64, tel: &Telemetry, q: &JointArray) {
        match Scenario::teach_phase(t) {
            TeachPhase::Teach => self.recording.push((tel.q, tel.qd, tel.qdd)),
            TeachPhase::Replay => {
                let idx = (((t - Scenario::replay_start()) * self.rate_hz).round() as usize)
                    .min(self.recording.len().max(1) - 1);
                if let Some((qr, _, _)) = self.recording.get(idx) {
                    let mut e = 0.0f64;
                    for j in 0..self.n {
                        e = e.max((q[j] - qr[j]).abs());
                    }
                    let s = &mut self.error;
                    s.max = s.max.max(e);
                    s.sq += e * e;
                    s.n += 1;
                }
            }
            _ => {}
        }
    }

    /// The replay error so far.
    pub(super) fn error(&self) -> ReplayError {
        self.error
    }
}
