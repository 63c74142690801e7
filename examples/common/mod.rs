//! The arms the Rust examples run on, from tests/data: the paper arm, the
//! UR10 with its drive data, the Panda with its fingers locked and drives
//! sized by `--drives auto`'s rule.

use std::path::Path;

use zfd_core::{DrivesFile, Robot};

/// `"ur10"`, `"panda"` (any case), or the paper arm for anything else.
pub fn robot(name: &str) -> Robot {
    let data = |f: &str| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(f)
    };
    match name.to_ascii_lowercase().as_str() {
        "ur10" => Robot::from_urdf_file(data("ur10_robot.urdf"))
            .unwrap()
            .with_drives_file(&DrivesFile::from_file(data("ur10.drives.json")).unwrap())
            .unwrap(),
        "panda" => {
            let lock = [("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0)];
            Robot::from_urdf_file_locked(data("panda.urdf"), &lock)
                .unwrap()
                .with_auto_drives()
                .unwrap()
                .0
        }
        _ => Robot::paper_arm(),
    }
}
