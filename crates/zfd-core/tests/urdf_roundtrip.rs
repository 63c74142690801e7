//! `to_urdf` writes what the reader reads: export -> import keeps the
//! drives (gear ratio, rotor inertia), friction and limits, and the
//! dynamics to the last bit, for the MDH-built paper arm and for a URDF
//! model (each joint's `rpy` is written back as it was read).

use zfd_core::{mass_matrix, rnea, DriveSource, JointFriction, Robot, Workspace, DRAKE_NAMESPACE};

/// Deterministic states in [-2, 2): an LCG (no rand dependency needed).
fn states(n: usize, dof: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut x = seed;
    let mut next = move || {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    };
    (0..n).map(|_| (0..dof).map(|_| next()).collect()).collect()
}

/// Same dynamics, bit for bit, on 50 random states.
fn same_dynamics(a: &Robot, b: &Robot) {
    assert_eq!(a.dof(), b.dof());
    let n = a.dof();
    let (mut wa, mut wb) = (Workspace::new(a), Workspace::new(b));
    let s = states(150, n, 7);
    for k in 0..50 {
        let (q, qd, qdd) = (&s[3 * k], &s[3 * k + 1], &s[3 * k + 2]);
        let ta = rnea(a, &mut wa, q, qd, qdd).unwrap().clone();
        let tb = rnea(b, &mut wb, q, qd, qdd).unwrap().clone();
        assert_eq!(ta, tb, "rnea at state {k}");
        let ha = mass_matrix(a, &mut wa, q).unwrap().clone();
        let hb = mass_matrix(b, &mut wb, q).unwrap().clone();
        assert_eq!(ha, hb, "mass matrix at state {k}");
    }
    assert_eq!(a.armature(), b.armature());
    assert_eq!(a.limits(), b.limits());
}

#[test]
fn the_paper_arm_round_trips_with_its_drives() {
    let arm = Robot::paper_arm();
    let text = arm.to_urdf();
    assert!(text.contains(&format!("xmlns:drake=\"{DRAKE_NAMESPACE}\"")));
    assert!(text.contains("<mechanicalReduction>101</mechanicalReduction>"));
    let back = Robot::from_urdf_str(&text).unwrap();
    assert!(back.warnings().is_empty(), "{:?}", back.warnings());
    for (d0, d1) in arm.drive().iter().zip(back.drive()) {
        assert_eq!(d1.gear_ratio, 101.0);
        assert_eq!(d0.gear_ratio, d1.gear_ratio);
        assert_eq!(d0.rotor_inertia, d1.rotor_inertia);
    }
    assert!(back.drive_source().iter().all(|s| *s == DriveSource::Urdf));
    let f0: Vec<(f64, f64)> = arm
        .friction()
        .iter()
        .map(|f| (f.viscous, f.coulomb_positive))
        .collect();
    let f1: Vec<(f64, f64)> = back
        .friction()
        .iter()
        .map(|f| (f.viscous, f.coulomb_positive))
        .collect();
    assert_eq!(f0, f1);
    same_dynamics(&arm, &back);
    // and once more: the second export is the first
    assert_eq!(back.to_urdf(), text.replace(arm.name(), back.name()));
}

#[test]
fn a_urdf_model_round_trips_to_the_last_bit() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/data/ur5_robot.urdf"
    );
    let ur5 = Robot::from_urdf_file(path).unwrap();
    // give it drives and friction, so that the export has them to write
    let drives: Vec<_> = (0..ur5.dof())
        .map(|i| zfd_core::DriveTrain {
            gear_ratio: 100.0 + i as f64,
            rotor_inertia: 1e-5 * (i + 1) as f64,
            motor: None,
        })
        .collect();
    let fr: Vec<_> = (0..ur5.dof())
        .map(|i| JointFriction::new(0.1 * i as f64, 0.3 + 0.01 * i as f64))
        .collect();
    let ur5 = ur5.with_drive(&drives).unwrap().with_friction(&fr).unwrap();
    let text = ur5.to_urdf();
    let back = Robot::from_urdf_str(&text).unwrap();
    same_dynamics(&ur5, &back);
    assert_eq!(back.drive(), ur5.drive());
    assert_eq!(back.friction(), ur5.friction());
    assert_eq!(back.to_urdf(), text);
    // a placeholder drive writes no transmission (it would come back as data)
    let n = ur5.dof();
    let plain = ur5
        .with_drive_from(
            &vec![zfd_core::DriveTrain::default(); n],
            DriveSource::Placeholder,
        )
        .unwrap();
    let t = plain.to_urdf();
    assert!(!t.contains("<transmission"), "{t}");
    let back = Robot::from_urdf_str(&t).unwrap();
    assert!(back
        .drive_source()
        .iter()
        .all(|s| *s == DriveSource::Placeholder));
    same_dynamics(&plain, &back);
}

#[test]
fn a_locked_model_exports_its_locked_joints_as_fixed() {
    let arm = Robot::paper_arm()
        .with_locked_joints(&[("joint6", 0.4)])
        .unwrap();
    let back = Robot::from_urdf_str(&arm.to_urdf()).unwrap();
    assert_eq!(back.dof(), 5);
    let (mut wa, mut wb) = (Workspace::new(&arm), Workspace::new(&back));
    for s in states(20, 5, 3) {
        let ta = rnea(&arm, &mut wa, &s, &s, &s).unwrap().clone();
        let tb = rnea(&back, &mut wb, &s, &s, &s).unwrap().clone();
        // the locked rotation goes through rpy: equal to rounding
        let d = (ta - tb).amax();
        assert!(d < 1e-12, "{d}");
    }
}
