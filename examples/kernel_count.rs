//! Calls one kernel many times, for instruction counting under callgrind
//! (`valgrind --tool=callgrind target/release/examples/kernel_count rnea 10000`).
use std::hint::black_box;
use zfd_core::*;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let which = a.get(1).map(String::as_str).unwrap_or("rnea");
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(10000);
    let robot = Robot::paper_arm();
    let mut ws = Workspace::new(&robot);
    let q = [0.3, -0.5, 0.9, 1.2, -0.7, 0.4];
    let qd = [0.5, -0.2, 0.3, -0.9, 1.1, 0.6];
    let mut comp = Compensator::new(&robot, Mode::Full);
    let mut acc = 0.0;
    for _ in 0..n {
        acc += match which {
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
            "fd" => forward_dynamics(
                &robot,
                &mut ws,
                black_box(&q),
                black_box(&qd),
                black_box(&qd),
            )
            .unwrap()[0],
            "coriolis" => {
                coriolis_matrix(&robot, &mut ws, black_box(&q), black_box(&qd)).unwrap()[(0, 0)]
            }
            "comp" => {
                comp.compute(black_box(&q), black_box(&qd), black_box(&qd))
                    .unwrap()
                    .tau_motor[0]
            }
            _ => panic!("unknown kernel"),
        };
    }
    println!("{acc}");
}
