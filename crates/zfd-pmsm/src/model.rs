//! The dq model of the PMSM and its RK4 integration.

use crate::error::{finite, positive, PmsmError};
use crate::params::MotorParams;
use crate::transforms::Dq;

/// State of one motor: dq currents and mechanical rotor speed and angle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorState {
    /// Direct-axis current `id`, A.
    pub id: f64,
    /// Quadrature-axis current `iq`, A.
    pub iq: f64,
    /// Mechanical rotor speed `w`, rad/s (electrical speed is `np w`).
    pub w: f64,
    /// Mechanical rotor angle `theta`, rad, not wrapped (multi-turn); see
    /// [`crate::electrical_angle`].
    pub theta: f64,
}

impl MotorState {
    /// The dq currents `(id, iq)`, A.
    #[inline]
    pub const fn current(&self) -> Dq {
        Dq {
            d: self.id,
            q: self.iq,
        }
    }

    /// `true` if all four components are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.id.is_finite() && self.iq.is_finite() && self.w.is_finite() && self.theta.is_finite()
    }
}

/// Inputs of one motor, held constant over an integration step (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorInput {
    /// Direct-axis voltage `ud`, V.
    pub ud: f64,
    /// Quadrature-axis voltage `uq`, V.
    pub uq: f64,
    /// Load torque `TL` on the shaft, N m (positive opposes positive `w`).
    pub load_torque: f64,
}

impl MotorInput {
    /// An input from dq voltage (V) and load torque (N m).
    #[inline]
    pub const fn new(u: Dq, load_torque: f64) -> Self {
        Self {
            ud: u.d,
            uq: u.q,
            load_torque,
        }
    }

    /// The dq voltage `(ud, uq)`, V.
    #[inline]
    pub const fn voltage(&self) -> Dq {
        Dq {
            d: self.ud,
            q: self.uq,
        }
    }

    /// `true` if all three inputs are finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.ud.is_finite() && self.uq.is_finite() && self.load_torque.is_finite()
    }
}

/// Energy integrals over a run, J, accumulated with the same RK4 stages as
/// the state (the state is augmented with these five integrals).
///
/// Balance (exact for the continuous model, to RK4 truncation for the
/// discrete one): `input = copper + shaft + delta(magnetic energy)` and, for a
/// free rotor, `shaft = delta(kinetic energy) + viscous + load`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub struct EnergyLedger {
    /// Electrical input `integral 1.5 (ud id + uq iq) dt`, J.
    pub input: f64,
    /// Copper loss `integral 1.5 Rs (id^2 + iq^2) dt`, J.
    pub copper: f64,
    /// Electromagnetic work on the shaft `integral Te w dt`, J.
    pub shaft: f64,
    /// Viscous loss `integral b w^2 dt`, J (zero with an imposed speed).
    pub viscous: f64,
    /// Work against the load `integral TL w dt`, J (zero with an imposed speed).
    pub load: f64,
}

/// RK4 step configuration: the control (or sample) period and the number of
/// classic RK4 substeps taken per period. Validated on construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rk4 {
    period: f64,
    substeps: u32,
    h: f64,
}

impl Rk4 {
    /// `substeps` RK4 steps of `period / substeps` each per call; `period` in s.
    pub fn new(period: f64, substeps: u32) -> Result<Self, PmsmError> {
        positive("period", period)?;
        if substeps == 0 {
            return Err(PmsmError::ZeroSubsteps { value: substeps });
        }
        Ok(Self {
            period,
            substeps,
            h: period / substeps as f64,
        })
    }

    /// The period covered by one call, s.
    #[inline]
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Number of RK4 substeps per call.
    #[inline]
    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    /// Length of one substep, s.
    #[inline]
    pub fn substep(&self) -> f64 {
        self.h
    }
}

/// Validated PMSM dq model (see the crate documentation for the equations).
///
/// Holds the [`MotorParams`] plus a few cached reciprocals; construct with
/// [`Pmsm::new`]. All methods are allocation-free and `no_std`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pmsm {
    params: MotorParams,
    np: f64,
    inv_ld: f64,
    inv_lq: f64,
    inv_j: f64,
    /// `1.5 np psi`, N m/A.
    k_pm: f64,
    /// `1.5 np (Ld - Lq)`, N m/A^2.
    k_rel: f64,
    /// State-dependent part of the free-rotor derivative.
    coef: FreeCoef,
}

/// `2^600`, the `c` of a non-salient motor in [`FreeCoef`].
const TWO_POW_600: f64 = 4.149_515_568_880_993e180;

/// Coefficients of the state-dependent part of the free-rotor derivative,
/// `f(x, u) = f_var(x) + f_const(u)` with
///
/// ```text
/// f_var   = (d0 id + dw w iq,
///            q0 iq - qw w (id + r),
///            m iq (id + c) - wb w,
///            w)
/// f_const = (ud / Ld, uq / Lq, -TL / J, 0)
/// ```
///
/// where `qw (id + r) = np (Ld id + psi) / Lq` (`r = psi / Ld`) and
/// `m iq (id + c)` is the torque term `(k_pm iq + k_rel id iq) / J` written
/// with one sum and two products: `m = k_rel / J`, `c = psi / (Ld - Lq)` for
/// a salient motor. With `Ld = Lq` the torque per ampere is constant and the
/// same form takes `c = 2^600`, `m = k_pm / (J 2^600)`: `id + c` rounds to
/// `c` for every `|id| < 2^546` A and powers of two scale without rounding,
/// so the term is `k_pm iq / J` exactly. The fields that scale with the step
/// length are in [`StageCoef`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct FreeCoef {
    scaled: StageCoef,
    r: f64,
    c: f64,
}

/// The coefficients of [`FreeCoef`] that scale with the step length.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct StageCoef {
    d0: f64,
    dw: f64,
    q0: f64,
    qw: f64,
    m: f64,
    wb: f64,
    th: f64,
}

impl StageCoef {
    #[inline(always)]
    fn scaled(&self, s: f64) -> Self {
        Self {
            d0: s * self.d0,
            dw: s * self.dw,
            q0: s * self.q0,
            qw: s * self.qw,
            m: s * self.m,
            wb: s * self.wb,
            th: s * self.th,
        }
    }
}

/// Per-period constants of the free-rotor RK4 of one motor.
#[derive(Debug, Clone, Copy, Default)]
struct Prepared {
    c_half: StageCoef,
    c_full: StageCoef,
    c_sixth: StageCoef,
    /// `1/3 + (h/6) (d0, q0, -wb)`: the linear coefficients of the last stage
    /// (see `substep`).
    k_last: [f64; 3],
    r: f64,
    c: f64,
    kc_half: [f64; 4],
    kc_full: [f64; 4],
}

impl Prepared {
    /// One RK4 stage with step-scaled coefficients `s`: the increment
    /// `g = s f_var(y)` and the next stage point `base + g`.
    ///
    /// The next stage point is not computed as `base + g` but as
    /// `(base + linear terms) + product`, so that the base joins the sum in
    /// the shadow of the two-multiplication product instead of after it: two
    /// multiplications and one addition deep from `y` (plus the
    /// multiplication-free `id + r`, `id + c`) instead of two
    /// multiplications and two additions. `g` itself (same products) only
    /// feeds the final weighted sum, off the dependency chain. Same values to
    /// rounding.
    #[inline(always)]
    fn stage(&self, s: &StageCoef, base: &[f64; 4], y: &[f64; 4]) -> ([f64; 4], [f64; 4]) {
        let (id, iq, w) = (y[0], y[1], y[2]);
        let l0 = s.d0 * id;
        let p0 = (s.dw * w) * iq;
        let l1 = s.q0 * iq;
        let p1 = (s.qw * w) * (id + self.r);
        let l2 = s.wb * w;
        let p2 = (s.m * iq) * (id + self.c);
        let l3 = s.th * w;
        let g = [l0 + p0, l1 - p1, p2 - l2, l3];
        let next = [
            (base[0] + l0) + p0,
            (base[1] + l1) - p1,
            (base[2] - l2) + p2,
            base[3] + l3,
        ];
        (next, g)
    }

    /// One classic RK4 substep.
    #[inline(always)]
    fn substep(&self, y: &[f64; 4]) -> [f64; 4] {
        // x + h/2 f_const and x + h f_const: the input part of the derivative
        // is constant over the step.
        let xa = add4(y, &self.kc_half);
        let xb = add4(y, &self.kc_full);
        let (y2, g1) = self.stage(&self.c_half, &xa, y);
        let (y3, g2) = self.stage(&self.c_half, &xa, &y2);
        let (y4, g3) = self.stage(&self.c_full, &xb, &y3);
        // The result x + h f_const + h/6 (k1 + 2 k2 + 2 k3 + k4) of the
        // variable part is xb + (g1 + 2 g2 + g3)/3 + g4. For the currents and
        // the speed, with g3 = y4 - xb and g4 = l y4 + (product), l the linear
        // coefficient h/6 (d0, q0, -wb), it is e + k y4 + (product) with
        // k = 1/3 + l and e = xb - k xb + l xb + (g1 + 2 g2)/3, ready before
        // y4: the last stage is then as short as the others instead of one
        // addition longer. (k xb and k y4 with the same rounded k: its
        // rounding only scales the increment y4 - xb; 2 xb/3 + y4/3 would
        // drift by the rounding of 1/3 in every step.)
        let s = &self.c_sixth;
        let k = &self.k_last;
        let l = [s.d0, s.q0, -s.wb];
        let mut e = [0.0; 3];
        for i in 0..3 {
            e[i] = ((xb[i] - k[i] * xb[i]) + l[i] * xb[i]) + (g1[i] + 2.0 * g2[i]) * (1.0 / 3.0);
        }
        let (id, iq, w) = (y4[0], y4[1], y4[2]);
        let p0 = (s.dw * w) * iq;
        let p1 = (s.qw * w) * (id + self.r);
        let p2 = (s.m * iq) * (id + self.c);
        // The angle (off the dependency chain, and multi-turn: its rounding
        // grows with it) in the plain form.
        let th = xb[3] + (g1[3] + 2.0 * g2[3] + g3[3]) * (1.0 / 3.0);
        [
            (e[0] + k[0] * id) + p0,
            (e[1] + k[1] * iq) - p1,
            (e[2] + k[2] * w) + p2,
            th + s.th * w,
        ]
    }
}

/// Advance `N` independent free-rotor motors by one period of `rk4`, motor
/// `k` with state `x[k]` and inputs `u[k]` (zero-order hold): the same
/// result as calling [`Pmsm::step`] on each, bit for bit, but with the
/// substeps of the motors interleaved so that their independent dependency
/// chains overlap in the processor (the arm's six motors in one call).
#[inline]
pub fn step_motors<const N: usize>(
    motors: &[Pmsm; N],
    x: &mut [MotorState; N],
    u: &[MotorInput; N],
    rk4: &Rk4,
) {
    // Filled by plain loops: `core::array::from_fn` was not inlined here and
    // copied each element through memcpy.
    let mut prep = [Prepared::default(); N];
    let mut y = [[0.0; 4]; N];
    for k in 0..N {
        prep[k] = motors[k].prepare(&u[k], rk4.h);
        y[k] = [x[k].id, x[k].iq, x[k].w, x[k].theta];
    }
    for _ in 0..rk4.substeps {
        for k in 0..N {
            y[k] = prep[k].substep(&y[k]);
        }
    }
    for k in 0..N {
        x[k] = MotorState {
            id: y[k][0],
            iq: y[k][1],
            w: y[k][2],
            theta: y[k][3],
        };
    }
}

#[inline(always)]
fn add4(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

/// One classic RK4 step of `x' = f(t, x)` on a fixed-size array.
#[inline(always)]
fn rk4<const N: usize>(
    x: &[f64; N],
    t: f64,
    h: f64,
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
) -> [f64; N] {
    let hh = 0.5 * h;
    let k1 = f(t, x);
    let mut y = [0.0; N];
    for i in 0..N {
        y[i] = x[i] + hh * k1[i];
    }
    let k2 = f(t + hh, &y);
    for i in 0..N {
        y[i] = x[i] + hh * k2[i];
    }
    let k3 = f(t + hh, &y);
    for i in 0..N {
        y[i] = x[i] + h * k3[i];
    }
    let k4 = f(t + h, &y);
    let h6 = h * (1.0 / 6.0);
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    out
}

impl Pmsm {
    /// Validate `params` and build the model.
    pub fn new(params: MotorParams) -> Result<Self, PmsmError> {
        params.validate()?;
        let np = params.pole_pairs as f64;
        let (ld, lq, j) = (params.ld, params.lq, params.rotor_inertia);
        let k_pm = 1.5 * np * params.flux_linkage;
        let k_rel = 1.5 * np * (ld - lq);
        // Torque term of dw/dt as m iq (id + c) (see `FreeCoef`).
        let c_rel = params.flux_linkage / (ld - lq);
        let (m, c) = if c_rel.is_finite() && k_rel / j != 0.0 {
            (k_rel / j, c_rel)
        } else {
            (k_pm / j * (1.0 / TWO_POW_600), TWO_POW_600)
        };
        let coef = FreeCoef {
            scaled: StageCoef {
                d0: -params.rs / ld,
                dw: np * lq / ld,
                q0: -params.rs / lq,
                qw: np * ld / lq,
                m,
                wb: params.viscous_loss / j,
                th: 1.0,
            },
            r: params.flux_linkage / ld,
            c,
        };
        Ok(Self {
            params,
            np,
            inv_ld: 1.0 / params.ld,
            inv_lq: 1.0 / params.lq,
            inv_j: 1.0 / params.rotor_inertia,
            k_pm,
            k_rel,
            coef,
        })
    }

    /// The validated parameters.
    #[inline]
    pub fn params(&self) -> &MotorParams {
        &self.params
    }

    /// Electromagnetic torque `Te = 1.5 np ((Ld - Lq) id iq + psi iq)`, N m,
    /// from the dq currents `i` (A).
    #[inline]
    pub fn torque(&self, i: Dq) -> f64 {
        i.q * (self.k_pm + self.k_rel * i.d)
    }

    /// Time derivative of the dq currents (A/s) at currents `i` (A), imposed
    /// mechanical speed `w` (rad/s) and dq voltage `u` (V):
    ///
    /// `did/dt = (-Rs id + np w Lq iq + ud) / Ld`,
    /// `diq/dt = (-Rs iq - np w Ld id - np w psi + uq) / Lq`.
    ///
    /// This is the function an outer integrator calls when it integrates the
    /// motor currents together with an arm that imposes `w` through the gearbox.
    #[inline]
    pub fn current_derivative(&self, i: Dq, w: f64, u: Dq) -> Dq {
        let p = &self.params;
        let we = self.np * w;
        Dq {
            d: (-p.rs * i.d + we * p.lq * i.q + u.d) * self.inv_ld,
            q: (-p.rs * i.q - we * (p.ld * i.d + p.flux_linkage) + u.q) * self.inv_lq,
        }
    }

    /// Time derivative of the whole state for a free rotor with its own
    /// inertia: `(did/dt, diq/dt, dw/dt, dtheta/dt)` in (A/s, A/s, rad/s^2, rad/s),
    /// with `J dw/dt = Te - TL - b w` and `dtheta/dt = w`.
    #[inline]
    pub fn derivative(&self, x: &MotorState, u: &MotorInput) -> MotorState {
        let i = x.current();
        let di = self.current_derivative(i, x.w, u.voltage());
        let te = self.torque(i);
        MotorState {
            id: di.d,
            iq: di.q,
            w: (te - u.load_torque - self.params.viscous_loss * x.w) * self.inv_j,
            theta: x.w,
        }
    }

    #[inline(always)]
    fn f_free(&self, x: &[f64; 4], u: &MotorInput) -> [f64; 4] {
        let d = self.derivative(
            &MotorState {
                id: x[0],
                iq: x[1],
                w: x[2],
                theta: x[3],
            },
            u,
        );
        [d.id, d.iq, d.w, d.theta]
    }

    /// Advance a free rotor by one period of `rk4` (its substeps), inputs held
    /// constant (zero-order hold).
    ///
    /// Classic RK4, arranged for a short dependency chain: the
    /// input-dependent part of the derivative is constant over the step and
    /// is added to the base point once, the stage coefficients are
    /// pre-scaled by `h/2`, `h` and `h/6`, the derivative is written with
    /// one sum under each product, and each stage point is summed so that the
    /// base point joins before the products (same method, different rounding
    /// order than the textbook form, ~1e-16 relative).
    ///
    /// Infallible hot path: non-finite inputs propagate into the state (use
    /// [`Pmsm::try_step`] to have them refused).
    #[inline]
    pub fn step(&self, x: &mut MotorState, u: &MotorInput, rk4: &Rk4) {
        let prep = self.prepare(u, rk4.h);
        let mut y = [x.id, x.iq, x.w, x.theta];
        for _ in 0..rk4.substeps {
            y = prep.substep(&y);
        }
        *x = MotorState {
            id: y[0],
            iq: y[1],
            w: y[2],
            theta: y[3],
        };
    }

    #[inline(always)]
    fn prepare(&self, u: &MotorInput, h: f64) -> Prepared {
        let hh = 0.5 * h;
        let kc = [
            u.ud * self.inv_ld,
            u.uq * self.inv_lq,
            -u.load_torque * self.inv_j,
        ];
        let sc = &self.coef.scaled;
        let c_sixth = sc.scaled(h * (1.0 / 6.0));
        Prepared {
            c_half: sc.scaled(hh),
            c_full: sc.scaled(h),
            c_sixth,
            k_last: [
                1.0 / 3.0 + c_sixth.d0,
                1.0 / 3.0 + c_sixth.q0,
                1.0 / 3.0 - c_sixth.wb,
            ],
            r: self.coef.r,
            c: self.coef.c,
            kc_half: [hh * kc[0], hh * kc[1], hh * kc[2], 0.0],
            kc_full: [h * kc[0], h * kc[1], h * kc[2], 0.0],
        }
    }

    /// [`Pmsm::step`] that refuses a non-finite state or input with
    /// [`PmsmError::NonFinite`] and leaves `x` untouched in that case.
    pub fn try_step(&self, x: &mut MotorState, u: &MotorInput, rk4: &Rk4) -> Result<(), PmsmError> {
        check_state(x)?;
        check_input(u)?;
        self.step(x, u, rk4);
        Ok(())
    }

    /// Advance the currents with the mechanical speed imposed from outside
    /// (`w`, rad/s, constant over the period; e.g. the arm's gearbox ties the
    /// rotor to the link). Sets `x.w = w` and advances `x.theta` by `w` times
    /// the period. `u.load_torque` is unused. Locked rotor: `w = 0`.
    #[inline]
    pub fn step_imposed_speed(&self, x: &mut MotorState, u: Dq, w: f64, rk4: &Rk4) {
        let mut y = [x.id, x.iq];
        for _ in 0..rk4.substeps {
            y = self::rk4(&y, 0.0, rk4.h, |_, y| {
                let d = self.current_derivative(Dq { d: y[0], q: y[1] }, w, u);
                [d.d, d.q]
            });
        }
        x.id = y[0];
        x.iq = y[1];
        x.w = w;
        x.theta += w * rk4.period;
    }

    /// Free-rotor RK4 step with inputs given as a function of time (s),
    /// evaluated at the RK4 stage times `t0 + k h/2` inside each substep
    /// (continuous inputs instead of a zero-order hold). `t0` is the time at
    /// the start of the period, s. Useful to reproduce references that
    /// integrate continuous-time input formulas.
    #[inline]
    pub fn step_with_input_fn(
        &self,
        x: &mut MotorState,
        t0: f64,
        rk4: &Rk4,
        input: impl Fn(f64) -> MotorInput,
    ) {
        let mut y = [x.id, x.iq, x.w, x.theta];
        for k in 0..rk4.substeps {
            let t = t0 + k as f64 * rk4.h;
            y = self::rk4(&y, t, rk4.h, |t, y| self.f_free(y, &input(t)));
        }
        *x = MotorState {
            id: y[0],
            iq: y[1],
            w: y[2],
            theta: y[3],
        };
    }

    /// [`Pmsm::step`] with the state augmented by the energy integrals of
    /// `ledger` (J), integrated with the same RK4 stages.
    pub fn step_with_energy(
        &self,
        x: &mut MotorState,
        ledger: &mut EnergyLedger,
        u: &MotorInput,
        rk4: &Rk4,
    ) {
        let p = &self.params;
        let mut y = [
            x.id,
            x.iq,
            x.w,
            x.theta,
            ledger.input,
            ledger.copper,
            ledger.shaft,
            ledger.viscous,
            ledger.load,
        ];
        for _ in 0..rk4.substeps {
            y = self::rk4(&y, 0.0, rk4.h, |_, y| {
                let s = [y[0], y[1], y[2], y[3]];
                let d = self.f_free(&s, u);
                let i = Dq { d: y[0], q: y[1] };
                let w = y[2];
                [
                    d[0],
                    d[1],
                    d[2],
                    d[3],
                    self.input_power(i, u.voltage()),
                    self.copper_loss(i),
                    self.torque(i) * w,
                    p.viscous_loss * w * w,
                    u.load_torque * w,
                ]
            });
        }
        *x = MotorState {
            id: y[0],
            iq: y[1],
            w: y[2],
            theta: y[3],
        };
        *ledger = EnergyLedger {
            input: y[4],
            copper: y[5],
            shaft: y[6],
            viscous: y[7],
            load: y[8],
        };
    }

    /// [`Pmsm::step_imposed_speed`] with the energy integrals `input`, `copper`
    /// and `shaft` of `ledger` (J) integrated with the same RK4 stages
    /// (`viscous` and `load` are left as they are: they belong to whatever
    /// imposes the speed).
    pub fn step_imposed_speed_with_energy(
        &self,
        x: &mut MotorState,
        ledger: &mut EnergyLedger,
        u: Dq,
        w: f64,
        rk4: &Rk4,
    ) {
        let mut y = [x.id, x.iq, ledger.input, ledger.copper, ledger.shaft];
        for _ in 0..rk4.substeps {
            y = self::rk4(&y, 0.0, rk4.h, |_, y| {
                let i = Dq { d: y[0], q: y[1] };
                let d = self.current_derivative(i, w, u);
                [
                    d.d,
                    d.q,
                    self.input_power(i, u),
                    self.copper_loss(i),
                    self.torque(i) * w,
                ]
            });
        }
        x.id = y[0];
        x.iq = y[1];
        x.w = w;
        x.theta += w * rk4.period;
        ledger.input = y[2];
        ledger.copper = y[3];
        ledger.shaft = y[4];
    }

    /// Electrical input power `1.5 (ud id + uq iq)`, W, at currents `i` (A)
    /// and voltage `u` (V).
    #[inline]
    pub fn input_power(&self, i: Dq, u: Dq) -> f64 {
        1.5 * (u.d * i.d + u.q * i.q)
    }

    /// Copper loss `1.5 Rs (id^2 + iq^2)`, W.
    #[inline]
    pub fn copper_loss(&self, i: Dq) -> f64 {
        1.5 * self.params.rs * (i.d * i.d + i.q * i.q)
    }

    /// Mechanical (electromagnetic) power delivered to the shaft `Te w`, W.
    #[inline]
    pub fn mechanical_power(&self, x: &MotorState) -> f64 {
        self.torque(x.current()) * x.w
    }

    /// Energy stored in the winding inductances `1.5 x 1/2 (Ld id^2 + Lq iq^2)`, J.
    #[inline]
    pub fn magnetic_energy(&self, i: Dq) -> f64 {
        0.75 * (self.params.ld * i.d * i.d + self.params.lq * i.q * i.q)
    }

    /// Kinetic energy of the rotor `1/2 J w^2`, J, at mechanical speed `w` (rad/s).
    #[inline]
    pub fn kinetic_energy(&self, w: f64) -> f64 {
        0.5 * self.params.rotor_inertia * w * w
    }
}

fn check_state(x: &MotorState) -> Result<(), PmsmError> {
    finite("id", x.id)?;
    finite("iq", x.iq)?;
    finite("w", x.w)?;
    finite("theta", x.theta)?;
    Ok(())
}

fn check_input(u: &MotorInput) -> Result<(), PmsmError> {
    finite("ud", u.ud)?;
    finite("uq", u.uq)?;
    finite("load_torque", u.load_torque)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The latency-optimised free-rotor step is classic RK4: it agrees with
    /// the textbook form (generic `rk4` on `derivative`) to rounding, over
    /// 1000 steps of a strongly coupled trajectory (relative 1e-12: ~1e-16
    /// per operation, a few hundred operations per step, errors damped by
    /// the stable electrical dynamics).
    #[test]
    fn optimised_step_is_textbook_rk4() {
        for p in [MotorParams::preset_a(), MotorParams::preset_b()] {
            let m = Pmsm::new(p).unwrap();
            let rk4c = Rk4::new(2e-5, 3).unwrap();
            let u = MotorInput {
                ud: -1.2,
                uq: 5.0,
                load_torque: 0.03,
            };
            let mut x = MotorState {
                id: 0.5,
                iq: -1.0,
                w: 20.0,
                theta: 1.0,
            };
            let mut y = [x.id, x.iq, x.w, x.theta];
            for _ in 0..1000 {
                m.step(&mut x, &u, &rk4c);
                for _ in 0..3 {
                    y = rk4(&y, 0.0, rk4c.substep(), |_, y| m.f_free(y, &u));
                }
            }
            let got = [x.id, x.iq, x.w, x.theta];
            for i in 0..4 {
                assert!(
                    (got[i] - y[i]).abs() <= 1e-12 * (1.0 + y[i].abs()),
                    "component {i}: {} vs {}",
                    got[i],
                    y[i]
                );
            }
        }
    }

    /// The batch step is the single step, bit for bit.
    #[test]
    fn step_motors_equals_step() {
        let motors = [
            Pmsm::new(MotorParams::preset_a()).unwrap(),
            Pmsm::new(MotorParams::preset_b()).unwrap(),
            Pmsm::new(MotorParams::preset_a().with_rotor_inertia(1.4e-5)).unwrap(),
        ];
        let u = [
            MotorInput {
                ud: 1.0,
                uq: 3.0,
                load_torque: 0.01,
            },
            MotorInput {
                ud: -0.5,
                uq: 2.0,
                load_torque: -0.02,
            },
            MotorInput {
                ud: 0.0,
                uq: -4.0,
                load_torque: 0.0,
            },
        ];
        let rk4c = Rk4::new(1e-4, 4).unwrap();
        let mut xs = [MotorState::default(); 3];
        let mut x1 = xs;
        for _ in 0..50 {
            step_motors(&motors, &mut xs, &u, &rk4c);
            for k in 0..3 {
                motors[k].step(&mut x1[k], &u[k], &rk4c);
            }
        }
        assert_eq!(xs, x1);
        assert!(xs.iter().all(|x| x.iq != 0.0));
    }

    /// The one-sum torque term `m iq (id + c)` of the stage derivative is
    /// the model's `(k_pm iq + k_rel id iq) / J`: bit for bit `k_pm iq / J`
    /// on a non-salient motor, to rounding on a salient one.
    #[test]
    fn torque_term_form() {
        assert_eq!(TWO_POW_600, libm::exp2(600.0));
        let b = Pmsm::new(MotorParams::preset_b()).unwrap();
        assert!(!b.params.is_salient());
        let a = Pmsm::new(MotorParams::preset_a()).unwrap();
        assert!(a.params.is_salient());
        for (id, iq) in [
            (0.0, 1.0),
            (-3.7, 2.9),
            (12.5, -8.0),
            (-1e-3, 1e-9),
            (1e6, -1e6),
        ] {
            let sc = &b.coef.scaled;
            let j = b.params.rotor_inertia;
            assert_eq!((sc.m * iq) * (id + b.coef.c), b.k_pm / j * iq);
            let sc = &a.coef.scaled;
            let j = a.params.rotor_inertia;
            let want = (a.k_pm * iq + a.k_rel * id * iq) / j;
            let got = (sc.m * iq) * (id + a.coef.c);
            assert!((got - want).abs() <= 1e-15 * (a.k_pm * iq).abs().max(want.abs()));
        }
    }

    /// `Rk4` stores `period / substeps`.
    #[test]
    fn rk4_config() {
        let r = Rk4::new(1e-4, 4).unwrap();
        assert_eq!((r.period(), r.substeps(), r.substep()), (1e-4, 4, 2.5e-5));
    }
}
