//! `zfd sweep GRID` (issue 19): a grid, a list or random draws over any
//! simulate option, one CSV row per run with its options and its summary;
//! the same CSV for the same file whatever the threads; hostile GRID files
//! refused with one line naming the key and no file written; and `zfd
//! calibrate sweep`, now a preset of the sweep engine, writing the CSVs it
//! wrote before it (tests/data/sweep, written at 6ea63a0).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn zfd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs")
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).unwrap()
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/sweep")
        .join(name)
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// The CSV's rows as maps of column to cell.
fn rows(csv_text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_reader(csv_text.as_bytes());
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            head.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn calibrate_sweep_csv_is_byte_for_byte_what_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str]); 2] = [
        (
            "calibrate-sweep-full.csv",
            &[
                "--joint",
                "2",
                "--coulomb",
                "0.5:1.5:0.5",
                "--viscous",
                "0.5:1:0.5",
            ],
        ),
        (
            "calibrate-sweep-gf-j3.csv",
            &[
                "--joint",
                "3",
                "--mode",
                "gravity-friction",
                "--ideal-sensors",
                "--seed",
                "4",
                "--coulomb",
                "0:2:1",
                "--viscous",
                "1",
            ],
        ),
    ];
    for (name, args) in cases {
        let out = dir.path().join(name);
        let mut a = vec!["calibrate", "sweep"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["--out", out.to_str().unwrap()]);
        ok(&zfd(&a));
        assert_eq!(
            std::fs::read(&out).unwrap(),
            std::fs::read(data(name)).unwrap(),
            "{name} differs from the CSV written before the sweep engine"
        );
    }
}

/// A grid over two options: every combination, the first option
/// outermost; the options and the summary in each row, the summary the
/// one `zfd simulate --json` prints for the same options.
#[test]
fn grid_over_two_options_writes_the_expected_rows() {
    let dir = tempfile::tempdir().unwrap();
    let grid = write(
        dir.path(),
        "g.toml",
        "scenario = \"drag-release\"\nduration = 0.6\n[grid]\ncoulomb_gain = [0.5, 1.0, 1.5]\nviscous_gain = [0.5, 1.0]\n",
    );
    let out = dir.path().join("r.csv");
    let text = ok(&zfd(&["sweep", &grid, "--out", out.to_str().unwrap()]));
    assert!(
        text.starts_with("zfd sweep: 6 runs (grid) in ") && text.contains("runs/s"),
        "{text}"
    );
    let csv_text = std::fs::read_to_string(&out).unwrap();
    assert!(csv_text.starts_with("run,scenario,duration,coulomb_gain,viscous_gain,"));
    let r = rows(&csv_text);
    let pairs: Vec<(&str, &str)> = r
        .iter()
        .map(|x| (x["coulomb_gain"].as_str(), x["viscous_gain"].as_str()))
        .collect();
    assert_eq!(
        pairs,
        [
            ("0.5", "0.5"),
            ("0.5", "1.0"),
            ("1.0", "0.5"),
            ("1.0", "1.0"),
            ("1.5", "0.5"),
            ("1.5", "1.0")
        ]
    );
    assert!(r
        .iter()
        .all(|x| x["scenario"] == "drag-release" && x["ticks"] == "6000"));
    assert!(!csv_text.contains("wall_time_s"));
    // row 3 is simulate's run with the same options
    let sim = ok(&zfd(&[
        "simulate",
        "--scenario",
        "drag-release",
        "--duration",
        "0.6",
        "--coulomb-gain",
        "1",
        "--viscous-gain",
        "1",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&sim).unwrap();
    for key in [
        "effort_rms",
        "effort_peak",
        "target_error_max",
        "operator_energy_j",
    ] {
        assert_eq!(
            r[3][key].parse::<f64>().unwrap(),
            v[key].as_f64().unwrap(),
            "{key}"
        );
    }
    assert_eq!(
        serde_json::from_str::<serde_json::Value>(&r[3]["final_q"]).unwrap(),
        v["final_q"]
    );
    // one thread or all: the same file, and the same again on stdout
    let again = ok(&zfd(&["sweep", &grid, "--threads", "1"]));
    assert_eq!(again, csv_text);
}

/// The JSON form of a file is the TOML form; a list over stock URDF arms
/// (the UR10 with its drives file, the Panda sized with its fingers
/// locked); random draws are the same from the same seed.
#[test]
fn json_list_over_robots_and_random_draws() {
    let dir = tempfile::tempdir().unwrap();
    let toml_grid = write(
        dir.path(),
        "arms.toml",
        r#"scenario = "hold"
duration = 0.3
[[list]]
robot = "paper-arm"
[[list]]
robot = { model = "tests/data/ur10_robot.urdf", drives = "tests/data/ur10.drives.json" }
mode = "gravity-friction"
[[list]]
robot = { model = "tests/data/panda.urdf", drives = "auto", lock = { panda_finger_joint1 = 0.0, panda_finger_joint2 = 0.0 } }
"#,
    );
    let json_grid = write(
        dir.path(),
        "arms.json",
        r#"{"scenario": "hold", "duration": 0.3, "list": [
  {"robot": "paper-arm"},
  {"robot": {"model": "tests/data/ur10_robot.urdf", "drives": "tests/data/ur10.drives.json"}, "mode": "gravity-friction"},
  {"robot": {"model": "tests/data/panda.urdf", "drives": "auto", "lock": {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}}}
]}"#,
    );
    let a = ok(&zfd(&["sweep", &toml_grid]));
    let b = ok(&zfd(&["sweep", &json_grid]));
    assert_eq!(a, b);
    let r = rows(&a);
    let dofs: Vec<usize> = r
        .iter()
        .map(|x| {
            serde_json::from_str::<Vec<f64>>(&x["final_q"])
                .unwrap()
                .len()
        })
        .collect();
    assert_eq!(dofs, [6, 6, 7]);
    assert_eq!(r[1]["mode"], "gravity-friction");
    assert_eq!(r[2]["mode"], "", "the list's own options only where given");

    let rnd = write(
        dir.path(),
        "mc.toml",
        "scenario = \"drag-release\"\nduration = 0.4\n[random]\nruns = 5\nseed = 7\n[random.draw]\nfriction_spread = { uniform = [0.0, 0.3] }\npayload = { uniform = [0.0, 2.0] }\nseed = { integers = [0, 1000] }\nmode = { choice = [\"full\", \"gravity-friction\"] }\n",
    );
    let x = ok(&zfd(&["sweep", &rnd]));
    assert_eq!(x, ok(&zfd(&["sweep", &rnd])));
    let r = rows(&x);
    assert_eq!(r.len(), 5);
    for row in &r {
        let s: f64 = row["friction_spread"].parse().unwrap();
        let m: f64 = row["payload"].parse().unwrap();
        let seed: u64 = row["seed"].parse().unwrap();
        assert!((0.0..0.3).contains(&s) && (0.0..2.0).contains(&m) && seed <= 1000);
        assert!(["full", "gravity-friction"].contains(&row["mode"].as_str()));
    }
}

/// Hostile GRID files: one line on stderr naming the key (or the run) and
/// the value, exit 2, nothing run, no CSV written.
#[test]
fn hostile_grids_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str)] = &[
        ("unknown.toml", "[grid]\ncolomb_gain = [1.0]\n", "grid.colomb_gain: not a simulate option"),
        ("type.toml", "[grid]\nseed = [\"one\"]\n", "grid.seed: expected a whole number, got the string \"one\""),
        ("empty.toml", "[grid]\ncoulomb_gain = []\n", "no runs: grid.coulomb_gain is an empty array"),
        ("nogrid.toml", "scenario = \"hold\"\n", "nothing to sweep"),
        ("nan.toml", "[grid]\nmass_scale = [1.0, nan]\n", "grid.mass_scale = NaN: not a finite number"),
        (
            "huge.toml",
            "[grid]\nseed = [1,2,3,4,5,6,7,8,9,10]\nmass_scale = [1,2,3,4,5,6,7,8,9,10]\nfriction_scale = [1,2,3,4,5,6,7,8,9,10]\nduration = [1,2,3,4,5,6,7,8,9,10]\nsubsteps = [1,2,3,4,5,6,7,8,9,10]\nfriction_spread = [0, 0.1]\n",
            "200000 runs: a sweep takes at most 100000",
        ),
        ("robot.toml", "[grid]\nrobot = [\"paper-arm\", \"no/such/arm.urdf\"]\n", "run 1 (robot = \"no/such/arm.urdf\"): --robot no/such/arm.urdf"),
        ("range.toml", "[grid]\ncoulomb_gain = [1.0, -1.0]\n", "run 1 (coulomb_gain = -1.0): coulomb_gain must be >= 0, got -1"),
        ("joints.toml", "coulomb_gain = [1.0, 1.0]\n[grid]\nseed = [0]\n", "coulomb_gain: 2 values for a robot of 6 joints"),
        ("scenario.toml", "scenario = \"drag-j7\"\n[grid]\nseed = [0]\n", "scenario = \"drag-j7\": unknown scenario"),
        ("realtime.toml", "realtime = true\n[grid]\nseed = [0]\n", "realtime: not a sweep option"),
        ("two.toml", "[grid]\nseed = [0]\n[random]\nruns = 2\n", "a file has one of grid, list and random"),
        ("draw.toml", "[random]\nruns = 2\n[random.draw]\nseed = { uniform = [0, 9] }\n", "random.draw.seed: expected whole numbers"),
        ("null.json", "{\"grid\": {\"seed\": [0, null]}}", "null is no value here"),
        ("broken.toml", "[grid\nseed = [0]\n", "TOML, line 1"),
        ("grid.yaml", "grid: {}\n", "a GRID file is a .toml or a .json file"),
    ];
    for (name, text, words) in cases {
        let g = write(dir.path(), name, text);
        let out_csv = dir.path().join(format!("{name}.csv"));
        let out = zfd(&["sweep", &g, "--out", out_csv.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with("zfd: error: ") && err.contains(words),
            "{name}: {err}"
        );
        assert!(!out_csv.exists(), "{name}: a CSV was written");
    }
    let out = zfd(&["sweep", "no/such/grid.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let out = zfd(&[
        "sweep",
        &write(dir.path(), "ok.toml", "[grid]\nseed = [0]\n"),
        "--out",
        "no/such/dir/r.csv",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not exist"));
}

#[test]
fn help_shows_a_grid_file() {
    let h = ok(&zfd(&["sweep", "--help"]));
    for words in [
        "[grid]",
        "[[list]]",
        "[random.draw]",
        "docs/sweeps.md",
        "--threads",
    ] {
        assert!(h.contains(words), "{words} missing from zfd sweep --help");
    }
}

/// The GRID files of examples/grids are valid: every run's configuration
/// checks (`--dry-run` runs nothing).
#[test]
fn the_example_grids_check() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/grids");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = ok(&zfd(&["sweep", p.to_str().unwrap(), "--dry-run"]));
            assert!(text.contains("every configuration checked"), "{text}");
            n += 1;
        }
    }
    assert!(n >= 4);
}

/// Per-joint gains in a grid: each value a list of one gain per joint,
/// the run `zfd simulate --coulomb-gain 1,1.5,1,1,1,1` makes.
#[test]
fn per_joint_gains_in_a_grid() {
    let dir = tempfile::tempdir().unwrap();
    let grid = write(
        dir.path(),
        "pj.toml",
        "scenario = \"drag-release\"\nduration = 0.6\n[grid]\ncoulomb_gain = [[1, 0.5, 1, 1, 1, 1], [1, 1.5, 1, 1, 1, 1]]\n",
    );
    let r = rows(&ok(&zfd(&["sweep", &grid])));
    assert_eq!(r[1]["coulomb_gain"], "[1,1.5,1,1,1,1]");
    let sim = ok(&zfd(&[
        "simulate",
        "--scenario",
        "drag-release",
        "--duration",
        "0.6",
        "--coulomb-gain",
        "1,1.5,1,1,1,1",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_str(&sim).unwrap();
    assert_eq!(
        r[1]["effort_rms"].parse::<f64>().unwrap(),
        v["effort_rms"].as_f64().unwrap()
    );
    assert_ne!(r[0]["effort_rms"], r[1]["effort_rms"]);
}
