//! Latency of the closed-form 3-joint model (eq (4)) against the general
//! RNEA on the same reduced model (paper arm, joints 4-6 locked at zero).
//!
//! * `dynamics/closed_form3/paper-arm`: `tau` of the closed form, one state;
//! * `dynamics/closed_form3_hcfg/paper-arm`: `H, C, F, G` together;
//! * `dynamics/rnea_reduced3/paper-arm`: `rnea` of the reduced robot, same state.
//!
//! Run: `cargo bench --bench closed_form -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use zfd_core::{rnea, ClosedForm3, Robot, Workspace};

fn bench(c: &mut Criterion) {
    let robot = Robot::paper_arm();
    let cf = ClosedForm3::new(&robot, &[0.0; 3], None).expect("paper arm is an MDH model");
    let reduced = cf.reduced_robot().clone();
    let mut ws = Workspace::new(&reduced);
    let q = [0.3, -0.7, 1.1];
    let qd = [0.4, -0.2, 0.9];
    let qdd = [1.5, 0.3, -2.0];

    let mut g = c.benchmark_group("dynamics");
    g.bench_function("closed_form3/paper-arm", |b| {
        b.iter(|| cf.tau(black_box(&q), black_box(&qd), black_box(&qdd)))
    });
    g.bench_function("closed_form3_hcfg/paper-arm", |b| {
        b.iter(|| cf.hcfg(black_box(&q)))
    });
    g.bench_function("rnea_reduced3/paper-arm", |b| {
        b.iter(|| {
            let tau = rnea(
                &reduced,
                &mut ws,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
            )
            .expect("valid state");
            black_box(tau[0] + tau[1] + tau[2])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
