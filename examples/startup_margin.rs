//! What start-up compensation costs in hold margin: for each dither
//! amplitude (a multiple of the model's Coulomb level), the start-up effort
//! it saves on `drag-j2` and what a mass error of the model then does to
//! `hold` and `drag-release` in full mode (docs/scenarios.md, "Start-up
//! compensation and the feel of a drag").
//!
//! ```text
//! cargo run --release --example startup_margin -- [paper|ur10|panda] [seeds] [amp,amp,...] [mass,mass,...]
//! ```
//!
//! Defaults: the paper arm, 3 seeds, amplitudes 0 (off), 0.25, 0.5, 0.75,
//! 1 and mass scales 0.9, 0.95, 1.05, 1.1, 1.2. One line per amplitude: the
//! start-up effort cut against off (worst over the seeds), then per mass
//! scale and scenario the worst outcome over the seeds, as one of
//!
//! * `held`: the run reached its goal (the arm stayed; `hold` within
//!   1e-3 rad, the drag's free joints within 1 deg);
//! * `caught`: a safety reaction (the fall or runaway detector, a wall)
//!   stopped it; the arm moved by the figure in parentheses \[rad\];
//! * `MOVED`: nothing stopped it and the goal was missed (the arm slid or
//!   fell by the figure in parentheses) — the case that must not happen.
//!
//! The figure is the larger of the free joints' largest excursion and the
//! drift after release \[rad\].
//!
//! The order of badness is held < caught < MOVED.

use zfd::{run, ScenarioKind, SimConfig, StartupConfig, Summary};
use zfd_core::{Mode, Robot};

mod common;
use common::robot;

fn list(s: Option<&String>, default: &[f64]) -> Vec<f64> {
    s.map_or_else(
        || default.to_vec(),
        |s| s.split(',').map(|x| x.parse().unwrap()).collect(),
    )
}

fn sim(robot: &Robot, scen: ScenarioKind, amp: f64, mass: f64, seed: u64) -> Summary {
    let mut cfg = SimConfig::new(scen).with_mode(Mode::Full);
    cfg.robot = robot.clone();
    cfg.seed = seed;
    cfg.mismatch.mass_scale = mass;
    cfg.startup = if amp > 0.0 {
        StartupConfig {
            amplitude: amp,
            ..StartupConfig::on()
        }
    } else {
        StartupConfig::off()
    };
    run(&cfg, None, None).unwrap().summary
}

/// The outcome's rank (0 held, 1 caught, 2 moved) and the arm's motion.
fn outcome(s: &Summary) -> (u8, f64) {
    let moved = s
        .max_hold_error
        .unwrap_or(0.0)
        .max(s.drift_displacement.unwrap_or(0.0));
    if s.reached_target {
        (0, moved)
    } else if s.stopped_by.is_some() {
        (1, moved)
    } else {
        (2, moved)
    }
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let arm = a.first().map_or("paper", |s| s.as_str());
    let seeds: u64 = a.get(1).map_or(3, |s| s.parse().unwrap());
    let amps = list(a.get(2), &[0.0, 0.25, 0.5, 0.75, 1.0]);
    let masses = list(a.get(3), &[0.9, 0.95, 1.05, 1.1, 1.2]);
    let robot = robot(arm);
    let off: Vec<f64> = (0..seeds)
        .map(|s| {
            sim(&robot, ScenarioKind::DragJ2, 0.0, 1.0, s)
                .startup_effort
                .unwrap()
        })
        .collect();
    println!(
        "{arm}, {seeds} seeds; start-up effort off: {:.3} N*m (seed 0)",
        off[0]
    );
    for &amp in &amps {
        let cut = (0..seeds)
            .map(|s| {
                let on = sim(&robot, ScenarioKind::DragJ2, amp, 1.0, s);
                1.0 - on.startup_effort.unwrap() / off[s as usize]
            })
            .fold(f64::INFINITY, f64::min);
        let mut line = format!("amplitude {amp:.2}: cut {:5.1} %", 100.0 * cut);
        for &m in &masses {
            for scen in [ScenarioKind::Hold, ScenarioKind::DragRelease] {
                let worst = (0..seeds)
                    .map(|s| outcome(&sim(&robot, scen, amp, m, s)))
                    .fold((0, 0.0), |w, o| if o > w { o } else { w });
                let word = ["held", "caught", "MOVED"][worst.0 as usize];
                let tag = if scen == ScenarioKind::Hold { "h" } else { "r" };
                line += &format!("  x{m} {tag} {word}({:.0e})", worst.1);
            }
        }
        println!("{line}");
    }
}
