//! The robots the integration tests run besides the paper arm: the stock
//! UR10 with its drives file and the Panda with locked fingers and auto
//! drives (example-robot-data, BSD; the licence is in tests/data).
#![allow(dead_code)] // each test file uses what it needs

use std::path::{Path, PathBuf};

use zfd_core::{DrivesFile, Robot};

/// A file of tests/data.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The Panda, fingers locked at 0, drives sized from the arm.
pub fn panda() -> Robot {
    let lock = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
    Robot::from_urdf_file_locked(data("panda.urdf"), &lock)
        .unwrap()
        .with_auto_drives()
        .unwrap()
        .0
}

/// The UR10 with tests/data/ur10.drives.json.
pub fn ur10() -> Robot {
    Robot::from_urdf_file(data("ur10_robot.urdf"))
        .unwrap()
        .with_drives_file(&DrivesFile::from_file(data("ur10.drives.json")).unwrap())
        .unwrap()
}
