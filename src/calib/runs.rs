//! The simulations calibration runs besides the sweep: a recorded run for
//! identification, and `drag-j2` with two controller models on one plant.

use zfd_core::{Mode, Robot};

use super::CalibError;
use crate::hardware::SensorNoise;
use crate::scenario::ScenarioKind;
use crate::sim::{run, SimConfig, Summary};
use zfd_control::TickRecord;

/// Operator effort of `drag-j2` on the same plant with two controller
/// models: the plant's own (`plant`) and `model` (e.g. identified). The
/// plant's friction is `plant`'s in both runs; its inertials are the
/// controller model's (an identified model keeps the links). Returns the
/// two summaries (true model first).
pub fn compare_drag(
    plant: &Robot,
    model: &Robot,
    mode: Mode,
    noise: Option<SensorNoise>,
    seed: u64,
) -> Result<(Summary, Summary), CalibError> {
    if plant.joint_names() != model.joint_names() {
        return Err(CalibError::JointMismatch {
            log: model.joint_names().to_vec(),
            model: plant.joint_names().to_vec(),
        });
    }
    let go = |m: &Robot| -> Result<Summary, CalibError> {
        let mut cfg = SimConfig::new(ScenarioKind::DragJ2).with_mode(mode);
        cfg.robot = m.clone();
        cfg.plant_friction = Some(plant.friction().to_vec());
        cfg.noise = noise;
        cfg.seed = seed;
        Ok(run(&cfg, None, None)?.summary)
    };
    Ok((go(plant)?, go(model)?))
}

/// Runs a scenario for identification and returns its records (every
/// `decimate`-th tick; the identification's central differences then span
/// `2 decimate` ticks).
pub fn record_run(
    robot: &Robot,
    scenario: ScenarioKind,
    noise: Option<SensorNoise>,
    seed: u64,
    decimate: u32,
) -> Result<Vec<TickRecord>, CalibError> {
    let mut cfg = SimConfig::new(scenario);
    cfg.robot = robot.clone();
    cfg.noise = noise;
    cfg.seed = seed;
    cfg.trace_decimate = decimate.max(1);
    Ok(run(&cfg, None, None)?.trace)
}
