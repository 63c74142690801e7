//! The drives' own current loops of the virtual hardware, for
//! [`zfd_control::DriveMode::Torque`]: what a CiA 402 drive in cyclic synchronous torque
//! mode does with its set-point between two controller periods.
//!
//! Per motor and per drive period `1 / rate` (default 20 kHz: two per
//! 100 us control period): the motor torque set-point -> current reference
//! (MTPA on a salient motor, `id = 0` otherwise) -> the FOC PI loop on the
//! drive's own measurement of the currents and the rotor angle and speed
//! (exact: a drive samples them itself, faster than the bus) -> a dq voltage
//! held for that drive period. The loop is the controller's
//! ([`zfd_control::current_loop`]), at the drive's rate.

use zfd_control::{current_loop, HardwareError, MAX_JOINTS};
use zfd_pmsm::{CurrentController, CurrentStrategy, Dq, Pmsm};

/// Default rate of the drives' current loops in torque mode \[Hz\]: 20 kHz,
/// a common PWM and current-loop rate of servo drives.
pub const DEFAULT_DRIVE_LOOP_HZ: f64 = 20_000.0;

/// Most drive periods per control period (a 1 MHz loop at 10 kHz).
const MAX_STEPS: f64 = 100.0;

/// The current loops of every drive, and what they last did.
#[derive(Clone, Debug)]
pub(crate) struct DriveLoops {
    foc: Vec<CurrentController>,
    strategy: Vec<CurrentStrategy>,
    /// Drive periods per control period.
    steps: u32,
    /// The set-points of the last command \[N*m, motor side\].
    tau_motor: [f64; MAX_JOINTS],
    /// The last current reference and voltage of each drive.
    pub(crate) i_ref: [Dq; MAX_JOINTS],
    pub(crate) u: [Dq; MAX_JOINTS],
}

impl DriveLoops {
    /// The loops of `motors` at `rate` \[Hz\], a whole multiple of the
    /// control rate `1 / period`.
    pub(crate) fn new(motors: &[Pmsm], period: f64, rate: f64) -> Result<Self, HardwareError> {
        let ratio = rate * period;
        let steps = ratio.round();
        if !(rate.is_finite()
            && (1.0..=MAX_STEPS).contains(&steps)
            && (ratio - steps).abs() < 1e-6 * steps)
        {
            return Err(HardwareError::InvalidSetting {
                what: "drive current-loop rate [Hz]",
                value: rate,
                reason: "must be a whole multiple (1 to 100) of the control rate 1 / period",
            });
        }
        let mut foc = Vec::with_capacity(motors.len());
        let mut strategy = Vec::with_capacity(motors.len());
        for (j, m) in motors.iter().enumerate() {
            let (f, s) = current_loop(m, j, rate)?;
            foc.push(f);
            strategy.push(s);
        }
        Ok(Self {
            foc,
            strategy,
            steps: steps as u32,
            tau_motor: [0.0; MAX_JOINTS],
            i_ref: [Dq::default(); MAX_JOINTS],
            u: [Dq::default(); MAX_JOINTS],
        })
    }

    /// Drive periods per control period.
    pub(crate) fn steps(&self) -> u32 {
        self.steps
    }

    /// Takes the set-points of a torque command.
    pub(crate) fn set_torque(&mut self, tau_motor: &[f64; MAX_JOINTS]) {
        self.tau_motor = *tau_motor;
    }

    /// Braked: set-points to zero and the integrators reset (a drive's
    /// quick stop).
    pub(crate) fn stop(&mut self) {
        self.tau_motor = [0.0; MAX_JOINTS];
        for f in &mut self.foc {
            f.reset();
        }
    }

    /// One drive period of motor `j` at the true currents `i_dq`, rotor
    /// angle `theta_m` \[rad\] and speed `w_m` \[rad/s\]: the voltage to hold.
    #[inline]
    pub(crate) fn voltage(
        &mut self,
        j: usize,
        motor: &Pmsm,
        i_dq: Dq,
        theta_m: f64,
        w_m: f64,
    ) -> Dq {
        let iref = motor
            .current_reference(self.tau_motor[j], self.strategy[j])
            .map(|r| r.current)
            .unwrap_or_default();
        let out = self.foc[j].step_dq(i_dq, theta_m, w_m, iref);
        self.i_ref[j] = out.current_ref;
        self.u[j] = out.voltage;
        out.voltage
    }
}
