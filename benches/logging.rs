//! Cost of MCAP logging per control tick.
//!
//! * `log/record_all_channels/paper-arm`: one [`McapLogger::log`] call with
//!   every channel at every tick, lz4 chunks (six protobuf messages: five
//!   per-tick ones and `/tf` with FK of the true `q`), for the paper arm.
//!   The records cycle through 10 000 pre-made ticks of a sinusoidal motion
//!   (so lz4 sees realistic, varying numbers), their tick and time
//!   incrementing. The file goes to a temp dir; every 100 000 ticks it is
//!   finished (untimed) and removed, to bound disk use.
//! * `log/record_all_channels_uncompressed/paper-arm`: the same without
//!   compression (the encoding and FK alone).
//! * `log/record_default/paper-arm`: the default rates (joint states every
//!   tick, zfd's channels every 10th, `/tf` every 100th).
//!
//! [`McapLogger::log`] only queues the record for the logger's writer
//! thread, so the timed span runs from [`McapLogger::create`] to the end of
//! [`McapLogger::finish`] (every queued tick formatted, compressed and
//! written): the figure is the logger's throughput, not the cost of the
//! queueing alone. Samples are large (10 per run, thousands of ticks each),
//! so that a file's creation and closing weigh little.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use zfd::{LogCompression, LogOptions, McapLogger, RunInfo, TickRecord, WhenFull};
use zfd_core::Robot;

const RING: usize = 10_000;
const BATCH: u64 = 100_000;

fn records(robot: &Robot) -> Vec<TickRecord> {
    let n = robot.dof();
    (0..RING)
        .map(|k| {
            let t = k as f64 * 1e-4;
            let mut r = TickRecord {
                tick: k as u64,
                t,
                n,
                ..Default::default()
            };
            for j in 0..n {
                let w = 2.0 * std::f64::consts::PI * (0.5 + 0.3 * j as f64);
                let s = (w * t + 0.7 * j as f64).sin();
                let c = (w * t + 0.7 * j as f64).cos();
                r.q[j] = 0.5 * s;
                r.qd[j] = 0.5 * w * c;
                r.q_est[j] = r.q[j] + 1e-6 * (k as f64).sin();
                r.qd_est[j] = r.qd[j] * (1.0 + 1e-3 * c);
                r.qdd_est[j] = -0.5 * w * w * s;
                r.tau_operator[j] = 2.0 * c + 0.1 * j as f64;
                r.tau_joint[j] = 15.0 * s + 0.3 * c;
                r.tau_motor_cmd[j] = r.tau_joint[j] / 101.0;
                r.terms.gravity[j] = 20.0 * r.q[j].cos();
                r.terms.coulomb[j] = 1.2 * c.signum() * (1.0 - (-c.abs() * 50.0).exp());
                r.terms.viscous[j] = 0.3 * r.qd[j];
                r.terms.inertial[j] = 0.05 * r.qdd_est[j];
                r.terms.coriolis[j] = 0.01 * r.qd[j] * r.qd[(j + 1) % n];
                r.terms.rotor[j] = 1e-4 * r.qdd_est[j];
                r.i_d[j] = 1e-3 * (37.0 * t).sin();
                r.i_q[j] = 0.8 * r.tau_motor_cmd[j] + 1e-3 * c;
                r.i_d_ref[j] = 0.0;
                r.i_q_ref[j] = 0.8 * r.tau_motor_cmd[j];
                r.u_d[j] = -0.2 * r.qd[j];
                r.u_q[j] = 3.0 * r.qd[j] + 0.5 * r.i_q[j];
            }
            r.force_operator = [0.0; 3];
            r
        })
        .collect()
}

fn bench_log(c: &mut BenchmarkGroup<'_, WallTime>, name: &str, robot: &Robot, opts: LogOptions) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("bench-logging");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{}.mcap", name.replace('/', "_")));
    let info = RunInfo {
        scenario: "bench".into(),
        ..Default::default()
    };
    let mut ring = records(robot);
    let mut tick = 0u64;
    c.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                let batch = (iters - done).min(BATCH);
                let start = Instant::now();
                let mut log = McapLogger::create(&path, robot, &info, opts).unwrap();
                for _ in 0..batch {
                    let r = &mut ring[(tick % RING as u64) as usize];
                    r.tick = tick;
                    r.t = tick as f64 * 1e-4;
                    log.log(black_box(r)).unwrap();
                    tick += 1;
                }
                log.finish(None).unwrap();
                total += start.elapsed();
                done += batch;
            }
            let _ = std::fs::remove_file(&path);
            total
        })
    });
}

fn logging(c: &mut Criterion) {
    let robot = Robot::paper_arm();
    let mut g = c.benchmark_group("log");
    g.sample_size(10);
    let c = &mut g;
    // every tick written (waiting for room): the logger's throughput
    let all = LogOptions {
        diag_decimate: 1,
        tf_decimate: 1,
        when_full: WhenFull::Wait,
        ..Default::default()
    };
    bench_log(c, "record_all_channels/paper-arm", &robot, all);
    bench_log(
        c,
        "record_all_channels_uncompressed/paper-arm",
        &robot,
        LogOptions {
            compression: LogCompression::None,
            ..all
        },
    );
    let default = LogOptions {
        when_full: WhenFull::Wait,
        ..Default::default()
    };
    bench_log(c, "record_default/paper-arm", &robot, default);
    g.finish();
}

criterion_group!(benches, logging);
criterion_main!(benches);
