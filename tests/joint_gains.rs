//! Per-joint gains (issue 16, item 5): `--coulomb-gain 1,1.5,1,1,1,1` and
//! the like, one value per joint, on the paper arm, the UR10 and the Panda.

use std::path::{Path, PathBuf};

use zfd::{run, OptionsError, PerJoint, SimOptions, Summary};
use zfd_core::{Compensator, DrivesFile, Gains, Mode, Robot};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn arms() -> Vec<(&'static str, Robot)> {
    let ur10 = Robot::from_urdf_file(data("ur10_robot.urdf"))
        .unwrap()
        .with_drives_file(&DrivesFile::from_file(data("ur10.drives.json")).unwrap())
        .unwrap();
    let lock = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
    let panda = Robot::from_urdf_file_locked(data("panda.urdf"), &lock)
        .unwrap()
        .with_auto_drives()
        .unwrap()
        .0;
    vec![
        ("paper arm", Robot::paper_arm()),
        ("UR10", ur10),
        ("Panda", panda),
    ]
}

fn summary(robot: &Robot, opts: &SimOptions) -> Summary {
    let cfg = opts.to_config(robot.clone()).unwrap();
    let mut s = run(&cfg, None, None).unwrap().summary;
    s.wall_time_s = 0.0;
    s.realtime_factor = 0.0;
    s
}

fn drag_release(coulomb: Option<PerJoint>) -> SimOptions {
    SimOptions {
        scenario: "drag-release".into(),
        duration: Some(1.5),
        coulomb_gain: coulomb,
        ..SimOptions::default()
    }
}

/// A list of equal values is the single value, bit for bit; a list that
/// sets one joint apart changes the run.
#[test]
fn a_list_of_one_value_is_that_value_and_one_joint_apart_is_not() {
    for (label, robot) in arms() {
        let n = robot.dof();
        let one = summary(&robot, &drag_release(Some(PerJoint::All(1.2))));
        let list = summary(&robot, &drag_release(Some(PerJoint::Each(vec![1.2; n]))));
        assert_eq!(one, list, "{label}");
        let mut v = vec![1.0; n];
        v[1] = 1.2;
        let apart = summary(&robot, &drag_release(Some(PerJoint::Each(v))));
        let plain = summary(&robot, &drag_release(None));
        println!(
            "{label}: drag-release effort rms, every joint 1.2: {:?}; joint 2 only: {:?}; none: {:?}",
            one.effort_rms, apart.effort_rms, plain.effort_rms
        );
        assert_ne!(apart, one, "{label}");
        assert_ne!(apart, plain, "{label}");
    }
}

/// The compensator scales each joint's terms by its own gains.
#[test]
fn the_compensator_applies_each_joints_gains() {
    let robot = Robot::paper_arm();
    let n = robot.dof();
    let (q, qd, qdd) = ([0.1, 0.5, -0.4, 0.2, 0.3, 0.1], [0.2; 6], [0.5; 6]);
    let mut base = Compensator::new(&robot, Mode::Full);
    let t1 = base.compute(&q, &qd, &qdd).unwrap().clone();
    let mut gains = vec![Gains::for_mode(Mode::Full); n];
    gains[1].coulomb = 2.0;
    gains[2].gravity = 0.5;
    let mut c = Compensator::new(&robot, Mode::Full)
        .with_joint_gains(&gains)
        .unwrap();
    let t2 = c.compute(&q, &qd, &qdd).unwrap();
    assert_eq!(t2.coulomb[1], 2.0 * t1.coulomb[1]);
    assert_eq!(t2.gravity[2], 0.5 * t1.gravity[2]);
    for j in [0, 3, 4, 5] {
        assert_eq!(t2.tau_motor[j], t1.tau_motor[j], "joint {j}");
    }
    assert_eq!(c.joint_gains()[1].coulomb, 2.0);
    assert!(Compensator::new(&robot, Mode::Full)
        .with_joint_gains(&gains[..3])
        .is_err());
}

/// Refused with the option's name: a list of the wrong length, a NaN or
/// negative entry, text that is not numbers (the CLI's parser).
#[test]
fn bad_lists_are_refused() {
    let robot = Robot::paper_arm();
    let e = drag_release(Some(PerJoint::Each(vec![1.0, 2.0])))
        .to_config(robot.clone())
        .unwrap_err();
    assert_eq!(
        e,
        OptionsError::PerJointLength {
            what: "coulomb_gain",
            expected: 6,
            found: 2
        }
    );
    for bad in [f64::NAN, -0.5, f64::INFINITY] {
        let mut v = vec![1.0; 6];
        v[3] = bad;
        let e = drag_release(Some(PerJoint::Each(v)))
            .to_config(robot.clone())
            .unwrap_err();
        assert!(
            matches!(
                e,
                OptionsError::OutOfRange {
                    what: "coulomb_gain",
                    ..
                }
            ),
            "{e}"
        );
    }
    assert!("1,x".parse::<PerJoint>().is_err());
    assert_eq!("1.5".parse::<PerJoint>(), Ok(PerJoint::All(1.5)));
    assert_eq!(
        "1, 2".parse::<PerJoint>(),
        Ok(PerJoint::Each(vec![1.0, 2.0]))
    );
}
