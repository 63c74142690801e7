//! Latency of the motor-side hot paths: `pmsm/rk4_step/A` (one RK4 step of
//! one free-rotor motor), `pmsm/foc_step/A` (one FOC step: Clarke, Park, two
//! PI, decoupling, limits, inverse Park; normal tracking, with
//! `pmsm/foc_step_saturated/A` the same in voltage saturation) and `pmsm/period_six_motors` (one
//! 100 us control period of the arm's six motors, 3 x A and 3 x B: per motor
//! the sensed phase currents and one FOC step, then 4 RK4 substeps of 25 us
//! of all six motors through `step_motors`).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use zfd_pmsm::{
    electrical_angle, inverse_clarke, inverse_park, step_motors, Abc, CurrentController,
    CurrentStrategy, Dq, FocConfig, MotorInput, MotorParams, MotorState, Pmsm, Rk4,
};

/// The arm's six drives: per motor the FOC and the voltage computed in the
/// previous period (applied now: one period of computation delay).
struct Arm {
    motors: [Pmsm; 6],
    foc: [CurrentController; 6],
    state: [MotorState; 6],
    input: [MotorInput; 6],
    i_ref: [Dq; 6],
    load: [f64; 6],
}

impl Arm {
    fn new() -> Self {
        let params = [
            MotorParams::preset_a(),
            MotorParams::preset_a(),
            MotorParams::preset_a().with_rotor_inertia(1.4e-5),
            MotorParams::preset_b(),
            MotorParams::preset_b(),
            MotorParams::preset_b(),
        ];
        let torque = [0.3, -0.2, 0.1, 0.05, -0.04, 0.02];
        let motors = params.map(|p| Pmsm::new(p).unwrap());
        let foc = core::array::from_fn(|k| {
            CurrentController::new(&motors[k], FocConfig::default_for(&params[k]).unwrap()).unwrap()
        });
        let i_ref = core::array::from_fn(|k| {
            motors[k]
                .current_reference(torque[k], CurrentStrategy::Mtpa)
                .unwrap()
                .current
        });
        Self {
            motors,
            foc,
            state: [MotorState::default(); 6],
            input: [MotorInput::default(); 6],
            i_ref,
            // The load balances the requested torque, so the rotors stay
            // near standstill over millions of simulated periods (a held
            // arm) instead of spinning up into voltage saturation.
            load: torque,
        }
    }

    /// One 100 us period: sense, control, then integrate all six motors.
    #[inline]
    fn period(&mut self, rk4: &Rk4, load_scale: f64) {
        let mut next = [Dq::default(); 6];
        for k in 0..6 {
            let x = &self.state[k];
            let th = electrical_angle(self.motors[k].params().pole_pairs, x.theta);
            let i_abc = inverse_clarke(inverse_park(x.current(), th));
            next[k] = self.foc[k].step(i_abc, x.theta, x.w, self.i_ref[k]).voltage;
            self.input[k].load_torque = load_scale * self.load[k];
        }
        step_motors(&self.motors, &mut self.state, &self.input, rk4);
        for k in 0..6 {
            self.input[k].ud = next[k].d;
            self.input[k].uq = next[k].q;
        }
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("pmsm");

    let a = Pmsm::new(MotorParams::preset_a()).unwrap();
    let step = Rk4::new(25e-6, 1).unwrap();
    let u = MotorInput {
        ud: -0.5,
        uq: 3.0,
        load_torque: 0.05,
    };
    let mut x = MotorState {
        id: -0.3,
        iq: 4.0,
        w: 50.0,
        theta: 0.2,
    };
    g.bench_function("rk4_step/A", |b| {
        b.iter(|| {
            a.step(black_box(&mut x), black_box(&u), &step);
            x.iq
        })
    });

    // FOC in normal tracking: 64 sensed samples (angle, phase currents)
    // whose dq current is within 0.1 A of the reference, cycled through;
    // prepared outside the timed closure.
    let pa = MotorParams::preset_a();
    let mut foc = CurrentController::new(&a, FocConfig::default_for(&pa).unwrap()).unwrap();
    let i_ref = Dq::new(-0.7, 8.9);
    let samples: Vec<(f64, Abc)> = (0..64)
        .map(|k| {
            let theta_m = 0.37 * k as f64;
            let err = 0.1 * (k as f64 * 0.9).sin();
            let i = Dq::new(i_ref.d + err, i_ref.q - err);
            let th = electrical_angle(pa.pole_pairs, theta_m);
            (theta_m, inverse_clarke(inverse_park(i, th)))
        })
        .collect();
    let mut k = 0usize;
    g.bench_function("foc_step/A", |b| {
        b.iter(|| {
            let (theta_m, i_abc) = samples[k & 63];
            k += 1;
            let out = foc.step(
                black_box(i_abc),
                black_box(theta_m),
                black_box(50.0),
                black_box(i_ref),
            );
            out.voltage.q
        })
    });
    // The same in voltage saturation (low bus, high speed): the limiter
    // branches and square roots are taken.
    let mut foc_sat = CurrentController::new(&a, FocConfig::default_for(&pa).unwrap()).unwrap();
    foc_sat.set_dc_bus_voltage(12.0).unwrap();
    g.bench_function("foc_step_saturated/A", |b| {
        b.iter(|| {
            let (theta_m, i_abc) = samples[k & 63];
            k += 1;
            let out = foc_sat.step(
                black_box(i_abc),
                black_box(theta_m),
                black_box(400.0),
                black_box(i_ref),
            );
            out.voltage.q
        })
    });

    let period = Rk4::new(1e-4, 4).unwrap();
    let mut arm = Arm::new();
    g.bench_function("period_six_motors", |b| {
        b.iter(|| {
            arm.period(&period, black_box(1.0));
            arm.state[0].iq
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
