//! Every `zfd ... --help` (and `-h`) of every subcommand: it prints, exits 0,
//! and carries no backslash (the rustdoc escapes `\[` `\]` of a doc comment
//! would otherwise leak into clap's help text).

use std::process::Command;

fn help(path: &[String], flag: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(path)
        .arg(flag)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "zfd {} {flag}: {}",
        path.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 help")
}

/// The subcommands a help text lists under `Commands:` (`help` left out).
fn subcommands(text: &str) -> Vec<String> {
    text.lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next())
        .filter(|c| *c != "help")
        .map(str::to_string)
        .collect()
}

#[test]
fn no_help_text_has_a_backslash() {
    let mut todo = vec![Vec::<String>::new()];
    let mut seen = Vec::new();
    while let Some(path) = todo.pop() {
        let long = help(&path, "--help");
        let short = help(&path, "-h");
        for (flag, text) in [("--help", &long), ("-h", &short)] {
            assert!(
                !text.contains('\\'),
                "zfd {} {flag} has a backslash:\n{text}",
                path.join(" ")
            );
        }
        for c in subcommands(&long) {
            let mut p = path.clone();
            p.push(c);
            todo.push(p);
        }
        seen.push(path.join(" "));
    }
    // the walk reached every command, the nested ones included
    for cmd in [
        "",
        "simulate",
        "sweep",
        "scenarios",
        "model",
        "model show",
        "model export-urdf",
        "calibrate",
        "calibrate sweep",
        "calibrate identify",
        "calibrate excitation",
        "calibrate check",
        "log",
        "log recover",
    ] {
        assert!(
            seen.iter().any(|s| s == cmd),
            "not reached: {cmd:?} in {seen:?}"
        );
    }
}

#[test]
fn units_read_as_written() {
    let sim = help(&["simulate".into()], "--help");
    assert!(
        sim.contains("--duration <SECONDS>") && sim.contains("Simulated duration in seconds"),
        "{sim}"
    );
    let id = help(&["calibrate".into(), "identify".into()], "--help");
    assert!(id.contains("Smallest joint speed used [rad/s]"), "{id}");
    assert!(id.contains("Stribeck velocity [rad/s]"), "{id}");
}
