//! The inertia gain's stability margin: full mode on `drag-j2` and
//! `drag-release` for a list of inertia gains and both estimators, on the
//! paper arm, the UR10 or the Panda (docs/architecture.md, "The inertia
//! term").
//!
//! ```text
//! cargo run --release --example inertia_sweep -- [paper|ur10|panda] [seeds] [mass_scale] [friction_scale] [ki,ki,...] [model|kinematic]
//! cargo run --release --example inertia_sweep -- readme [kinematic]
//! ```
//!
//! (`readme`: the README's figure, how far the loop's inertial terms are
//! from the paper's gain 1 on drag-j2's estimates.) Environment, for
//! experiments: `BW` the observer's bandwidth \[Hz\], `VS` the model
//! estimator's fade speed \[rad/s\], `SEED0` the first seed, `DUMP=j` a
//! trace of joint `j` (index from 0) every 1 ms.
//!
//! One line per run: the estimator, `ki`, the scenario, the seed, whether
//! the target was reached (and what stopped it), the effort RMS (whole,
//! and from the first tick the dragged joint moves, |qd| > 0.01), the
//! free joints' largest excursion, the drift after release, and the
//! verdict: `stable` when the free joints stay within 0.05 rad (about
//! 3 deg), the release drifts at most 0.05 rad and nothing stops the run.

use zfd::{run, EstimatorKind, ScenarioKind, SimConfig};
use zfd_core::Mode;

mod common;
use common::robot;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.first().map(|s| s.as_str()) == Some("readme") {
        return readme_figures(a.get(1).map(|s| s.as_str()) == Some("kinematic"));
    }
    let arm = a.first().map_or("paper", |s| s.as_str());
    let seeds: u64 = a.get(1).map_or(1, |s| s.parse().unwrap());
    let mass: f64 = a.get(2).map_or(1.0, |s| s.parse().unwrap());
    let fric: f64 = a.get(3).map_or(1.0, |s| s.parse().unwrap());
    let kis: Vec<f64> = a
        .get(4)
        .map_or(vec![0.6, 0.8, 0.9, 1.0, 1.2, 1.5, 2.0], |s| {
            s.split(',').map(|x| x.parse().unwrap()).collect()
        });
    let est: Vec<EstimatorKind> = match a.get(5).map(|s| s.as_str()) {
        Some("model") => vec![EstimatorKind::Model],
        Some("kinematic") => vec![EstimatorKind::Kinematic],
        _ => vec![EstimatorKind::Kinematic, EstimatorKind::Model],
    };
    let robot = robot(arm);
    // the dragged joint's apparent inertia at the start pose, for the
    // linearised single-joint loop (tools/inertia_margin.py)
    let scen = zfd::Scenario::for_robot(ScenarioKind::DragJ2, &robot).unwrap();
    let j = if robot.dof() > 1 { 1 } else { 0 };
    println!(
        "# {arm}: joint {} apparent inertia H_jj + Jm r^2 = {:.4} at the start pose",
        j + 1,
        zfd::fit::apparent_inertia(&robot, &scen.q0, j).unwrap()
    );
    println!("estimator  ki    scenario      seed  reached  effort_rms  moving  peak_moving  free_max  drift  verdict  stopped_by");
    for scen in [ScenarioKind::DragJ2, ScenarioKind::DragRelease] {
        for &kind in &est {
            for &ki in &kis {
                for seed in std::env::var("SEED0").map_or(0, |s| s.parse().unwrap())..seeds {
                    let mut cfg = SimConfig::new(scen).with_mode(Mode::Full);
                    cfg.robot = robot.clone();
                    cfg.gains.inertia = ki;
                    let mut e = zfd::Estimator::of_kind(kind);
                    if let Ok(v) = std::env::var("BW") {
                        e.bandwidth = std::f64::consts::TAU * v.parse::<f64>().unwrap();
                    }
                    if let Ok(v) = std::env::var("VS") {
                        e.model_speed = v.parse().unwrap();
                    }
                    cfg.estimator = Some(e);
                    cfg.seed = seed;
                    cfg.mismatch.mass_scale = mass;
                    cfg.mismatch.friction_scale = fric;
                    let dump = std::env::var("DUMP").ok();
                    cfg.trace_decimate = if dump.is_some() { 10 } else { 0 };
                    let out = run(&cfg, None, None).unwrap();
                    if let Some(j) = dump {
                        let j: usize = j.parse().unwrap();
                        for r in out.trace.iter().take(8000) {
                            println!(
                                "T {:.4} q {:.5} qd {:.4} qde {:.4} qdde {:.3} ext {:.3} tj {:.3} op {:.3} inert {:.3}",
                                r.t, r.q[j], r.qd[j], r.qd_est[j], r.qdd_est[j], r.tau_ext_est[j],
                                r.tau_joint[j], r.tau_operator[j], r.terms.inertial[j] + r.terms.rotor[j]
                            );
                        }
                    }
                    let s = out.summary;
                    let free = s.max_hold_error.unwrap_or(0.0);
                    let drift = s.drift_displacement.unwrap_or(0.0);
                    let stable = s.stopped_by.is_none() && free <= 0.05 && drift <= 0.05;
                    println!(
                        "{:<10} {:<5} {:<13} {:<5} {:<8} {:<11.4} {:<7.4} {:<12.3} {:<9.4} {:<6.4} {:<8} {}",
                        kind.name(),
                        ki,
                        s.scenario,
                        seed,
                        s.reached_target,
                        s.effort_rms.unwrap_or(f64::NAN),
                        s.effort_rms_moving.unwrap_or(f64::NAN),
                        s.effort_peak_moving.unwrap_or(f64::NAN),
                        free,
                        drift,
                        if stable { "stable" } else { "UNSTABLE" },
                        s.stopped_by.as_deref().unwrap_or("-"),
                    );
                }
            }
        }
    }
}

/// README's figures: how far the loop's terms at its inertia gain are from
/// the paper's (gain 1) on the estimates of the default drag-j2.
fn readme_figures(kinematic: bool) {
    let mut cfg = SimConfig::new(ScenarioKind::DragJ2).with_mode(Mode::Full);
    if kinematic {
        cfg.estimator = Some(zfd::Estimator::kinematic());
    }
    cfg.trace_decimate = 1;
    let ki = cfg.gains.inertia;
    let out = run(&cfg, None, None).unwrap();
    let (mut inertial, mut command) = (0.0f64, 0.0f64);
    for r in &out.trace {
        for j in 0..r.n {
            let t = &r.terms;
            // the three terms scale with ki: at 1 they are these / ki
            let f = (1.0 - ki) / ki;
            if j == 1 {
                inertial = inertial.max((t.inertial[j] * f).abs());
            }
            command = command.max(((t.inertial[j] + t.coriolis[j] + t.rotor[j]) * f).abs());
        }
    }
    println!("ki {ki}: inertial term of joint 2 differs by up to {inertial:.3} N*m, the command by {command:.3} N*m");
}
