//! Compiles the log's message schemas (`proto/`: Foxglove's and zfd's own)
//! with `protox` (a protobuf compiler in Rust: no `protoc` needed) into
//!
//! * the Rust message types, by `prost-build` (`$OUT_DIR/foxglove.rs`,
//!   `$OUT_DIR/zfd.rs`, `$OUT_DIR/google.protobuf.rs`), and
//! * one `FileDescriptorSet` per logged message (`$OUT_DIR/<full name>.fds`:
//!   the message's file and every file it imports), the schema data that
//!   MCAP's protobuf profile and the Foxglove WebSocket protocol ask for.

use std::collections::BTreeSet;
use std::path::PathBuf;

use prost::Message as _;
use prost_types::{FileDescriptorProto, FileDescriptorSet};

/// The messages the log writes, by file.
const SCHEMAS: [(&str, &str); 7] = [
    ("foxglove/JointStates.proto", "foxglove.JointStates"),
    ("foxglove/FrameTransforms.proto", "foxglove.FrameTransforms"),
    (
        "foxglove/RobotDescription.proto",
        "foxglove.RobotDescription",
    ),
    ("zfd/JointEstimate.proto", "zfd.JointEstimate"),
    ("zfd/Compensator.proto", "zfd.Compensator"),
    ("zfd/Motors.proto", "zfd.Motors"),
    ("zfd/Operator.proto", "zfd.Operator"),
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto");
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    let files: Vec<&str> = SCHEMAS.iter().map(|(f, _)| *f).collect();
    let fds = protox::compile(&files, ["proto"])?;
    for (file, name) in SCHEMAS {
        let set = closure(&fds, file);
        std::fs::write(out.join(format!("{name}.fds")), set.encode_to_vec())?;
    }
    prost_build::Config::new().out_dir(&out).compile_fds(fds)?;
    Ok(())
}

/// `file` and every file it imports, imports first (the order protoc's
/// `--include_imports` writes).
fn closure(fds: &FileDescriptorSet, file: &str) -> FileDescriptorSet {
    fn visit(
        fds: &FileDescriptorSet,
        name: &str,
        seen: &mut BTreeSet<String>,
        out: &mut Vec<FileDescriptorProto>,
    ) {
        if !seen.insert(name.to_string()) {
            return;
        }
        let f = fds
            .file
            .iter()
            .find(|f| f.name() == name)
            .unwrap_or_else(|| panic!("{name}: not compiled"));
        for dep in &f.dependency {
            visit(fds, dep, seen, out);
        }
        let mut f = f.clone();
        // comments and positions are not schema: leave them out of the log
        f.source_code_info = None;
        out.push(f);
    }
    let mut out = Vec::new();
    visit(fds, file, &mut BTreeSet::new(), &mut out);
    FileDescriptorSet { file: out }
}
