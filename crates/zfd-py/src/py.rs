//! The Python side: the `#[pyclass]`es and `#[pyfunction]`s (conversions
//! only), one file per concept, and the module `zfd._zfd` that gathers them.

mod compensator;
mod convert;
mod errors;
mod identify;
mod interrupt;
mod load;
mod payload;
mod pmsm;
mod robot;
mod simulate;
mod sweep;
mod trace;

use pyo3::prelude::*;

use errors::{
    IdentificationError, LogError, ModelError, PayloadError, SimulationError, UrdfError, ZfdError,
};

/// The native module `zfd._zfd` (import `zfd`, which re-exports it).
#[pymodule]
pub fn _zfd(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ZfdError", py.get_type::<ZfdError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("UrdfError", py.get_type::<UrdfError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("IdentificationError", py.get_type::<IdentificationError>())?;
    m.add("PayloadError", py.get_type::<PayloadError>())?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<compensator::PyCompensator>()?;
    m.add_class::<pmsm::PyPmsm>()?;
    m.add_class::<trace::PyRawTrace>()?;
    m.add_class::<simulate::PyPreparedRun>()?;
    m.add_function(wrap_pyfunction!(simulate::prepare_run, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::run_trace, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_summary, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_summaries, m)?)?;
    m.add_function(wrap_pyfunction!(trace::read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(identify::identify, m)?)?;
    m.add_function(wrap_pyfunction!(payload::identify_payload, m)?)?;
    m.add("JOINT_CHANNELS", trace::joint_channels())?;
    m.add("TERM_CHANNELS", trace::term_channels())?;
    m.add("CHANNEL_DESCRIPTIONS", trace::channel_descriptions())?;
    m.add_function(wrap_pyfunction!(simulate::scenarios, m)?)?;
    m.add("MAX_JOINTS", zfd::MAX_JOINTS)?;
    m.add("FULL_MODE_INERTIA_GAIN", zfd::FULL_MODE_INERTIA_GAIN)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
