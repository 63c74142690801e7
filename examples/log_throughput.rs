//! Logs synthetic ticks of the paper arm through [`McapLogger`], for
//! profiling the logger's threads (`perf record`, `valgrind --tool=callgrind
//! --separate-threads=yes`):
//!
//! ```text
//! cargo build --release --example log_throughput
//! target/release/examples/log_throughput [TICKS] [DECIMATE] [plain]
//! ```
//!
//! Prints the wall time per tick from `create` to the end of `finish`, and
//! the file size per logged tick.
use std::time::Instant;

use zfd::{LogOptions, McapLogger, RunInfo, TickRecord};
use zfd_core::Robot;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let ticks: u64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let decimate: u32 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let compression = a.get(3).map(String::as_str) != Some("plain");
    let robot = Robot::paper_arm();
    let n = robot.dof();
    let path = std::env::temp_dir().join(format!("log_throughput-{}.mcap", std::process::id()));
    let opts = LogOptions {
        decimate,
        compression,
    };
    let info = RunInfo {
        scenario: "log_throughput".into(),
        ..Default::default()
    };
    let t0 = Instant::now();
    let mut log = McapLogger::create(&path, &robot, &info, opts).expect("create");
    let mut r = TickRecord {
        n,
        ..Default::default()
    };
    for k in 0..ticks {
        // the motion of benches/logging.rs
        let t = k as f64 * 1e-4;
        r.tick = k;
        r.t = t;
        for j in 0..n {
            let w = 2.0 * std::f64::consts::PI * (0.5 + 0.3 * j as f64);
            let (s, c) = (w * t + 0.7 * j as f64).sin_cos();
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
            r.i_q_ref[j] = 0.8 * r.tau_motor_cmd[j];
            r.u_d[j] = -0.2 * r.qd[j];
            r.u_q[j] = 3.0 * r.qd[j] + 0.5 * r.i_q[j];
        }
        log.log(&r).expect("log");
    }
    let stats = log.finish(None).expect("finish");
    let wall = t0.elapsed().as_secs_f64();
    println!(
        "{ticks} ticks, decimate {decimate}, compression {compression}: {:.2} us/tick, {:.0} B/logged tick",
        wall * 1e6 / ticks as f64,
        stats.bytes as f64 / stats.ticks_logged.max(1) as f64
    );
    let _ = std::fs::remove_file(&path);
}
