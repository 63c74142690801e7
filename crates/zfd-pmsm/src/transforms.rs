//! Amplitude-invariant Clarke and Park transforms and the electrical angle.

const SQRT3: f64 = 1.732_050_807_568_877_2;
const INV_SQRT3: f64 = 0.577_350_269_189_625_8;

/// Three phase quantities (V or A), phase `a` on the stator axis at electrical angle 0,
/// `b` at +120 deg, `c` at +240 deg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct Abc {
    /// Phase a (V or A).
    pub a: f64,
    /// Phase b (V or A).
    pub b: f64,
    /// Phase c (V or A).
    pub c: f64,
}

/// Stationary two-axis quantities (V or A); `alpha` along phase a.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct AlphaBeta {
    /// Alpha axis, aligned with phase a (V or A).
    pub alpha: f64,
    /// Beta axis, 90 electrical degrees ahead of alpha (V or A).
    pub beta: f64,
}

/// Rotor-frame quantities (V or A); `d` along the permanent-magnet flux,
/// `q` 90 electrical degrees ahead of `d`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct Dq {
    /// Direct axis (V or A).
    pub d: f64,
    /// Quadrature axis (V or A).
    pub q: f64,
}

impl Dq {
    /// A `Dq` from its two components (V or A).
    #[inline]
    pub const fn new(d: f64, q: f64) -> Self {
        Self { d, q }
    }

    /// Magnitude `sqrt(d^2 + q^2)`: with the amplitude-invariant transform this
    /// is the phase amplitude (V or A).
    #[inline]
    pub fn magnitude(self) -> f64 {
        libm::sqrt(self.d * self.d + self.q * self.q)
    }

    /// `true` if both components are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.d.is_finite() && self.q.is_finite()
    }
}

/// Amplitude-invariant Clarke transform `abc -> alpha beta`:
/// `alpha = (2a - b - c) / 3`, `beta = (b - c) / sqrt(3)`.
///
/// The zero-sequence component `(a + b + c) / 3` is dropped (it is zero for a
/// star-connected machine without neutral).
#[inline]
pub fn clarke(x: Abc) -> AlphaBeta {
    AlphaBeta {
        alpha: (2.0 * x.a - x.b - x.c) * (1.0 / 3.0),
        beta: (x.b - x.c) * INV_SQRT3,
    }
}

/// Inverse amplitude-invariant Clarke transform `alpha beta -> abc` (zero
/// sequence 0): `a = alpha`, `b = -alpha/2 + sqrt(3)/2 beta`, `c = -alpha/2 - sqrt(3)/2 beta`.
#[inline]
pub fn inverse_clarke(x: AlphaBeta) -> Abc {
    let h = -0.5 * x.alpha;
    let s = 0.5 * SQRT3 * x.beta;
    Abc {
        a: x.alpha,
        b: h + s,
        c: h - s,
    }
}

/// Park transform `alpha beta -> dq` at electrical angle `theta_e` (rad):
/// `d = alpha cos + beta sin`, `q = -alpha sin + beta cos`.
#[inline]
pub fn park(x: AlphaBeta, theta_e: f64) -> Dq {
    let (s, c) = zfd_math::sincos(theta_e);
    park_sc(x, s, c)
}

/// Inverse Park transform `dq -> alpha beta` at electrical angle `theta_e` (rad):
/// `alpha = d cos - q sin`, `beta = d sin + q cos`.
#[inline]
pub fn inverse_park(x: Dq, theta_e: f64) -> AlphaBeta {
    let (s, c) = zfd_math::sincos(theta_e);
    inverse_park_sc(x, s, c)
}

/// Park transform with a precomputed `sin(theta_e)`, `cos(theta_e)`.
#[inline]
pub(crate) fn park_sc(x: AlphaBeta, s: f64, c: f64) -> Dq {
    Dq {
        d: x.alpha * c + x.beta * s,
        q: -x.alpha * s + x.beta * c,
    }
}

/// Inverse Park transform with a precomputed `sin(theta_e)`, `cos(theta_e)`.
#[inline]
pub(crate) fn inverse_park_sc(x: Dq, s: f64, c: f64) -> AlphaBeta {
    AlphaBeta {
        alpha: x.d * c - x.q * s,
        beta: x.d * s + x.q * c,
    }
}

pub use zfd_math::wrap_angle;

/// Electrical angle `theta_e = pole_pairs * theta_m`, wrapped into `[-pi, pi)` (rad),
/// from the mechanical rotor angle `theta_m` (rad).
///
/// The product `pole_pairs * theta_m` is rounded by about
/// `pole_pairs |theta_m| x 1e-16` rad (5e-13 rad after 160 turns of a
/// 5-pole-pair motor).
#[inline]
pub fn electrical_angle(pole_pairs: u32, theta_m: f64) -> f64 {
    wrap_angle(pole_pairs as f64 * theta_m)
}
