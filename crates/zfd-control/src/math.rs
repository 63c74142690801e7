//! The floating-point functions std gives `f64` and `core` does not, for
//! the `no_std` build: nalgebra's (libm's) in both builds, so that they
//! are the same numbers with and without std.

/// `x.sqrt()`.
#[inline]
pub(crate) fn sqrt(x: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::sqrt(x)
}

/// `x.hypot(y)`.
#[inline]
pub(crate) fn hypot(x: f64, y: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::hypot(x, y)
}

/// `x.ceil()`.
#[inline]
pub(crate) fn ceil(x: f64) -> f64 {
    <f64 as nalgebra::ComplexField>::ceil(x)
}

/// `|v|` of the first `n` entries.
#[inline]
pub(crate) fn norm(v: &[f64]) -> f64 {
    sqrt(v.iter().map(|x| x * x).sum::<f64>())
}
