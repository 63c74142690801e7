//! The true arm's friction as real joints have it, beyond the model's
//! viscous + Coulomb + Stribeck levels: the terms the virtual hardware
//! ([`crate::VirtualHardware`]) adds, each off unless asked for (by an
//! option, or by the model file).
//!
//! * **Stribeck breakaway** ([`crate::PlantOptions::stribeck_ratio`]): where
//!   the model has no Stribeck term, the true static level is
//!   `ratio * Fc` (default 1.2; 1 ..= [`MAX_STRIBECK_RATIO`]).
//! * **Load-dependent Coulomb friction** ([`FrictionEffects::load`], or the
//!   model file's `friction.load`): both levels grow by `mu |G_j(q)|`, with
//!   `G_j(q)` the gravity torque of joint `j` of the *true* arm (its masses,
//!   its payload) — the load the gear carries in hand guiding, see
//!   [`zfd_core::JointFriction::load`]. The plant evaluates `G(q)` once per
//!   control period, at the period's start, and holds it over the RK4
//!   stages like the held voltages (at drag speeds, below 0.5 rad/s, `q`
//!   moves less than 5e-5 rad in a 100 us period, and `mu G` by less than
//!   `mu |dG/dq| 5e-5`: 1e-4 N*m on the paper arm's shoulder at `mu = 0.1`).
//! * **Thermal drift** ([`FrictionEffects::thermal`], or the model file's
//!   `friction.thermal`): each joint has a
//!   temperature rise `T` over ambient \[K\] driven by its friction power,
//!   `dT/dt = (P_f - T / R_th) / C_th` with `P_f = |tau_f(qd) qd|`, and the
//!   whole friction (viscous, Coulomb, Stribeck, load) scales by
//!   `max(1 - alpha T, 1 - max_drop)` (lubricant viscosity falls as the
//!   joint warms). Integrated once per control period, exactly for the
//!   period's power held constant (`T` relaxes by `exp(-dt / tau)`): it is
//!   slow (minutes) against the 100 us period.
//!
//! Thermal parameters per joint: `C_th = capacity_per_nm * Fc_j` (a joint's
//! heat capacity taken proportional to its Coulomb level, a stand-in for its
//! size: bigger joints have bigger gears and housings) and `R_th = tau /
//! C_th`, so every joint has the time constant `tau` and heats at a rate
//! `P_f / C_th ~ |qd| / capacity_per_nm` that depends on how fast it moves,
//! not on its size. The defaults ([`Thermal::default`]) give about -20 %
//! friction after ten minutes of the `drag-cycle` scenario's motion (the
//! dragged joint at 0.29 rad/s RMS, 0.41 peak): measured in `docs/calibration.md`.

use zfd_control::MAX_JOINTS;
use zfd_core::{JointFriction, PreparedFriction, SignModel};

/// Largest Stribeck ratio (static over Coulomb friction) the plant takes:
/// real actuators' breakaway torque is 2-4 times the sliding friction; 3
/// is the largest this plant's integrator is checked with (the stiff
/// substeps grow with the static level, `tests/friction_load.rs`).
pub const MAX_STRIBECK_RATIO: f64 = 3.0;

/// The thermal model of the true arm's joints (module documentation): a
/// model file's `friction.thermal` ([`zfd_core::FrictionThermal`]).
pub use zfd_core::FrictionThermal as Thermal;

/// Whether the true friction drifts with temperature.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum ThermalSetting {
    /// As the model says: its `friction.thermal`, if any (the default).
    #[default]
    Model,
    /// Off, whatever the model says: the friction stays cold.
    Off,
    /// On with these parameters, whatever the model says.
    On(Thermal),
}

impl ThermalSetting {
    /// The thermal model of a plant built from `model`.
    pub fn resolve(&self, model: &zfd_core::Robot) -> Option<Thermal> {
        match *self {
            ThermalSetting::Model => model.friction_thermal(),
            ThermalSetting::Off => None,
            ThermalSetting::On(t) => Some(t),
        }
    }
}

/// The terms the plant adds to the true friction (module documentation);
/// the default adds what the model file has (none on the built-in arms).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FrictionEffects {
    /// The true arm's load coefficient `mu`, every joint (`None`: the
    /// model's own `friction.load`, scaled as its Coulomb levels).
    pub load: Option<f64>,
    /// The thermal model (default: the model's `friction.thermal`, none on
    /// the built-in arms).
    pub thermal: ThermalSetting,
}

/// The true friction's state over a run: the cold friction (the load
/// coefficient in it), the joints' temperatures, and the friction as the
/// RK4 stages evaluate it this period.
#[derive(Clone, Debug)]
pub(crate) struct FrictionState {
    /// The true friction at ambient temperature.
    cold: Vec<JointFriction>,
    thermal: Option<Thermal>,
    /// Per joint: `R_th` \[K/W\] and the temperature rise \[K\].
    resistance: [f64; MAX_JOINTS],
    temperature: [f64; MAX_JOINTS],
    /// `exp(-period / tau)`.
    decay: f64,
    /// Whether any joint has a load term.
    loaded: bool,
    sign: SignModel,
}

impl FrictionState {
    /// The state for the true friction `cold` (the load coefficients in it)
    /// with the Coulomb sign `sign`, at ambient temperature, integrated
    /// every `period` \[s\].
    pub(crate) fn new(
        cold: Vec<JointFriction>,
        thermal: Option<Thermal>,
        sign: SignModel,
        period: f64,
    ) -> Self {
        let mut resistance = [0.0; MAX_JOINTS];
        let mut decay = 1.0;
        if let Some(th) = thermal {
            for (j, f) in cold.iter().enumerate() {
                // a floor so that a joint without Coulomb friction (it then
                // heats only by its viscous power) has a finite resistance
                let c = th.capacity_per_nm * f.coulomb_positive.max(f.coulomb_negative).max(1e-3);
                resistance[j] = th.time_constant / c;
            }
            decay = (-period / th.time_constant).exp();
        }
        Self {
            loaded: cold.iter().any(|f| f.load != 0.0),
            cold,
            thermal,
            resistance,
            temperature: [0.0; MAX_JOINTS],
            decay,
            sign,
        }
    }

    /// Whether the friction changes over the run (a load term or the
    /// thermal model): otherwise it is prepared once.
    pub(crate) fn varies(&self) -> bool {
        self.loaded || self.thermal.is_some()
    }

    /// Whether the thermal model is on.
    pub(crate) fn thermal(&self) -> bool {
        self.thermal.is_some()
    }

    /// Whether any joint's friction depends on its gravity load.
    pub(crate) fn loaded(&self) -> bool {
        self.loaded
    }

    /// The true friction at ambient temperature, without load.
    pub(crate) fn cold(&self) -> &[JointFriction] {
        &self.cold
    }

    /// Joint `j`'s thermal factor on its friction: `max(1 - alpha T, 1 -
    /// max_drop)`, 1 without the thermal model.
    pub(crate) fn factor(&self, j: usize) -> f64 {
        match self.thermal {
            Some(th) => (1.0 - th.alpha * self.temperature[j]).max(1.0 - th.max_drop),
            None => 1.0,
        }
    }

    /// The temperature rises over ambient \[K\], one per joint.
    pub(crate) fn temperatures(&self) -> &[f64] {
        &self.temperature[..self.cold.len()]
    }

    /// Joint `j`'s true friction now: scaled by its thermal factor, at
    /// the load torque `tau_load` \[N*m\].
    pub(crate) fn current(&self, j: usize, tau_load: f64) -> JointFriction {
        let k = self.factor(j);
        let f = if k == 1.0 {
            self.cold[j]
        } else {
            self.cold[j].scaled(k, k)
        };
        f.at_load(tau_load)
    }

    /// Prepares every joint's friction for this period into `out`, at the
    /// load torques `gravity` (the true arm's `G(q)`; ignored without a load
    /// term) and the current temperatures.
    pub(crate) fn prepare(&self, gravity: &[f64], out: &mut [PreparedFriction]) {
        for (j, o) in out.iter_mut().enumerate() {
            let g = if self.loaded { gravity[j] } else { 0.0 };
            *o = self.current(j, g).prepare(&self.sign);
        }
    }

    /// Advances the temperatures by one period with each joint's friction
    /// power at the velocity `qd` \[rad/s\], `|tau_f(qd) qd|` by `friction`
    /// (this period's), held over the period.
    pub(crate) fn heat(&mut self, qd: &[f64], friction: &[PreparedFriction]) {
        if self.thermal.is_none() {
            return;
        }
        for (j, f) in friction.iter().enumerate() {
            let p = (f.torque(qd[j]) * qd[j]).abs();
            let target = p * self.resistance[j];
            let t = target + (self.temperature[j] - target) * self.decay;
            // a non-finite velocity leaves the temperature as it was
            if t.is_finite() {
                self.temperature[j] = t;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Constant power: the temperature follows `P R (1 - exp(-t / tau))`
    /// (exact per period), the factor falls with it and stops at the bound.
    #[test]
    fn thermal_step_response() {
        let th = Thermal {
            alpha: 0.01,
            time_constant: 10.0,
            capacity_per_nm: 2.0,
            max_drop: 0.3,
        };
        let f = JointFriction::new(0.0, 1.5);
        let sign = SignModel::Tanh {
            velocity_scale: 1e-3,
        };
        let mut s = FrictionState::new(vec![f], Some(th), sign, 1e-3);
        let prep = [f.prepare(&sign)];
        // 1.5 N*m at 1 rad/s: 1.5 W into 3 J/K with R = 10 / 3 K/W
        for _ in 0..10_000 {
            s.heat(&[1.0], &prep);
        }
        let want = 1.5 * (10.0 / 3.0) * (1.0 - (-1.0f64).exp());
        assert!((s.temperatures()[0] - want).abs() < 1e-9 * want);
        assert!((s.factor(0) - (1.0 - 0.01 * want)).abs() < 1e-12);
        // at 10 %/K the 5 K of the steady state would be -50 %: bounded at -30 %
        let hot = Thermal { alpha: 0.1, ..th };
        let mut s = FrictionState::new(vec![f], Some(hot), sign, 1e-3);
        for _ in 0..100_000 {
            s.heat(&[1.0], &prep);
        }
        assert!((s.temperatures()[0] - 5.0).abs() < 1e-3);
        assert_eq!(s.factor(0), 1.0 - hot.max_drop);
        assert!(Thermal { alpha: -1.0, ..th }.validate().is_err());
        assert!(Thermal {
            max_drop: 1.0,
            ..th
        }
        .validate()
        .is_err());
        assert!(Thermal::default().validate().is_ok());
    }
}
