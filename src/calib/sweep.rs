//! The paper's friction-gain sweep (its section 4): every pair of Coulomb
//! and viscous compensation gains of one joint, run on `drag-j2` and
//! `drag-release` in parallel and scored ([`SweepPoint`]), with the sweep's
//! CSV and one-screen summary.
//!
//! A preset of the sweep engine ([`crate::run_ordered`], what `zfd sweep`
//! runs on): its grid is the two gains of one joint (the controller's
//! model friction of that joint scaled, the true arm's kept), its job a
//! `drag-j2` and a `drag-release` run per cell with a probe that counts
//! stick-slip reversals, and its scoring the paper's.

use std::fmt::Write as _;

use serde::Serialize;
use zfd_core::{Mode, Robot};

use super::CalibError;
use crate::hardware::SensorNoise;
use crate::scenario::ScenarioKind;
use crate::sim::{run, SimConfig, Summary, TickSink};
use zfd_control::TickRecord;

/// What counts as jamming in the sweep.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct JamCriteria {
    /// Largest acceptable error to the hand's target while it pulls \[rad\]
    /// (default 5 deg: the arm lags or stalls behind the hand).
    pub target_error_max: f64,
    /// Velocity sign reversals of the dragged joint while the hand pulls it
    /// one way that count as stick-slip (default 2).
    pub reversals: u32,
    /// Hysteresis of a reversal: the speed must pass +-this \[rad/s\]
    /// (default 0.01).
    pub reversal_speed: f64,
}

impl Default for JamCriteria {
    fn default() -> Self {
        Self {
            target_error_max: 5f64.to_radians(),
            reversals: 2,
            reversal_speed: 0.01,
        }
    }
}

/// Settings of [`sweep`].
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// Joint whose compensation is swept (index from 0: the paper's joint
    /// 2 is 1).
    pub joint: usize,
    /// Coulomb compensation gains (1 = the model's Coulomb level).
    pub coulomb_gains: Vec<f64>,
    /// Viscous compensation gains.
    pub viscous_gains: Vec<f64>,
    /// Compensation mode.
    pub mode: Mode,
    /// Sensor noise of the runs.
    pub noise: Option<SensorNoise>,
    /// Seed of the runs.
    pub seed: u64,
    /// Jamming criteria.
    pub jam: JamCriteria,
}

impl SweepOptions {
    /// The default grid for the paper's joint 2 in `mode`: gains 0 to 2 in
    /// steps of 0.25 for both (81 pairs, 162 runs of 3.5 s).
    pub fn new(mode: Mode) -> Self {
        let g: Vec<f64> = (0..=8).map(|k| 0.25 * k as f64).collect();
        Self {
            joint: 1,
            coulomb_gains: g.clone(),
            viscous_gains: g,
            mode,
            noise: Some(SensorNoise::default()),
            seed: 0,
            jam: JamCriteria::default(),
        }
    }
}

/// One pair of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepPoint {
    /// Coulomb gain.
    pub coulomb_gain: f64,
    /// Viscous gain.
    pub viscous_gain: f64,
    /// Coulomb compensation of the joint \[N*m\] (gain x model level).
    pub coulomb_nm: f64,
    /// Viscous compensation of the joint \[N*m*s/rad\].
    pub viscous_nms: f64,
    /// Operator effort of `drag-j2`, RMS \[N*m\].
    pub effort_rms: f64,
    /// Peak operator effort of `drag-j2` \[N*m\].
    pub effort_peak: f64,
    /// Whether `drag-j2` reached 30 +- 1 deg.
    pub reached_target: bool,
    /// Largest target error while the hand pulls (`drag-j2`) \[rad\].
    pub target_error_max: f64,
    /// Velocity sign reversals of the joint while the hand pulls (`drag-j2`).
    pub reversals: u32,
    /// Whether `drag-release` stayed within 1 deg of the release pose target.
    pub release_holds: bool,
    /// Drift speed after release (`drag-release`) \[rad/s\].
    pub drift_speed: f64,
    /// Whether the runaway detector fired in either run.
    pub runaway: bool,
    /// Jamming: not reached, target error above the bound, or stick-slip
    /// (reversals at or above the criterion) in `drag-j2`.
    pub jam: bool,
    /// Acceptable: reached, no jam, no runaway, and the release holds.
    pub acceptable: bool,
}

/// The whole sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepResult {
    /// Mode.
    pub mode: String,
    /// Joint name.
    pub joint: String,
    /// The model's Coulomb level of the joint \[N*m\].
    pub model_coulomb: f64,
    /// The model's viscous coefficient of the joint \[N*m*s/rad\].
    pub model_viscous: f64,
    /// Every pair, Coulomb-major.
    pub points: Vec<SweepPoint>,
    /// Wall-clock time \[s\].
    pub wall_time_s: f64,
}

/// Counts velocity sign reversals of one joint while the hand pulls.
struct ReversalProbe {
    joint: usize,
    window: (f64, f64),
    speed: f64,
    state: i8,
    reversals: u32,
}

impl TickSink for ReversalProbe {
    fn tick(&mut self, rec: &TickRecord) -> Result<(), crate::SinkError> {
        if rec.t < self.window.0 || rec.t > self.window.1 || rec.tau_operator[self.joint] == 0.0 {
            return Ok(());
        }
        let v = rec.qd[self.joint];
        let s = if v > self.speed {
            1
        } else if v < -self.speed {
            -1
        } else {
            0
        };
        if s != 0 {
            if self.state != 0 && s != self.state {
                self.reversals += 1;
            }
            self.state = s;
        }
        Ok(())
    }
}

/// Runs the paper's calibration sweep (see the module documentation).
/// `progress(done, total)` is called after each pair, from worker threads.
///
/// Errors: [`CalibError::EmptyGrid`], [`CalibError::OutOfRange`] (a negative
/// or non-finite gain), [`CalibError::NoSuchJoint`], [`CalibError::TooFewJoints`]; [`CalibError::Sim`] if a run fails.
pub fn sweep(
    robot: &Robot,
    opts: &SweepOptions,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<SweepResult, CalibError> {
    let n = robot.dof();
    if opts.joint >= n {
        return Err(CalibError::NoSuchJoint {
            joint: opts.joint + 1,
            dof: n,
        });
    }
    if n < 2 {
        return Err(CalibError::TooFewJoints(n));
    }
    if opts.coulomb_gains.is_empty() || opts.viscous_gains.is_empty() {
        return Err(CalibError::EmptyGrid);
    }
    for &g in opts.coulomb_gains.iter().chain(&opts.viscous_gains) {
        if !(g.is_finite() && g >= 0.0) {
            return Err(CalibError::OutOfRange {
                what: "a gain",
                value: g,
                reason: "finite and >= 0",
            });
        }
    }
    let base = robot.friction()[opts.joint];
    let pairs: Vec<(f64, f64)> = opts
        .coulomb_gains
        .iter()
        .flat_map(|&c| opts.viscous_gains.iter().map(move |&v| (c, v)))
        .collect();
    let t0 = std::time::Instant::now();
    // the sweep engine (`zfd sweep`'s): a job per pair, results in the grid's order
    let points = crate::run_ordered(
        pairs.len(),
        None,
        |i| sweep_point(robot, opts, pairs[i].0, pairs[i].1),
        progress,
        None,
    )
    .map_err(|e| CalibError::Sweep(e.to_string()))?;
    let points: Result<Vec<SweepPoint>, CalibError> = points
        .into_iter()
        .map(|p| p.unwrap_or_else(|| Err(CalibError::Sweep("cancelled".into()))))
        .collect();
    Ok(SweepResult {
        mode: opts.mode.name().into(),
        joint: robot.joint_names()[opts.joint].clone(),
        model_coulomb: base.coulomb_positive,
        model_viscous: base.viscous,
        points: points?,
        wall_time_s: t0.elapsed().as_secs_f64(),
    })
}

fn sweep_point(
    robot: &Robot,
    opts: &SweepOptions,
    kc: f64,
    kv: f64,
) -> Result<SweepPoint, CalibError> {
    let j = opts.joint;
    let mut fr = robot.friction().to_vec();
    fr[j] = fr[j].scaled(kv, kc);
    let model = robot.with_friction(&fr)?;
    let run_one = |kind: ScenarioKind| -> Result<(Summary, u32), CalibError> {
        let mut cfg = SimConfig::new(kind).with_mode(opts.mode);
        cfg.robot = model.clone();
        cfg.plant_friction = Some(robot.friction().to_vec());
        cfg.noise = opts.noise;
        cfg.seed = opts.seed;
        let end = if kind == ScenarioKind::DragJ2 {
            2.5
        } else {
            2.0
        };
        let mut probe = ReversalProbe {
            joint: j,
            window: (0.5, end),
            speed: opts.jam.reversal_speed,
            state: 0,
            reversals: 0,
        };
        let out = run(&cfg, Some(&mut probe), None)?;
        Ok((out.summary, probe.reversals))
    };
    let (drag, rev) = run_one(ScenarioKind::DragJ2)?;
    let (rel, _) = run_one(ScenarioKind::DragRelease)?;
    // drag-j2 always has a hand and drag-release a release: the figures
    // are there (NaN would show if not, never a silent 0)
    let nan = f64::NAN;
    let target_error_max = drag.target_error_max.unwrap_or(nan);
    // jammed: the hand did not get the joint to its target (a run the
    // runaway detector stopped counts as a runaway, not as a jam)
    let jam = (!drag.reached_target && drag.stopped_by.is_none())
        || target_error_max > opts.jam.target_error_max
        || rev >= opts.jam.reversals;
    let runaway = drag.runaway || rel.runaway;
    let f = robot.friction()[j];
    Ok(SweepPoint {
        coulomb_gain: kc,
        viscous_gain: kv,
        coulomb_nm: kc * f.coulomb_positive,
        viscous_nms: kv * f.viscous,
        effort_rms: drag.effort_rms.unwrap_or(nan),
        effort_peak: drag.effort_peak.unwrap_or(nan),
        reached_target: drag.reached_target,
        target_error_max,
        reversals: rev,
        release_holds: rel.reached_target,
        drift_speed: rel.drift_speed.unwrap_or(nan),
        runaway,
        jam,
        acceptable: drag.reached_target && !jam && !runaway && rel.reached_target,
    })
}

impl SweepResult {
    /// The pair of least effort among the acceptable ones.
    pub fn best(&self) -> Option<&SweepPoint> {
        self.points
            .iter()
            .filter(|p| p.acceptable)
            .min_by(|a, b| a.effort_rms.total_cmp(&b.effort_rms))
    }

    /// The sweep as CSV text (header and one line per pair).
    pub fn to_csv(&self) -> String {
        let mut s = String::from(
            "mode,joint,coulomb_gain,viscous_gain,coulomb_nm,viscous_nms,effort_rms_nm,effort_peak_nm,reached_target,target_error_max_deg,reversals,release_holds,drift_speed_rad_s,runaway,jam,acceptable\n",
        );
        for p in &self.points {
            let _ = writeln!(
                s,
                "{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{:.4},{},{},{:.6},{},{},{}",
                self.mode,
                self.joint,
                p.coulomb_gain,
                p.viscous_gain,
                p.coulomb_nm,
                p.viscous_nms,
                p.effort_rms,
                p.effort_peak,
                p.reached_target,
                p.target_error_max.to_degrees(),
                p.reversals,
                p.release_holds,
                p.drift_speed,
                p.runaway,
                p.jam,
                p.acceptable
            );
        }
        s
    }

    /// A one-screen summary: a map of the grid (`.` acceptable, `R`
    /// runaway, `J` jam, `D` release drifts, `*` the best) and the best pair.
    pub fn summary_text(&self) -> String {
        let mut s = String::new();
        let mut cs: Vec<f64> = self.points.iter().map(|p| p.coulomb_gain).collect();
        let mut vs: Vec<f64> = self.points.iter().map(|p| p.viscous_gain).collect();
        cs.sort_by(f64::total_cmp);
        cs.dedup();
        vs.sort_by(f64::total_cmp);
        vs.dedup();
        let best = self.best();
        let _ = writeln!(
            s,
            "zfd calibrate sweep: {} in {} mode, {} pairs in {:.1} s (model: Coulomb {:.3} N*m, viscous {:.3} N*m*s/rad)",
            self.joint,
            self.mode,
            self.points.len(),
            self.wall_time_s,
            self.model_coulomb,
            self.model_viscous
        );
        let _ = writeln!(
            s,
            "  effort rms [N*m] of drag-j2; R runaway, J jam, D drifts after release, * best"
        );
        let _ = write!(s, "  {:>8} |", "kc \\ kv");
        for v in &vs {
            let _ = write!(s, " {v:>6.2}");
        }
        let _ = writeln!(s);
        for c in &cs {
            let _ = write!(s, "  {c:>8.2} |");
            for v in &vs {
                let p = self
                    .points
                    .iter()
                    .find(|p| p.coulomb_gain == *c && p.viscous_gain == *v);
                let cell = match p {
                    None => "     -".to_string(),
                    Some(p) if best.is_some_and(|b| std::ptr::eq(b, p)) => {
                        format!("{:>5.2}*", p.effort_rms)
                    }
                    Some(p) if p.runaway => "     R".into(),
                    Some(p) if p.jam => "     J".into(),
                    Some(p) if !p.release_holds => "     D".into(),
                    Some(p) => format!("{:>6.2}", p.effort_rms),
                };
                let _ = write!(s, " {cell}");
            }
            let _ = writeln!(s);
        }
        match best {
            Some(b) => {
                let _ = writeln!(
                    s,
                    "  best: Coulomb gain {:.2} ({:.3} N*m), viscous gain {:.2} ({:.3} N*m*s/rad): effort rms {:.3} N*m, peak {:.3} N*m",
                    b.coulomb_gain, b.coulomb_nm, b.viscous_gain, b.viscous_nms, b.effort_rms, b.effort_peak
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  best: none (no pair reached the target without runaway or jam)"
                );
            }
        }
        s
    }
}
