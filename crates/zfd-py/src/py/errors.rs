//! The exception tree under `zfd.ZfdError` and the mapping of the Rust
//! errors onto it (and onto ValueError, IndexError, OSError and
//! FileNotFoundError where Python has its own).

use std::path::Path;

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyIndexError, PyOSError, PyValueError};
use pyo3::prelude::*;
use zfd::{LogError as RsLogError, SimError};
use zfd_core::ModelError as RsModelError;
use zfd_pmsm::PmsmError;

use crate::batch::BatchError;

create_exception!(
    zfd,
    ZfdError,
    PyException,
    "Base of every error zfd raises (besides ValueError for bad array shapes or values, TypeError, FileNotFoundError)."
);
create_exception!(
    zfd,
    ModelError,
    ZfdError,
    "A robot or motor model was refused (bad file, bad parameter)."
);
create_exception!(
    zfd,
    UrdfError,
    ModelError,
    "A URDF could not be parsed or describes what zfd does not model."
);
create_exception!(
    zfd,
    SimulationError,
    ZfdError,
    "A simulation could not be set up or run."
);
create_exception!(
    zfd,
    LogError,
    ZfdError,
    "An MCAP log could not be written or read."
);
create_exception!(
    zfd,
    IdentificationError,
    ZfdError,
    "Parameters could not be identified from a trace (too little motion, a rank-deficient regressor)."
);

create_exception!(
    zfd,
    PayloadError,
    ModelError,
    "A payload or tool was refused: a malformed or non-finite number, a negative or huge mass, an inertia no body has, a tool file that is not JSON with mass and com."
);

/// A payload refused.
pub(super) fn payload_err(e: zfd_core::PayloadError) -> PyErr {
    PayloadError::new_err(e.to_string())
}

/// A model error from loading or building a model.
pub(super) fn model_err(e: RsModelError) -> PyErr {
    match e {
        RsModelError::UrdfTooLarge { .. }
        | RsModelError::UrdfXml { .. }
        | RsModelError::UrdfTooDeep { .. }
        | RsModelError::UrdfInvalid { .. }
        | RsModelError::MimicJoint { .. }
        | RsModelError::Transmission { .. }
        | RsModelError::MissingLink { .. }
        | RsModelError::NotATree(_)
        | RsModelError::UnsupportedJoint { .. }
        | RsModelError::ZeroAxis { .. } => UrdfError::new_err(e.to_string()),
        RsModelError::Io { .. } => PyOSError::new_err(e.to_string()),
        RsModelError::Payload(p) => payload_err(p),
        _ => ModelError::new_err(e.to_string()),
    }
}

/// A model error from an algorithm call: bad inputs are `ValueError`.
pub(super) fn input_err(e: RsModelError) -> PyErr {
    match e {
        RsModelError::DofMismatch { .. } | RsModelError::NonFinite { .. } => {
            PyValueError::new_err(e.to_string())
        }
        RsModelError::UnknownFrame { .. } => PyIndexError::new_err(e.to_string()),
        RsModelError::UnknownJoint(_) | RsModelError::UnknownLock { .. } => {
            PyValueError::new_err(e.to_string())
        }
        other => model_err(other),
    }
}

pub(super) fn batch_err(e: BatchError) -> PyErr {
    let msg = e.to_string();
    match e.error {
        RsModelError::DofMismatch { .. } | RsModelError::NonFinite { .. } => {
            PyValueError::new_err(msg)
        }
        RsModelError::UnknownFrame { .. } => PyIndexError::new_err(msg),
        _ => ModelError::new_err(msg),
    }
}

pub(super) fn motor_err(e: PmsmError) -> PyErr {
    ModelError::new_err(format!("motor: {e}"))
}

pub(super) fn log_err(e: RsLogError) -> PyErr {
    match &e {
        RsLogError::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err((2, e.to_string(), path.display().to_string()))
        }
        _ => LogError::new_err(e.to_string()),
    }
}

pub(super) fn sim_err(e: SimError) -> PyErr {
    match e {
        SimError::Hardware(zfd::HardwareError::Model(m)) => model_err(m),
        e @ (SimError::InvalidSetting { .. } | SimError::InvalidExcitation) => {
            PyValueError::new_err(e.to_string())
        }
        e @ SimError::Hardware(
            zfd::HardwareError::InvalidSetting { .. }
            | zfd::HardwareError::UnsupportedDriveMode { .. },
        ) => PyValueError::new_err(e.to_string()),
        SimError::Sink(m) => LogError::new_err(m.to_string()),
        other => SimulationError::new_err(other.to_string()),
    }
}

/// `FileNotFoundError` (errno 2, with the file name) if `path` does not exist.
pub(super) fn require_file(path: &Path) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err((
            2,
            "No such file or directory",
            path.display().to_string(),
        )))
    }
}
pub(super) fn calib_err(e: zfd::CalibError) -> PyErr {
    match e {
        zfd::CalibError::Model(m) => model_err(m),
        zfd::CalibError::Log(l) => log_err(l),
        e @ (zfd::CalibError::OutOfRange { .. }
        | zfd::CalibError::NoSuchJoint { .. }
        | zfd::CalibError::TooFewJoints(_)
        | zfd::CalibError::EmptyGrid
        | zfd::CalibError::ExcitationOptions
        | zfd::CalibError::StartPose { .. }) => PyValueError::new_err(e.to_string()),
        other => IdentificationError::new_err(other.to_string()),
    }
}
