//! Latency of the motor-side hot paths: `pmsm/rk4_step/A` (one RK4 step of
//! one free-rotor motor), `pmsm/foc_step/A` (one FOC step: Clarke, Park, two
//! PI, decoupling, limits, inverse Park; normal tracking, with
//! `pmsm/foc_step_saturated/A` the same in voltage saturation) and `pmsm/period_six_motors` (one
//! 100 us control period of the arm's six motors, 3 x A and 3 x B: per motor
//! the sensed phase currents, one FOC step and 4 RK4 substeps of 25 us).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use zfd_pmsm::{
    electrical_angle, inverse_clarke, inverse_park, Abc, CurrentController, CurrentStrategy, Dq,
    FocConfig, MotorInput, MotorParams, MotorState, Pmsm, Rk4,
};

struct Drive {
    motor: Pmsm,
    foc: CurrentController,
    state: MotorState,
    pending: Dq,
    i_ref: Dq,
}

impl Drive {
    fn new(p: MotorParams, torque: f64) -> Self {
        let motor = Pmsm::new(p).unwrap();
        let foc = CurrentController::new(&motor, FocConfig::default_for(&p).unwrap()).unwrap();
        let i_ref = motor
            .current_reference(torque, CurrentStrategy::Mtpa)
            .unwrap()
            .current;
        Self {
            motor,
            foc,
            state: MotorState::default(),
            pending: Dq::default(),
            i_ref,
        }
    }

    #[inline]
    fn period(&mut self, rk4: &Rk4, load: f64) {
        let x = &self.state;
        let th = electrical_angle(self.motor.params().pole_pairs, x.theta);
        let i_abc = inverse_clarke(inverse_park(x.current(), th));
        let out = self.foc.step(i_abc, x.theta, x.w, self.i_ref);
        let u = MotorInput::new(self.pending, load);
        self.motor.step(&mut self.state, &u, rk4);
        self.pending = out.voltage;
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
    let mut drives = [
        Drive::new(MotorParams::preset_a(), 0.3),
        Drive::new(MotorParams::preset_a(), -0.2),
        Drive::new(MotorParams::preset_a().with_rotor_inertia(1.4e-5), 0.1),
        Drive::new(MotorParams::preset_b(), 0.05),
        Drive::new(MotorParams::preset_b(), -0.04),
        Drive::new(MotorParams::preset_b(), 0.02),
    ];
    g.bench_function("period_six_motors", |b| {
        b.iter(|| {
            for d in drives.iter_mut() {
                d.period(&period, black_box(0.01));
            }
            drives[0].state.iq
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
