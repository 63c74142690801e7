//! Start-up compensation against wrong models, counted: on the paper arm,
//! the Panda and the UR10, full mode, seeds 0 and 1, `hold`, `drag-release`
//! and `drag-j2` with the model's masses scaled by 0.9, 0.95, 1.05, 1.1 and
//! 1.2 and with the true friction at 0.85 and 0.7 of the model's (42 runs
//! per arm). Per arm: how many runs **slid** (nothing stopped them, the
//! goal was missed and the free joints moved, or the arm drifted after
//! release, more than 0.01 rad), how many were caught **late** (a safety
//! reaction stopped them after more than 0.05 rad), each such run (scenario, factor, seed: excursion in rad), and
//! the start-up effort cut on drag-j2 with the right model (the worse seed)
//! (docs/scenarios.md, "What it costs, and why it is opt-in").
//!
//! ```text
//! cargo run --release --example startup_safety -- [on|off|no-probe]
//! ```
//!
//! `on` is `--startup-comp` (the default here), `off` without it,
//! `no-probe` with the dither at its level at once (`probe_time` 0).

use zfd::{run, ScenarioKind, SimConfig, StartupConfig};
use zfd_core::Mode;

mod common;
use common::robot;

/// A wrong model: masses scaled, or (below 0.9) the true friction.
#[derive(Clone, Copy)]
enum Wrong {
    Mass(f64),
    Friction(f64),
}

fn main() {
    let variant = std::env::args().nth(1).unwrap_or_else(|| "on".into());
    let startup = match variant.as_str() {
        "off" => StartupConfig::off(),
        "no-probe" => StartupConfig {
            probe_time: 0.0,
            ..StartupConfig::on()
        },
        _ => StartupConfig::on(),
    };
    let wrongs = [
        Wrong::Mass(0.9),
        Wrong::Mass(0.95),
        Wrong::Mass(1.05),
        Wrong::Mass(1.1),
        Wrong::Mass(1.2),
        Wrong::Friction(0.85),
        Wrong::Friction(0.7),
    ];
    let scenarios = [
        ScenarioKind::Hold,
        ScenarioKind::DragRelease,
        ScenarioKind::DragJ2,
    ];
    for arm in ["paper arm", "Panda", "UR10"] {
        let r = robot(arm);
        let (mut slid, mut late, mut cut, mut cases) = (0, 0, f64::INFINITY, vec![]);
        for seed in 0..2u64 {
            for wrong in wrongs {
                for sc in scenarios {
                    let mut cfg = SimConfig::new(sc).with_mode(Mode::Full);
                    cfg.robot = r.clone();
                    cfg.seed = seed;
                    cfg.startup = startup;
                    let tag = match wrong {
                        Wrong::Mass(m) => {
                            cfg.mismatch.mass_scale = m;
                            format!("mass x{m}")
                        }
                        Wrong::Friction(f) => {
                            cfg.mismatch.friction_scale = f;
                            format!("friction x{f}")
                        }
                    };
                    let s = run(&cfg, None, None).unwrap().summary;
                    // the free joints' excursion, or the drift after release
                    let e = s
                        .max_hold_error
                        .unwrap_or(0.0)
                        .max(s.drift_displacement.unwrap_or(0.0));
                    let case = format!("{} {tag} seed {seed}: {e:.2}", sc.name());
                    if !s.reached_target && s.stopped_by.is_none() && e > 0.01 {
                        slid += 1;
                        cases.push(format!("slid {case}"));
                    } else if s.stopped_by.is_some() && e > 0.05 {
                        late += 1;
                        cases.push(format!("late {case}"));
                    }
                }
            }
            let mut cfg = SimConfig::new(ScenarioKind::DragJ2).with_mode(Mode::Full);
            cfg.robot = r.clone();
            cfg.seed = seed;
            cfg.startup = startup;
            let on = run(&cfg, None, None)
                .unwrap()
                .summary
                .startup_effort
                .unwrap();
            cfg.startup = StartupConfig::off();
            let off = run(&cfg, None, None)
                .unwrap()
                .summary
                .startup_effort
                .unwrap();
            cut = cut.min(1.0 - on / off);
        }
        println!(
            "{arm} ({variant}): slid {slid}, caught late {late} of 42; start-up cut {:.1} %",
            100.0 * cut
        );
        for c in cases {
            println!("  {c}");
        }
    }
}
