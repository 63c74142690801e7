//! Calls one closed-form kernel many times, for instruction counting under
//! callgrind:
//! `valgrind --tool=callgrind target/release/examples/closed_form_count tau 100000`
//! (kernels: `tau`, `hcfg`, `generic-tau`, `generic-hcfg`, `rnea3`; `tau-dep`: each
//! call's angles depend on the previous result, for latency rather than throughput).
use std::hint::black_box;
use zfd_core::{rnea, ClosedForm3, Eq4, MdhExtras, MdhJoint, Robot, Workspace};

fn generic() -> Robot {
    let j = |name: &str, alpha: f64, a: f64, d: f64| MdhJoint {
        name: name.into(),
        alpha,
        a,
        d,
        theta_offset: 0.1,
        joint_type: None,
    };
    let arm = Robot::paper_arm();
    let links = arm.body_inertials();
    Robot::from_mdh(
        "generic",
        &[
            j("j1", 0.3, 0.05, 0.2),
            j("j2", -1.1, 0.12, -0.07),
            j("j3", 0.7, 0.31, 0.09),
        ],
        &links[..3],
        [1.3, -2.2, -9.4],
        MdhExtras::default(),
    )
    .expect("valid generic arm")
}

/// The kernels behind a call boundary, so that their code can be read with
/// `objdump -d` (symbols `closed_form_count::tau_once`, `hcfg_once`).
#[inline(never)]
fn tau_once(cf: &ClosedForm3, q: &[f64; 3], qd: &[f64; 3], qdd: &[f64; 3]) -> [f64; 3] {
    cf.tau(q, qd, qdd).into()
}

#[inline(never)]
fn hcfg_once(cf: &ClosedForm3, q: &[f64; 3]) -> Eq4 {
    cf.hcfg(q)
}

const BATCH: usize = 2_000;

/// Minimum time per call of `f` \[ns\] over batches of `BATCH` calls, `n` calls in all.
fn min_time<T>(n: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..n.div_ceil(BATCH) {
        let t0 = std::time::Instant::now();
        for _ in 0..BATCH {
            black_box(f());
        }
        best = best.min(t0.elapsed().as_secs_f64() / BATCH as f64);
    }
    best * 1e9
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let which = a.get(1).map(String::as_str).unwrap_or("tau");
    let n: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let robot = if which.starts_with("generic") {
        generic()
    } else {
        Robot::paper_arm()
    };
    let locked = vec![0.0; robot.dof() - 3];
    let cf = ClosedForm3::new(&robot, &locked, None).expect("MDH model");
    let reduced = cf.reduced_robot().clone();
    let mut ws = Workspace::new(&reduced);
    // the benches' state, or `CF_Q=q1,q2,q3`
    let q: [f64; 3] = std::env::var("CF_Q")
        .ok()
        .map(|v| {
            let x: Vec<f64> = v
                .split(',')
                .map(|s| s.parse().expect("CF_Q: 3 numbers"))
                .collect();
            [x[0], x[1], x[2]]
        })
        .unwrap_or([0.3, -0.7, 1.1]);
    let qd = [0.4, -0.2, 0.9];
    let qdd = [1.5, 0.3, -2.0];
    if let Some(kernel) = which.strip_prefix("min-") {
        // minimum over batches: robust to other processes on a shared machine
        let ns = match kernel {
            "tau" => min_time(n, || {
                tau_once(&cf, black_box(&q), black_box(&qd), black_box(&qdd))
            }),
            "hcfg" => min_time(n, || hcfg_once(&cf, black_box(&q))),
            // inlined into the loop, as in the criterion benches
            "tau-inline" => min_time(n, || cf.tau(black_box(&q), black_box(&qd), black_box(&qdd))),
            "hcfg-inline" => min_time(n, || cf.hcfg(black_box(&q))),
            _ => panic!("unknown kernel {kernel}"),
        };
        println!("{kernel}: {ns:.2} ns per call (minimum over batches of {BATCH})");
        return;
    }
    let mut acc = 0.0;
    let mut qq = q;
    let which = match which {
        "tau" | "generic-tau" => 0,
        "tau-dep" => 3,
        "hcfg" | "generic-hcfg" => 1,
        "rnea3" => 2,
        _ => panic!("unknown kernel {which}"),
    };
    for _ in 0..n {
        acc += match which {
            0 => black_box(tau_once(
                &cf,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
            ))[0],
            1 => {
                let e = black_box(hcfg_once(&cf, black_box(&q)));
                e.h[(0, 0)] + e.c[(0, 1)] + e.f[(1, 2)] + e.g[1]
            }
            2 => {
                let t = rnea(
                    &reduced,
                    &mut ws,
                    black_box(&q),
                    black_box(&qd),
                    black_box(&qdd),
                )
                .expect("valid state");
                t[0] + t[1] + t[2]
            }
            3 => {
                // each call's angles depend on the previous result: latency, not throughput
                let t = tau_once(&cf, black_box(&qq), black_box(&qd), black_box(&qdd));
                qq[1] = q[1] + t[0] * 1e-300;
                qq[2] = q[2] + t[1] * 1e-300;
                t[0]
            }
            _ => unreachable!(),
        };
    }
    println!("{acc}");
}
