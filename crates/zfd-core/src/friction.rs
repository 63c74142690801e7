//! Joint friction on the joint (output) side, eq (7)-(8) of the paper,
//! with the extensions a compensator and a plant need.
//!
//! ```text
//! tau_f(qd) = Fv qd + s(qd) Fc(dir) + s(qd) (Fs(dir) - Fc(dir)) exp(-(qd / vs)^2)
//! ```
//!
//! * `Fv` viscous coefficient \[N*m*s/rad\], `Fc` Coulomb level \[N*m\], taken
//!   for the direction of motion (`coulomb_positive` for qd > 0,
//!   `coulomb_negative` for qd < 0, both given as positive magnitudes);
//! * `s` a sign function: the exact `sign` (s(0) = 0), or a smooth one
//!   ([`SignModel`]) so that a compensator does not chatter at rest;
//! * the optional Stribeck term raises the level at low speed to the static
//!   (breakaway) friction `Fs`, decaying with the Stribeck velocity `vs`.
//!
//! **Load-dependent Coulomb friction** (strain-wave and other gears whose
//! tooth and bearing forces grow with the torque they carry): both levels
//! grow by `mu |tau_load|`,
//!
//! ```text
//! Fc(dir, tau_load) = Fc(dir) + mu |tau_load|,   Fs(dir, tau_load) = Fs(dir) + mu |tau_load|
//! ```
//!
//! the additive form of the load-dependent joint-friction models (a Coulomb
//! level linear in the load torque, as Bittencourt et al., IROS 2010, fit
//! on strain-wave robot joints; about `mu = 0.1` on some), with `mu`
//! ([`JointFriction::load`]) dimensionless. The Stribeck excess `Fs - Fc`
//! does not grow with the load, so the term stays linear in the parameters
//! for identification: its regressor column is `|tau_load| s(qd)`. The
//! load torque in this crate is the **gravity torque `G_j(q)` of the joint**:
//! the torque the gear carries in hand guiding, where the arm moves slowly
//! and gravity dominates the joint torque, and the one torque a compensator
//! has without a loop through its own output (the transmitted torque
//! includes the friction compensation itself). `load = 0` (the default):
//! none, the paper's model.
//!
//! The sign convention is that of a dissipative torque written on the
//! equation's torque side: the torque a motor must add to overcome friction,
//! `tau = H qdd + C qd + G + tau_f`.

use crate::error::{ModelError, Result};
use crate::prelude::*;

/// The sign function used for Coulomb (and Stribeck) friction.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum SignModel {
    /// `sign(qd)` with `sign(0) = 0`: the textbook model (and the reference data's).
    #[default]
    Sign,
    /// `tanh(qd / velocity_scale)` \[rad/s\]: smooth, never exactly saturated.
    Tanh {
        /// Velocity at which the sign reaches tanh(1) = 0.76 \[rad/s\].
        velocity_scale: f64,
    },
    /// Linear inside `|qd| < band` \[rad/s\], saturated outside.
    Linear {
        /// Half-width of the linear band \[rad/s\].
        band: f64,
    },
}

/// `tanh x = (1 - e) / (1 + e)` with `e = exp(-2 |x|)`, the sign of `x`
/// restored: one `exp` (the inlined, table-driven one of `crate::exp`)
/// instead of `tanh` (an `expm1` and more), which matters in a plant that
/// evaluates it 24 times per control tick. `1 - e` is exact (Sterbenz) for
/// `e >= 1/2`, so the absolute error stays below about 4.5e-16: `e` is
/// within 1 ulp of libm's (so about 1.5 ulp, 2^-53 each, of the truth),
/// amplified at most 2 times by `d tanh / de = -2 / (1 + e)^2`, plus the
/// rounding of the division. The relative error grows as `|x|` falls
/// (1e-13 at `|x| = 1e-3`), harmless for a friction torque `Fc s(qd)`. NaN
/// gives NaN.
#[inline]
fn tanh_by_exp(x: f64) -> f64 {
    let e = zfd_math::exp(-2.0 * x.abs());
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

impl SignModel {
    /// Evaluates the sign function at `qd`.
    #[inline]
    pub fn eval(&self, qd: f64) -> f64 {
        match *self {
            SignModel::Sign => {
                if qd > 0.0 {
                    1.0
                } else if qd < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            SignModel::Tanh { velocity_scale } => {
                let x = qd / velocity_scale;
                // tanh(x) rounds to +-1 exactly for |x| > 19.1
                if x > 19.5 {
                    1.0
                } else if x < -19.5 {
                    -1.0
                } else {
                    tanh_by_exp(x)
                }
            }
            SignModel::Linear { band } => (qd / band).clamp(-1.0, 1.0),
        }
    }

    /// Checks the scale or band is positive and finite.
    pub fn validate(&self) -> Result<()> {
        let (what, v) = match *self {
            SignModel::Sign => return Ok(()),
            SignModel::Tanh { velocity_scale } => ("tanh velocity scale", velocity_scale),
            SignModel::Linear { band } => ("linear band", band),
        };
        if !(v.is_finite() && v > 0.0) {
            return Err(ModelError::InvalidParameter {
                what,
                name: "sign model".into(),
                value: v,
                reason: "must be positive and finite",
            });
        }
        Ok(())
    }
}

/// The Stribeck (low-speed) part of a joint's friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stribeck {
    /// Static (breakaway) friction for qd > 0 \[N*m\], >= the Coulomb level.
    pub static_positive: f64,
    /// Static friction for qd < 0 \[N*m\] (magnitude).
    pub static_negative: f64,
    /// Stribeck velocity \[rad/s\] (> 0).
    pub velocity: f64,
}

/// Friction of one joint, joint side (the model of this module).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointFriction {
    /// Viscous coefficient Fv \[N*m*s/rad\].
    pub viscous: f64,
    /// Coulomb level for positive velocity \[N*m\].
    pub coulomb_positive: f64,
    /// Coulomb level for negative velocity \[N*m\] (a magnitude, >= 0).
    pub coulomb_negative: f64,
    /// Optional Stribeck term.
    pub stribeck: Option<Stribeck>,
    /// Load coefficient `mu` (dimensionless, `0 ..= MAX_LOAD_COEFFICIENT`):
    /// both Coulomb levels (and the static ones) grow by `mu |tau_load|`,
    /// `tau_load` the joint's gravity torque (module documentation). 0: none.
    pub load: f64,
}

/// The thermal drift of a robot's joint friction (a model file's
/// `friction.thermal`; what a plant with temperature does, not what a
/// compensator uses): each joint's temperature rise `T` over ambient \[K\]
/// follows `dT/dt = (P_f - T / R_th) / C_th`, `P_f = |tau_f qd|` the
/// friction power, and the whole friction (viscous, Coulomb, Stribeck,
/// load) scales by `max(1 - alpha T, 1 - max_drop)`. Per joint `C_th =
/// capacity_per_nm * Fc` (its Coulomb level standing for its size) and
/// `R_th = time_constant / C_th`. The defaults give about -20 % friction
/// after ten minutes of drag motion (zfd's `drag-cycle` scenario).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionThermal {
    /// Friction's relative drop per kelvin of temperature rise \[1/K\]
    /// (default 0.01).
    pub alpha: f64,
    /// Thermal time constant `R_th C_th` of every joint \[s\] (default 600).
    pub time_constant: f64,
    /// Heat capacity per N*m of the joint's Coulomb level \[J/K per N*m\]
    /// (default 5.8).
    pub capacity_per_nm: f64,
    /// Largest relative drop of the friction, in \[0, 1) (default 0.5).
    pub max_drop: f64,
}

impl Default for FrictionThermal {
    /// 1 %/K, 600 s, 5.8 J/K per N*m, at most -50 %.
    fn default() -> Self {
        Self {
            alpha: 0.01,
            time_constant: 600.0,
            capacity_per_nm: 5.8,
            max_drop: 0.5,
        }
    }
}

impl FrictionThermal {
    /// The same model `k` times faster: the time constant and the heat
    /// capacity divided by `k` (the resistance kept), so that a temperature
    /// history `T(t)` becomes `T(k t)` for the same friction power history
    /// (a periodic motion's, on average).
    pub fn sped_up(&self, k: f64) -> Self {
        Self {
            time_constant: self.time_constant / k,
            capacity_per_nm: self.capacity_per_nm / k,
            ..*self
        }
    }

    /// Checks every parameter is finite and in range: `alpha >= 0`, the
    /// time constant and the capacity > 0, `0 <= max_drop < 1`.
    pub fn validate(&self) -> Result<()> {
        let check = |what: &'static str, v: f64, ok: bool, reason: &'static str| {
            if ok && v.is_finite() {
                Ok(())
            } else {
                Err(ModelError::InvalidParameter {
                    what,
                    name: "friction.thermal".into(),
                    value: v,
                    reason,
                })
            }
        };
        check("alpha", self.alpha, self.alpha >= 0.0, "must be >= 0")?;
        check(
            "time_constant",
            self.time_constant,
            self.time_constant > 0.0,
            "must be > 0",
        )?;
        check(
            "capacity_per_nm",
            self.capacity_per_nm,
            self.capacity_per_nm > 0.0,
            "must be > 0",
        )?;
        check(
            "max_drop",
            self.max_drop,
            (0.0..1.0).contains(&self.max_drop),
            "must be in [0, 1)",
        )
    }
}

/// Largest load coefficient a model may give (dimensionless): a Coulomb
/// level that grows by the whole load torque is no gear's (reported
/// strain-wave values are about 0.1).
pub const MAX_LOAD_COEFFICIENT: f64 = 1.0;

impl JointFriction {
    /// Symmetric viscous + Coulomb friction, the paper's model.
    pub fn new(viscous: f64, coulomb: f64) -> Self {
        Self {
            viscous,
            coulomb_positive: coulomb,
            coulomb_negative: coulomb,
            stribeck: None,
            load: 0.0,
        }
    }

    /// The Coulomb and static (breakaway) levels for the direction of
    /// `direction` (`>= 0`: positive) at the load torque `tau_load`
    /// \[N*m\]: `(Fc + mu |tau_load|, Fs + mu |tau_load|)`, `Fs = Fc`
    /// without a Stribeck term. Both are magnitudes.
    #[inline]
    pub fn levels(&self, direction: f64, tau_load: f64) -> (f64, f64) {
        let (fc, fs) = if direction >= 0.0 {
            (
                self.coulomb_positive,
                self.stribeck
                    .map_or(self.coulomb_positive, |s| s.static_positive),
            )
        } else {
            (
                self.coulomb_negative,
                self.stribeck
                    .map_or(self.coulomb_negative, |s| s.static_negative),
            )
        };
        let extra = self.load * tau_load.abs();
        (fc + extra, fs + extra)
    }

    /// This friction at the load torque `tau_load` \[N*m\]: the levels
    /// raised by `mu |tau_load|` and the load coefficient folded in (0),
    /// so that [`JointFriction::torque`] (and [`JointFriction::prepare`])
    /// give the loaded friction. Itself when `load` is 0.
    pub fn at_load(&self, tau_load: f64) -> Self {
        if self.load == 0.0 {
            return *self;
        }
        let extra = self.load * tau_load.abs();
        Self {
            viscous: self.viscous,
            coulomb_positive: self.coulomb_positive + extra,
            coulomb_negative: self.coulomb_negative + extra,
            stribeck: self.stribeck.map(|s| Stribeck {
                static_positive: s.static_positive + extra,
                static_negative: s.static_negative + extra,
                velocity: s.velocity,
            }),
            load: 0.0,
        }
    }

    /// Coulomb (plus Stribeck) torque at the load torque `tau_load`
    /// \[N*m\]: [`JointFriction::coulomb_torque`] plus `mu |tau_load| s(qd)`.
    #[inline]
    pub fn coulomb_torque_loaded(&self, qd: f64, sign: &SignModel, tau_load: f64) -> f64 {
        let tau = self.coulomb_torque(qd, sign);
        if self.load == 0.0 {
            tau
        } else {
            tau + self.load * tau_load.abs() * sign.eval(qd)
        }
    }

    /// Checks every coefficient is finite and non-negative.
    pub fn validate(&self, joint: &str) -> Result<()> {
        let check = |what: &'static str, v: f64| -> Result<()> {
            if !v.is_finite() {
                return Err(ModelError::NonFiniteParameter {
                    what,
                    name: joint.to_string(),
                });
            }
            if v < 0.0 {
                return Err(ModelError::InvalidParameter {
                    what,
                    name: joint.to_string(),
                    value: v,
                    reason: "must be >= 0",
                });
            }
            Ok(())
        };
        check("viscous friction", self.viscous)?;
        check("coulomb friction (+)", self.coulomb_positive)?;
        check("coulomb friction (-)", self.coulomb_negative)?;
        if let Some(s) = &self.stribeck {
            check("static friction (+)", s.static_positive)?;
            check("static friction (-)", s.static_negative)?;
            check("stribeck velocity", s.velocity)?;
            if s.velocity == 0.0 {
                return Err(ModelError::InvalidParameter {
                    what: "stribeck velocity",
                    name: joint.to_string(),
                    value: 0.0,
                    reason: "must be > 0",
                });
            }
        }
        check("load friction coefficient", self.load)?;
        if self.load > MAX_LOAD_COEFFICIENT {
            return Err(ModelError::InvalidParameter {
                what: "load friction coefficient",
                name: joint.to_string(),
                value: self.load,
                reason: "must be <= 1 (the Coulomb level grows by at most the whole load torque)",
            });
        }
        Ok(())
    }

    /// Viscous torque `Fv qd` \[N*m\].
    #[inline]
    pub fn viscous_torque(&self, qd: f64) -> f64 {
        self.viscous * qd
    }

    /// Coulomb (plus Stribeck, if any) torque with the given sign model
    /// \[N*m\], without the load term (no load torque: see
    /// [`JointFriction::coulomb_torque_loaded`]).
    #[inline]
    pub fn coulomb_torque(&self, qd: f64, sign: &SignModel) -> f64 {
        let s = sign.eval(qd);
        let (fc, fs) = if s >= 0.0 {
            (
                self.coulomb_positive,
                self.stribeck.map(|st| st.static_positive),
            )
        } else {
            (
                self.coulomb_negative,
                self.stribeck.map(|st| st.static_negative),
            )
        };
        let mut tau = s * fc;
        if let (Some(fs), Some(st)) = (fs, self.stribeck) {
            let x = qd / st.velocity;
            let x2 = x * x;
            // exp(-x^2) < 1e-19 past x^2 = 44: below any friction level's rounding
            if x2 < 44.0 {
                tau += s * (fs - fc) * zfd_math::exp(-x2);
            }
        }
        tau
    }

    /// Total friction torque `Fv qd + Coulomb(qd)` \[N*m\].
    #[inline]
    pub fn torque(&self, qd: f64, sign: &SignModel) -> f64 {
        self.viscous_torque(qd) + self.coulomb_torque(qd, sign)
    }

    /// The same friction with the viscous and Coulomb parts scaled
    /// (the Stribeck excess and the load coefficient scale with the Coulomb
    /// part).
    pub fn scaled(&self, viscous_scale: f64, coulomb_scale: f64) -> Self {
        Self {
            viscous: self.viscous * viscous_scale,
            coulomb_positive: self.coulomb_positive * coulomb_scale,
            coulomb_negative: self.coulomb_negative * coulomb_scale,
            stribeck: self.stribeck.map(|s| Stribeck {
                static_positive: s.static_positive * coulomb_scale,
                static_negative: s.static_negative * coulomb_scale,
                velocity: s.velocity,
            }),
            load: self.load * coulomb_scale,
        }
    }
}

/// A [`JointFriction`] with its sign model, prepared for many evaluations
/// (a plant evaluates each joint's friction at every RK4 stage): the
/// divisions by the velocity scales become multiplies by their reciprocals,
/// and the velocity-dependent choices (direction of the levels, the tanh
/// saturation, skipping a negligible Stribeck term) are made without
/// branches, which mispredict when a joint hovers around rest. The model and
/// its conventions are those of [`JointFriction::torque`]; the result agrees
/// with it to a few ulp of the friction level (tested): the reciprocal
/// rounds once more, and the Stribeck excess is evaluated, not skipped,
/// where it is below `1e-19` of the levels.
///
/// Without branches it evaluates both `exp` at every velocity, where
/// [`JointFriction::torque`] skips them once the sign saturates: faster for
/// a plant, whose joints spend most of a drag near rest (the virtual
/// hardware uses it: 5 % of a tick), slower for a compensator evaluated at
/// speed (the compensator keeps `JointFriction`, measured on its bench
/// state: 243 against 304 ns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreparedFriction {
    viscous: f64,
    /// `[Fc(+), Fc(-)]`, `[Fs(+), Fs(-)]` (Fs = Fc without a Stribeck term).
    coulomb: [f64; 2],
    static_level: [f64; 2],
    /// `1 / vs`, 0 without a Stribeck term.
    inv_stribeck: f64,
    sign: PreparedSign,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PreparedSign {
    Sign,
    /// `1 / velocity_scale`.
    Tanh(f64),
    /// `1 / band`.
    Linear(f64),
}

/// `a` if `pick` else `b`, without a branch.
#[inline(always)]
fn select(pick: bool, a: f64, b: f64) -> f64 {
    let m = 0u64.wrapping_sub(u64::from(pick));
    f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

impl JointFriction {
    /// This friction with the sign model `sign`, prepared for repeated
    /// evaluation ([`PreparedFriction::torque`]). The parameters are used as
    /// given (validate them first with [`JointFriction::validate`] and
    /// [`SignModel::validate`]); the load term is not in it: prepare
    /// [`JointFriction::at_load`] for a load torque.
    pub fn prepare(&self, sign: &SignModel) -> PreparedFriction {
        let (static_level, inv_stribeck) = match self.stribeck {
            Some(st) => ([st.static_positive, st.static_negative], 1.0 / st.velocity),
            None => ([self.coulomb_positive, self.coulomb_negative], 0.0),
        };
        PreparedFriction {
            viscous: self.viscous,
            coulomb: [self.coulomb_positive, self.coulomb_negative],
            static_level,
            inv_stribeck,
            sign: match *sign {
                SignModel::Sign => PreparedSign::Sign,
                SignModel::Tanh { velocity_scale } => PreparedSign::Tanh(1.0 / velocity_scale),
                SignModel::Linear { band } => PreparedSign::Linear(1.0 / band),
            },
        }
    }
}

impl PreparedFriction {
    /// Viscous torque `Fv qd` \[N*m\].
    #[inline]
    pub fn viscous_torque(&self, qd: f64) -> f64 {
        self.viscous * qd
    }

    /// Total friction torque `Fv qd + s Fc + s (Fs - Fc) exp(-(qd/vs)^2)`
    /// \[N*m\] at `qd` \[rad/s\], as [`JointFriction::torque`].
    #[inline]
    pub fn torque(&self, qd: f64) -> f64 {
        self.viscous_torque(qd) + self.coulomb_torque(qd)
    }

    /// The Coulomb (plus Stribeck) part `s Fc + s (Fs - Fc) exp(-(qd/vs)^2)`
    /// \[N*m\], as [`JointFriction::coulomb_torque`].
    #[inline]
    pub fn coulomb_torque(&self, qd: f64) -> f64 {
        let s = match self.sign {
            // sign(0) = 0: copysign(1, qd) masked to zero at qd = 0
            PreparedSign::Sign => select(qd != 0.0, 1.0f64.copysign(qd), 0.0),
            PreparedSign::Tanh(inv) => {
                // tanh rounds to +-1 past |x| = 19.1, as the quotient does
                // (e < 1e-16); the clamp keeps exp on its fast range
                let x = qd * inv;
                let e = zfd_math::exp(-2.0 * x.abs().min(40.0));
                ((1.0 - e) / (1.0 + e)).copysign(x)
            }
            PreparedSign::Linear(inv) => (qd * inv).clamp(-1.0, 1.0),
        };
        // NaN in, NaN out (`min` and the masks above would drop it)
        let s = select(qd.is_nan(), f64::NAN, s);
        let pos = s >= 0.0;
        let fc = select(pos, self.coulomb[0], self.coulomb[1]);
        let fs = select(pos, self.static_level[0], self.static_level[1]);
        let x = qd * self.inv_stribeck;
        // exp(-x^2) below 1e-304 past x^2 = 700 instead of exp's slow path
        let decay = zfd_math::exp(-(x * x).min(700.0));
        s * fc + s * (fs - fc) * decay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_by_exp_is_within_its_stated_error() {
        let mut worst = 0.0_f64;
        let mut x = -20.0;
        while x < 20.0 {
            worst = worst.max((tanh_by_exp(x) - x.tanh()).abs());
            x += 1.37e-4;
        }
        for x in [1e-300, 1e-12, 1e-6, -1e-3, 0.5, -0.55, 19.4] {
            worst = worst.max((tanh_by_exp(x) - x.tanh()).abs());
        }
        // the bound of the doc comment above (3.3e-16 is what this sample finds)
        assert!(worst < 4.5e-16, "{worst:e}");
        assert_eq!(tanh_by_exp(0.0), 0.0);
        assert!(tanh_by_exp(f64::NAN).is_nan());
        // odd, monotone across zero
        assert_eq!(tanh_by_exp(-0.3), -tanh_by_exp(0.3));
        assert!(tanh_by_exp(-1e-9) < 0.0 && tanh_by_exp(1e-9) > 0.0);
    }

    /// The prepared form is the model: within a few ulp of the friction
    /// level (4e-16 of the largest level, the reciprocal's extra rounding
    /// amplified by the slope of tanh and of the Stribeck decay) of
    /// `JointFriction::torque`, for every sign model, with and without a
    /// Stribeck term, asymmetric levels, across rest, and NaN in, NaN out.
    #[test]
    fn prepared_friction_is_the_model() {
        let st = JointFriction {
            viscous: 0.8,
            coulomb_positive: 2.0,
            coulomb_negative: 1.6,
            stribeck: Some(Stribeck {
                static_positive: 2.6,
                static_negative: 2.1,
                velocity: 0.013,
            }),
            load: 0.0,
        };
        let plain = JointFriction::new(0.5, 1.2);
        let signs = [
            SignModel::Sign,
            SignModel::Tanh {
                velocity_scale: 0.002,
            },
            SignModel::Linear { band: 0.01 },
        ];
        for f in [st, plain] {
            for sign in signs {
                let p = f.prepare(&sign);
                let level = f.coulomb_positive.max(f.coulomb_negative) * 1.5;
                let mut qd = -1.5;
                while qd < 1.5 {
                    for v in [qd, qd * 1e-3, qd * 1e-6] {
                        let (a, b) = (p.torque(v), f.torque(v, &sign));
                        let (ca, cb) = (p.coulomb_torque(v), f.coulomb_torque(v, &sign));
                        assert!((ca - cb).abs() <= 4e-16 * level, "{sign:?} qd = {v:e}");
                        assert!(
                            (a - b).abs() <= 4e-16 * level + 2e-16 * b.abs(),
                            "{sign:?} qd = {v:e}: {a:e} vs {b:e}"
                        );
                    }
                    qd += 1.3e-3;
                }
                assert_eq!(p.torque(0.0), f.torque(0.0, &sign));
                assert!(p.torque(f64::NAN).is_nan());
                assert!(p.coulomb_torque(f64::NAN).is_nan());
                for v in [f64::INFINITY, f64::NEG_INFINITY] {
                    assert_eq!(p.coulomb_torque(v), f.coulomb_torque(v, &sign), "{sign:?}");
                }
                assert_eq!(p.torque(1e3), f.torque(1e3, &sign));
            }
        }
    }

    /// The textbook sign has sign(0) = 0; the smooth ones are odd and bounded.
    #[test]
    fn sign_models() {
        assert_eq!(SignModel::Sign.eval(0.0), 0.0);
        assert_eq!(SignModel::Sign.eval(-3.0), -1.0);
        let t = SignModel::Tanh {
            velocity_scale: 0.01,
        };
        assert!((t.eval(0.01) - 1f64.tanh()).abs() < 1e-15);
        assert!((t.eval(-0.5) + t.eval(0.5)).abs() < 1e-15);
        let l = SignModel::Linear { band: 0.02 };
        assert_eq!(l.eval(0.01), 0.5);
        assert_eq!(l.eval(-1.0), -1.0);
        assert!(SignModel::Tanh {
            velocity_scale: -1.0
        }
        .validate()
        .is_err());
    }

    /// Asymmetric Coulomb picks the level of the direction of motion; the
    /// Stribeck term reaches the static level at zero speed and fades out.
    #[test]
    fn asymmetric_and_stribeck() {
        let f = JointFriction {
            viscous: 2.0,
            coulomb_positive: 1.0,
            coulomb_negative: 3.0,
            stribeck: Some(Stribeck {
                static_positive: 1.5,
                static_negative: 4.0,
                velocity: 0.1,
            }),
            load: 0.0,
        };
        let s = SignModel::Sign;
        assert!((f.coulomb_torque(1e-9, &s) - 1.5).abs() < 1e-9);
        assert!((f.coulomb_torque(-1e-9, &s) + 4.0).abs() < 1e-9);
        assert!((f.coulomb_torque(10.0, &s) - 1.0).abs() < 1e-12);
        assert!((f.torque(-10.0, &s) + 23.0).abs() < 1e-12);
        assert!(JointFriction::new(-1.0, 0.0).validate("j").is_err());
    }

    /// The load term raises both levels by `mu |tau_load|` (the Stribeck
    /// excess unchanged), whatever the sign of the load; `at_load` folds it
    /// in; bad coefficients are refused.
    #[test]
    fn load_dependent_coulomb() {
        let mut f = JointFriction {
            viscous: 1.0,
            coulomb_positive: 2.0,
            coulomb_negative: 3.0,
            stribeck: Some(Stribeck {
                static_positive: 4.0,
                static_negative: 5.0,
                velocity: 0.1,
            }),
            load: 0.1,
        };
        assert_eq!(f.levels(1.0, -20.0), (4.0, 6.0));
        assert_eq!(f.levels(-1.0, 20.0), (5.0, 7.0));
        let s = SignModel::Sign;
        let loaded = f.at_load(-20.0);
        assert_eq!(loaded.load, 0.0);
        for qd in [-1.0, -1e-3, 0.0, 1e-3, 0.05, 2.0] {
            let a = f.coulomb_torque_loaded(qd, &s, 20.0);
            let b = loaded.coulomb_torque(qd, &s);
            assert!((a - b).abs() < 1e-12, "{qd}: {a} vs {b}");
        }
        assert_eq!(
            f.coulomb_torque_loaded(2.0, &s, 0.0),
            f.coulomb_torque(2.0, &s)
        );
        assert!(f.validate("j").is_ok());
        for bad in [-0.1, 1.5, f64::NAN, f64::INFINITY] {
            f.load = bad;
            assert!(f.validate("j").is_err(), "{bad}");
        }
        f.load = 0.0;
        assert_eq!(f.at_load(100.0), f);
    }
}
