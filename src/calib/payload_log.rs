//! The payload wizard's log (`zfd calibrate payload --log FILE.mcap`) and
//! the identification from it (`--from FILE.mcap`): the wizard's options
//! stored in the log's `zfd.run` metadata rebuild its reference, and the
//! logged ticks are sampled and fitted as the live wizard does
//! ([`super::payload`]'s `Measure`).

use std::path::Path;

use serde::{Deserialize, Serialize};
use zfd_core::Robot;
use zfd_pmsm::Dq;

use super::payload::{
    result, sensor_fault, timeline, Measure, PayloadIdentification, PayloadOptions, RunFacts,
    DECIMATE, LOG_DECIMATE,
};
use super::CalibError;
use crate::hardware::VirtualHardware;
use crate::log::{read_log, LogOptions, McapLogger, RunInfo};
use zfd_control::{Reference, SafetyFlags, TickRecord};
/// Identifies the payload from the log of a wizard's run (written with
/// [`PayloadOptions::log`], `zfd calibrate payload --log`): the wizard's
/// reference is rebuilt from the options stored in the log's `zfd.run`
/// metadata, and the logged ticks inside its measured windows are sampled
/// and fitted as the live wizard does, from the logged channels: the
/// controller's estimate of the state (`/joint_estimate`), the motors'
/// currents (`/motors`) and the reference's acceleration at the record's
/// `t`. `robot` is the bare model (`None`: the log's URDF attachment).
///
/// Errors: [`CalibError::Log`] if the file is not a readable zfd log,
/// [`CalibError::NotAWizardLog`] if it is not a wizard's,
/// [`CalibError::JointMismatch`] if its joints are not `robot`'s.
pub fn identify_payload_from_log(
    path: &Path,
    robot: Option<&Robot>,
) -> Result<PayloadIdentification, CalibError> {
    let run = read_log(path)?;
    let not_wizard = || CalibError::NotAWizardLog {
        path: path.to_path_buf(),
        scenario: run.run.get("scenario").cloned().unwrap_or_default(),
    };
    if run.run.get("scenario").map(String::as_str) != Some(WIZARD_SCENARIO) {
        return Err(not_wizard());
    }
    let meta: WizardMeta = run
        .run
        .get("options_json")
        .and_then(|s| serde_json::from_str(s).ok())
        .ok_or_else(not_wizard)?;
    let from_urdf;
    let robot = match robot {
        Some(r) => r,
        None => {
            let urdf = run.urdf.as_deref().ok_or_else(|| {
                CalibError::Wizard(format!(
                    "{}: the log has no robot.urdf attachment (pass the arm with --robot)",
                    path.display()
                ))
            })?;
            from_urdf = Robot::from_urdf_str(urdf)?;
            &from_urdf
        }
    };
    if run.joint_names != robot.joint_names() {
        return Err(CalibError::JointMismatch {
            log: run.joint_names.clone(),
            model: robot.joint_names().to_vec(),
        });
    }
    let n = robot.dof();
    if meta.poses.len() < 3 || meta.poses.iter().any(|p| p.len() != n) {
        return Err(not_wizard());
    }
    let segments = timeline(&meta.poses, meta.amplitude, meta.speed);
    let mut meas = Measure::new(robot, &meta.poses, &segments)?;
    let mut r = Reference::default();
    for rec in &run.records {
        if rec.safety & SafetyFlags::SENSOR_FAULT.bits() != 0 {
            return Err(sensor_fault(rec.t));
        }
        if meas.reference(rec.t, &mut r).is_some() && rec.tick % DECIMATE == 0 {
            meas.sample(rec.t, &rec.q_est, &rec.qd_est, |j| {
                Dq::new(rec.i_d[j], rec.i_q[j])
            })?;
        }
    }
    // a log cut short (an interrupted or recovered run) holds the poses
    // measured before the cut: those are fitted, and the report says so
    let complete = run.run.get("status").map(String::as_str) == Some("complete");
    let logged = run.records.last().map_or(0.0, |r| r.t);
    let cut_short = |e: CalibError| {
        if complete {
            e
        } else {
            CalibError::Wizard(format!(
                "{}: the wizard's run was cut short at t = {logged:.1} s with {} of its {} poses measured, too few to fit ({e}); run the wizard again",
                path.display(),
                meas.poses_measured(),
                meta.poses.len()
            ))
        }
    };
    let f = if meas.poses_measured() == 0 {
        Err(cut_short(CalibError::Wizard("no pose measured".into())))
    } else {
        meas.fit().map_err(cut_short)
    }?;
    let info = RunFacts {
        method: "wizard-log",
        duration: if complete { meta.duration_s } else { logged },
        seed: meta.seed,
        sensor_noise: !meta.ideal_sensors,
        complete,
        poses_measured: meas.poses_measured(),
    };
    Ok(result(robot, &f, meta.poses, &info))
}

/// The `zfd.run` scenario of a wizard's log.
const WIZARD_SCENARIO: &str = "payload-wizard";

/// The wizard's options as its log stores them (`options_json`): what
/// rebuilds its reference, and what its report says.
#[derive(Serialize, Deserialize)]
struct WizardMeta {
    /// The poses visited, in order \[rad or m\].
    poses: Vec<Vec<f64>>,
    amplitude: f64,
    speed: f64,
    duration_s: f64,
    seed: u64,
    ideal_sensors: bool,
    /// The controller's prior (a tool file's JSON).
    prior: zfd_core::ToolFile,
    /// The true payload of the virtual arm (a tool file's JSON).
    payload: zfd_core::ToolFile,
    /// Every `decimate`-th tick is logged.
    decimate: u64,
}

/// The wizard's log while it runs.
pub(super) struct WizardLog {
    pub(super) logger: McapLogger,
    rec: TickRecord,
}

impl WizardLog {
    pub(super) fn create(
        path: &Path,
        robot: &Robot,
        opts: &PayloadOptions,
        poses: &[Vec<f64>],
        end: f64,
    ) -> Result<Self, CalibError> {
        let meta = WizardMeta {
            poses: poses.to_vec(),
            amplitude: opts.amplitude,
            speed: opts.speed,
            duration_s: end,
            seed: opts.seed,
            ideal_sensors: opts.noise.is_none(),
            prior: opts.prior.to_tool_file(),
            payload: opts.payload.to_tool_file(),
            decimate: LOG_DECIMATE,
        };
        let info = RunInfo {
            scenario: WIZARD_SCENARIO.into(),
            mode: "full".into(),
            seed: opts.seed,
            duration_s: end,
            options_json: serde_json::to_string(&meta)
                .map_err(|e| CalibError::Wizard(format!("log options: {e}")))?,
        };
        // every channel at every logged tick: the fit reads the currents
        let log_opts = LogOptions {
            decimate: LOG_DECIMATE as u32,
            diag_decimate: LOG_DECIMATE as u32,
            tf_decimate: LOG_DECIMATE as u32 * 10,
            // a run off the wall clock: waiting for the writer costs only time
            when_full: crate::log::WhenFull::Wait,
            ..LogOptions::default()
        };
        Ok(Self {
            logger: McapLogger::create(path, robot, &info, log_opts)?,
            rec: TickRecord {
                n: robot.dof(),
                ..TickRecord::default()
            },
        })
    }

    /// Tick `k` at `t`, as the simulator's recorder fills it (no hand).
    pub(super) fn tick(
        &mut self,
        k: u64,
        t: f64,
        hw: &VirtualHardware,
        tel: &zfd_control::Telemetry,
    ) -> Result<(), CalibError> {
        if !self.logger.wants(k) {
            return Ok(());
        }
        crate::sim::fill_record(&mut self.rec, k, t, (hw.q(), hw.qd()), tel, hw);
        self.logger.log(&self.rec)?;
        Ok(())
    }

    pub(super) fn finish(self) -> Result<(), CalibError> {
        self.logger.finish(None)?;
        Ok(())
    }
}
