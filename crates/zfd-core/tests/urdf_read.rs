//! What the URDF reader accepts (as forgiving as urdfdom, so Pinocchio)
//! and what it refuses (what is not physical), with warnings as data:
//! `<texture/>` and other unknown elements, point masses, the triangle
//! tolerance, kinematics-only files, mimic joints, transmissions in each
//! convention, locks before the joint-count limit, errors with lines.

use zfd_core::{
    gravity_torque, DriveSource, ModelError, ModelWarning, Robot, Workspace, INERTIA_REL_TOL,
};

fn inertial(mass: f64, i: [f64; 3]) -> String {
    format!(
        "<inertial><origin xyz=\"0 0 0.1\"/><mass value=\"{mass}\"/>\
         <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/></inertial>",
        i[0], i[1], i[2]
    )
}

/// A chain base -> l1 -> ... of revolute joints j1.. about y, each link
/// given by `links[k]` (its inner XML) and each joint's extra XML.
fn chain(links: &[String], joint_extra: &[&str], tail: &str) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"t\">\n<link name=\"base\"/>\n");
    for (k, l) in links.iter().enumerate() {
        let i = k + 1;
        let parent = if k == 0 {
            "base".to_string()
        } else {
            format!("l{k}")
        };
        let extra = joint_extra.get(k).copied().unwrap_or("");
        s.push_str(&format!(
            "<link name=\"l{i}\">{l}</link>\n<joint name=\"j{i}\" type=\"revolute\">\
             <parent link=\"{parent}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.2\"/>\
             <axis xyz=\"0 1 0\"/><limit lower=\"-3\" upper=\"3\" effort=\"50\" velocity=\"2\"/>{extra}</joint>\n"
        ));
    }
    s.push_str(tail);
    s.push_str("</robot>\n");
    s
}

fn body() -> String {
    inertial(1.0, [0.01, 0.01, 0.01])
}

#[test]
fn unknown_elements_and_attributes_are_ignored_as_urdfdom_does() {
    let link = format!(
        "{}<visual><geometry><box size=\"1 1 1\"/></geometry>\
         <material name=\"m\"><texture/><color rgba=\"1 1 1 1\"/></material></visual>\
         <collision foo=\"bar\"><geometry><mesh filename=\"x.stl\"/></geometry></collision>\
         <sensor name=\"s\"/>",
        body()
    );
    let s = chain(
        &[link, body()],
        &["<calibration rising=\"0\"/><safety_controller k_velocity=\"1\"/>"],
        "<gazebo reference=\"l1\"><material>Gazebo/Grey</material></gazebo>\
         <material name=\"top\"><texture filename=\"a.png\"/></material>\
         <xacro:property xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=\"x\" value=\"1\"/>",
    );
    let r = Robot::from_urdf_str(&s).unwrap();
    assert_eq!(r.dof(), 2);
    assert!(r.warnings().is_empty(), "{:?}", r.warnings());
}

#[test]
fn a_point_mass_is_physical() {
    // link 1 a point mass of 2 kg at 0.1 m above joint 1's axis... about y
    let s = chain(&[inertial(2.0, [0.0; 3])], &[], "");
    let r = Robot::from_urdf_str(&s).unwrap();
    assert!(r.warnings().is_empty(), "{:?}", r.warnings());
    let mut ws = Workspace::new(&r);
    // tilted by 0.3 rad: torque m g l sin(q) about y (the COM is 0.1 m up)
    let g = gravity_torque(&r, &mut ws, &[0.3]).unwrap();
    let expect = -2.0 * 9.81 * 0.1 * 0.3f64.sin();
    assert!((g[0] - expect).abs() < 1e-12, "{} vs {expect}", g[0]);
}

#[test]
fn a_kinematics_only_urdf_loads_massless() {
    let s = chain(&[String::new(), String::new()], &[], "");
    let r = Robot::from_urdf_str(&s).unwrap();
    assert_eq!(r.dof(), 2);
    assert_eq!(r.total_mass(), 0.0);
}

#[test]
fn the_triangle_inequality_has_a_rounding_tolerance() {
    // a thin disc about z: Izz = Ixx + Iyy, printed rounded up by 4e-4
    let izz = 0.02 * (1.0 + 4e-4);
    let s = chain(&[inertial(1.0, [0.01, 0.01, izz])], &[], "");
    let r = Robot::from_urdf_str(&s).unwrap();
    match r.warnings() {
        [ModelWarning::InertiaRounding { link, excess, .. }] => {
            assert_eq!(link, "l1");
            assert!((excess - 0.02 * 4e-4).abs() < 1e-12, "{excess}");
            assert!(*excess <= INERTIA_REL_TOL * izz);
        }
        w => panic!("{w:?}"),
    }
    let text = r.warnings()[0].to_string();
    assert!(
        text.contains("link l1") && text.contains("rounding"),
        "{text}"
    );
    // exactly on the edge (a lamina): no warning
    let s = chain(&[inertial(1.0, [0.01, 0.01, 0.02])], &[], "");
    assert!(Robot::from_urdf_str(&s).unwrap().warnings().is_empty());
    // a real violation (5 % off): refused
    let s = chain(&[inertial(1.0, [0.01, 0.01, 0.021])], &[], "");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(
        matches!(e, ModelError::InertiaTriangleInequality { .. }),
        "{e}"
    );
    // a clearly negative moment: refused; one of 1e-20 on a 1 kg link: noise
    let s = chain(&[inertial(1.0, [0.01, 0.01, -0.001])], &[], "");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(
        matches!(e, ModelError::InertiaNotPositiveDefinite { .. }),
        "{e}"
    );
    let s = chain(&[inertial(1.0, [-1e-20, 1e-20, 0.0])], &[], "");
    let r = Robot::from_urdf_str(&s).unwrap();
    assert!(matches!(
        r.warnings(),
        [ModelWarning::InertiaRounding { .. }]
    ));
    // the warnings survive locking
    let s = chain(&[inertial(1.0, [0.01, 0.01, izz]), body()], &[], "");
    let r = Robot::from_urdf_str(&s)
        .unwrap()
        .with_locked_joints(&[("j2", 0.1)])
        .unwrap();
    assert_eq!(r.warnings().len(), 1);
}

#[test]
fn errors_say_what_and_where() {
    let mut s = chain(&[body(), body()], &[], "");
    s = s.replace("<limit lower=\"-3\"", "<limit lower=\"minus three\"");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    match &e {
        ModelError::UrdfInvalid {
            element,
            line,
            message,
        } => {
            assert_eq!(element, "joint \"j1\" <limit>");
            assert_eq!(*line, 5);
            assert!(message.contains("lower=\"minus three\""), "{message}");
        }
        _ => panic!("{e}"),
    }
    let s = chain(&[body()], &[], "").replace("xyz=\"0 1 0\"", "xyz=\"0 1\"");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(
        e.to_string().contains("xyz=\"0 1\" is not three numbers"),
        "{e}"
    );
    let s = chain(&[body()], &[], "").replace("<mass value=\"1\"/>", "");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert_eq!(
        e.to_string(),
        "URDF line 4, link \"l1\" <inertial>: <mass> is missing"
    );
    let s = chain(&[body()], &[], "").replace("<child link=\"l1\"/>", "<child link=\"nope\"/>");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(
        matches!(
            &e,
            ModelError::MissingLink {
                line: 5,
                role: "child",
                ..
            }
        ),
        "{e}"
    );
    let e = Robot::from_urdf_str("<model name=\"x\"/>").unwrap_err();
    assert!(e.to_string().contains("must be <robot>"), "{e}");
    // four roots, named in a capped list
    let s = "<robot name=\"r\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/><link name=\"d\"/></robot>";
    let e = Robot::from_urdf_str(s).unwrap_err();
    assert!(
        e.to_string()
            .ends_with("4 root links (links no joint has as child): a, b, c and 1 more"),
        "{e}"
    );
    // a very long name is cut
    let long = "n".repeat(5000);
    let s = chain(&[body()], &[], "").replace("name=\"j1\"", &format!("name=\"{long}\""));
    let s = s.replace("type=\"revolute\"", "type=\"floating\"");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(matches!(e, ModelError::UnsupportedJoint { .. }));
    assert!(e.to_string().len() < 200, "{e}");
}

#[test]
fn mimic_joints_are_refused_unless_their_master_is_locked() {
    let mimic = "<mimic joint=\"j1\" multiplier=\"-2\" offset=\"0.1\"/>";
    let s = chain(&[body(), body(), body()], &["", mimic], "");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    match &e {
        ModelError::MimicJoint {
            joint,
            master,
            line,
        } => {
            assert_eq!((joint.as_str(), master.as_str(), *line), ("j2", "j1", 7));
        }
        _ => panic!("{e}"),
    }
    assert!(e.to_string().contains("lock \"j1\""), "{e}");
    // master locked: the mimic joint is locked at -2 * 0.3 + 0.1
    let r = Robot::from_urdf_str_locked(&s, &[("j1", 0.3)]).unwrap();
    assert_eq!(r.joint_names(), ["j3"]);
    match r.warnings() {
        [ModelWarning::MimicLocked {
            joint,
            master,
            value,
        }] => {
            assert_eq!((joint.as_str(), master.as_str()), ("j2", "j1"));
            assert!((value - (-0.5)).abs() < 1e-15);
        }
        w => panic!("{w:?}"),
    }
    // the same as locking both by hand
    let plain = chain(&[body(), body(), body()], &[], "");
    let by_hand =
        Robot::from_urdf_str_locked(&plain, &[("j1", 0.3), ("j2", -2.0 * 0.3 + 0.1)]).unwrap();
    let (mut w1, mut w2) = (Workspace::new(&r), Workspace::new(&by_hand));
    let g1 = gravity_torque(&r, &mut w1, &[0.4]).unwrap().clone();
    let g2 = gravity_torque(&by_hand, &mut w2, &[0.4]).unwrap().clone();
    assert_eq!(g1, g2);
    // the follower locked alone (its master moving) is refused too
    let e = Robot::from_urdf_str_locked(&s, &[("j2", 0.0)]).unwrap_err();
    assert!(matches!(e, ModelError::MimicJoint { .. }), "{e}");
    // a master that does not exist
    let bad = chain(&[body(), body()], &["", "<mimic joint=\"zz\"/>"], "");
    let e = Robot::from_urdf_str(&bad).unwrap_err();
    assert!(
        e.to_string()
            .contains("names joint \"zz\", which does not exist"),
        "{e}"
    );
}

#[test]
fn locks_apply_before_the_joint_count_limit() {
    let links: Vec<String> = (0..50).map(|_| body()).collect();
    let s = chain(&links, &[], "");
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(
        matches!(e, ModelError::UnsupportedDof { found: 50, max: 16 }),
        "{e}"
    );
    let names: Vec<String> = (17..=50).map(|i| format!("j{i}")).collect();
    let locks: Vec<(&str, f64)> = names.iter().map(|n| (n.as_str(), 0.1)).collect();
    let r = Robot::from_urdf_str_locked(&s, &locks).unwrap();
    assert_eq!(r.dof(), 16);
    assert!((r.total_mass() - 50.0).abs() < 1e-12);
    // the same as locking after loading a smaller model's worth
    let e = Robot::from_urdf_str_locked(&s, &[("j99", 0.0)]).unwrap_err();
    match &e {
        ModelError::UnknownLock { joint, known } => {
            assert_eq!(joint, "j99");
            assert_eq!(known, "j1, j2, j3, j4, j5 and 45 more");
        }
        _ => panic!("{e}"),
    }
}

fn ros1(joint: &str, r: &str) -> String {
    format!(
        "<transmission name=\"t_{joint}\"><type>transmission_interface/SimpleTransmission</type>\
         <joint name=\"{joint}\"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>\
         <actuator name=\"m_{joint}\"><mechanicalReduction>{r}</mechanicalReduction></actuator></transmission>"
    )
}

#[test]
fn transmissions_give_the_drives_in_each_convention() {
    let tail = format!(
        "{}\
         <transmission type=\"pr2_mechanism_model/SimpleTransmission\" name=\"t2\">\
           <actuator name=\"m2\"/><joint name=\"j2\"/><mechanicalReduction>-50</mechanicalReduction></transmission>\
         <ros2_control name=\"sys\" type=\"system\"><joint name=\"j3\"><command_interface name=\"effort\"/></joint>\
           <transmission name=\"t3\"><plugin>transmission_interface/SimpleTransmission</plugin>\
           <actuator name=\"a3\" role=\"actuator1\"/><joint name=\"j3\" role=\"joint1\">\
           <mechanical_reduction>80</mechanical_reduction><offset>0</offset></joint></transmission></ros2_control>\
         <transmission type=\"SimpleTransmission\" name=\"t4\"><joint name=\"j4\"/>\
           <actuator name=\"a4\"><drake:gear_ratio value=\"120\"/><drake:rotor_inertia value=\"2.5e-5\"/></actuator></transmission>\
         <transmission name=\"diff\"><type>transmission_interface/DifferentialTransmission</type>\
           <joint name=\"j5\"/><joint name=\"j6\"/><actuator name=\"a\"/><actuator name=\"b\"/></transmission>\
         <transmission name=\"gone\"><type>transmission_interface/SimpleTransmission</type>\
           <joint name=\"cut_away\"/><actuator name=\"x\"><mechanicalReduction>9</mechanicalReduction></actuator></transmission>",
        ros1("j1", "101")
    );
    let links: Vec<String> = (0..6).map(|_| body()).collect();
    let s = chain(&links, &[], &tail).replace(
        "<robot name=\"t\">",
        "<robot name=\"t\" xmlns:drake=\"http://drake.mit.edu\">",
    );
    let r = Robot::from_urdf_str(&s).unwrap();
    let d = r.drive();
    let ratios: Vec<f64> = d.iter().map(|d| d.gear_ratio).collect();
    assert_eq!(ratios, [101.0, 50.0, 80.0, 120.0, 1.0, 1.0]);
    assert_eq!(d[3].rotor_inertia, 2.5e-5);
    use DriveSource::{Placeholder as P, Urdf as U};
    assert_eq!(r.drive_source(), [U, U, U, U, P, P]);
    let w: Vec<String> = r.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(w.len(), 3, "{w:?}");
    assert!(w[0].contains("-50 of joint j2 is negative"), "{w:?}");
    assert!(
        w[1].contains("DifferentialTransmission is not a simple"),
        "{w:?}"
    );
    assert!(
        w[2].contains("names joint cut_away, which the URDF does not have"),
        "{w:?}"
    );
}

#[test]
fn bad_transmissions_are_errors_naming_them() {
    let links: Vec<String> = (0..2).map(|_| body()).collect();
    let cases = [
        (
            ros1("j1", "0"),
            "mechanical reduction 0 in the <actuator> of joint \"j1\" must be non-zero",
        ),
        (
            ros1("j1", "lots"),
            "<mechanicalReduction> \"lots\" in the <actuator> is not a number",
        ),
        (
            format!("{}{}", ros1("j1", "10"), ros1("j1", "20")),
            "joint \"j1\" already has transmission \"t_j1\"",
        ),
        (
            ros1("j1", "10").replace("</actuator>", "<drake:gear_ratio value=\"11\"/></actuator>"),
            "two reductions for joint \"j1\": 10 in the <actuator> and 11 in <drake:gear_ratio>",
        ),
    ];
    for (tail, want) in cases {
        let s = chain(&links, &[], &tail).replace(
            "<robot name=\"t\">",
            "<robot name=\"t\" xmlns:drake=\"http://drake.mit.edu\">",
        );
        let e = Robot::from_urdf_str(&s).unwrap_err();
        assert!(matches!(e, ModelError::Transmission { line: 8, .. }), "{e}");
        assert!(e.to_string().contains(want), "{e}\nwanted: {want}");
    }
}

#[test]
fn the_papers_urdf_has_its_gear_ratios() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/paper-arm.urdf"
    );
    let r = Robot::from_urdf_file(path).unwrap();
    assert!(r.drive().iter().all(|d| d.gear_ratio == 101.0));
    assert!(r.drive_source().iter().all(|s| *s == DriveSource::Urdf));
}

#[test]
fn undeclared_namespace_prefixes_are_read_as_urdfdom_reads_them() {
    let links: Vec<String> = (0..2).map(|_| body()).collect();
    let tail = "<transmission name=\"t\"><type>SimpleTransmission</type><joint name=\"j2\"/>\
                <actuator name=\"a\"><drake:gear_ratio value=\"30\"/>\
                <drake:rotor_inertia value=\"1e-5\"/></actuator></transmission>\
                <xacro:macro name=\"m\"/>";
    let s = chain(&links, &[], tail);
    let r = Robot::from_urdf_str(&s).unwrap();
    assert_eq!(r.drive()[1].gear_ratio, 30.0);
    assert_eq!(r.drive()[1].rotor_inertia, 1e-5);
    let w: Vec<String> = r.warnings().iter().map(|w| w.to_string()).collect();
    assert_eq!(w.len(), 2, "{w:?}");
    assert!(
        w[0].contains("prefix drake is used but not declared"),
        "{w:?}"
    );
    assert!(w[1].contains("prefix xacro"), "{w:?}");
    // an undeclared prefix on an attribute, too
    let attr = s.replace("<link name=\"l1\">", "<link name=\"l1\" foo:bar=\"1\">");
    let r = Robot::from_urdf_str(&attr).unwrap();
    assert_eq!(r.warnings().len(), 3, "{:?}", r.warnings());
    // the line numbers are those of the file
    let bad = s.replace("<limit lower=\"-3\"", "<limit lower=\"x\"");
    let e = Robot::from_urdf_str(&bad).unwrap_err();
    assert!(matches!(e, ModelError::UrdfInvalid { line: 5, .. }), "{e}");
}

#[test]
fn an_unknown_lock_is_named_before_any_mimic() {
    let mimic = "<mimic joint=\"j1\"/>";
    let s = chain(&[body(), body()], &["", mimic], "");
    let e = Robot::from_urdf_str_locked(&s, &[("j_1", 0.0)]).unwrap_err();
    assert!(matches!(e, ModelError::UnknownLock { .. }), "{e}");
    assert!(
        e.to_string().contains("\"j_1\"") && e.to_string().contains("j1, j2"),
        "{e}"
    );
}

#[test]
fn a_json_model_takes_its_locks_before_the_joint_count_limit_too() {
    use zfd_core::{Inertial, MdhExtras, MdhJoint};
    let table: Vec<MdhJoint> = (1..=20)
        .map(|i| MdhJoint {
            name: format!("j{i}"),
            alpha: if i % 2 == 0 {
                std::f64::consts::FRAC_PI_2
            } else {
                0.0
            },
            a: 0.1,
            d: 0.05,
            theta_offset: 0.0,
            joint_type: None,
        })
        .collect();
    let links = vec![Inertial::new(1.0, [0.05, 0.0, 0.0], [0.01, 0.01, 0.01, 0.0, 0.0, 0.0]); 20];
    let e = Robot::from_mdh(
        "long",
        &table,
        &links,
        [0.0, 0.0, -9.81],
        MdhExtras::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, ModelError::UnsupportedDof { found: 20, .. }),
        "{e}"
    );
    let locks = [("j17", 0.0), ("j18", 0.2), ("j19", 0.0), ("j20", -0.1)];
    let r = Robot::from_mdh_locked(
        "long",
        &table,
        &links,
        [0.0, 0.0, -9.81],
        MdhExtras::default(),
        &locks,
    )
    .unwrap();
    assert_eq!(r.dof(), 16);
    assert!(r.mdh().is_none());
    assert!((r.total_mass() - 20.0).abs() < 1e-12);
}

/// zfd's `<zfd:motor>` (what `to_urdf` writes for the motors) is read back
/// into the model's motors; one without a required parameter is refused,
/// naming it and its line.
#[test]
fn zfd_motor_elements_are_read_and_checked() {
    let arm = zfd_core::Robot::paper_arm();
    let text = arm.to_urdf();
    let back = zfd_core::Robot::from_urdf_str(&text).unwrap();
    assert_eq!(back.motors(), arm.motors());
    assert_eq!(back.drive(), arm.drive());
    assert_eq!(back.encoder_counts_per_rev(), arm.encoder_counts_per_rev());
    assert_eq!(back.control_rate_hz(), arm.control_rate_hz());
    let broken = text.replacen(" rs=\"0.26\"", "", 1);
    assert_ne!(broken, text);
    let e = zfd_core::Robot::from_urdf_str(&broken)
        .unwrap_err()
        .to_string();
    assert!(e.contains("rs") && e.contains("line"), "{e}");
}
