//! Field-oriented current control: PI on id and iq, decoupling, back-EMF
//! feed-forward, inverter voltage limit, current limit, torque-to-current
//! reference (id = 0 or MTPA).

use core::f64::consts::PI;

use crate::error::{finite, non_negative, positive, PmsmError};
use crate::model::Pmsm;
use crate::params::MotorParams;
use crate::transforms::{clarke, inverse_park_sc, park_sc, Abc, AlphaBeta, Dq};
use zfd_math as trig;

const INV_SQRT3: f64 = 0.577_350_269_189_625_8;

/// Default current-control rate, Hz.
pub const DEFAULT_SAMPLE_RATE: f64 = 10_000.0;

/// Default current-loop bandwidth as a fraction of the sample rate:
/// `wc = 2 pi fs / 20` (500 Hz, 3.14 krad/s at 10 kHz).
///
/// The ceiling `2 pi fs / 6` is what the loop tolerates with the zero-order
/// hold alone; a drive that applies the voltage computed from the samples at
/// `t_k` only from `t_{k+1}` on (one period of computation delay) gets a
/// closed loop `z^2 - z + wc Ts = 0`, critically damped at `wc Ts = 1/4` and
/// unstable at `wc Ts = 1`; `wc Ts = 2 pi / 20 = 0.314` gives a damping of
/// about 0.78 (2-3 % overshoot with the actual, slightly imperfect, pole-zero
/// cancellation).
pub const DEFAULT_BANDWIDTH_DIVISOR: f64 = 20.0;

/// Gains and options of the [`CurrentController`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct FocConfig {
    /// Control rate `fs`, Hz (the controller's period is `1 / fs`).
    pub sample_rate: f64,
    /// Proportional gain of the d-axis PI, V/A.
    pub kp_d: f64,
    /// Integral gain of the d-axis PI, V/(A s).
    pub ki_d: f64,
    /// Proportional gain of the q-axis PI, V/A.
    pub kp_q: f64,
    /// Integral gain of the q-axis PI, V/(A s).
    pub ki_q: f64,
    /// Add the cross-coupling decoupling `ud += -np w Lq iq`, `uq += np w Ld id`
    /// (with the measured currents).
    pub decoupling: bool,
    /// Add the back-EMF feed-forward `uq += np w psi`.
    pub back_emf_feedforward: bool,
}

impl FocConfig {
    /// Gains from a current-loop bandwidth `wc` (rad/s) by pole-zero
    /// cancellation: `Kp = L wc`, `Ki = Rs wc` per axis (`L = Ld` for d, `Lq`
    /// for q), so that the open loop is `wc / s`. `sample_rate` in Hz.
    /// Refuses `wc > 2 pi fs / 6` with [`PmsmError::BandwidthTooHigh`].
    /// Decoupling and feed-forward on.
    pub fn from_bandwidth(
        params: &MotorParams,
        sample_rate: f64,
        bandwidth: f64,
    ) -> Result<Self, PmsmError> {
        params.validate()?;
        positive("sample_rate", sample_rate)?;
        positive("bandwidth", bandwidth)?;
        let limit = 2.0 * PI * sample_rate / 6.0;
        if bandwidth > limit {
            return Err(PmsmError::BandwidthTooHigh { bandwidth, limit });
        }
        Ok(Self {
            sample_rate,
            kp_d: params.ld * bandwidth,
            ki_d: params.rs * bandwidth,
            kp_q: params.lq * bandwidth,
            ki_q: params.rs * bandwidth,
            decoupling: true,
            back_emf_feedforward: true,
        })
    }

    /// [`FocConfig::from_bandwidth`] at [`DEFAULT_SAMPLE_RATE`] with
    /// `wc = 2 pi fs /` [`DEFAULT_BANDWIDTH_DIVISOR`].
    pub fn default_for(params: &MotorParams) -> Result<Self, PmsmError> {
        Self::from_bandwidth(
            params,
            DEFAULT_SAMPLE_RATE,
            2.0 * PI * DEFAULT_SAMPLE_RATE / DEFAULT_BANDWIDTH_DIVISOR,
        )
    }

    fn validate(&self) -> Result<(), PmsmError> {
        positive("sample_rate", self.sample_rate)?;
        non_negative("kp_d", self.kp_d)?;
        non_negative("ki_d", self.ki_d)?;
        non_negative("kp_q", self.kp_q)?;
        non_negative("ki_q", self.ki_q)?;
        Ok(())
    }
}

/// Why the controller refused to act in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum FocFault {
    /// A measurement or reference was NaN or infinite.
    NonFiniteInput,
    /// The computed voltage was not finite (finite but absurd inputs that
    /// overflowed).
    NonFiniteOutput,
}

/// Result of one controller step. On a fault the voltages are zero.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FocOutput {
    /// Commanded dq voltage, V, inside the circle of radius `Vdc / sqrt(3)`.
    pub voltage: Dq,
    /// The same voltage in the stationary frame (inverse Park at the sampled
    /// electrical angle), V; feed it to the modulator.
    pub voltage_ab: AlphaBeta,
    /// Measured dq current (after Clarke and Park), A.
    pub current: Dq,
    /// The current reference actually tracked (after the current limit), A.
    pub current_ref: Dq,
    /// `true` if the voltage limit was active this step.
    pub voltage_limited: bool,
    /// `true` if the current limit cut the reference this step.
    pub current_limited: bool,
    /// `Some` if the step was refused; then all voltages are zero and the
    /// integrators were not touched.
    pub fault: Option<FocFault>,
}

/// FOC current controller of one motor: PI on id and iq with anti-windup,
/// decoupling, back-EMF feed-forward, current and voltage limits.
///
/// Per step: Clarke and Park of the phase currents at `theta_e = np theta_m`;
/// limit the reference to `|i_ref| <= max_current` (d axis first, q gets what
/// is left of the circle); PI per axis with a backward-Euler integrator
/// (`x += Ki Ts e`, then `v = ff + Kp e + x`, `ff` the decoupling and
/// back-EMF terms); voltage limit on the circle
/// `|u| <= Vdc / sqrt(3)` with d priority (`ud` clamped to the radius first,
/// `uq` to `sqrt(r^2 - ud^2)`); inverse Park.
///
/// **Anti-windup: clamping (conditional integration).** An axis' integrator
/// keeps its previous value in a step where that axis' output is limited
/// and the error has the sign that pushes further into the limit (the
/// output is then recomputed with the held value); otherwise it integrates.
/// So during saturation it holds roughly the value it had before (for an
/// iq loop at speed: about `Rs iq`, which is right once the saturation ends),
/// and recovery is the closed loop's response rather than the unwinding of a
/// wound-up integrator. Additionally each integrator is clamped to
/// `[-Vdc/sqrt(3), Vdc/sqrt(3)]`, so it is bounded whatever happens.
/// (Back-calculation with a one-period tracking constant was tried first: it
/// pulls the integrator down by the proportional term during saturation,
/// and the pole-zero-cancelling PI then rejects that error only with the
/// plant's `L / Rs`, about 2 ms on motor B.)
///
/// **Non-finite inputs**: the step returns zero voltage and
/// `fault = Some(..)` and leaves the integrators untouched; no NaN voltage
/// ever leaves the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentController {
    cfg: FocConfig,
    ts: f64,
    /// Pole pairs as `f64`.
    np: f64,
    /// `Ki Ts` per axis.
    ki_ts_d: f64,
    ki_ts_q: f64,
    ld: f64,
    lq: f64,
    psi: f64,
    max_current: f64,
    v_max: f64,
    x_d: f64,
    x_q: f64,
}

/// `true` if every value is finite: `x * 0` is NaN for an infinite or NaN
/// `x` and a zero otherwise, so the sum is zero exactly when all are finite
/// (one multiply and one add per value instead of a compare and a branch).
#[inline(always)]
fn all_finite<const N: usize>(v: [f64; N]) -> bool {
    const { assert!(N <= 8) };
    // Summed pairwise (missing terms are zeros), for a short dependency chain.
    let z = |i: usize| if i < N { v[i] * 0.0 } else { 0.0 };
    ((z(0) + z(1)) + (z(2) + z(3))) + ((z(4) + z(5)) + (z(6) + z(7))) == 0.0
}

#[inline(always)]
fn clamp_sym(x: f64, r: f64) -> f64 {
    if x > r {
        r
    } else if x < -r {
        -r
    } else {
        x
    }
}

/// Limit `r` to the disc of radius `max`, d first. Returns the limited
/// reference and whether it was cut.
#[inline(always)]
fn limit_d_first(r: Dq, max: f64) -> (Dq, bool) {
    if r.d * r.d + r.q * r.q <= max * max {
        return (r, false);
    }
    let d = clamp_sym(r.d, max);
    let q_max = libm::sqrt((max * max - d * d).max(0.0));
    let q = clamp_sym(r.q, q_max);
    (Dq { d, q }, d != r.d || q != r.q)
}

impl CurrentController {
    /// A controller for `motor` with `cfg`; the integrators start at zero.
    pub fn new(motor: &Pmsm, cfg: FocConfig) -> Result<Self, PmsmError> {
        cfg.validate()?;
        let p = motor.params();
        Ok(Self {
            cfg,
            ts: 1.0 / cfg.sample_rate,
            np: p.pole_pairs as f64,
            ki_ts_d: cfg.ki_d * (1.0 / cfg.sample_rate),
            ki_ts_q: cfg.ki_q * (1.0 / cfg.sample_rate),
            ld: p.ld,
            lq: p.lq,
            psi: p.flux_linkage,
            max_current: p.max_current,
            v_max: p.dc_bus_voltage * INV_SQRT3,
            x_d: 0.0,
            x_q: 0.0,
        })
    }

    /// The configuration.
    #[inline]
    pub fn config(&self) -> &FocConfig {
        &self.cfg
    }

    /// Control period `1 / fs`, s.
    #[inline]
    pub fn period(&self) -> f64 {
        self.ts
    }

    /// Radius of the voltage circle `Vdc / sqrt(3)`, V.
    #[inline]
    pub fn voltage_limit(&self) -> f64 {
        self.v_max
    }

    /// Update the DC bus voltage (V), e.g. from the drive's bus measurement.
    pub fn set_dc_bus_voltage(&mut self, dc_bus_voltage: f64) -> Result<(), PmsmError> {
        positive("dc_bus_voltage", dc_bus_voltage)?;
        self.v_max = dc_bus_voltage * INV_SQRT3;
        Ok(())
    }

    /// The two integrator states (d, q), V.
    #[inline]
    pub fn integrators(&self) -> Dq {
        Dq {
            d: self.x_d,
            q: self.x_q,
        }
    }

    /// Zero the integrators.
    #[inline]
    pub fn reset(&mut self) {
        self.x_d = 0.0;
        self.x_q = 0.0;
    }

    /// One control step from phase currents `i_abc` (A), mechanical rotor
    /// angle `theta_m` (rad) and speed `w` (rad/s), and the dq current
    /// reference `i_ref` (A). See the type documentation for the algorithm.
    #[inline]
    pub fn step(&mut self, i_abc: Abc, theta_m: f64, w: f64, i_ref: Dq) -> FocOutput {
        if !all_finite([i_abc.a, i_abc.b, i_abc.c, theta_m, w, i_ref.d, i_ref.q]) {
            return fault(FocFault::NonFiniteInput);
        }
        let (s, c) = self.sincos_e(theta_m);
        let i = park_sc(clarke(i_abc), s, c);
        self.control(i, s, c, w, i_ref)
    }

    /// [`CurrentController::step`] with the current already in the rotor frame
    /// (`i_dq`, A), e.g. from a dq plant model; `theta_m` (rad) is still used
    /// for the stationary-frame output voltage.
    #[inline]
    pub fn step_dq(&mut self, i_dq: Dq, theta_m: f64, w: f64, i_ref: Dq) -> FocOutput {
        if !all_finite([i_dq.d, i_dq.q, theta_m, w, i_ref.d, i_ref.q]) {
            return fault(FocFault::NonFiniteInput);
        }
        let (s, c) = self.sincos_e(theta_m);
        self.control(i_dq, s, c, w, i_ref)
    }

    #[inline(always)]
    fn sincos_e(&self, theta_m: f64) -> (f64, f64) {
        // Branch-free reduction of np theta_m itself up to 2^20 pi/2 rad
        // (about 52 000 turns of a 5-pole-pair rotor), wrapped first beyond;
        // see `zfd_math::sincos_wrapped`.
        trig::sincos_wrapped(self.np * theta_m)
    }

    #[inline(always)]
    fn control(&mut self, i: Dq, s: f64, c: f64, w: f64, i_ref: Dq) -> FocOutput {
        let (r, current_limited) = limit_d_first(i_ref, self.max_current);
        let cfg = &self.cfg;
        let we = self.np * w;
        let e_d = r.d - i.d;
        let e_q = r.q - i.q;

        let mut ff_d = 0.0;
        let mut ff_q = 0.0;
        if cfg.decoupling {
            ff_d -= we * self.lq * i.q;
            ff_q += we * self.ld * i.d;
        }
        if cfg.back_emf_feedforward {
            ff_q += we * self.psi;
        }

        // PI with conditional integration: the integrator takes the new
        // increment unless the output is limited and the error pushes it
        // further into the limit; it is also bounded by the circle radius.
        let vm = self.v_max;
        let p_d = ff_d + cfg.kp_d * e_d;
        let p_q = ff_q + cfg.kp_q * e_q;

        let mut x_d = clamp_sym(self.x_d + self.ki_ts_d * e_d, vm);
        let mut v_d = p_d + x_d;
        let mut u_d = clamp_sym(v_d, vm);
        if u_d != v_d && e_d * (v_d - u_d) > 0.0 {
            x_d = self.x_d;
            v_d = p_d + x_d;
            u_d = clamp_sym(v_d, vm);
        }
        // d-axis priority: q gets what is left of the circle (the square
        // root only when the pair would leave the circle).
        let mut x_q = clamp_sym(self.x_q + self.ki_ts_q * e_q, vm);
        let mut v_q = p_q + x_q;
        let uq_max = if u_d * u_d + v_q * v_q <= vm * vm {
            vm
        } else {
            libm::sqrt((vm * vm - u_d * u_d).max(0.0))
        };
        let mut u_q = clamp_sym(v_q, uq_max);
        if u_q != v_q && e_q * (v_q - u_q) > 0.0 {
            x_q = self.x_q;
            v_q = p_q + x_q;
            u_q = clamp_sym(v_q, uq_max);
        }
        if !all_finite([u_d, u_q, x_d, x_q]) {
            return fault(FocFault::NonFiniteOutput);
        }
        let voltage_limited = u_d != v_d || u_q != v_q;
        self.x_d = x_d;
        self.x_q = x_q;

        let voltage = Dq { d: u_d, q: u_q };
        FocOutput {
            voltage,
            voltage_ab: inverse_park_sc(voltage, s, c),
            current: i,
            current_ref: r,
            voltage_limited,
            current_limited,
            fault: None,
        }
    }
}

#[inline(always)]
fn fault(f: FocFault) -> FocOutput {
    FocOutput {
        fault: Some(f),
        ..FocOutput::default()
    }
}

/// How a torque request is turned into a dq current reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub enum CurrentStrategy {
    /// `id = 0`, `iq = T / (1.5 np psi)`; torque per ampere is optimal only
    /// for a non-salient motor (`Ld = Lq`).
    ZeroD,
    /// Maximum torque per ampere: the current of least magnitude that gives
    /// the torque (equals [`CurrentStrategy::ZeroD`] when `Ld = Lq`).
    #[default]
    Mtpa,
}

/// A dq current reference computed from a torque request.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CurrentReference {
    /// The current reference, A, with `|current| <= max_current`.
    pub current: Dq,
    /// The torque this current produces, N m (less than requested in
    /// magnitude if limited).
    pub torque: f64,
    /// `true` if the request needed more than `max_current`.
    pub limited: bool,
}

/// Maximum number of Newton iterations of the MTPA solve.
const MTPA_MAX_ITER: usize = 12;

impl Pmsm {
    /// Current reference (A) that produces the torque `torque` (N m) with
    /// `strategy`, limited to `max_current` in magnitude.
    ///
    /// **MTPA method.** On the MTPA curve (`dTe/dbeta = 0` at constant current
    /// magnitude) `id` is a function of `iq`:
    /// `id = (psi - sqrt(psi^2 + 4 dL^2 iq^2)) / (2 dL)`, `dL = Lq - Ld`
    /// (the equivalent form in the current magnitude `I` is
    /// `id = (psi - sqrt(psi^2 + 8 dL^2 I^2)) / (4 dL)`), evaluated as
    /// `id = -2 dL iq^2 / (psi + s)`, `s = sqrt(psi^2 + 4 dL^2 iq^2)`, which is
    /// exact for `dL = 0` and any sign of `dL`. Along it
    /// `Te(iq) = 1.5 np iq (psi + s) / 2`, convex and increasing for `iq > 0`,
    /// so Newton on `iq` started from the `id = 0` value `|T| / (1.5 np psi)`
    /// (which lies above the root) converges monotonically; at most 12
    /// iterations (quadratic convergence, 3-4 in practice),
    /// no allocation. If the result exceeds `max_current`, the MTPA point at
    /// `I = max_current` is returned instead.
    ///
    /// Refuses a non-finite torque with [`PmsmError::NonFinite`].
    pub fn current_reference(
        &self,
        torque: f64,
        strategy: CurrentStrategy,
    ) -> Result<CurrentReference, PmsmError> {
        finite("torque", torque)?;
        let p = self.params();
        let kt = 1.5 * p.pole_pairs as f64;
        let psi = p.flux_linkage;
        let imax = p.max_current;
        let sign = if torque < 0.0 { -1.0 } else { 1.0 };
        let t = libm::fabs(torque);
        let (id, iq) = match strategy {
            CurrentStrategy::ZeroD => (0.0, t / (kt * psi)),
            CurrentStrategy::Mtpa => {
                let dl = p.lq - p.ld;
                let c = 4.0 * dl * dl;
                let mut iq = t / (kt * psi);
                for _ in 0..MTPA_MAX_ITER {
                    let s = libm::sqrt(psi * psi + c * iq * iq);
                    let f = kt * iq * (psi + s) * 0.5 - t;
                    let df = kt * ((psi + s) * 0.5 + 0.5 * c * iq * iq / s);
                    let step = f / df;
                    iq -= step;
                    if libm::fabs(step) <= 1e-13 * (1.0 + iq) {
                        break;
                    }
                }
                let s = libm::sqrt(psi * psi + c * iq * iq);
                (-2.0 * dl * iq * iq / (psi + s), iq)
            }
        };
        let (id, iq, limited) = if id * id + iq * iq > imax * imax {
            match strategy {
                CurrentStrategy::ZeroD => (0.0, imax, true),
                CurrentStrategy::Mtpa => {
                    let dl = p.lq - p.ld;
                    let r = libm::sqrt(psi * psi + 8.0 * dl * dl * imax * imax);
                    let id = -2.0 * dl * imax * imax / (psi + r);
                    (id, libm::sqrt((imax * imax - id * id).max(0.0)), true)
                }
            }
        } else {
            (id, iq, false)
        };
        let current = Dq::new(id, sign * iq);
        Ok(CurrentReference {
            current,
            torque: self.torque(current),
            limited,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn current_limit_is_d_first() {
        let (r, cut) = limit_d_first(Dq::new(3.0, 4.0), 5.0);
        assert!(!cut);
        assert_eq!(r, Dq::new(3.0, 4.0));
        let (r, cut) = limit_d_first(Dq::new(-6.0, 1.0), 5.0);
        assert!(cut);
        assert_eq!(r, Dq::new(-5.0, 0.0));
        let (r, cut) = limit_d_first(Dq::new(3.0, -10.0), 5.0);
        assert!(cut);
        assert_eq!(r.d, 3.0);
        assert!((r.q + 4.0).abs() < 1e-15);
    }

    /// In voltage saturation the d axis keeps its demand and q gets the rest
    /// of the circle; an integrator whose error pushes further into the
    /// limit is held.
    #[test]
    fn voltage_limit_is_d_first_and_clamps_integration() {
        let p = MotorParams::preset_b().with_dc_bus_voltage(12.0);
        let m = Pmsm::new(p).unwrap();
        let mut c = CurrentController::new(&m, FocConfig::default_for(&p).unwrap()).unwrap();
        let vm = c.voltage_limit();
        // 600 rad/s: back-EMF 12.5 V > vm = 6.9 V.
        let out = c.step_dq(Dq::new(0.0, 0.0), 0.0, 600.0, Dq::new(0.0, 2.0));
        assert!(out.voltage_limited);
        assert!((out.voltage.magnitude() - vm).abs() < 1e-12);
        let x1 = c.integrators();
        // q has been held since the first saturated step.
        for _ in 0..100 {
            c.step_dq(Dq::new(0.0, 0.0), 0.0, 600.0, Dq::new(0.0, 2.0));
        }
        assert_eq!(c.integrators().q, x1.q);
        // d demand (-np w Lq iq with iq = 1 A measured) is served first.
        let out = c.step_dq(Dq::new(0.0, 1.0), 0.0, 600.0, Dq::new(0.0, 1.0));
        let ud_demand = -(4.0 * 600.0) * p.lq * 1.0;
        assert!((out.voltage.d - ud_demand).abs() < 1e-9);
        let uq_left = (vm * vm - out.voltage.d * out.voltage.d).sqrt();
        assert!((out.voltage.q - uq_left).abs() < 1e-9);
    }
}
