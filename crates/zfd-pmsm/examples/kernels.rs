//! Calls one hot-path kernel N times, for instruction counting with
//! `valgrind --tool=callgrind` and a rough timing:
//! `kernels rk4|foc|foc_sat|period [N]`. The inputs and the timed work
//! mirror `benches/pmsm.rs`. Prints to stderr the fastest time per call over
//! chunks of 10 000 calls (the least disturbed by other processes; criterion
//! is the reference).

use std::hint::black_box;
use std::time::Instant;

use zfd_pmsm::{
    electrical_angle, inverse_clarke, inverse_park, step_motors, Abc, CurrentController,
    CurrentStrategy, Dq, FocConfig, MotorInput, MotorParams, MotorState, Pmsm, Rk4,
};

const CHUNK: usize = 10_000;

/// `n` calls of `f` in chunks; returns the fastest chunk's time per call, ns.
fn timed(n: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut best = f64::INFINITY;
    let mut done = 0;
    while done < n {
        let m = CHUNK.min(n - done);
        let t = Instant::now();
        f(m);
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / m as f64);
        done += m;
    }
    best
}

/// Criterion's `Bencher::iter` loop: `n` calls of `routine`, each result
/// through `black_box`. Monomorphised per closure and kept out of line like
/// criterion's, so that the timed code is compiled as in `benches/pmsm.rs`
/// (and is easy to find in a disassembly).
#[inline(never)]
fn iter<O>(n: usize, mut routine: impl FnMut() -> O) {
    for _ in 0..n {
        black_box(routine());
    }
}

/// The arm of `pmsm/period_six_motors`.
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

fn main() {
    let mut args = std::env::args().skip(1);
    let which = args.next().unwrap_or_else(|| "rk4".into());
    let n: usize = args.next().map_or(1_000_000, |s| s.parse().unwrap());
    let pa = MotorParams::preset_a();
    let a = Pmsm::new(pa).unwrap();
    let ns = match which.as_str() {
        "rk4" => {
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
            timed(n, |m| {
                iter(m, || {
                    a.step(black_box(&mut x), black_box(&u), &step);
                    x.iq
                })
            })
        }
        "foc" | "foc_sat" => {
            let mut foc = CurrentController::new(&a, FocConfig::default_for(&pa).unwrap()).unwrap();
            let w = if which == "foc" {
                50.0
            } else {
                foc.set_dc_bus_voltage(12.0).unwrap();
                400.0
            };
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
            timed(n, |m| {
                iter(m, || {
                    let (theta_m, i_abc) = samples[k & 63];
                    k += 1;
                    let out = foc.step(
                        black_box(i_abc),
                        black_box(theta_m),
                        black_box(w),
                        black_box(i_ref),
                    );
                    out.voltage.q
                })
            })
        }
        "period" => {
            let rk4 = Rk4::new(1e-4, 4).unwrap();
            let mut arm = Arm::new();
            timed(n, |m| {
                iter(m, || {
                    arm.period(&rk4, black_box(1.0));
                    arm.state[0].iq
                })
            })
        }
        other => panic!("unknown kernel {other}"),
    };
    eprintln!("{which}: {ns:.2} ns/call (fastest chunk)");
}
