//! Runs each scenario in each mode and prints the summary (development aid).
use zfd::{run, ScenarioKind, SimConfig};
use zfd_core::Mode;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scen: ScenarioKind = args
        .get(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(ScenarioKind::DragJ2);
    for mode in Mode::ALL {
        let mut cfg = SimConfig::new(scen).with_mode(mode);
        if let Ok(k) = std::env::var("KI") {
            if mode == Mode::Full {
                cfg.gains.inertia = k.parse().unwrap();
            }
        }
        if let Ok(k) = std::env::var("KF") {
            if mode != Mode::Gravity {
                cfg.gains.coulomb = k.parse().unwrap();
                cfg.gains.viscous = k.parse().unwrap();
            }
        }
        let out = run(&cfg, None, None).unwrap();
        let s = &out.summary;
        println!(
            "{:<16} {:<17} reached={} effort_rms={:.3} peak={:.3} hold_err={:.2e} drift_v={:.3e} drift_x={:.3e} runaway={} events={} sat={} replay={:.3e} q2={:.4} deg wall={:.2}s x{:.1}",
            s.scenario, s.mode, s.reached_target, s.effort_rms, s.effort_peak, s.max_hold_error, s.drift_speed,
            s.drift_displacement, s.runaway, s.safety_events, s.saturations, s.replay_error_max,
            s.final_q[1].to_degrees(), s.wall_time_s, s.realtime_factor
        );
    }
}
