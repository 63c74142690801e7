//! `zfd sweep GRID`: many `zfd simulate` runs over a grid, a list or
//! random draws of any simulate option (the library's `zfd::Grid`), every
//! run's configuration checked before the first runs, then all of them in
//! parallel with a progress bar; one CSV row per run with its options and
//! its summary.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;

use crate::cli::{self, Error};

const AFTER_HELP: &str = "\
GRID is a TOML (or JSON) file: the options every run shares at the top, and one
section that gives the runs. Its keys are zfd.simulate's (the simulate flags in
snake_case): scenario, mode, duration, seed, robot, drives, lock, plant,
ideal_sensors, coulomb_gain, viscous_gain, gravity_gain, inertia_gain (a number,
or a list of one per joint), mass_scale, friction_scale, friction_spread,
payload (\"2.0@0,0,0.05\", a mass in kg, or {mass, com, inertia}), tool,
stribeck_ratio, hand_inertia, load_friction, thermal, thermal_speedup,
startup_comp, startup_amplitude, estimator, substeps, drive_mode,
drive_loop_rate, guiding.

Every combination of the values listed (the first option outermost):

  scenario = \"drag-release\"
  duration = 2.0
  [grid]
  coulomb_gain = [0.5, 1.0, 1.5]
  viscous_gain = [0.5, 1.0]

The runs one by one (any robot: a URDF with its drives):

  scenario = \"hold\"
  [[list]]
  robot = \"paper-arm\"
  [[list]]
  robot = { model = \"tests/data/ur10_robot.urdf\", drives = \"tests/data/ur10.drives.json\" }

Random draws (uniform, normal, integers, choice), reproducible from their seed:

  scenario = \"drag-release\"
  [random]
  runs = 200
  seed = 1
  [random.draw]
  friction_spread = { uniform = [0.0, 0.3] }
  payload = { uniform = [0.0, 2.0] }
  seed = { integers = [0, 1000000] }

Every run's configuration is checked before the first runs: a bad key or value
names it and its run, and nothing runs. A run that fails fails the sweep
(exit 2, naming the run); no CSV is written then. The CSV has one row per run:
its index, its options (the file's keys) and its summary (simulate --json less
the wall-clock figures, so a sweep run twice gives the same file). The format:
docs/sweeps.md.

Examples:
  zfd sweep grid.toml --out results.csv
  zfd sweep grid.toml --threads 1          # one run after another (to compare)
  zfd sweep grid.json --dry-run            # check and list the runs";

/// `zfd sweep`'s arguments.
#[derive(Args, Debug)]
#[command(after_help = AFTER_HELP)]
pub(crate) struct SweepArgs {
    /// The GRID file (.toml or .json): shared options and a grid, list or
    /// random section.
    #[arg(value_name = "GRID")]
    grid: PathBuf,
    /// Write the CSV to FILE.csv (atomically: nothing is written if a run
    /// fails); without it the CSV goes to stdout.
    #[arg(long, value_name = "FILE.csv")]
    out: Option<PathBuf>,
    /// Threads that run the sweep (default: one per core); 1 runs one
    /// after another.
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Check every run's configuration and list the runs, without running
    /// them.
    #[arg(long)]
    dry_run: bool,
}

/// `zfd sweep GRID`.
pub(crate) fn sweep(a: SweepArgs) -> Result<(), Error> {
    let shown = a.grid.display().to_string();
    if a.threads == Some(0) {
        return Err("--threads 0: give at least 1".into());
    }
    if let Some(out) = &a.out {
        check_out_dir(out)?;
    }
    let grid = zfd::Grid::from_file(&a.grid).map_err(|e| format!("{shown}: {e}"))?;
    let configs = grid
        .configs(&mut |spec| cli::load_spec(spec))
        .map_err(|e| format!("{shown}: {e}"))?;
    if a.dry_run {
        for i in 0..grid.len() {
            println!("run {i}: {}", grid.describe(i));
        }
        println!(
            "zfd sweep: {} runs ({}), every configuration checked; none run (--dry-run)",
            grid.len(),
            grid.kind
        );
        return Ok(());
    }
    let bar = cli::progress_bar(
        configs.len(),
        "{spinner} sweep {pos}/{len} runs [{bar:40}] eta {eta}",
    );
    let tick = |d: usize, _n: usize| {
        if let Some(pb) = &bar {
            pb.set_position(d as u64);
        }
    };
    let t0 = Instant::now();
    let res = zfd::run_summaries(&configs, a.threads, Some(&tick), None);
    let wall = t0.elapsed().as_secs_f64();
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    let summaries = res.map_err(|e| match e {
        zfd::SweepError::Run { index, source } => {
            format!("{shown}: run {index} ({}): {source}", grid.describe(index))
        }
        e => format!("{shown}: {e}"),
    })?;
    let rows: Vec<_> = summaries.iter().map(zfd::summary_row).collect();
    let options: Vec<_> = (0..grid.len()).map(|i| grid.options(i)).collect();
    let csv = zfd::csv_table(&grid.columns(), &options, &rows)?;
    let threads = a.threads.unwrap_or_else(rayon::current_num_threads);
    let line = format!(
        "zfd sweep: {} runs ({}) in {wall:.2} s, {:.1} runs/s on {threads} threads",
        grid.len(),
        grid.kind,
        grid.len() as f64 / wall.max(1e-9)
    );
    match &a.out {
        Some(out) => {
            cli::write_atomically(out, csv.as_bytes())?;
            println!("{line}; csv: {}", out.display());
        }
        None => {
            print!("{csv}");
            eprintln!("{line}");
        }
    }
    Ok(())
}

/// `--out`'s directory exists (said before the sweep, not after it).
fn check_out_dir(path: &Path) -> Result<(), String> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if dir.is_dir() {
        Ok(())
    } else {
        Err(format!(
            "--out {}: the directory {} does not exist",
            path.display(),
            dir.display()
        ))
    }
}
