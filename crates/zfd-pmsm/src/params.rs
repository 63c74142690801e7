//! Motor parameters, their validation and the presets of the paper's arm.

use crate::error::{non_negative, positive, PmsmError};

/// Physical parameters of one surface or interior PMSM, SI units.
///
/// Plain data (what a configuration file holds); [`MotorParams::validate`]
/// checks it and [`crate::Pmsm::new`] builds the validated model from it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorParams {
    /// Number of pole pairs `np` (electrical speed = `np` x mechanical speed).
    pub pole_pairs: u32,
    /// Stator phase resistance `Rs`, ohm.
    pub rs: f64,
    /// Direct-axis inductance `Ld`, H.
    pub ld: f64,
    /// Quadrature-axis inductance `Lq`, H.
    pub lq: f64,
    /// Permanent-magnet flux linkage `psi` (amplitude-invariant, i.e. the peak
    /// phase flux linkage), Wb.
    pub flux_linkage: f64,
    /// Rotor inertia `J` (rotor only, motor side of any gearbox), kg m^2.
    pub rotor_inertia: f64,
    /// Viscous loss coefficient `b`, N m s/rad (torque `b w` opposing the
    /// mechanical speed `w`).
    pub viscous_loss: f64,
    /// Rated (continuous) current, phase amplitude, A.
    pub rated_current: f64,
    /// Maximum (peak) current, phase amplitude, A; the FOC limits its current
    /// reference magnitude `sqrt(id^2 + iq^2)` to this.
    pub max_current: f64,
    /// DC bus voltage `Vdc`, V; the inverter can produce a dq voltage of
    /// magnitude up to `Vdc / sqrt(3)` (linear SVPWM range).
    pub dc_bus_voltage: f64,
}

/// Viscous loss of the presets, N m s/rad (the value the reference files use).
pub const PRESET_VISCOUS_LOSS: f64 = 1e-5;

impl MotorParams {
    /// Motor type A (joints 1-3 of the paper's arm; salient, `Ld < Lq`):
    /// 5 pole pairs, Rs 0.26 ohm, Ld 0.28 mH, Lq 0.36 mH, psi 8.8 mWb,
    /// rated 9 A, max 20 A, 48 V bus, rotor inertia 3.3e-5 kg m^2 (joints 1, 2;
    /// joint 3 uses 1.4e-5, see [`MotorParams::with_rotor_inertia`]),
    /// viscous loss [`PRESET_VISCOUS_LOSS`].
    pub const fn preset_a() -> Self {
        Self {
            pole_pairs: 5,
            rs: 0.26,
            ld: 0.000_28,
            lq: 0.000_36,
            flux_linkage: 0.008_8,
            rotor_inertia: 3.3e-5,
            viscous_loss: PRESET_VISCOUS_LOSS,
            rated_current: 9.0,
            max_current: 20.0,
            dc_bus_voltage: 48.0,
        }
    }

    /// Motor type B (wrist joints; non-salient, `Ld = Lq`): 4 pole pairs,
    /// Rs 0.9 ohm, Ld = Lq = 0.55 mH, psi 5.2 mWb, rated 4 A, max 8 A, 48 V bus,
    /// rotor inertia 5e-6 kg m^2, viscous loss [`PRESET_VISCOUS_LOSS`].
    pub const fn preset_b() -> Self {
        Self {
            pole_pairs: 4,
            rs: 0.9,
            ld: 0.000_55,
            lq: 0.000_55,
            flux_linkage: 0.005_2,
            rotor_inertia: 5e-6,
            viscous_loss: PRESET_VISCOUS_LOSS,
            rated_current: 4.0,
            max_current: 8.0,
            dc_bus_voltage: 48.0,
        }
    }

    /// The same motor with another rotor inertia, kg m^2 (validated later, by
    /// [`MotorParams::validate`] / [`crate::Pmsm::new`]).
    pub const fn with_rotor_inertia(mut self, rotor_inertia: f64) -> Self {
        self.rotor_inertia = rotor_inertia;
        self
    }

    /// The same motor on another DC bus, V (validated later).
    pub const fn with_dc_bus_voltage(mut self, dc_bus_voltage: f64) -> Self {
        self.dc_bus_voltage = dc_bus_voltage;
        self
    }

    /// The same motor with another viscous loss, N m s/rad (validated later).
    pub const fn with_viscous_loss(mut self, viscous_loss: f64) -> Self {
        self.viscous_loss = viscous_loss;
        self
    }

    /// Check every parameter: all finite; `pole_pairs >= 1`; `rs`, `ld`, `lq`,
    /// `flux_linkage`, `rotor_inertia`, `rated_current`, `max_current`,
    /// `dc_bus_voltage` `> 0`; `viscous_loss >= 0`; `rated_current <= max_current`.
    /// The first violation found is returned.
    pub fn validate(&self) -> Result<(), PmsmError> {
        if self.pole_pairs == 0 {
            return Err(PmsmError::InvalidPolePairs {
                value: self.pole_pairs,
            });
        }
        positive("rs", self.rs)?;
        positive("ld", self.ld)?;
        positive("lq", self.lq)?;
        positive("flux_linkage", self.flux_linkage)?;
        positive("rotor_inertia", self.rotor_inertia)?;
        non_negative("viscous_loss", self.viscous_loss)?;
        positive("rated_current", self.rated_current)?;
        positive("max_current", self.max_current)?;
        positive("dc_bus_voltage", self.dc_bus_voltage)?;
        if self.rated_current > self.max_current {
            return Err(PmsmError::RatedAboveMax {
                rated: self.rated_current,
                max: self.max_current,
            });
        }
        Ok(())
    }

    /// `true` if `Ld != Lq` (reluctance torque exists; MTPA differs from `id = 0`).
    #[inline]
    pub fn is_salient(&self) -> bool {
        self.ld != self.lq
    }
}
