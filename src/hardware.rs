//! The virtual hardware behind the controller's [`Hardware`] boundary
//! (`zfd_control`): the arm as a plant with its true friction, rotor
//! inertia and gears, six PMSMs whose currents are integrated together with
//! the arm, quantised motor encoders and optional sensor noise.

use zfd_core::{
    forward_dynamics_armature, gravity_torque, gravity_torque_bounds, mass_matrix, JointFriction,
    ModelError, Payload, PreparedFriction, Robot, SignModel, Stribeck, Workspace,
};

use crate::plant_friction::{FrictionEffects, FrictionState, MAX_STRIBECK_RATIO};
use zfd_pmsm::{inverse_clarke, inverse_park, Dq, Pmsm};

use crate::rng::Rng;
use zfd_control::{
    motor_params_for, DriveCommand, DriveMode, Hardware, HardwareError, JointArray, Sensors,
    MAX_JOINTS,
};

use crate::drive_loops::{DriveLoops, DEFAULT_DRIVE_LOOP_HZ};

/// What a simulation knows of the true plant behind the drives, and the one
/// input it gives it besides the drive command: the operator's hand. A real
/// drive bus has no such thing; [`VirtualHardware`] implements it, and the
/// simulation loop ([`crate::run`]) takes its metrics and its log from it.
pub trait PlantTruth {
    /// True joint positions \[rad or m\], one per joint.
    fn q(&self) -> &[f64];
    /// True joint velocities \[rad/s or m/s\], one per joint.
    fn qd(&self) -> &[f64];
    /// Motor `j`'s dq currents \[A\].
    fn currents(&self, j: usize) -> Dq;
    /// Joint torque motor `j` delivers through its gear \[N*m\].
    fn joint_torque(&self, j: usize) -> f64;
    /// Sets the external (operator) joint torque applied from the next
    /// [`Hardware::write`] on \[N*m\].
    fn set_external_torque(&mut self, tau: &JointArray);
    /// In [`DriveMode::Torque`], drive `j`'s own current loop in the last
    /// period: its current reference and the dq voltage it applied \[A, V\];
    /// `None` when the controller runs the current loops (voltage mode).
    fn drive_loop(&self, j: usize) -> Option<(Dq, Dq)>;
    /// Whether the operator holds the guiding button from the next
    /// [`Hardware::read`] on.
    fn set_guide_button(&mut self, pressed: bool);
    /// Whether the operator's hand holds the arm from the next
    /// [`Hardware::write`] on: while it does, the joints it drives carry
    /// the inertia of the operator's arm ([`PlantOptions::hand_inertia`]).
    fn set_hand_held(&mut self, held: bool);
    /// The true friction's thermal factor per joint (1: cold), when the
    /// plant has a thermal model (default: `None`).
    fn friction_factors(&self) -> Option<Vec<f64>> {
        None
    }
}

/// Sensor noise of the virtual drives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// Standard deviation of each phase-current sample \[A\].
    pub current_std: f64,
    /// Standard deviation of the encoder reading \[counts\].
    pub encoder_std_counts: f64,
}

impl Default for SensorNoise {
    /// 20 mA of current noise and 2 counts of encoder jitter.
    fn default() -> Self {
        Self {
            current_std: 0.02,
            encoder_std_counts: 2.0,
        }
    }
}

/// How the virtual plant differs from the controller's model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mismatch {
    /// Scale of every link mass and inertia of the true arm.
    pub mass_scale: f64,
    /// Scale of the true viscous and Coulomb friction.
    pub friction_scale: f64,
    /// Relative spread of a random per-joint friction scale (uniform in
    /// `1 +- spread`, drawn from the seed).
    pub friction_spread: f64,
    /// A load the true arm carries at its flange that the controller's
    /// model does not have (0 kg: none): mass, centre of mass and inertia
    /// in the flange frame (the last moving joint's child link; see
    /// [`Payload`]).
    pub payload: Payload,
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            mass_scale: 1.0,
            friction_scale: 1.0,
            friction_spread: 0.0,
            payload: Payload::default(),
        }
    }
}

/// Settings of the virtual hardware.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantOptions {
    /// Control period \[s\].
    pub period: f64,
    /// RK4 substeps per period for the coupled arm + motor-current state:
    /// the least the plant takes; it takes more when the arm's friction is
    /// too stiff for RK4 at this step ([`stiff_substeps`]).
    pub substeps: u32,
    /// Sensor noise (`None`: ideal sensors, encoders still quantised).
    pub noise: Option<SensorNoise>,
    /// Model mismatch.
    pub mismatch: Mismatch,
    /// Static (breakaway) friction of the true arm as a multiple of its
    /// Coulomb level (Stribeck effect), where the model has no Stribeck
    /// term: 1 ..= [`MAX_STRIBECK_RATIO`] (default 1.2).
    pub stribeck_ratio: f64,
    /// Stribeck velocity of the true arm \[rad/s\].
    pub stribeck_velocity: f64,
    /// Velocity scale of the true arm's Coulomb sign, `tanh(qd / scale)`
    /// \[rad/s\]: a regularisation of the discontinuous sign that the
    /// integrator can follow (1e-3 rad/s makes the friction stiff but stable
    /// for RK4 at 100 us).
    pub coulomb_velocity_scale: f64,
    /// Whether the motors are connected (`false`: open circuit, no torque;
    /// used for energy checks of the mechanical plant).
    pub motors_connected: bool,
    /// Whether the true arm has friction at all.
    pub friction: bool,
    /// The load-dependent and thermal terms of the true friction
    /// ([`crate::plant_friction`]; default: the model's load term only).
    pub effects: FrictionEffects,
    /// Seed of the noise and mismatch draws.
    pub seed: u64,
    /// Rate of the drives' own current loops when the controller sends
    /// torque set-points ([`DriveMode::Torque`]) \[Hz\]: a whole multiple
    /// of the control rate (default 20 kHz, two drive periods per 100 us).
    pub drive_loop_hz: f64,
    /// The inertia of the operator's own arm about each joint its hand
    /// drives, carried by that joint while the hand holds it
    /// ([`PlantTruth::set_hand_held`]) \[kg*m^2\]; zeros (the default): a
    /// massless hand.
    pub hand_inertia: JointArray,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            period: 1e-4,
            substeps: 1,
            noise: None,
            mismatch: Mismatch::default(),
            stribeck_ratio: 1.2,
            stribeck_velocity: 0.02,
            coulomb_velocity_scale: 1e-3,
            motors_connected: true,
            friction: true,
            effects: FrictionEffects::default(),
            seed: 0,
            drive_loop_hz: DEFAULT_DRIVE_LOOP_HZ,
            hand_inertia: [0.0; MAX_JOINTS],
        }
    }
}

/// The simulated arm with its drives.
///
/// State: joint positions and velocities and the motors' dq currents,
/// integrated together by RK4 with the commanded voltages held over the
/// period; with torque set-points ([`DriveMode::Torque`]) the drives' own
/// current loops set the voltages at their own rate inside the period. Per joint: `(H + diag(Jm r^2)) qdd = r Te - r^2 b qd - tau_f(qd) + tau_ext - C qd - G`,
/// `Te` from the motor currents, `b` the rotor's viscous loss, `tau_f` the
/// true friction (viscous + Coulomb + Stribeck, and the load and thermal
/// terms of [`crate::plant_friction`] when on), and the currents follow
/// the dq model at the rotor speed `r qd`.
#[derive(Clone, Debug)]
pub struct VirtualHardware {
    robot: Robot,
    /// The true arm with the operator's arm's inertia on the joints the
    /// hand drives (`None`: a massless hand), the plant while `hand_held`.
    held_robot: Option<Robot>,
    hand_held: bool,
    ws: Workspace,
    motors: Vec<Pmsm>,
    /// The true friction, cold, its temperatures and load term.
    friction: FrictionState,
    /// The friction with the sign model (at this period's load and
    /// temperature), as the RK4 stages evaluate it.
    friction_eval: Vec<PreparedFriction>,
    opts: PlantOptions,
    rng: Rng,
    n: usize,
    counts_per_rev: u64,
    gear: JointArray,
    q: JointArray,
    qd: JointArray,
    id: JointArray,
    iq: JointArray,
    u: [Dq; MAX_JOINTS],
    /// The mode of the last command, and the drives' loops for torque mode.
    mode: DriveMode,
    drives: DriveLoops,
    /// The guiding button, as the operator holds it.
    guide_button: bool,
    tau_ext: JointArray,
    braked: bool,
    t: f64,
    qdd_last: JointArray,
    /// Scratch of the RK4 step, kept here so that a step zeroes nothing:
    /// the stage derivative (q, qd, id, iq), the weighted sum of the
    /// stages, the joint torque; only the first `n` entries are used.
    dk: [JointArray; 4],
    ksum: [JointArray; 4],
    tau_stage: JointArray,
}

/// Largest `h * lambda` the plant lets one RK4 step take, `lambda` the
/// fastest decay rate of the arm at rest under its friction: 2.5, 10 %
/// inside RK4's stability limit on the negative real axis (2.785). Past
/// it the integration of the stiff regularised Coulomb friction is
/// unstable and settles into a limit cycle that creeps (a stock UR10's
/// wrists drift 1.6 mrad in 5 s with one substep, 2e-6 rad with three).
pub const STIFF_STEP_LIMIT: f64 = 2.5;

/// The RK4 substeps per `period` the plant needs for its friction, at the
/// start pose `q0`: `ceil(lambda_max * period / STIFF_STEP_LIMIT)`, with
/// `lambda_max` the largest eigenvalue of `M^-1 B`, `M = H(q0) +
/// diag(Jm r^2)` and `B` the friction's slope at rest per joint (static
/// friction over the Coulomb velocity scale, plus viscous friction, plus
/// the rotor's viscous loss `r^2 b`). The static friction includes the load
/// term at the joint's largest gravity torque ([`gravity_torque_bounds`];
/// `|G_j(q0)|` where that is unbounded), so that no pose needs more. The
/// paper arm needs 1.
pub fn stiff_substeps(
    robot: &Robot,
    friction: &[JointFriction],
    motor_loss: &[f64],
    q0: &[f64],
    opts: &PlantOptions,
) -> Result<u32, ModelError> {
    let n = robot.dof();
    let mut ws = Workspace::new(robot);
    let mut m = mass_matrix(robot, &mut ws, q0)?.clone();
    for (j, a) in robot.armature().iter().enumerate() {
        m[(j, j)] += a;
    }
    let Some(chol) = m.cholesky() else {
        return Err(ModelError::SingularMassMatrix);
    };
    let mi = chol.inverse();
    let loaded = friction.iter().any(|f| f.load != 0.0);
    let bounds = if loaded {
        gravity_torque_bounds(robot)
    } else {
        vec![0.0; n]
    };
    let g0 = if loaded {
        gravity_torque(robot, &mut ws, q0)?.as_slice().to_vec()
    } else {
        vec![0.0; n]
    };
    let mut root_b = nalgebra::DVector::zeros(n);
    for j in 0..n {
        let f = &friction[j];
        let load = if bounds[j].is_finite() {
            bounds[j]
        } else {
            g0[j]
        };
        let fs = f.levels(1.0, load).1.max(f.levels(-1.0, load).1);
        let b = fs / opts.coulomb_velocity_scale + f.viscous + motor_loss[j];
        root_b[j] = b.max(0.0).sqrt();
    }
    let s = nalgebra::DMatrix::from_fn(n, n, |i, k| root_b[i] * mi[(i, k)] * root_b[k]);
    let lambda = s.symmetric_eigenvalues().max();
    let need = (lambda * opts.period / STIFF_STEP_LIMIT).ceil();
    Ok(if need.is_finite() && need >= 1.0 {
        need.min(1000.0) as u32
    } else {
        1
    })
}

fn check_setting(
    what: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), HardwareError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(HardwareError::InvalidSetting {
            what,
            value,
            reason,
        })
    }
}

impl VirtualHardware {
    /// The plant for `model` (the controller's model); the true arm applies
    /// `opts.mismatch` to it. Starts at rest at `q0` with zero currents.
    pub fn new(model: &Robot, q0: &[f64], opts: PlantOptions) -> Result<Self, HardwareError> {
        let n = check_plant_options(model, q0, &opts)?;
        let mut rng = Rng::new(opts.seed ^ 0x5eed_0fa1);
        let mut robot = if opts.mismatch.mass_scale != 1.0 {
            model.with_scaled_inertials(opts.mismatch.mass_scale)?
        } else {
            model.clone()
        };
        if !opts.mismatch.payload.is_none() {
            robot = robot.with_payload(&opts.mismatch.payload)?;
        }
        let held_robot = with_hand_inertia(&robot, &opts.hand_inertia)?;
        let friction = true_friction(model, &opts, &mut rng);
        let mut motors = Vec::with_capacity(n);
        for j in 0..n {
            motors.push(
                Pmsm::new(motor_params_for(model, j)?)
                    .map_err(|source| HardwareError::Motor { joint: j, source })?,
            );
        }
        let mut gear = [1.0; MAX_JOINTS];
        for (j, d) in model.drive().iter().enumerate() {
            gear[j] = d.gear_ratio;
        }
        let loss: Vec<f64> = (0..n)
            .map(|j| {
                let b = motors[j].params().viscous_loss;
                if opts.motors_connected {
                    gear[j] * gear[j] * b
                } else {
                    0.0
                }
            })
            .collect();
        let mut opts = opts;
        if opts.friction {
            opts.substeps = opts
                .substeps
                .max(stiff_substeps(&robot, &friction, &loss, q0, &opts)?);
        }
        let mut q = [0.0; MAX_JOINTS];
        q[..n].copy_from_slice(q0);
        let sign = SignModel::Tanh {
            velocity_scale: opts.coulomb_velocity_scale,
        };
        let thermal = opts.effects.thermal.resolve(model);
        let friction = FrictionState::new(friction, thermal, sign, opts.period);
        let mut friction_eval: Vec<PreparedFriction> =
            friction.cold().iter().map(|f| f.prepare(&sign)).collect();
        let mut ws = Workspace::new(&robot);
        if friction.loaded() {
            let g = gravity_torque(&robot, &mut ws, q0)?;
            friction.prepare(g.as_slice(), &mut friction_eval);
        }
        let drives = DriveLoops::new(&motors, opts.period, opts.drive_loop_hz)?;
        Ok(Self {
            ws,
            robot,
            held_robot,
            hand_held: false,
            motors,
            friction,
            friction_eval,
            rng,
            n,
            counts_per_rev: model.encoder_counts_per_rev().unwrap_or(131_072),
            gear,
            q,
            qd: [0.0; MAX_JOINTS],
            id: [0.0; MAX_JOINTS],
            iq: [0.0; MAX_JOINTS],
            u: [Dq::default(); MAX_JOINTS],
            mode: DriveMode::Voltage,
            drives,
            guide_button: false,
            tau_ext: [0.0; MAX_JOINTS],
            braked: false,
            t: 0.0,
            qdd_last: [0.0; MAX_JOINTS],
            dk: [[0.0; MAX_JOINTS]; 4],
            ksum: [[0.0; MAX_JOINTS]; 4],
            tau_stage: [0.0; MAX_JOINTS],
            opts,
        })
    }

    /// The true arm (mismatch applied).
    pub fn true_robot(&self) -> &Robot {
        &self.robot
    }

    /// The true friction of each joint, cold (at ambient temperature;
    /// its load coefficient in it).
    pub fn true_friction(&self) -> &[JointFriction] {
        self.friction.cold()
    }

    /// Joint `j`'s true friction now: at its temperature, the load term
    /// folded in at the true arm's gravity torque `load_torque` \[N*m\]
    /// ([`zfd_core::JointFriction::at_load`]).
    pub fn friction_now(&self, j: usize, load_torque: f64) -> JointFriction {
        self.friction.current(j, load_torque)
    }

    /// Joint `j`'s thermal factor on its friction (1: cold, or no thermal
    /// model; [`crate::plant_friction`]).
    pub fn friction_factor(&self, j: usize) -> f64 {
        self.friction.factor(j)
    }

    /// The joints' temperature rises over ambient \[K\] (zeros without the
    /// thermal model).
    pub fn temperatures(&self) -> &[f64] {
        self.friction.temperatures()
    }

    /// RK4 substeps per period the plant takes: the options' or more, as
    /// [`stiff_substeps`] asks.
    pub fn substeps(&self) -> u32 {
        self.opts.substeps
    }

    /// The motors.
    pub fn motors(&self) -> &[Pmsm] {
        &self.motors
    }

    /// Sets the external (operator) joint torque applied from now on \[N*m\].
    pub fn set_external_torque(&mut self, tau: &JointArray) {
        self.tau_ext = *tau;
    }

    /// Simulated time \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// True joint positions \[rad\].
    pub fn q(&self) -> &[f64] {
        &self.q[..self.n]
    }

    /// True joint velocities \[rad/s\].
    pub fn qd(&self) -> &[f64] {
        &self.qd[..self.n]
    }

    /// True joint accelerations of the last step's first stage \[rad/s^2\].
    pub fn qdd(&self) -> &[f64] {
        &self.qdd_last[..self.n]
    }

    /// Motor dq currents \[A\].
    pub fn currents(&self, j: usize) -> Dq {
        Dq::new(self.id[j], self.iq[j])
    }

    /// Joint torque the motors deliver through the gears, `r Te` \[N*m\].
    pub fn joint_torque(&self, j: usize) -> f64 {
        self.gear[j] * self.motors[j].torque(self.currents(j))
    }

    /// Whether the brakes are engaged.
    pub fn braked(&self) -> bool {
        self.braked
    }

    /// Mechanical energy of the arm with its rotors: kinetic (rigid bodies
    /// + `1/2 Jm (r qd)^2`) + gravitational potential \[J\].
    pub fn mechanical_energy(&mut self) -> f64 {
        let n = self.n;
        let ke = zfd_core::kinetic_energy(&self.robot, &mut self.ws, &self.q[..n], &self.qd[..n])
            .unwrap_or(f64::NAN);
        let pe =
            zfd_core::potential_energy(&self.robot, &mut self.ws, &self.q[..n]).unwrap_or(f64::NAN);
        let rotor: f64 = (0..n)
            .map(|j| 0.5 * self.robot.drive()[j].reflected_inertia() * self.qd[j] * self.qd[j])
            .sum();
        ke + pe + rotor
    }

    /// Derivative of the coupled state at (q, qd, id, iq) with the held
    /// voltages, into `self.dk`.
    #[inline]
    fn derivative(&mut self, q: &JointArray, qd: &JointArray, id: &JointArray, iq: &JointArray) {
        let n = self.n;
        let out = &mut self.dk;
        let tau = &mut self.tau_stage;
        for j in 0..n {
            let r = self.gear[j];
            let mut t = self.tau_ext[j] - self.friction_eval[j].torque(qd[j]);
            if self.opts.motors_connected {
                let m = &self.motors[j];
                let i = Dq::new(id[j], iq[j]);
                t += r * m.torque(i) - r * r * m.params().viscous_loss * qd[j];
                let di = m.current_derivative(i, r * qd[j], self.u[j]);
                out[2][j] = di.d;
                out[3][j] = di.q;
            } else {
                out[2][j] = 0.0;
                out[3][j] = 0.0;
            }
            tau[j] = t;
        }
        let robot = match &self.held_robot {
            Some(held) if self.hand_held => held,
            _ => &self.robot,
        };
        match forward_dynamics_armature(robot, &mut self.ws, &q[..n], &qd[..n], &tau[..n]) {
            Ok(qdd) => {
                for j in 0..n {
                    out[0][j] = qd[j];
                    out[1][j] = qdd[j];
                }
            }
            Err(_) => {
                // a non-finite state: freeze (the controller sees it and stops)
                for j in 0..n {
                    out[0][j] = f64::NAN;
                    out[1][j] = f64::NAN;
                }
            }
        }
    }

    /// Advances the plant by one control period: the held voltages over
    /// `substeps` RK4 steps (voltage mode), or the drives' current loops
    /// once per drive period with as many RK4 steps in each as make at
    /// least `substeps` per control period (torque mode).
    fn advance(&mut self) {
        let n = self.n;
        if self.braked {
            // brakes hold the joints; the currents still decay
            self.qd = [0.0; MAX_JOINTS];
        }
        if self.friction.varies() {
            self.update_friction();
        }
        match self.mode {
            DriveMode::Voltage => {
                let h = self.opts.period / self.opts.substeps as f64;
                for _ in 0..self.opts.substeps {
                    self.rk4_step(h);
                }
            }
            DriveMode::Torque => {
                let drive_steps = self.drives.steps();
                let per_drive_step = self.opts.substeps.div_ceil(drive_steps);
                let h = self.opts.period / (drive_steps * per_drive_step) as f64;
                for _ in 0..drive_steps {
                    for j in 0..n {
                        self.u[j] = if self.opts.motors_connected {
                            let theta_m = self.gear[j] * self.q[j];
                            let w_m = self.gear[j] * self.qd[j];
                            let i = Dq::new(self.id[j], self.iq[j]);
                            self.drives.voltage(j, &self.motors[j], i, theta_m, w_m)
                        } else {
                            Dq::default()
                        };
                    }
                    for _ in 0..per_drive_step {
                        self.rk4_step(h);
                    }
                }
            }
        }
        if self.friction.varies() {
            self.friction.heat(&self.qd[..n], &self.friction_eval);
        }
        self.t += self.opts.period;
    }

    /// This period's friction: at the true arm's gravity torque at the
    /// period's start (held over the RK4 stages) and the joints'
    /// temperatures.
    fn update_friction(&mut self) {
        let n = self.n;
        if self.friction.loaded() {
            // a non-finite state keeps the last friction: the dynamics freeze it anyway
            if let Ok(g) = gravity_torque(&self.robot, &mut self.ws, &self.q[..n]) {
                self.friction.prepare(g.as_slice(), &mut self.friction_eval);
            }
        } else {
            self.friction.prepare(&[], &mut self.friction_eval);
        }
    }

    /// One RK4 step of `h` of the coupled arm + current state at the held
    /// voltages.
    #[inline]
    fn rk4_step(&mut self, h: f64) {
        let n = self.n;
        let y = [self.q, self.qd, self.id, self.iq];
        // k1 + 2 k2 + 2 k3 + k4, summed in that order as the stages come
        // (no stage derivative is kept)
        let mut stage = y;
        for s in 0..4 {
            self.derivative(&stage[0], &stage[1], &stage[2], &stage[3]);
            let (d, ksum) = (&mut self.dk, &mut self.ksum);
            if self.braked {
                d[0][..n].fill(0.0);
                d[1][..n].fill(0.0);
            }
            if s == 0 {
                self.qdd_last[..n].copy_from_slice(&d[1][..n]);
            }
            let (c, wk) = match s {
                0 => (0.5 * h, 1.0),
                1 => (0.5 * h, 2.0),
                2 => (h, 2.0),
                _ => (0.0, 1.0),
            };
            for v in 0..4 {
                for j in 0..n {
                    ksum[v][j] = if s == 0 {
                        d[v][j]
                    } else {
                        ksum[v][j] + wk * d[v][j]
                    };
                    if s < 3 {
                        stage[v][j] = y[v][j] + c * d[v][j];
                    }
                }
            }
        }
        let w = h / 6.0;
        let ks = &self.ksum;
        for j in 0..n {
            self.q[j] = y[0][j] + w * ks[0][j];
            self.qd[j] = y[1][j] + w * ks[1][j];
            self.id[j] = y[2][j] + w * ks[2][j];
            self.iq[j] = y[3][j] + w * ks[3][j];
        }
    }
}

impl Hardware for VirtualHardware {
    fn dof(&self) -> usize {
        self.n
    }

    fn encoder_counts_per_rev(&self) -> u64 {
        self.counts_per_rev
    }

    fn read(&mut self, out: &mut Sensors) {
        let cpr = self.counts_per_rev as f64;
        for j in 0..self.n {
            let theta_m = self.gear[j] * self.q[j];
            let mut c = theta_m / core::f64::consts::TAU * cpr;
            if let Some(nz) = self.opts.noise {
                c += nz.encoder_std_counts * self.rng.normal();
            }
            out.encoder_counts[j] = if c.is_finite() {
                c.round() as i64
            } else {
                i64::MAX
            };
            let np = self.motors[j].params().pole_pairs;
            let theta_e = zfd_pmsm::electrical_angle(np, theta_m);
            let mut abc = inverse_clarke(inverse_park(Dq::new(self.id[j], self.iq[j]), theta_e));
            if let Some(nz) = self.opts.noise {
                abc.a += nz.current_std * self.rng.normal();
                abc.b += nz.current_std * self.rng.normal();
                abc.c = -abc.a - abc.b; // two sensors, the third phase by Kirchhoff
            }
            out.i_abc[j] = abc;
        }
        out.guide_button = self.guide_button;
    }

    fn supports(&self, _mode: DriveMode) -> bool {
        true // both: the controller's voltages, or the drives' own loops
    }

    fn write(&mut self, cmd: &DriveCommand) {
        self.mode = cmd.mode;
        match cmd.mode {
            DriveMode::Voltage => {
                for j in 0..self.n {
                    self.u[j] = cmd.u_dq[j];
                }
            }
            DriveMode::Torque => self.drives.set_torque(&cmd.tau_motor),
        }
        // the brakes hold while the controller asks for them (a safe stop
        // asks on every tick after it)
        self.braked = cmd.brake;
        if self.braked {
            self.drives.stop();
        }
        self.advance();
    }
}

impl PlantTruth for VirtualHardware {
    #[inline]
    fn q(&self) -> &[f64] {
        VirtualHardware::q(self)
    }

    #[inline]
    fn qd(&self) -> &[f64] {
        VirtualHardware::qd(self)
    }

    #[inline]
    fn currents(&self, j: usize) -> Dq {
        VirtualHardware::currents(self, j)
    }

    #[inline]
    fn joint_torque(&self, j: usize) -> f64 {
        VirtualHardware::joint_torque(self, j)
    }

    #[inline]
    fn set_external_torque(&mut self, tau: &JointArray) {
        VirtualHardware::set_external_torque(self, tau)
    }

    #[inline]
    fn set_guide_button(&mut self, pressed: bool) {
        self.guide_button = pressed;
    }

    #[inline]
    fn set_hand_held(&mut self, held: bool) {
        self.hand_held = held;
    }

    fn friction_factors(&self) -> Option<Vec<f64>> {
        self.friction
            .thermal()
            .then(|| (0..self.n).map(|j| self.friction.factor(j)).collect())
    }

    #[inline]
    fn drive_loop(&self, j: usize) -> Option<(Dq, Dq)> {
        (self.mode == DriveMode::Torque).then(|| (self.drives.i_ref[j], self.drives.u[j]))
    }
}

/// `robot` with `inertia[j]` added to joint `j`'s reflected rotor inertia
/// (the operator's arm riding on the joint: inertia without weight, the
/// operator carries that); `None` where every entry is 0.
fn with_hand_inertia(robot: &Robot, inertia: &JointArray) -> Result<Option<Robot>, HardwareError> {
    let n = robot.dof();
    if inertia[..n].iter().all(|&m| m == 0.0) {
        return Ok(None);
    }
    let mut drive = robot.drive().to_vec();
    for (d, &m) in drive.iter_mut().zip(&inertia[..n]) {
        d.rotor_inertia += m / (d.gear_ratio * d.gear_ratio);
    }
    Ok(Some(robot.with_drive(&drive)?))
}

/// Checks the plant's options and the start pose against the model; the
/// number of joints.
pub(crate) fn check_plant_options(
    model: &Robot,
    q0: &[f64],
    opts: &PlantOptions,
) -> Result<usize, HardwareError> {
    let n = model.dof();
    if n > MAX_JOINTS {
        return Err(HardwareError::TooManyJoints {
            found: n,
            max: MAX_JOINTS,
        });
    }
    if q0.len() != n {
        return Err(ModelError::DofMismatch {
            what: "q0",
            expected: n,
            found: q0.len(),
        }
        .into());
    }
    check_setting("period", opts.period, opts.period > 0.0, "must be > 0")?;
    check_setting(
        "substeps",
        opts.substeps as f64,
        opts.substeps >= 1,
        "must be >= 1",
    )?;
    let m = &opts.mismatch;
    check_setting(
        "mass scale",
        m.mass_scale,
        m.mass_scale > 0.0,
        "must be > 0",
    )?;
    check_setting(
        "friction scale",
        m.friction_scale,
        m.friction_scale >= 0.0,
        "must be >= 0",
    )?;
    check_setting(
        "friction spread",
        m.friction_spread,
        (0.0..1.0).contains(&m.friction_spread),
        "must be in [0, 1)",
    )?;
    check_setting(
        "stribeck ratio",
        opts.stribeck_ratio,
        (1.0..=MAX_STRIBECK_RATIO).contains(&opts.stribeck_ratio),
        "must be in [1, 3] (breakaway up to 3 times the sliding friction)",
    )?;
    if let Some(mu) = opts.effects.load {
        check_setting(
            "load friction",
            mu,
            (0.0..=zfd_core::MAX_LOAD_COEFFICIENT).contains(&mu),
            "must be in [0, 1] (dimensionless: the Coulomb level grows by mu |G_j(q)|)",
        )?;
    }
    if let Some(th) = opts.effects.thermal.resolve(model) {
        th.validate()?;
    }
    check_setting(
        "stribeck velocity",
        opts.stribeck_velocity,
        opts.stribeck_velocity > 0.0,
        "must be > 0",
    )?;
    for &m in &opts.hand_inertia {
        check_setting(
            "hand inertia [kg*m^2]",
            m,
            m >= 0.0,
            "must be >= 0 (the inertia of the operator's arm about a joint the hand drives)",
        )?;
    }
    check_setting(
        "coulomb velocity scale",
        opts.coulomb_velocity_scale,
        opts.coulomb_velocity_scale > 0.0,
        "must be > 0",
    )?;
    Ok(n)
}

/// The true arm's friction: the model's, scaled by the mismatch (and its
/// random per-joint spread, drawn from `rng`; the load coefficient scales
/// with the Coulomb levels), with a Stribeck breakaway where the model has
/// none, and the load coefficient of `opts.effects.load` in place of the
/// model's when given; zero with `opts.friction` off.
fn true_friction(model: &Robot, opts: &PlantOptions, rng: &mut Rng) -> Vec<JointFriction> {
    let m = &opts.mismatch;
    model
        .friction()
        .iter()
        .map(|f| {
            if !opts.friction {
                return JointFriction::default();
            }
            let k = m.friction_scale * (1.0 + m.friction_spread * rng.uniform(-1.0, 1.0));
            let mut t = f.scaled(k, k);
            if t.stribeck.is_none() {
                t.stribeck = Some(Stribeck {
                    static_positive: t.coulomb_positive * opts.stribeck_ratio,
                    static_negative: t.coulomb_negative * opts.stribeck_ratio,
                    velocity: opts.stribeck_velocity,
                });
            }
            if let Some(mu) = opts.effects.load {
                t.load = mu;
            }
            t
        })
        .collect()
}
