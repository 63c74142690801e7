//! One full control tick of the 10 kHz loop (estimation + compensator + six
//! FOC + coupled RK4 plant step with PMSM currents), without and with MCAP
//! logging of every channel at every tick: `loop/tick/paper-arm`,
//! `loop/tick_logging/paper-arm`. An iteration is one tick: each sample
//! runs a simulation of exactly that many ticks of drag-j2 (setup, a few
//! microseconds, is included but spread over thousands of ticks).
//!
//! With logging (every channel at every tick: `/joint_states`, zfd's four
//! channels and `/tf`, protobuf, lz4), the span runs from `McapLogger::create`
//! to the end of `finish`: the logger's writer thread works beside the
//! loop's, so on a 2-core machine the figure is the slower of the two
//! threads when the cores are free.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use zfd::{
    run, LogOptions, McapLogger, RunInfo, ScenarioKind, SimConfig, TickRecord, TickSink, WhenFull,
};

struct Sink(McapLogger);

impl TickSink for Sink {
    fn tick(&mut self, rec: &TickRecord) -> Result<(), zfd::SinkError> {
        Ok(self.0.log(rec)?)
    }
}

fn config(ticks: u64) -> SimConfig {
    let mut cfg = SimConfig::new(ScenarioKind::DragJ2);
    cfg.duration = ticks.max(1) as f64 / cfg.rate_hz;
    cfg
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("loop");
    g.sample_size(20);
    g.bench_function("tick/paper-arm", |b| {
        b.iter_custom(|iters| {
            let cfg = config(iters);
            let t0 = Instant::now();
            std::hint::black_box(run(&cfg, None, None).unwrap().summary.ticks);
            t0.elapsed()
        })
    });
    let dir = std::env::temp_dir().join(format!("zfd-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    g.bench_function("tick_logging/paper-arm", |b| {
        b.iter_custom(|iters| {
            let cfg = config(iters);
            let path = dir.join("tick.mcap");
            let info = RunInfo {
                scenario: "drag-j2".into(),
                mode: "full".into(),
                seed: 0,
                duration_s: cfg.duration,
                options_json: "{}".into(),
            };
            let mut total = Duration::ZERO;
            let t0 = Instant::now();
            // waiting for room rather than dropping: the figure is the
            // sustained rate with every tick written, the writer included
            let every_tick = LogOptions {
                diag_decimate: 1,
                tf_decimate: 1,
                when_full: WhenFull::Wait,
                ..LogOptions::default()
            };
            let logger = McapLogger::create(&path, &cfg.robot, &info, every_tick).unwrap();
            let mut sink = Sink(logger);
            std::hint::black_box(run(&cfg, Some(&mut sink), None).unwrap().summary.ticks);
            sink.0.finish(None).unwrap();
            total += t0.elapsed();
            total
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
