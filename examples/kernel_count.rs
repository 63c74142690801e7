//! Calls one kernel many times, for instruction counting under callgrind
//! (`valgrind --tool=callgrind target/release/examples/kernel_count rnea 10000`),
//! or, with `min` as the third argument, prints the fastest of 2000 batches
//! in ns per call (a load-tolerant figure for a busy machine; the criterion
//! benches in benches/ are the reference).
//!
//! ```text
//! kernel_count [KERNEL] [N] [min]
//!   KERNEL  rnea (default) | mass | gravity | fd | fd-armature | fd-cholesky
//!           | coriolis | comp
//!   N       calls per batch (default 10000)
//!   min     time 2000 batches and print the fastest, in ns per call
//! ```
//!
//! Every run ends with a checksum line (the sum of one output of every call:
//! it keeps the calls from being optimised away, and its value means nothing).
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;
use zfd_core::*;

const KERNELS: [&str; 8] = [
    "rnea",
    "mass",
    "gravity",
    "fd",
    "fd-armature",
    "fd-cholesky",
    "coriolis",
    "comp",
];

/// What a kernel computes, for the printed label.
fn describe(which: &str) -> &'static str {
    match which {
        "rnea" => "inverse dynamics tau(q, qd, qdd) by RNEA",
        "mass" => "mass matrix H(q) by CRBA",
        "gravity" => "gravity torque G(q)",
        "fd" => "forward dynamics qdd = H^-1 (tau - C qd - G)",
        "fd-armature" => {
            "forward dynamics with the rotor inertia on H's diagonal, the plant's call"
        }
        "fd-cholesky" => {
            "forward dynamics from the public pieces: mass matrix, nonlinear effects, nalgebra's fixed-size Cholesky"
        }
        "coriolis" => "Coriolis matrix C(q, qd), Christoffel form",
        _ => "full-mode compensator, motor-side command",
    }
}

fn main() -> ExitCode {
    let a: Vec<String> = std::env::args().collect();
    let usage =
        "usage: kernel_count [rnea|mass|gravity|fd|fd-armature|fd-cholesky|coriolis|comp] [N] [min]";
    let which = a.get(1).map(String::as_str).unwrap_or("rnea");
    if !KERNELS.contains(&which) {
        eprintln!(
            "kernel_count: error: unknown kernel {which:?} (one of: {}); {usage}",
            KERNELS.join(", ")
        );
        return ExitCode::from(2);
    }
    let n: usize = match a.get(2).map(|s| s.parse::<usize>()) {
        None => 10000,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!(
                "kernel_count: error: N must be a positive whole number, not {:?}; {usage}",
                a[2]
            );
            return ExitCode::from(2);
        }
    };
    let timed = match a.get(3).map(String::as_str) {
        None => false,
        Some("min") => true,
        Some(other) => {
            eprintln!("kernel_count: error: unknown third argument {other:?}; {usage}");
            return ExitCode::from(2);
        }
    };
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
            // what forward_dynamics would be without zfd's LDLT: the same
            // H and C qd + G, then nalgebra's Cholesky on a fixed 6 x 6
            "fd-cholesky" => {
                let h = nalgebra::Matrix6::from_column_slice(
                    mass_matrix(&robot, &mut ws, black_box(&q))
                        .unwrap()
                        .as_slice(),
                );
                let nle = nalgebra::Vector6::from_column_slice(
                    nonlinear_effects(&robot, &mut ws, black_box(&q), black_box(&qd))
                        .unwrap()
                        .as_slice(),
                );
                let tau = nalgebra::Vector6::from_column_slice(black_box(&qd));
                h.cholesky().unwrap().solve(&(tau - nle))[0]
            }
            "coriolis" => {
                coriolis_matrix(&robot, &mut ws, black_box(&q), black_box(&qd)).unwrap()[(0, 0)]
            }
            _ => {
                comp.compute(black_box(&q), black_box(&qd), black_box(&qd))
                    .unwrap()
                    .tau_motor[0]
            }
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
        println!(
            "{which}: {}, paper arm: {:.1} ns per call (the fastest of 2000 batches of {n} calls)",
            describe(which),
            best * 1e9
        );
    } else {
        for _ in 0..n {
            acc += kernel();
        }
        println!("{which}: {}, paper arm: {n} calls", describe(which));
    }
    println!("checksum {acc} (keeps the calls from being optimised away; no meaning)");
    ExitCode::SUCCESS
}
