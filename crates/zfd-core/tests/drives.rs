//! Drive data for any robot: drives files (precedence, errors), `--drives
//! auto` sizing, the placeholder check, and the JSON model form of every
//! robot (round trips bit for bit).

use zfd_core::{
    gravity_torque, gravity_torque_bounds, rnea, DriveSource, DrivesFile, ModelError, Robot,
    Workspace,
};

fn data(name: &str) -> String {
    format!("{}/../../tests/data/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn ur5() -> Robot {
    Robot::from_urdf_file(data("ur5_robot.urdf")).unwrap()
}

fn drives(text: &str) -> Result<Robot, ModelError> {
    ur5().with_drives_file(&DrivesFile::from_json_str(text)?)
}

const MOTOR: &str = r#"{"pole_pairs": 5, "rs": 0.26, "ld": 0.00028, "lq": 0.00036,
    "flux_linkage": 0.0088, "rated_current": 9.0, "max_current": 20.0, "dc_bus_voltage": 48.0}"#;

#[test]
fn drives_file_overrides_the_model_and_leaves_the_rest() {
    let text = format!(
        r#"{{"motors": {{"M": {MOTOR}}}, "motor_encoder_counts_per_rev": 4096,
            "joints": {{
              "shoulder_lift_joint": {{"gear_ratio": 121, "rotor_inertia": 1e-4, "motor": "M",
                  "friction": {{"viscous": 4.0, "coulomb": 3.0, "coulomb_negative": 2.5}},
                  "limits": {{"effort": 200, "velocity": 2.0, "position": [-3.0, null]}}}},
              "elbow_joint": {{"motor": {MOTOR}}},
              "wrist_1_joint": {{"friction": {{"viscous": 0.5}}}}
            }}}}"#
    );
    let base = ur5();
    let r = drives(&text).unwrap();
    let j = r.joint_index("shoulder_lift_joint").unwrap();
    let d = &r.drive()[j];
    assert_eq!(
        (d.gear_ratio, d.rotor_inertia, d.motor.as_deref()),
        (121.0, 1e-4, Some("M"))
    );
    assert_eq!(r.drive_source()[j], DriveSource::DrivesFile);
    let f = r.friction()[j];
    assert_eq!(
        (f.viscous, f.coulomb_positive, f.coulomb_negative),
        (4.0, 3.0, 2.5)
    );
    let l = r.limits()[j];
    assert_eq!(
        (l.effort, l.velocity, l.lower, l.upper),
        (200.0, 2.0, -3.0, f64::INFINITY)
    );
    // an inline motor is listed under the joint's name
    let e = r.joint_index("elbow_joint").unwrap();
    assert_eq!(r.drive()[e].motor.as_deref(), Some("elbow_joint"));
    assert!(r.motors().contains_key("elbow_joint"));
    assert_eq!(
        r.drive()[e].gear_ratio,
        1.0,
        "gear ratio not given: the model's"
    );
    // friction only: the drive stays the model's (a placeholder here)
    let w = r.joint_index("wrist_1_joint").unwrap();
    assert_eq!(r.drive_source()[w], DriveSource::Placeholder);
    assert_eq!(r.friction()[w].viscous, 0.5);
    // joints left out keep everything
    let p = r.joint_index("shoulder_pan_joint").unwrap();
    assert_eq!(r.drive()[p], base.drive()[p]);
    assert_eq!(r.limits()[p], base.limits()[p]);
    assert_eq!(r.drive_source()[p], DriveSource::Placeholder);
    assert_eq!(r.encoder_counts_per_rev(), Some(4096));
}

#[test]
fn drives_file_beats_the_model_and_auto_fills_only_placeholders() {
    // the paper arm's own drives are the model's: auto leaves them alone
    let paper = Robot::paper_arm();
    let (same, report) = paper.with_auto_drives().unwrap();
    assert!(report.choices.is_empty());
    assert_eq!(same.drive(), paper.drive());
    assert_eq!(same.to_model_file(), paper.to_model_file());
    // a drives file replaces the model's value
    let f = DrivesFile::from_json_str(r#"{"joints": {"joint2": {"gear_ratio": 81}}}"#).unwrap();
    let r = paper.with_drives_file(&f).unwrap();
    assert_eq!(r.drive()[1].gear_ratio, 81.0);
    assert_eq!(r.drive()[1].motor.as_deref(), Some("A"));
    assert_eq!(r.drive_source()[1], DriveSource::DrivesFile);
    assert_eq!(r.drive_source()[0], DriveSource::Model);
    // on a URDF: the file's joint is kept, auto sizes the others
    let text = format!(
        r#"{{"auto": true, "joints": {{"shoulder_lift_joint": {{"gear_ratio": 161, "rotor_inertia": 2e-5, "motor": {MOTOR}}}}}}}"#
    );
    let f = DrivesFile::from_json_str(&text).unwrap();
    assert!(f.auto);
    let (r, report) = ur5()
        .with_drives_file(&f)
        .unwrap()
        .with_auto_drives()
        .unwrap();
    let j = r.joint_index("shoulder_lift_joint").unwrap();
    assert_eq!(r.drive()[j].gear_ratio, 161.0);
    assert_eq!(r.drive_source()[j], DriveSource::DrivesFile);
    assert_eq!(report.choices.len(), 5);
    assert!(report
        .choices
        .iter()
        .all(|c| c.joint != "shoulder_lift_joint"));
    for (k, s) in r.drive_source().iter().enumerate() {
        assert_eq!(*s == DriveSource::Auto, k != j);
    }
}

#[test]
fn drives_file_errors_name_what_is_wrong() {
    let msg = |t: &str| drives(t).unwrap_err().to_string();
    let m = msg(r#"{"joints": {"elbow": {"gear_ratio": 101}}}"#);
    assert!(m.contains("\"elbow\"") && m.contains("elbow_joint"), "{m}");
    let m = msg(r#"{"joints": {"elbow_joint": {"gear": 101}}}"#);
    assert!(m.contains("elbow_joint") && m.contains("`gear`"), "{m}");
    let m = msg(r#"{"joint": {}}"#);
    assert!(m.contains("`joint`"), "{m}");
    let m = msg(r#"{"joints": {"elbow_joint": {"friction": {"viscus": 1}}}}"#);
    assert!(m.contains("`viscus`"), "{m}");
    let m = msg(r#"{"joints": {"elbow_joint": {"motor": "X"}}}"#);
    assert!(m.contains("\"X\"") && m.contains("not in `motors`"), "{m}");
    let m = msg(r#"{"joints": {"elbow_joint": {"motor": {"pole_pairs": 5}}}}"#);
    assert!(
        m.contains("inline motor") && m.contains("elbow_joint"),
        "{m}"
    );
    let m = msg(r#"{"joints": {"elbow_joint": {"motor": 3}}}"#);
    assert!(m.contains("motor name"), "{m}");
    // bad values
    for (t, what) in [
        (
            r#"{"joints": {"elbow_joint": {"gear_ratio": 0}}}"#,
            "gear ratio",
        ),
        (
            r#"{"joints": {"elbow_joint": {"gear_ratio": -5}}}"#,
            "gear ratio",
        ),
        (
            r#"{"joints": {"elbow_joint": {"rotor_inertia": -1e-5}}}"#,
            "rotor inertia",
        ),
        (
            r#"{"joints": {"elbow_joint": {"friction": {"coulomb": -1}}}}"#,
            "elbow_joint",
        ),
        (
            r#"{"joints": {"elbow_joint": {"limits": {"velocity": -1}}}}"#,
            "velocity limit",
        ),
        (
            r#"{"joints": {"elbow_joint": {"limits": {"position": [1, -1]}}}}"#,
            "position limits",
        ),
        (
            r#"{"joints": {"elbow_joint": {"friction": {"stribeck_static": 2}}}}"#,
            "stribeck_velocity",
        ),
    ] {
        let m = msg(t);
        assert!(m.contains(what), "{t}: {m}");
    }
    let bad_motor = MOTOR.replace("\"rs\": 0.26", "\"rs\": 0");
    let m = msg(&format!(
        r#"{{"motors": {{"M": {bad_motor}}}, "joints": {{}}}}"#
    ));
    assert!(
        m.contains("motor M") && m.contains("stator resistance"),
        "{m}"
    );
    let m = msg(r#"{"motor_encoder_counts_per_rev": 0, "joints": {}}"#);
    assert!(m.contains("motor_encoder_counts_per_rev"), "{m}");
    let m = msg("{");
    assert!(m.starts_with("drives file:"), "{m}");
    let e = DrivesFile::from_file("/nonexistent/ur5.drives.json").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e}");
}

#[test]
fn a_locked_joint_cannot_take_drive_data() {
    let locked = ur5().with_locked_joints(&[("wrist_3_joint", 0.0)]).unwrap();
    let f =
        DrivesFile::from_json_str(r#"{"joints": {"wrist_3_joint": {"gear_ratio": 50}}}"#).unwrap();
    let m = locked.with_drives_file(&f).unwrap_err().to_string();
    assert!(m.contains("fixed (or locked)"), "{m}");
}

/// The gravity bound holds at random configurations, and the motors auto
/// picks for the UR5 hold the bound with the rule's margin 1.5 at their
/// rated current and reach the URDF's effort limits at their peak.
#[test]
fn auto_sizes_the_ur5_to_hold_gravity_with_the_margin() {
    let robot = ur5();
    let bounds = gravity_torque_bounds(&robot);
    // the base joint is vertical: no gravity torque at all
    assert_eq!(bounds[0], 0.0);
    let mut ws = Workspace::new(&robot);
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst = [0.0f64; 6];
    for _ in 0..2000 {
        let q: Vec<f64> = (0..6)
            .map(|_| (next() * 2.0 - 1.0) * std::f64::consts::PI)
            .collect();
        let g = gravity_torque(&robot, &mut ws, &q).unwrap();
        for j in 0..6 {
            assert!(
                g[j].abs() <= bounds[j] * (1.0 + 1e-12) + 1e-12,
                "joint {j}: {} > {}",
                g[j],
                bounds[j]
            );
            worst[j] = worst[j].max(g[j].abs());
        }
    }
    // the bound is tight for the shoulder (the arm stretches out level)
    assert!(worst[1] > 0.95 * bounds[1], "{worst:?} vs {bounds:?}");
    let (auto, report) = robot.with_auto_drives().unwrap();
    assert_eq!(report.choices.len(), 6);
    auto.check_drives().unwrap();
    for (j, c) in report.choices.iter().enumerate() {
        assert_eq!(auto.drive_source()[j], DriveSource::Auto);
        assert_eq!(auto.drive()[j].gear_ratio, 101.0);
        let m = &auto.motors()[&c.motor];
        let kt = 1.5 * f64::from(m.pole_pairs) * m.flux_linkage;
        let rated = 101.0 * kt * m.rated_current;
        let peak = 101.0 * kt * m.max_current;
        assert!(rated >= 1.5 * bounds[j] * (1.0 - 1e-12), "{c:?}");
        assert!(peak >= robot.limits()[j].effort * (1.0 - 1e-12), "{c:?}");
        // the back-EMF at the velocity limit fits the voltage circle
        let e = f64::from(m.pole_pairs) * 101.0 * robot.limits()[j].velocity * m.flux_linkage;
        assert!(
            e <= 0.8 * m.dc_bus_voltage / 3f64.sqrt() * (1.0 + 1e-12),
            "{c:?}"
        );
        assert!(c.no_load_velocity > robot.limits()[j].velocity);
        // friction by the rule (the UR5 URDF has none)
        let f = auto.friction()[j];
        assert!(f.viscous > 0.0 && f.coulomb_positive > 0.0);
    }
    let table = report.table();
    assert!(
        table.contains("shoulder_lift_joint") && table.contains("T_rated"),
        "{table}"
    );
}

#[test]
fn placeholders_are_refused_with_a_pointer_to_drives() {
    let e = ur5().check_drives().unwrap_err();
    assert!(matches!(e, ModelError::NoMotor { .. }), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("shoulder_pan_joint") && m.contains("--drives"),
        "{m}"
    );
    assert!(!m.contains('\n'));
    // a placeholder with a motor too weak for gravity (r = 1)
    let f = DrivesFile::from_json_str(&format!(
        r#"{{"motors": {{"M": {MOTOR}}}, "joints": {{}}}}"#
    ))
    .unwrap();
    let mut r = ur5().with_drives_file(&f).unwrap();
    let mut text = String::from(r#"{"joints": {"#);
    for (k, n) in r.joint_names().iter().enumerate() {
        if k > 0 {
            text.push(',');
        }
        text.push_str(&format!(r#""{n}": {{"friction": {{"viscous": 1}}}}"#));
    }
    text.push_str("}}");
    r = r
        .with_drives_file(&DrivesFile::from_json_str(&text).unwrap())
        .unwrap();
    // give the motor name through the model file form (keeps the placeholder source)
    let mut mf = r.to_model_file();
    let d = mf.drive.as_mut().unwrap();
    d.motor = Some(vec![Some("M".into()); 6]);
    let weak = mf.to_robot().unwrap();
    assert!(weak
        .drive_source()
        .iter()
        .all(|s| *s == DriveSource::Placeholder));
    let e = weak.check_drives().unwrap_err();
    assert!(matches!(e, ModelError::PlaceholderDrive { .. }), "{e}");
    let m = e.to_string();
    assert!(
        m.contains("shoulder_lift_joint") && m.contains("--drives"),
        "{m}"
    );
    Robot::paper_arm().check_drives().unwrap();
}

fn assert_same_model(a: &Robot, b: &Robot) {
    assert_eq!(a.to_model_file(), b.to_model_file());
    assert_eq!(a.joint_names(), b.joint_names());
    assert_eq!(a.drive(), b.drive());
    // the file is the model now: every source reads back as `Model`,
    // except placeholders, which stay placeholders
    for (sa, sb) in a.drive_source().iter().zip(b.drive_source()) {
        let expect = if *sa == DriveSource::Placeholder {
            DriveSource::Placeholder
        } else {
            DriveSource::Model
        };
        assert_eq!(*sb, expect);
    }
    assert_eq!(a.limits(), b.limits());
    assert_eq!(a.friction(), b.friction());
    let n = a.dof();
    let (mut wa, mut wb) = (Workspace::new(a), Workspace::new(b));
    for k in 0..5 {
        let q: Vec<f64> = (0..n).map(|i| 0.3 * (i + k) as f64 - 0.7).collect();
        let qd: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 0.1 * k as f64).collect();
        let ta = rnea(a, &mut wa, &q, &qd, &q).unwrap().clone();
        let tb = rnea(b, &mut wb, &q, &qd, &q).unwrap();
        assert_eq!(ta.as_slice(), tb.as_slice(), "rnea differs at k = {k}");
    }
}

#[test]
fn every_robot_has_a_json_form_that_reads_back_bit_for_bit() {
    let paper = Robot::paper_arm();
    let (ur5_auto, _) = ur5().with_auto_drives().unwrap();
    let cases = vec![
        ("paper arm", paper.clone()),
        (
            "paper arm, locked",
            paper.with_locked_joints(&[("joint5", 0.3)]).unwrap(),
        ),
        (
            "paper arm urdf",
            Robot::from_urdf_file(data("paper-arm.urdf")).unwrap(),
        ),
        ("ur5", ur5()),
        ("ur5 auto", ur5_auto.clone()),
        (
            "ur5 auto locked",
            ur5_auto
                .with_locked_joints(&[("wrist_3_joint", 0.7)])
                .unwrap(),
        ),
    ];
    for (what, r) in cases {
        let text = r.to_model_file().to_json_string();
        let back = Robot::from_json_str(&text).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_same_model(&r, &back);
        assert_eq!(back.to_model_file().to_json_string(), text, "{what}");
    }
    // the paper arm keeps its MDH form, byte for byte as before
    let mf = paper.to_model_file();
    assert!(mf.tree.is_none() && mf.joints.len() == 6);
    // a URDF model is a tree, infinite limits are null, placeholders stay
    let mf = ur5().to_model_file();
    assert!(mf.joints.is_empty() && mf.tree.is_some());
    let text = mf.to_json_string();
    assert!(
        text.contains("\"placeholder\""),
        "placeholder drives are marked"
    );
    let back = Robot::from_json_str(&text).unwrap();
    assert!(back
        .drive_source()
        .iter()
        .all(|s| *s == DriveSource::Placeholder));
}

#[test]
fn tree_form_errors_are_clear() {
    let mf = ur5().to_model_file();
    let mut bad = mf.clone();
    bad.tree.as_mut().unwrap().joints.swap(1, 2);
    let e = bad.to_robot().unwrap_err().to_string();
    assert!(
        e.contains("comes before the joint of its parent link"),
        "{e}"
    );
    let mut bad = mf.clone();
    bad.tree.as_mut().unwrap().joints[1].joint_type = "ball".into();
    let e = bad.to_robot().unwrap_err().to_string();
    assert!(e.contains("ball"), "{e}");
    let mut bad = mf.clone();
    bad.joints = Robot::paper_arm().to_model_file().joints;
    let e = bad.to_robot().unwrap_err().to_string();
    assert!(e.contains("not both"), "{e}");
    let mut bad = mf.clone();
    bad.tree.as_mut().unwrap().joints[2].parent = "nowhere".into();
    let e = bad.to_robot().unwrap_err().to_string();
    assert!(e.contains("nowhere"), "{e}");
}

/// The UR10 example of docs/drives.md meets what its description claims:
/// the URDF's effort limits at the maximum current, gravity with a margin
/// of 1.5 at the rated current, the back-EMF at the velocity limit within
/// 0.8 of the voltage circle.
#[test]
fn the_ur10_example_drives_meet_their_stated_sizing() {
    let ur10 = Robot::from_urdf_file(data("ur10_robot.urdf")).unwrap();
    let file = DrivesFile::from_file(data("ur10.drives.json")).unwrap();
    let r = ur10.with_drives_file(&file).unwrap();
    r.check_drives().unwrap();
    let bounds = gravity_torque_bounds(&r);
    for j in 0..r.dof() {
        assert_eq!(r.drive_source()[j], DriveSource::DrivesFile);
        let d = &r.drive()[j];
        let m = &r.motors()[d.motor.as_deref().unwrap()];
        let kt = 1.5 * f64::from(m.pole_pairs) * m.flux_linkage;
        let name = &r.joint_names()[j];
        assert!(
            d.gear_ratio * kt * m.max_current >= r.limits()[j].effort,
            "{name}"
        );
        assert!(
            d.gear_ratio * kt * m.rated_current >= 1.5 * bounds[j],
            "{name}"
        );
        let e = f64::from(m.pole_pairs) * d.gear_ratio * r.limits()[j].velocity * m.flux_linkage;
        assert!(e <= 0.8 * m.dc_bus_voltage / 3f64.sqrt(), "{name}: {e} V");
    }
}

/// A vertical prismatic lift carrying a revolute arm: the lift's bound is
/// the carried weight, auto gives it a ball screw; without position limits
/// on the lift, the arm's load has no bound and auto says so.
#[test]
fn auto_sizes_prismatic_joints_and_refuses_unbounded_ones() {
    let urdf = |limits: &str| {
        format!(
            r#"<robot name="lift">
  <link name="base"/>
  <link name="carriage"><inertial><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="arm"><inertial><origin xyz="0.25 0 0"/><mass value="2"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="carriage"/><axis xyz="0 0 1"/>{limits}</joint>
  <joint name="shoulder" type="revolute"><parent link="carriage"/><child link="arm"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="2"/></joint>
</robot>"#
        )
    };
    let r = Robot::from_urdf_str(&urdf(
        r#"<limit lower="0" upper="0.5" effort="200" velocity="0.3"/>"#,
    ))
    .unwrap();
    let b = gravity_torque_bounds(&r);
    assert!((b[0] - 7.0 * 9.81).abs() < 1e-9, "{b:?}");
    assert!((b[1] - 2.0 * 9.81 * 0.25).abs() < 1e-9, "{b:?}");
    let (a, report) = r.with_auto_drives().unwrap();
    a.check_drives().unwrap();
    assert_eq!(report.choices.len(), 2);
    assert!((a.drive()[0].gear_ratio - std::f64::consts::TAU / 0.005).abs() < 1e-9);
    assert_eq!(a.drive()[1].gear_ratio, 101.0);
    // a lift without position limits: its own load is still bounded
    let free = Robot::from_urdf_str(&urdf(r#"<limit effort="200" velocity="0.3"/>"#)).unwrap();
    assert!(free.with_auto_drives().is_ok());
    // but a revolute joint that carries an unlimited slider has no bound
    let boom = Robot::from_urdf_str(
        r#"<robot name="boom">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="pivot" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="50" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="l1"/><child link="l2"/><axis xyz="1 0 0"/><limit effort="50" velocity="0.2"/></joint>
</robot>"#,
    )
    .unwrap();
    assert!(gravity_torque_bounds(&boom)[0].is_infinite());
    let e = boom.with_auto_drives().unwrap_err().to_string();
    assert!(e.contains("pivot") && e.contains("no bound"), "{e}");
}
