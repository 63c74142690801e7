//! The CLI with URDF robots: hostile files give one `zfd: error:` line and
//! exit code 2 within 10 s, warnings are `zfd: warning:` lines on stderr,
//! `--lock` applies before the joint-count limit, and the exported paper
//! arm keeps its gear ratios.

use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn zfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .expect("runs")
}

fn temp(name: &str, text: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("zfd-cli-{}-{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn hostile_urdfs_give_one_error_line_and_exit_2_within_10_s() {
    let deep = format!(
        "<robot>{}{}</robot>",
        "<a>".repeat(13_000),
        "</a>".repeat(13_000)
    );
    let mut links = String::from("<robot name=\"r\">\n");
    let mut i = 0;
    while links.len() < 10_000_000 {
        links.push_str(&format!("<link name=\"l{i}\"/>\n"));
        i += 1;
    }
    links.push_str("</robot>\n");
    for (name, text) in [("deep.urdf", deep), ("links.urdf", links)] {
        let p = temp(name, &text);
        let t = Instant::now();
        let o = zfd(&["model", "show", "--robot", p.to_str().unwrap()]);
        let _ = std::fs::remove_file(&p);
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "{name}: {:?}",
            t.elapsed()
        );
        assert_eq!(o.status.code(), Some(2), "{name}");
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "{name}: {e}");
        assert!(e.starts_with("zfd: error: "), "{name}: {e}");
        assert!(e.len() < 600, "{name}: {} bytes", e.len());
    }
}

fn chain(n: usize, izz: f64) -> String {
    let mut s = String::from("<robot name=\"c\"><link name=\"l0\"/>\n");
    for i in 1..=n {
        s.push_str(&format!(
            "<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" \
             ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"{izz}\"/></inertial></link>\
             <joint name=\"j{i}\" type=\"continuous\"><parent link=\"l{}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 0.1\"/><axis xyz=\"0 1 0\"/></joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

#[test]
fn warnings_are_printed_and_locks_come_before_the_joint_limit() {
    // a rounding-level triangle violation: loads, with one warning per link
    let p = temp("round.urdf", &chain(2, 0.02 * (1.0 + 2e-4)));
    let o = zfd(&["model", "show", "--robot", p.to_str().unwrap()]);
    let _ = std::fs::remove_file(&p);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(
        e.lines()
            .filter(|l| l.starts_with("zfd: warning: "))
            .count(),
        2,
        "{e}"
    );
    assert!(e.contains("link l1: principal moments"), "{e}");
    // 20 joints: refused; with 4 locked: 16
    let p = temp("twenty.urdf", &chain(20, 0.01));
    let path = p.to_str().unwrap();
    let o = zfd(&["model", "show", "--robot", path]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("this one has 20"), "{}", stderr(&o));
    let o = zfd(&[
        "model",
        "show",
        "--robot",
        path,
        "--lock",
        "j17=0,j18=0.1,j19=0,j20=0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(": 16 joints"));
    let o = zfd(&["model", "show", "--robot", path, "--lock", "j21=0"]);
    let _ = std::fs::remove_file(&p);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cannot lock joint \"j21\""),
        "{}",
        stderr(&o)
    );
}

#[test]
fn the_exported_paper_arm_keeps_its_gear_ratios() {
    let p = std::env::temp_dir().join(format!("zfd-cli-{}-arm.urdf", std::process::id()));
    let o = zfd(&["model", "export-urdf", "--out", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = zfd(&["model", "show", "--robot", p.to_str().unwrap()]);
    let _ = std::fs::remove_file(&p);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.trim_start().starts_with("joint"))
        .collect();
    assert_eq!(rows.len(), 7, "{out}"); // the header and six joints
    for r in &rows[1..] {
        assert!(r.contains(" 101.0 "), "{r}");
    }
}

#[test]
fn a_json_model_takes_its_locks_before_the_joint_limit() {
    let mut m = zfd_core::Robot::paper_arm().to_model_file();
    let (j, l) = (m.joints.clone(), m.links.clone());
    for k in 0..14 {
        let mut jk = j[k % 6].clone();
        jk.name = format!("extra{k}");
        m.joints.push(jk);
        m.links.push(l[k % 6].clone());
    }
    (m.limits, m.friction, m.drive, m.motors) = (None, None, None, None);
    let p = temp("twenty.json", &m.to_json_string());
    let path = p.to_str().unwrap();
    let o = zfd(&["model", "show", "--robot", path]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("this one has 20"), "{}", stderr(&o));
    let o = zfd(&[
        "model",
        "show",
        "--robot",
        path,
        "--lock",
        "extra10=0,extra11=0,extra12=0,extra13=0.3",
    ]);
    let _ = std::fs::remove_file(&p);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains(": 16 joints"));
}
