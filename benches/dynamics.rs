//! Latency of the rigid-body algorithms and the compensator, one state per
//! call, for the paper arm and the UR5: `dynamics/<algorithm>/<robot>`.

mod common;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use zfd_core::{
    coriolis_matrix, forward_dynamics, gravity_torque, mass_matrix, rnea, Compensator, Mode,
    Workspace,
};

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("dynamics");
    for (name, robot) in common::robots() {
        let n = robot.dof();
        let mut rng = common::Lcg::new(7);
        let q = rng.vec(n, -3.0, 3.0);
        let qd = rng.vec(n, -2.0, 2.0);
        let qdd = rng.vec(n, -2.0, 2.0);
        let tau = rng.vec(n, -10.0, 10.0);
        let mut ws = Workspace::new(&robot);
        g.bench_function(format!("rnea/{name}"), |b| {
            b.iter(|| {
                rnea(
                    &robot,
                    &mut ws,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qdd),
                )
                .unwrap()[0]
            })
        });
        g.bench_function(format!("mass_matrix/{name}"), |b| {
            b.iter(|| mass_matrix(&robot, &mut ws, black_box(&q)).unwrap()[(0, 0)])
        });
        g.bench_function(format!("forward_dynamics/{name}"), |b| {
            b.iter(|| {
                forward_dynamics(
                    &robot,
                    &mut ws,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&tau),
                )
                .unwrap()[0]
            })
        });
        g.bench_function(format!("gravity/{name}"), |b| {
            b.iter(|| gravity_torque(&robot, &mut ws, black_box(&q)).unwrap()[0])
        });
        g.bench_function(format!("coriolis_matrix/{name}"), |b| {
            b.iter(|| {
                coriolis_matrix(&robot, &mut ws, black_box(&q), black_box(&qd)).unwrap()[(0, 0)]
            })
        });
        let mut comp = Compensator::new(&robot, Mode::Full);
        g.bench_function(format!("compensator_full/{name}"), |b| {
            b.iter(|| {
                comp.compute(black_box(&q), black_box(&qd), black_box(&qdd))
                    .unwrap()
                    .tau_motor[0]
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
