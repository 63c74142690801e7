//! `zfd feel`'s table: how a drag feels to the hand, from a run's summary.

use std::fmt::Write;

use zfd::{RunOutput, SimConfig};

/// The feel of `out` (a run of `cfg`) as text: the efforts, then one line
/// per joint the hand drives with the inertia and damping it feels
/// (`n/a` where the joint moved too little to fit them).
pub(crate) fn table(cfg: &SimConfig, out: &RunOutput) -> String {
    let s = &out.summary;
    let mut t = String::new();
    let _ = writeln!(
        t,
        "zfd feel: {} in {} mode, start-up compensation {}{}",
        s.scenario,
        s.mode,
        if cfg.startup.enabled { "on" } else { "off" },
        if cfg.hand_inertia > 0.0 {
            format!(
                ", the operator's arm {} kg*m^2 (efforts at the handle)",
                cfg.hand_inertia
            )
        } else {
            String::new()
        }
    );
    match &s.stopped_by {
        Some(why) => {
            let _ = writeln!(t, "  (the run did not count: {why})");
        }
        None if !s.reached_target => {
            let _ = match &s.missed_because {
                Some(why) => writeln!(t, "  (the run did not reach its target: {why})"),
                None => writeln!(t, "  (the run did not reach its target)"),
            };
        }
        None => {}
    }
    let Some(rms) = s.effort_rms else {
        let _ = writeln!(
            t,
            "  no hand touches the arm in this scenario: nothing to feel"
        );
        return t;
    };
    let u = &s.effort_unit;
    let v = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    let _ = writeln!(t, "  start-up effort   {} {u}   (peak before the hand's motion first exceeds 0.01 rad/s or m/s)", v(s.startup_effort));
    let _ = writeln!(
        t,
        "  effort            rms {rms:.3} {u}, peak {} {u}",
        v(s.effort_peak)
    );
    let prismatic = |j: usize| cfg.robot.joint_types()[j] == zfd_core::JointType::Prismatic;
    let inertia = s.apparent_inertia.as_deref().unwrap_or(&[]);
    let damping = s.apparent_damping.as_deref().unwrap_or(&[]);
    let _ = writeln!(
        t,
        "  {:<22} {:>18} {:>20}",
        "joint", "apparent inertia", "apparent damping"
    );
    let mut any = false;
    for (j, name) in out.joint_names.iter().enumerate() {
        let (m, b) = (
            inertia.get(j).copied().flatten(),
            damping.get(j).copied().flatten(),
        );
        if m.is_none() && b.is_none() {
            continue;
        }
        any = true;
        let (um, ub) = if prismatic(j) {
            ("kg", "N*s/m")
        } else {
            ("kg*m^2", "N*m*s/rad")
        };
        let _ = writeln!(
            t,
            "  {:<22} {:>11} {:<6} {:>10} {:<9}",
            format!("{} ({name})", j + 1),
            v(m),
            um,
            v(b),
            ub
        );
    }
    if !any {
        let _ = writeln!(
            t,
            "  (no joint moved enough under the hand to fit its inertia and damping)"
        );
    }
    let _ = writeln!(
        t,
        "  (fit of the hand's torque = inertia * qdd + damping * qd + offset over the drag; negative damping: the loop pushes the hand along)"
    );
    t
}
