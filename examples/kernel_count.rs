//! Calls one kernel many times, for instruction counting under callgrind
//! (`valgrind --tool=callgrind target/release/examples/kernel_count rnea 10000`),
//! or, with `min` as the third argument, prints the fastest of 2000 batches
//! in ns per call (a load-tolerant figure for a busy machine; the criterion
//! benches in benches/ are the reference).
use std::hint::black_box;
use std::time::Instant;
use zfd_core::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let which = a.get(1).map(String::as_str).unwrap_or("rnea");
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(10000);
    let timed = a.get(3).map(String::as_str) == Some("min");
    let robot = Robot::paper_arm();
    let mut ws = Workspace::new(&robot);
    // the state of benches/dynamics.rs is random; this one is fixed
    let q = [0.3, -0.5, 0.9, 1.2, -0.7, 0.4];
    let qd = [0.5, -0.2, 0.3, -0.9, 1.1, 0.6];
    let mut comp = Compensator::new(&robot, Mode::Full);
    let mut kernel = || -> f64 {
        match which {
            "rnea" => rnea(
                &robot,
                &mut ws,
                black_box(&q),
                black_box(&qd),
                black_box(&qd),
            )
            .unwrap()[0],
            "mass" => mass_matrix(&robot, &mut ws, black_box(&q)).unwrap()[(0, 0)],
            "gravity" => gravity_torque(&robot, &mut ws, black_box(&q)).unwrap()[0],
            // fd-armature: the plant's call (src/hardware.rs), rotor inertia
            // on H's diagonal
            "fd" | "fd-armature" => {
                let fd = if which == "fd" {
                    forward_dynamics
                } else {
                    forward_dynamics_armature
                };
                fd(
                    &robot,
                    &mut ws,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qd),
                )
                .unwrap()[0]
            }
            "coriolis" => {
                coriolis_matrix(&robot, &mut ws, black_box(&q), black_box(&qd)).unwrap()[(0, 0)]
            }
            "comp" => {
                comp.compute(black_box(&q), black_box(&qd), black_box(&qd))
                    .unwrap()
                    .tau_motor[0]
            }
            _ => panic!("unknown kernel"),
        }
    };
    let mut acc = 0.0;
    if timed {
        let mut best = f64::INFINITY;
        for _ in 0..2000 {
            let t = Instant::now();
            for _ in 0..n {
                acc += kernel();
            }
            best = best.min(t.elapsed().as_secs_f64() / n as f64);
        }
        println!("{which}: {:.1} ns/call (fastest batch of {n})", best * 1e9);
    } else {
        for _ in 0..n {
            acc += kernel();
        }
    }
    println!("{acc}");
}
