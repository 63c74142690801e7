//! Start-up (breakaway) compensation: the friction torque a joint at rest
//! needs before it moves.
//!
//! The compensator's Coulomb term is `kc Fc s(qd)` with a smooth sign
//! (`tanh(qd / 0.01 rad/s)` in the loop), so at rest it gives nothing and
//! the operator pulls the whole static friction before the joint moves.
//! Nor can the controller see the operator's push there: while the joint
//! sticks, static friction takes up every torque, so the motor currents
//! and the encoder (and the momentum observer that reads them) see no
//! external torque until the joint slips.
//!
//! What this module adds, per joint, to the Coulomb term:
//!
//! ```text
//! tau_s = (1 - |s(qd)|) A d(t),    A = kc * amplitude * Fc(dir)
//! ```
//!
//! * at rest, `d(t) = sin(2 pi f t)`: a dither of the joint's Coulomb
//!   level `A` (Li et al., Robotica 2025, compensate a joint at rest with a
//!   sinusoid of its static friction). Without a hand it has zero mean, and
//!   as long as `A` stays below the joint's true breakaway friction `Fs` the
//!   joint stays put: static friction takes it up. A push `h` of the
//!   operator breaks the joint away as soon as `h + A > Fs`, at the
//!   dither's next crest in `h`'s direction: the operator pulls `Fs - A`
//!   and waits at most one period, not `Fs`;
//! * once the joint slips the same way on two crests in a row (a slip:
//!   the estimated speed above `latch_speed`, one way, for `latch_time`),
//!   `d` latches to that direction: a steady push that carries the joint
//!   through the low-speed band where the dither would pull it back
//!   (stair-stepping). A hand pushes one way; a level above the true
//!   breakaway (a model whose friction is too high) makes the joint slip
//!   both ways in turn: it never latches, and each such pair of slips
//!   cuts that joint's level by 20 % (to no less than 20 % of it);
//! * the probe: each time a joint comes to rest (at the start, when a
//!   latch is released, when a joint that moved faster than 10 mrad/s has
//!   stayed below it for `rest_time`), the dither grows from nothing to
//!   its level over `probe_time`. A joint that slips while it grows holds
//!   a torque it cannot at that share of the level: a model error (a
//!   gravity or friction error, present from the moment the joint came to
//!   rest), or a hand already pushing. Its level is then capped at 80 % of
//!   that share for this rest, and nothing latches: the margin against the
//!   torque is kept, at the cost, with a hand, of its help until the next
//!   rest. A joint whose gravity load grows by a quarter at rest (the
//!   other joints moved it: a gravity error grows with it) is probed
//!   again;
//! * the weight `1 - |s(qd)|` hands over to the usual `kc Fc s(qd)` as the
//!   joint speeds up (their sum is `A` to within `1 - amplitude` at every
//!   speed in the latched direction);
//! * back at rest (the speed below `latch_speed` for `rest_time`), the
//!   latch is released and the dither resumes (so it is, at once, if the
//!   joint turns);
//! * a joint at rest also gets, with the same weight, the inertial
//!   coupling the inertia gain `ki < 1` leaves on it by the model,
//!   `(1 - ki) (H qdd + C qd)`: with its friction margin cut to `Fs - A`,
//!   the other joints' motion would otherwise make a free joint slip (the
//!   UR10's elbow while its shoulder is dragged).
//!
//! Conventions: `Fc(dir)` is the model's Coulomb level of the direction
//! (`coulomb_positive` or `coulomb_negative`; the dither's crest in each
//! direction uses that direction's), with its load term `mu |G_j(q)|` when
//! the model has one (`JointFriction::load`, at the estimate's gravity).
//! `kc` is the joint's Coulomb gain, so the mode `gravity` (kc = 0) has
//! none, and a gain above 1 counts as 1 (it over-compensates sliding
//! friction; at rest it would start the joint by itself). The torque is
//! joint side \[N*m or N\], on the equation's torque side like the
//! compensator's terms.
//!
//! Limits (docs/scenarios.md, Start-up compensation): the hold margin of
//! a joint at rest against a torque error falls from `Fs` to `Fs - A`; a
//! gravity error above that moves the arm as a hand would (the fall
//! detector sees a large one). The probe keeps the margin against an error
//! that is there when the joint comes to rest, but a joint whose error
//! exceeds its sliding friction falls once it slips, probe or not, and the
//! slide that starts from the growing dither is not always one the fall
//! detector sees. If the true breakaway friction is below
//! `A`, the dither moves the joint and the latch can carry it away: the
//! runaway detector then brakes it (over-compensation).

use crate::MAX_JOINTS;
use zfd_core::{Gains, JointFriction, SignModel};

/// Settings of the start-up compensation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupConfig {
    /// Whether it is on.
    pub enabled: bool,
    /// The dither's amplitude as a multiple of the model's Coulomb level
    /// (and the latched push's), before the Coulomb gain: it must stay
    /// below the true breakaway friction over the Coulomb level (the
    /// Stribeck ratio, 1.2 in the simulator's plant).
    pub amplitude: f64,
    /// The dither's frequency \[Hz\]: the operator waits at most one period
    /// for the crest in the push's direction.
    pub frequency: f64,
    /// The estimated speed above which a joint has slipped \[rad/s or m/s\]
    /// (above the estimate's noise at rest) ...
    pub latch_speed: f64,
    /// ... in one direction for this long \[s\].
    pub latch_time: f64,
    /// How long a latched joint stays below the latch speed before the
    /// dither resumes \[s\].
    pub rest_time: f64,
    /// How long the dither takes to grow from nothing to its level each
    /// time a joint comes to rest \[s\] (0: at once). A joint that slips
    /// while it grows has its level capped below the slip's (the probe:
    /// see the module's doc).
    pub probe_time: f64,
}

impl Default for StartupConfig {
    /// Off (opt-in: see the module's limits), with the settings
    /// [`StartupConfig::on`] turns on: amplitude 1 (the model's Coulomb
    /// level), 25 Hz, latch at 2 mrad/s for 5 ms, released after 50 ms
    /// under it, the dither grown over 0.3 s at each rest.
    fn default() -> Self {
        Self {
            enabled: false,
            amplitude: 1.0,
            frequency: 25.0,
            latch_speed: 2e-3,
            latch_time: 5e-3,
            rest_time: 0.05,
            probe_time: 0.3,
        }
    }
}

impl StartupConfig {
    /// On, with the default settings.
    pub fn on() -> Self {
        Self {
            enabled: true,
            ..Self::default()
        }
    }

    /// Off.
    pub fn off() -> Self {
        Self::default()
    }

    /// The first setting that is out of range, as (name, value, reason).
    pub(crate) fn invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        let checks: [(&'static str, f64, bool, &'static str); 6] = [
            (
                "start-up amplitude",
                self.amplitude,
                (0.0..=3.0).contains(&self.amplitude),
                "must be in 0..=3 (a multiple of the Coulomb level)",
            ),
            (
                "start-up frequency",
                self.frequency,
                self.frequency > 0.0 && self.frequency.is_finite(),
                "must be > 0",
            ),
            (
                "start-up latch speed",
                self.latch_speed,
                self.latch_speed > 0.0 && self.latch_speed.is_finite(),
                "must be > 0",
            ),
            (
                "start-up latch time",
                self.latch_time,
                self.latch_time >= 0.0 && self.latch_time.is_finite(),
                "must be >= 0",
            ),
            (
                "start-up rest time",
                self.rest_time,
                self.rest_time >= 0.0 && self.rest_time.is_finite(),
                "must be >= 0",
            ),
            (
                "start-up probe time",
                self.probe_time,
                self.probe_time >= 0.0 && self.probe_time.is_finite(),
                "must be >= 0",
            ),
        ];
        checks
            .into_iter()
            .find(|c| !c.2)
            .map(|(what, v, _, why)| (what, v, why))
    }
}

/// The start-up compensation's state: the dither's phase and, per joint,
/// the latched direction and its timers.
#[derive(Clone, Debug)]
pub(crate) struct Startup {
    cfg: StartupConfig,
    n: usize,
    /// The model's Coulomb levels times the gain and amplitude, per
    /// direction (+, -) ...
    level: [(f64, f64); MAX_JOINTS],
    /// ... and its load coefficient `mu` times the same: the level at a
    /// gravity torque `G_j` is `level + load |G_j|`.
    load: [f64; MAX_JOINTS],
    /// `|G_j|` at this tick's estimate (the load term's load torque).
    gravity: [f64; MAX_JOINTS],
    /// The dither's phase in turns, in `[0, 1)`.
    phase: f64,
    /// Latched direction (-1, 0, +1).
    dir: [f64; MAX_JOINTS],
    /// How long the speed has been above the latch speed in one direction
    /// (signed by it), or below it while latched \[s\].
    timer: [f64; MAX_JOINTS],
    /// The direction of the last slip under the dither (0: none) ...
    last_slip: [f64; MAX_JOINTS],
    /// ... and the time since \[s\].
    since: [f64; MAX_JOINTS],
    /// Whether the speed has fallen below the latch speed since that slip.
    armed: [bool; MAX_JOINTS],
    /// The level's scale, cut by [`BACK_OFF`] each time the joint slips
    /// both ways in turn.
    scale: [f64; MAX_JOINTS],
    /// The dither's share of the level this tick, `[0, 1]`: it grows over
    /// the probe time at each rest, up to `cap`.
    factor: [f64; MAX_JOINTS],
    /// Whether the dither is growing (the probe).
    probing: [bool; MAX_JOINTS],
    /// The share the probe found the joint holds at: 1, or
    /// [`PROBE_CUT`] times the share at which it slipped.
    cap: [f64; MAX_JOINTS],
    /// Whether the joint moved (faster than [`MOVING`] times the latch
    /// speed) since its last rest ...
    moving: [bool; MAX_JOINTS],
    /// ... and how long it has been below that speed \[s\].
    still: [f64; MAX_JOINTS],
    /// `|G_j|` when the probe ended: the joint is probed again once its
    /// gravity load grows by [`REPROBE_GROWTH`] of it (a gravity error
    /// grows with it).
    g_probed: [f64; MAX_JOINTS],
}

/// What a joint's level is cut by when it slips both ways in turn under
/// the dither (the level is above its true breakaway).
const BACK_OFF: f64 = 0.8;

/// The least the level is cut to.
const MIN_SCALE: f64 = 0.2;

/// What the probe leaves of the share at which a joint slipped while the
/// dither grew: the margin against the torque that slipped it.
const PROBE_CUT: f64 = 0.8;

/// A joint moves, as opposed to creeping under the dither, above this
/// many latch speeds (10 mrad/s at the default 2 mrad/s, the start-up
/// effort's own threshold).
const MOVING: f64 = 5.0;

/// The growth of a resting joint's gravity load, as a share of its value
/// at the probe's end, that has it probed again.
const REPROBE_GROWTH: f64 = 0.25;

impl Startup {
    /// The compensation of joints with `friction` and `gains` (their
    /// Coulomb gains).
    pub(crate) fn new(cfg: StartupConfig, friction: &[JointFriction], gains: &[Gains]) -> Self {
        let mut level = [(0.0, 0.0); MAX_JOINTS];
        let mut load = [0.0; MAX_JOINTS];
        let n = friction.len().min(MAX_JOINTS);
        if cfg.enabled {
            for j in 0..n {
                // a gain above 1 over-compensates the sliding friction; at
                // rest it would start the joint by itself
                let a = cfg.amplitude * gains[j].coulomb.clamp(0.0, 1.0);
                level[j] = (
                    a * friction[j].coulomb_positive,
                    a * friction[j].coulomb_negative,
                );
                load[j] = a * friction[j].load;
            }
        }
        Self {
            cfg,
            n,
            level,
            load,
            gravity: [0.0; MAX_JOINTS],
            phase: 0.0,
            dir: [0.0; MAX_JOINTS],
            timer: [0.0; MAX_JOINTS],
            last_slip: [0.0; MAX_JOINTS],
            since: [0.0; MAX_JOINTS],
            armed: [true; MAX_JOINTS],
            scale: [1.0; MAX_JOINTS],
            factor: [0.0; MAX_JOINTS],
            probing: [true; MAX_JOINTS],
            cap: [1.0; MAX_JOINTS],
            moving: [false; MAX_JOINTS],
            still: [0.0; MAX_JOINTS],
            g_probed: [0.0; MAX_JOINTS],
        }
    }

    /// Joint `j` has come to rest (or the run starts, or its gravity load
    /// grew): the dither grows again from nothing, the slips so far
    /// forgotten.
    fn begin_probe(&mut self, j: usize) {
        self.probing[j] = true;
        self.factor[j] = 0.0;
        self.cap[j] = 1.0;
        self.timer[j] = 0.0;
        self.last_slip[j] = 0.0;
        self.since[j] = 0.0;
        self.armed[j] = true;
    }

    /// The probe's tick of joint `j` at speed `v`: whether it came to rest
    /// (a new probe), the dither's growth, and a new probe once its gravity
    /// load has grown.
    #[inline]
    fn probe(&mut self, j: usize, v: f64, dt: f64) {
        let c = self.cfg;
        if v.abs() > MOVING * c.latch_speed {
            self.moving[j] = true;
            self.still[j] = 0.0;
        } else if self.moving[j] && self.dir[j] == 0.0 {
            self.still[j] += dt;
            if self.still[j] >= c.rest_time {
                self.moving[j] = false;
                self.begin_probe(j);
            }
        }
        if self.probing[j] && !self.moving[j] {
            self.factor[j] = if c.probe_time > 0.0 {
                (self.factor[j] + dt / c.probe_time).min(self.cap[j])
            } else {
                self.cap[j]
            };
            if self.factor[j] >= self.cap[j] {
                self.probing[j] = false;
                self.g_probed[j] = self.gravity[j];
            }
        } else if self.dir[j] == 0.0
            && !self.moving[j]
            && self.gravity[j] > (1.0 + REPROBE_GROWTH) * self.g_probed[j]
            && self.gravity[j] - self.g_probed[j] > 0.1 * self.level[j].0.min(self.level[j].1)
        {
            self.begin_probe(j);
        }
    }

    /// The model's gravity torque at this tick's estimate, for the load
    /// term of the levels.
    #[inline]
    pub(crate) fn set_gravity(&mut self, g: &[f64; MAX_JOINTS]) {
        for j in 0..self.n {
            self.gravity[j] = g[j].abs();
        }
    }

    /// Joint `j`'s levels (+, -) at this tick, the load term's included.
    #[inline]
    fn levels(&self, j: usize) -> (f64, f64) {
        let (pos, neg) = self.level[j];
        let l = self.load[j] * self.gravity[j];
        (pos + l, neg + l)
    }

    /// A joint under the dither, at speed `v`: a slip is the speed above the
    /// latch speed, one way, for the latch time; two slips the same way
    /// within `window` (on two crests of the dither in a row) latch it, two
    /// the other way in turn cut its level by [`BACK_OFF`].
    #[inline]
    fn watch(&mut self, j: usize, v: f64, dt: f64, window: f64) {
        let c = self.cfg;
        if self.moving[j] {
            // not yet back at rest since it moved: nothing to watch
            return;
        }
        let s = if v > c.latch_speed {
            1.0
        } else if v < -c.latch_speed {
            -1.0
        } else {
            0.0
        };
        self.since[j] += dt;
        if s == 0.0 {
            self.armed[j] = true;
            self.timer[j] = 0.0;
            return;
        }
        if s * self.timer[j] < 0.0 {
            self.timer[j] = 0.0;
        }
        self.timer[j] += s * dt;
        if !self.armed[j] || self.timer[j].abs() < c.latch_time {
            return;
        }
        // a slip
        self.armed[j] = false;
        self.timer[j] = 0.0;
        if self.probing[j] {
            // while the dither grows: a torque the joint did not hold at
            // this share (an error of the model's, or a hand already
            // pushing); hold it with a margin, latch nothing
            self.cap[j] = PROBE_CUT * self.factor[j];
            self.factor[j] = self.cap[j];
            self.probing[j] = false;
            self.g_probed[j] = self.gravity[j];
            self.since[j] = 0.0;
            return;
        }
        let recent = self.since[j] <= window;
        if recent && self.last_slip[j] == s {
            self.dir[j] = s;
            self.last_slip[j] = 0.0;
        } else {
            if recent && self.last_slip[j] == -s {
                // both ways in turn: the level is above the true breakaway
                self.scale[j] = (self.scale[j] * BACK_OFF).max(MIN_SCALE);
            }
            self.last_slip[j] = s;
        }
        self.since[j] = 0.0;
    }

    /// One tick of `dt` at the estimated speeds `qd`: the start-up torque
    /// into `tau` (joint side; zero where off). `unbalanced` is the
    /// inertial torque the command leaves uncompensated on each joint by
    /// the model, `(ki - 1) (H qdd + C qd + Jm r^2 qdd)`: a joint at rest
    /// gets it too, so that the other joints' motion does not make it slip
    /// once the dither has cut its friction margin.
    #[inline]
    pub(crate) fn step(
        &mut self,
        qd: &[f64; MAX_JOINTS],
        unbalanced: &[f64; MAX_JOINTS],
        sign: &SignModel,
        dt: f64,
        tau: &mut [f64; MAX_JOINTS],
    ) {
        if !self.cfg.enabled {
            return;
        }
        let c = self.cfg;
        self.phase += c.frequency * dt;
        if self.phase >= 1.0 {
            self.phase -= 1.0;
        }
        let dither = <f64 as nalgebra::ComplexField>::sin(core::f64::consts::TAU * self.phase);
        let window = 1.5 / c.frequency;
        for j in 0..self.n {
            let v = qd[j];
            self.probe(j, v, dt);
            if self.dir[j] == 0.0 {
                self.watch(j, v, dt, window);
            } else if v * self.dir[j] < -c.latch_speed {
                // it turned: back to the dither
                self.dir[j] = 0.0;
                self.timer[j] = 0.0;
            } else if self.moving[j] && v.abs() < MOVING * c.latch_speed {
                // it moved and now slows down: the hand stops or has let
                // go; the latch has carried it through the start, and static
                // friction is to stop it now (the dither grows again once it
                // is at rest)
                self.dir[j] = 0.0;
                self.begin_probe(j);
            } else if v.abs() < c.latch_speed {
                self.timer[j] += dt;
                if self.timer[j] >= c.rest_time {
                    self.dir[j] = 0.0;
                    self.moving[j] = false;
                    self.begin_probe(j);
                }
            } else {
                self.timer[j] = 0.0;
            }
            let (pos, neg) = self.levels(j);
            let d = if self.dir[j] != 0.0 {
                self.dir[j]
            } else {
                dither
            };
            let a = self.scale[j] * self.factor[j] * if d >= 0.0 { pos } else { neg };
            if a > 0.0 {
                tau[j] = (1.0 - sign.eval(v).abs()) * (a * d - unbalanced[j]);
            }
        }
    }
}

impl Startup {
    /// While the controller tracks a reference: the start-up torque of each
    /// joint in the direction of the reference's speed `qd_ref` (no dither:
    /// the reference says which way the joint is to go), with the same
    /// weight `1 - |s(qd)|` on the estimated speed, into `tau`.
    #[inline]
    pub(crate) fn track(
        &self,
        qd: &[f64; MAX_JOINTS],
        qd_ref: &[f64; MAX_JOINTS],
        sign: &SignModel,
        tau: &mut [f64; MAX_JOINTS],
    ) {
        if !self.cfg.enabled {
            return;
        }
        for j in 0..self.n {
            let (pos, neg) = self.levels(j);
            let d = qd_ref[j];
            let a = if d > 0.0 {
                pos
            } else if d < 0.0 {
                -neg
            } else {
                0.0
            };
            tau[j] = (1.0 - sign.eval(qd[j]).abs()) * a;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use zfd_core::Mode;

    /// Joint 0 with Coulomb level 2, the dither at its level at once (no
    /// probe: the latch's and the dither's mechanics alone).
    fn startup() -> Startup {
        let f = [JointFriction::new(0.0, 2.0)];
        let cfg = StartupConfig {
            probe_time: 0.0,
            ..StartupConfig::on()
        };
        Startup::new(cfg, &f, &[Gains::for_mode(Mode::Full)])
    }

    /// The same with the default probe.
    fn probed() -> Startup {
        let f = [JointFriction::new(0.0, 2.0)];
        Startup::new(StartupConfig::on(), &f, &[Gains::for_mode(Mode::Full)])
    }

    /// The largest |start-up torque| of joint 0 over `ticks` at speed `v`.
    fn peak(s: &mut Startup, v: f64, ticks: usize) -> f64 {
        let mut qd = [0.0; MAX_JOINTS];
        qd[0] = v;
        let mut tau = [0.0; MAX_JOINTS];
        let mut p = 0.0f64;
        for _ in 0..ticks {
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
            p = p.max(tau[0].abs());
        }
        p
    }

    #[test]
    fn the_dither_grows_over_the_probe_time_at_each_rest() {
        let mut s = probed();
        // the last crest of the first 0.1 s (at 0.09 s) is at 0.3 of the
        // level; from 0.3 s on, the whole level
        assert!((peak(&mut s, 0.0, 1000) - 0.6).abs() < 0.01);
        peak(&mut s, 0.0, 2000);
        assert!((peak(&mut s, 0.0, 400) - 2.0).abs() < 1e-6);
        // moving, then 50 ms at rest: it starts again from nothing
        peak(&mut s, 0.05, 100);
        peak(&mut s, 0.0, 500);
        assert!(peak(&mut s, 0.0, 200) < 0.2);
    }

    #[test]
    fn a_slip_while_it_grows_caps_the_level_and_latches_nothing() {
        let mut s = probed();
        peak(&mut s, 0.0, 1500);
        // a slip at half the level (seen after 5 ms one way): capped at 0.8
        // of the share it had then
        peak(&mut s, 3e-3, 60);
        assert_eq!(s.dir[0], 0.0);
        assert!(
            (s.cap[0] - 0.8 * 1550.0 / 3000.0).abs() < 1e-3,
            "{}",
            s.cap[0]
        );
        let p = peak(&mut s, 0.0, 4000);
        assert!((p - 2.0 * s.cap[0]).abs() < 1e-6, "{p}");
    }

    #[test]
    fn a_grown_gravity_load_starts_a_new_probe() {
        let mut s = probed();
        let mut g = [0.0; MAX_JOINTS];
        g[0] = 10.0;
        s.set_gravity(&g);
        peak(&mut s, 0.0, 3500);
        assert!(!s.probing[0]);
        g[0] = 12.0; // 20 %: not yet
        s.set_gravity(&g);
        peak(&mut s, 0.0, 10);
        assert!(!s.probing[0]);
        g[0] = 13.0; // 30 %
        s.set_gravity(&g);
        peak(&mut s, 0.0, 10);
        assert!(s.probing[0] && s.factor[0] < 0.01);
    }

    const SIGN: SignModel = SignModel::Tanh {
        velocity_scale: 0.01,
    };
    const ZERO: [f64; MAX_JOINTS] = [0.0; MAX_JOINTS];

    #[test]
    fn a_joint_at_rest_also_gets_the_coupling_left_uncompensated() {
        let mut s = startup();
        let qd = [0.0; MAX_JOINTS];
        let mut u = [0.0; MAX_JOINTS];
        let mut tau = [0.0; MAX_JOINTS];
        u[0] = 1.5;
        let mut hi = f64::NEG_INFINITY;
        let mut lo = f64::INFINITY;
        for _ in 0..400 {
            s.step(&qd, &u, &SIGN, 1e-4, &mut tau);
            hi = hi.max(tau[0] + u[0]);
            lo = lo.min(tau[0] + u[0]);
        }
        // what reaches the joint's friction is the dither alone
        assert!(
            (hi - 2.0).abs() < 1e-6 && (lo + 2.0).abs() < 1e-6,
            "{hi} {lo}"
        );
    }

    #[test]
    fn at_rest_a_dither_of_the_coulomb_level_with_zero_mean() {
        let mut s = startup();
        let (mut sum, mut peak) = (0.0, 0.0f64);
        let qd = [0.0; MAX_JOINTS];
        let mut tau = [0.0; MAX_JOINTS];
        // four periods at 25 Hz, 10 kHz
        for _ in 0..1600 {
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
            sum += tau[0];
            peak = peak.max(tau[0].abs());
        }
        assert!((peak - 2.0).abs() < 1e-6, "{peak}");
        // the sum of a sampled sine over whole periods: zero to rounding
        assert!((sum / 1600.0).abs() < 1e-9, "{sum}");
    }

    #[test]
    fn two_slips_one_way_latch_the_direction_and_rest_releases_it() {
        let mut s = startup();
        let mut tau = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        // two slips of 6 ms backwards, 40 ms apart
        for k in 0..460 {
            qd[0] = if k % 400 < 60 { -3e-3 } else { 0.0 };
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
            assert_eq!(s.dir[0], if k >= 449 { -1.0 } else { 0.0 }, "{k}");
        }
        qd[0] = -3e-3;
        s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
        let w = 1.0 - (-3e-3f64 / 0.01).tanh().abs();
        assert!((tau[0] + 2.0 * w).abs() < 1e-9, "{}", tau[0]);
        // 50 ms below the latch speed: the dither again
        qd[0] = 0.0;
        for _ in 0..501 {
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
        }
        assert_eq!(s.dir[0], 0.0);
    }

    #[test]
    fn slips_both_ways_in_turn_never_latch_and_cut_the_level() {
        // a level above the true breakaway: the joint slips on every crest
        let mut s = startup();
        let mut tau = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        for k in 0..10_000 {
            qd[0] = match k % 400 {
                0..=79 => 4e-3,
                200..=279 => -4e-3,
                _ => 0.0,
            };
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
            assert_eq!(s.dir[0], 0.0, "{k}");
        }
        assert_eq!(s.scale[0], MIN_SCALE);
    }

    #[test]
    fn noise_below_the_latch_speed_never_latches() {
        let mut s = startup();
        let mut tau = [0.0; MAX_JOINTS];
        let mut qd = [0.0; MAX_JOINTS];
        for k in 0..10_000 {
            // alternating excursions above the latch speed, 2 ms each
            qd[0] = if (k / 20) % 2 == 0 { 2.5e-3 } else { -2.5e-3 };
            s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
            assert_eq!(s.dir[0], 0.0);
        }
    }

    #[test]
    fn off_and_gain_zero_give_nothing() {
        let f = [JointFriction::new(0.0, 2.0)];
        let mut tau = [0.0; MAX_JOINTS];
        let qd = [0.0; MAX_JOINTS];
        for s in [
            &mut Startup::new(StartupConfig::off(), &f, &[Gains::for_mode(Mode::Full)]),
            &mut Startup::new(StartupConfig::on(), &f, &[Gains::for_mode(Mode::Gravity)]),
        ] {
            for _ in 0..100 {
                s.step(&qd, &ZERO, &SIGN, 1e-4, &mut tau);
                assert_eq!(tau[0], 0.0);
            }
        }
    }

    #[test]
    fn out_of_range_settings_are_named() {
        let mut c = StartupConfig::on();
        assert!(c.invalid().is_none());
        c.frequency = f64::NAN;
        assert_eq!(c.invalid().unwrap().0, "start-up frequency");
        c.frequency = 25.0;
        c.amplitude = -1.0;
        assert_eq!(c.invalid().unwrap().0, "start-up amplitude");
    }
}
