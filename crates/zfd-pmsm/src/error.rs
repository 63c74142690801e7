//! The crate's single error type.

/// Everything that can go wrong in a checked (fallible) call of this crate.
///
/// Hot-path functions (the RK4 steps, the FOC step) are infallible by design;
/// the constructors and the `try_*` variants return this error instead of
/// panicking or propagating a NaN.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PmsmError {
    /// A parameter or input is NaN or infinite.
    #[error("`{name}` must be finite, got {value}")]
    NonFinite {
        /// Name of the offending parameter or input.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be strictly positive (resistance, inductance,
    /// flux linkage, inertia, currents, bus voltage, rates, ...) is not.
    #[error("`{name}` must be > 0, got {value}")]
    NotPositive {
        /// Name of the offending parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be non-negative (viscous loss, ...) is negative.
    #[error("`{name}` must be >= 0, got {value}")]
    Negative {
        /// Name of the offending parameter.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The number of pole pairs is zero.
    #[error("pole_pairs must be >= 1, got {value}")]
    InvalidPolePairs {
        /// The value given.
        value: u32,
    },
    /// The rated current exceeds the maximum current (A).
    #[error("rated current {rated} A exceeds max current {max} A")]
    RatedAboveMax {
        /// Rated (continuous) current, A.
        rated: f64,
        /// Maximum (peak) current, A.
        max: f64,
    },
    /// The number of RK4 substeps per period is zero.
    #[error("RK4 needs at least one substep per period, got {value}")]
    ZeroSubsteps {
        /// The value given.
        value: u32,
    },
    /// The requested current-loop bandwidth exceeds `2 pi fs / 6` (rad/s).
    #[error("current-loop bandwidth {bandwidth} rad/s exceeds 2*pi*fs/6 = {limit} rad/s")]
    BandwidthTooHigh {
        /// Requested bandwidth, rad/s.
        bandwidth: f64,
        /// The ceiling `2 pi fs / 6`, rad/s.
        limit: f64,
    },
}

/// `Err(NonFinite)` if `value` is NaN or infinite.
#[inline]
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64, PmsmError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PmsmError::NonFinite { name, value })
    }
}

/// Finite and `> 0`.
#[inline]
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, PmsmError> {
    finite(name, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(PmsmError::NotPositive { name, value })
    }
}

/// Finite and `>= 0`.
#[inline]
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64, PmsmError> {
    finite(name, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(PmsmError::Negative { name, value })
    }
}
