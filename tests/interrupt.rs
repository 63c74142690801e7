//! Ctrl-C during `zfd simulate`: SIGINT and SIGTERM stop a long run, which
//! finishes its log (renamed from `.partial`, status `interrupted`, with
//! its summary; readable by `read_log`) and exits with 130 within a second
//! of the signal, with or without `--out`, paced (`--realtime`) or not.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A fresh directory for one test.
fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("interrupt-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts")
}

/// Sends `sig` to the child.
#[allow(unsafe_code)]
fn signal(child: &Child, sig: libc::c_int) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on the pid of a child not yet waited for (it cannot
    // have been reused); no memory is touched.
    let r = unsafe { libc::kill(pid, sig) };
    assert_eq!(r, 0, "kill: {}", std::io::Error::last_os_error());
}

/// Waits until `ready` holds (the run is under way), at most 20 s, then
/// another 0.3 s.
fn wait_for(ready: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the run did not start"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
}

/// Signals the child and waits for its exit: its output and the time from
/// the signal to the exit.
fn interrupt(mut child: Child, sig: libc::c_int) -> (std::process::Output, Duration) {
    signal(&child, sig);
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("no exit 30 s after the signal");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let took = t0.elapsed();
    (child.wait_with_output().unwrap(), took)
}

/// A 600 s run with `--out`, signalled once its log is under way.
fn logged_run_stopped_by(sig: libc::c_int, name: &str) {
    let dir = tmp_dir(name);
    let path = dir.join("long.mcap");
    let partial = dir.join("long.mcap.partial");
    let child = start(&[
        "simulate",
        "--duration",
        "600",
        "--out",
        path.to_str().unwrap(),
    ]);
    wait_for(|| partial.exists());
    let (out, took) = interrupt(child, sig);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        took < Duration::from_secs(1),
        "exit {took:?} after the signal"
    );
    assert!(
        stderr.contains(&format!("zfd: interrupted by {name} at t = ")),
        "{stderr}"
    );
    assert!(stderr.contains("holds the run so far"), "{stderr}");
    assert!(path.exists() && !partial.exists(), "{:?}", dir.read_dir());
    let log = zfd::read_log(&path).expect("a finished, readable log");
    assert_eq!(log.run["status"], "interrupted");
    let summary: serde_json::Value =
        serde_json::from_str(log.summary_json.as_deref().expect("a summary")).unwrap();
    assert_eq!(summary["interrupted"], true);
    assert_eq!(summary["reached_target"], false);
    assert_eq!(summary["stopped_by"], "interrupted");
    let ticks = summary["ticks"].as_u64().unwrap();
    assert!(ticks > 0 && ticks < 6_000_000, "{ticks}");
    // every tick run is in the log, and the summary says how many
    assert_eq!(log.records.len() as u64, ticks);
    assert_eq!(log.run["ticks_logged"], ticks.to_string());
    // the text summary went out as well
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("reached target        NO (stopped: interrupted)"),
        "{stdout}"
    );
    // the file has its summary section: the mcap crate's indexed reader
    let data = std::fs::read(&path).unwrap();
    let s = mcap::Summary::read(&data)
        .unwrap()
        .expect("summary section");
    assert!(!s.chunk_indexes.is_empty());
}

#[test]
fn sigint_finishes_the_log_and_exits_130_within_a_second() {
    logged_run_stopped_by(libc::SIGINT, "SIGINT");
}

#[test]
fn sigterm_finishes_the_log_and_exits_130_within_a_second() {
    logged_run_stopped_by(libc::SIGTERM, "SIGTERM");
}

/// Without `--out`, paced to the wall clock: the metrics so far (JSON,
/// marked interrupted), exit 130.
#[test]
fn sigint_stops_a_realtime_run_without_a_log() {
    let child = start(&["simulate", "--duration", "600", "--realtime", "--json"]);
    let t0 = Instant::now();
    wait_for(|| t0.elapsed() > Duration::from_millis(500));
    let (out, took) = interrupt(child, libc::SIGINT);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        took < Duration::from_secs(1),
        "exit {took:?} after the signal"
    );
    assert!(
        stderr.contains("the metrics cover the run so far"),
        "{stderr}"
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["interrupted"], true);
    assert_eq!(v["reached_target"], false);
    assert_eq!(v["stopped_by"], "interrupted");
    // paced at 10 kHz: about 0.8 s simulated, far from the 600 asked for
    let t = v["duration_s"].as_f64().unwrap();
    assert!(t > 0.0 && t < 60.0, "{t}");
    assert!(v.get("realtime").is_some());
}

/// A run that completes says nothing of interruptions.
#[test]
fn a_completed_run_is_not_marked() {
    let out = Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args([
            "simulate",
            "--scenario",
            "hold",
            "--duration",
            "0.2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v.get("interrupted").is_none(), "{v}");
}

/// `zfd calibrate payload --log`: Ctrl-C stops the wizard, finishes its
/// log (status `interrupted`), writes no `--out`, exits 130.
#[test]
fn sigint_stops_the_payload_wizard_and_finishes_its_log() {
    let dir = tmp_dir("payload");
    let log = dir.join("wizard.mcap");
    let partial = dir.join("wizard.mcap.partial");
    let tool = dir.join("tool.json");
    let child = start(&[
        "calibrate",
        "payload",
        "--payload",
        "2.0@0,0,0.05",
        "--log",
        log.to_str().unwrap(),
        "--out",
        tool.to_str().unwrap(),
    ]);
    wait_for(|| partial.exists());
    let (out, took) = interrupt(child, libc::SIGINT);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        took < Duration::from_secs(1),
        "exit {took:?} after the signal"
    );
    assert!(
        stderr.starts_with("zfd: interrupted by SIGINT at t = "),
        "{stderr}"
    );
    assert!(!tool.exists() && !partial.exists());
    let l = zfd::read_log(&log).expect("a finished log");
    assert_eq!(l.run["status"], "interrupted");
}

/// The library's side: a run whose flag is raised stops at its first check
/// (tick 16) and returns its output so far, marked; a flag never raised
/// changes nothing.
#[test]
fn a_raised_stop_flag_stops_a_run_and_marks_its_summary() {
    let mut cfg = zfd::SimConfig::new(zfd::ScenarioKind::Hold);
    cfg.duration = 0.5;
    cfg.trace_decimate = 1;
    let plain = zfd::run(&cfg, None, None).unwrap().summary;
    let flag = zfd::StopFlag::new();
    cfg.stop = Some(flag.clone());
    let mut unraised = zfd::run(&cfg, None, None).unwrap().summary;
    unraised.wall_time_s = plain.wall_time_s;
    unraised.realtime_factor = plain.realtime_factor;
    assert_eq!(unraised, plain);
    assert!(plain.reached_target && !plain.interrupted);
    flag.request();
    let out = zfd::run(&cfg, None, None).unwrap();
    let s = &out.summary;
    assert!(s.interrupted && !s.reached_target);
    assert_eq!(
        s.stopped_by.as_deref(),
        Some(zfd::interrupt::STOPPED_BY_INTERRUPT)
    );
    assert_eq!((s.ticks, out.trace.len()), (16, 16));
    assert!((s.duration_s - 16e-4).abs() < 1e-12, "{}", s.duration_s);
}
