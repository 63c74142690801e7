//! `zfd sweep`'s GRID file: the options every run shares (the top-level
//! keys) and one section that gives the runs: `grid` (every combination of
//! the values listed per option, the first option outermost), `list` (the
//! runs one by one) or `random` (`runs` draws, from a `seed`, of the
//! distributions in `random.draw`). TOML or JSON, the same keys; the keys
//! are kept in the order written. docs/sweeps.md has the format.

use std::collections::HashMap;
use std::path::Path;

use toml::{Table, Value};
use zfd_core::{JointFriction, Robot};

use super::apply::{check, check_key, describe_value, kind, RunSpec};
use crate::rng::Rng;
use crate::robot_spec::{LoadError, RobotSpec};
use crate::sim::{check_config, SimConfig};

/// The most runs a sweep takes (a grid's size is checked before it is
/// expanded).
pub const MAX_RUNS: usize = 100_000;

/// The options of one run, in order: `(option, value)`.
pub type GridRun = Vec<(String, Value)>;

/// A GRID file, read and expanded into its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The options every run has (the file's top-level keys), in order.
    pub fixed: GridRun,
    /// The section that gave the runs: `"grid"`, `"list"` or `"random"`.
    pub kind: &'static str,
    /// What each run adds to (or overrides of) `fixed`.
    pub runs: Vec<GridRun>,
    /// The options the section varies, in order.
    pub varied: Vec<String>,
}

/// A GRID file refused, or one of its runs: each names the key (with its
/// section: `grid.coulomb_gain`, `list[2].seed`, `random.draw.payload`)
/// or the run, and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GridError {
    /// The file could not be read.
    #[error("{0}")]
    Read(String),
    /// The file is not TOML (or JSON) at all.
    #[error("{0}")]
    Parse(String),
    /// Neither `.toml` nor `.json`.
    #[error("a GRID file is a .toml or a .json file")]
    Format,
    /// A key that is no option of a sweep.
    #[error("{key}: {why} (see zfd sweep --help, docs/sweeps.md)")]
    UnknownKey {
        /// The key, with its section.
        key: String,
        /// Why (`not a simulate option; options: ...`).
        why: String,
    },
    /// A value of the wrong type.
    #[error("{key}: expected {expected}, got {found}")]
    Type {
        /// The key, with its section.
        key: String,
        /// What it takes.
        expected: &'static str,
        /// What it was given.
        found: String,
    },
    /// A value of the right type that is refused.
    #[error("{key} = {value}: {reason}")]
    Value {
        /// The key, with its section.
        key: String,
        /// The value as written.
        value: String,
        /// Why.
        reason: String,
    },
    /// A grid, list or draw that gives no run.
    #[error("no runs: {0}")]
    Empty(String),
    /// More runs than [`MAX_RUNS`].
    #[error("{runs} runs: a sweep takes at most {max} (split it into several)")]
    TooMany {
        /// The runs the file asks for.
        runs: u128,
        /// [`MAX_RUNS`].
        max: usize,
    },
    /// None, or more than one, of the sections `grid`, `list`, `random`.
    #[error("{0}")]
    Sections(String),
    /// A run whose configuration was refused (robot file, option ranges,
    /// a scenario that does not fit the arm).
    #[error("run {index} ({options}): {message}")]
    Run {
        /// The run, from 0 (its row in the CSV).
        index: usize,
        /// The options it varies, `key = value, ...`.
        options: String,
        /// What was refused.
        message: String,
    },
}

fn too_many(runs: u128) -> GridError {
    GridError::TooMany {
        runs,
        max: MAX_RUNS,
    }
}

/// A distribution of `random.draw`.
enum Draw {
    Uniform(f64, f64),
    Normal(f64, f64),
    Integers(i64, i64),
    Choice(Vec<Value>),
}

impl Draw {
    fn sample(&self, rng: &mut Rng) -> Value {
        match self {
            Draw::Uniform(lo, hi) => Value::Float(rng.uniform(*lo, *hi)),
            Draw::Normal(m, s) => Value::Float(m + s * rng.normal()),
            Draw::Integers(lo, hi) => {
                let span = (*hi as i128 - *lo as i128 + 1) as u128;
                let k = (rng.next_bits() as u128 % span) as i128;
                Value::Integer((*lo as i128 + k) as i64)
            }
            Draw::Choice(v) => v[(rng.next_bits() % v.len() as u64) as usize].clone(),
        }
    }

    /// A value it may give, to check the option takes its type.
    fn example(&self) -> Value {
        match self {
            Draw::Uniform(lo, _) | Draw::Normal(lo, _) => Value::Float(*lo),
            Draw::Integers(lo, _) => Value::Integer(*lo),
            Draw::Choice(v) => v[0].clone(),
        }
    }
}

impl Grid {
    /// Reads a GRID file: TOML (`.toml`) or JSON (`.json`).
    pub fn from_file(path: &Path) -> Result<Self, GridError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let json = match ext.as_deref() {
            Some("toml") => false,
            Some("json") => true,
            _ => return Err(GridError::Format),
        };
        let text = std::fs::read_to_string(path).map_err(|e| GridError::Read(e.to_string()))?;
        if json {
            Self::from_json_str(&text)
        } else {
            Self::from_toml_str(&text)
        }
    }

    /// A GRID file's TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, GridError> {
        let t: Table = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| 1 + text[..s.start.min(text.len())].matches('\n').count());
            let msg = e.message().trim().replace('\n', " ");
            GridError::Parse(match line {
                Some(l) => format!("TOML, line {l}: {msg}"),
                None => format!("TOML: {msg}"),
            })
        })?;
        Self::from_table(t)
    }

    /// A GRID file's JSON text (an object with the keys of the TOML form;
    /// `null` is refused: leave a key out for its default).
    pub fn from_json_str(text: &str) -> Result<Self, GridError> {
        let t: Table = serde_json::from_str(text).map_err(|e| {
            let msg = e.to_string();
            GridError::Parse(if msg.contains("unit value") || msg.contains("null") {
                format!("JSON: {msg} (null is no value here: leave the key out for its default)")
            } else {
                format!("JSON: {msg}")
            })
        })?;
        Self::from_table(t)
    }

    /// The file's table: the shared options and its one section of runs.
    pub fn from_table(t: Table) -> Result<Self, GridError> {
        let mut fixed = Vec::new();
        let mut sections = Vec::new();
        for (k, v) in t {
            match k.as_str() {
                "grid" | "list" | "random" => sections.push((k, v)),
                _ => {
                    check_key(&k, &k)?;
                    check(&k, &k, &v)?;
                    fixed.push((k, v));
                }
            }
        }
        let (name, section) = match sections.len() {
            1 => sections.remove(0),
            0 => return Err(GridError::Sections(
                "nothing to sweep: the file needs a grid, list or random section (docs/sweeps.md)"
                    .into(),
            )),
            _ => {
                return Err(GridError::Sections(format!(
                    "sections {}: a file has one of grid, list and random",
                    sections
                        .iter()
                        .map(|(k, _)| k.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )))
            }
        };
        let (kind, (runs, varied)) = match name.as_str() {
            "grid" => ("grid", Self::product(section)?),
            "list" => ("list", Self::list(section)?),
            _ => ("random", Self::random(section)?),
        };
        Ok(Self {
            fixed,
            kind,
            runs,
            varied,
        })
    }

    /// `grid`: every combination, the first option outermost.
    fn product(section: Value) -> Result<(Vec<GridRun>, Vec<String>), GridError> {
        let Value::Table(g) = section else {
            return Err(GridError::Type {
                key: "grid".into(),
                expected: "a table of option = [values]",
                found: kind(&section),
            });
        };
        if g.is_empty() {
            return Err(GridError::Empty("grid has no option".into()));
        }
        let mut axes: Vec<(String, Vec<Value>)> = Vec::new();
        let mut total: u128 = 1;
        for (k, vals) in g {
            let at = format!("grid.{k}");
            check_key(&at, &k)?;
            let Value::Array(vals) = vals else {
                return Err(GridError::Type {
                    key: at,
                    expected: "an array of the values to sweep",
                    found: kind(&vals),
                });
            };
            if vals.is_empty() {
                return Err(GridError::Empty(format!("{at} is an empty array")));
            }
            total = total.saturating_mul(vals.len() as u128);
            if total > MAX_RUNS as u128 {
                return Err(too_many(total));
            }
            for v in &vals {
                check(&at, &k, v)?;
            }
            axes.push((k, vals));
        }
        let names: Vec<String> = axes.iter().map(|(k, _)| k.clone()).collect();
        let mut runs: Vec<GridRun> = vec![Vec::new()];
        for (k, vals) in &axes {
            runs = runs
                .into_iter()
                .flat_map(|r| {
                    vals.iter().map(move |v| {
                        let mut r = r.clone();
                        r.push((k.clone(), v.clone()));
                        r
                    })
                })
                .collect();
        }
        Ok((runs, names))
    }

    /// `list`: the runs as written.
    fn list(section: Value) -> Result<(Vec<GridRun>, Vec<String>), GridError> {
        let Value::Array(items) = section else {
            return Err(GridError::Type {
                key: "list".into(),
                expected: "an array of tables (one per run)",
                found: kind(&section),
            });
        };
        if items.is_empty() {
            return Err(GridError::Empty("list is an empty array".into()));
        }
        if items.len() > MAX_RUNS {
            return Err(too_many(items.len() as u128));
        }
        let mut names: Vec<String> = Vec::new();
        let mut runs = Vec::with_capacity(items.len());
        for (i, it) in items.into_iter().enumerate() {
            let Value::Table(t) = it else {
                return Err(GridError::Type {
                    key: format!("list[{i}]"),
                    expected: "a table of option = value",
                    found: kind(&it),
                });
            };
            let mut run = Vec::new();
            for (k, v) in t {
                let at = format!("list[{i}].{k}");
                check_key(&at, &k)?;
                check(&at, &k, &v)?;
                if !names.contains(&k) {
                    names.push(k.clone());
                }
                run.push((k, v));
            }
            runs.push(run);
        }
        Ok((runs, names))
    }

    /// `random`: `runs` draws of every distribution of `draw`, run by run
    /// and in the order written, from `seed`.
    fn random(section: Value) -> Result<(Vec<GridRun>, Vec<String>), GridError> {
        let Value::Table(r) = section else {
            return Err(GridError::Type {
                key: "random".into(),
                expected: "a table with runs, seed and draw",
                found: kind(&section),
            });
        };
        let mut runs = None;
        let mut seed = 0u64;
        let mut draws: Vec<(String, Draw)> = Vec::new();
        for (k, v) in r {
            let at = format!("random.{k}");
            match k.as_str() {
                "runs" => runs = Some(count(&at, &v)?),
                "seed" => {
                    seed = match v {
                        Value::Integer(s) if s >= 0 => s as u64,
                        _ => return Err(type_err(&at, "an integer >= 0", &v)),
                    }
                }
                "draw" => {
                    let Value::Table(d) = v else {
                        return Err(type_err(&at, "a table of option = {distribution}", &v));
                    };
                    for (opt, dist) in d {
                        let at = format!("random.draw.{opt}");
                        check_key(&at, &opt)?;
                        let dr = distribution(&at, dist)?;
                        match &dr {
                            Draw::Choice(values) => {
                                for c in values {
                                    check(&at, &opt, c)?;
                                }
                            }
                            d => check(&at, &opt, &d.example()).map_err(|e| match e {
                                GridError::Type { key, found, .. } => GridError::Type {
                                    key,
                                    expected: "whole numbers: draw them with {integers = [lo, hi]}",
                                    found,
                                },
                                e => e,
                            })?,
                        }
                        draws.push((opt, dr));
                    }
                }
                _ => {
                    return Err(GridError::UnknownKey {
                        key: at,
                        why: "random takes runs, seed and draw".into(),
                    })
                }
            }
        }
        let runs = runs.ok_or_else(|| GridError::Empty("random has no runs = N".into()))?;
        if draws.is_empty() {
            return Err(GridError::Empty("random has no draw table".into()));
        }
        let mut rng = Rng::new(seed);
        let out = (0..runs)
            .map(|_| {
                draws
                    .iter()
                    .map(|(k, d)| (k.clone(), d.sample(&mut rng)))
                    .collect()
            })
            .collect();
        Ok((out, draws.into_iter().map(|(k, _)| k).collect()))
    }

    /// The number of runs.
    pub fn len(&self) -> usize {
        self.runs.len()
    }

    /// Whether it has no run (never, for a grid that was read).
    pub fn is_empty(&self) -> bool {
        self.runs.is_empty()
    }

    /// Run `i`'s options: the shared ones, then its own (which override).
    pub fn options(&self, i: usize) -> GridRun {
        let own = &self.runs[i];
        let mut out: GridRun = self
            .fixed
            .iter()
            .filter(|(k, _)| !own.iter().any(|(o, _)| o == k))
            .cloned()
            .collect();
        out.extend(own.iter().cloned());
        out
    }

    /// The option columns of the CSV: the shared options, then those the
    /// section varies.
    pub fn columns(&self) -> Vec<String> {
        let mut cols: Vec<String> = self.fixed.iter().map(|(k, _)| k.clone()).collect();
        for k in &self.varied {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
        cols
    }

    /// Run `i`'s varied options as `key = value, ...` (for its errors).
    pub fn describe(&self, i: usize) -> String {
        let d: Vec<String> = self.runs[i]
            .iter()
            .map(|(k, v)| format!("{k} = {}", describe_value(v)))
            .collect();
        d.join(", ")
    }

    /// Every run's configuration, built and checked before any runs
    /// ([`check_config`]): robots loaded once per distinct spec with `load`
    /// (and checked with [`crate::check_model`]), tool files read, the
    /// options' ranges, the scenario on the arm. The first run refused is
    /// the error ([`GridError::Run`]). The configurations keep no trace.
    pub fn configs(
        &self,
        load: &mut dyn FnMut(&RobotSpec) -> Result<Robot, LoadError>,
    ) -> Result<Vec<SimConfig>, GridError> {
        let mut robots: HashMap<String, Result<Robot, String>> = HashMap::new();
        let mut plants: HashMap<String, Result<Robot, String>> = HashMap::new();
        let mut out = Vec::with_capacity(self.len());
        for i in 0..self.len() {
            let fail = |message: String| GridError::Run {
                index: i,
                options: self.describe(i),
                message,
            };
            let spec = RunSpec::from_options(&self.options(i)).map_err(|e| fail(e.to_string()))?;
            let robot = robots
                .entry(format!("{:?}", spec.robot))
                .or_insert_with(|| {
                    let r = load(&spec.robot).map_err(|e| e.to_string())?;
                    crate::check_model(&r)
                        .map_err(|e| format!("robot {}: {e}", spec.robot.model))?;
                    Ok(r)
                })
                .clone()
                .map_err(fail)?;
            let plant = match &spec.plant {
                None => None,
                Some(p) => {
                    let ps = RobotSpec {
                        model: p.clone(),
                        drives: None,
                        lock: spec.robot.lock.clone(),
                    };
                    let plant = plants
                        .entry(format!("{ps:?}"))
                        .or_insert_with(|| load(&ps).map_err(|e| format!("plant: {e}")))
                        .clone()
                        .map_err(fail)?;
                    if plant.dof() != robot.dof() {
                        return Err(fail(format!(
                            "plant {p} has {} joints, robot has {}",
                            plant.dof(),
                            robot.dof()
                        )));
                    }
                    Some(plant.friction().to_vec())
                }
            };
            let cfg = build(&spec, robot, plant).map_err(fail)?;
            out.push(cfg);
        }
        Ok(out)
    }
}

/// A run's configuration from its spec, checked.
fn build(
    spec: &RunSpec,
    robot: Robot,
    plant: Option<Vec<JointFriction>>,
) -> Result<SimConfig, String> {
    let mut o = spec.options.clone();
    if let Some(path) = &spec.tool_file {
        o.tool = Some(crate::load_tool(Path::new(path)).map_err(|e| e.to_string())?);
    }
    let mut cfg = o
        .to_config(robot)
        .map_err(|e| e.to_string().replace("--tool", "tool"))?;
    cfg.trace_decimate = 0;
    cfg.plant_friction = plant;
    check_config(&cfg).map_err(|e| e.to_string())?;
    Ok(cfg)
}

fn type_err(at: &str, expected: &'static str, v: &Value) -> GridError {
    GridError::Type {
        key: at.into(),
        expected,
        found: kind(v),
    }
}

/// `random.runs`: 1 ..= [`MAX_RUNS`].
fn count(at: &str, v: &Value) -> Result<usize, GridError> {
    match v {
        Value::Integer(n) if *n >= 1 && *n as u128 <= MAX_RUNS as u128 => Ok(*n as usize),
        Value::Integer(n) if *n > 0 => Err(too_many(*n as u128)),
        Value::Integer(_) => Err(GridError::Empty(format!("{at} = {}", describe_value(v)))),
        _ => Err(type_err(at, "a whole number of runs", v)),
    }
}

/// One distribution: `{uniform = [lo, hi]}`, `{normal = [mean, std]}`,
/// `{integers = [lo, hi]}` (both included) or `{choice = [values]}`.
fn distribution(at: &str, v: Value) -> Result<Draw, GridError> {
    const EXPECTED: &str =
        "one of {uniform = [lo, hi]}, {normal = [mean, std]}, {integers = [lo, hi]}, {choice = [values]}";
    let bad = |v: &Value| type_err(at, EXPECTED, v);
    let Value::Table(t) = &v else {
        return Err(bad(&v));
    };
    let Some((name, arg)) = t.iter().next().filter(|_| t.len() == 1) else {
        return Err(bad(&v));
    };
    let at = format!("{at}.{name}");
    let refuse = |reason: &str| GridError::Value {
        key: at.clone(),
        value: describe_value(arg),
        reason: reason.into(),
    };
    let pair = |a: &Value| -> Result<(f64, f64), GridError> {
        match a {
            Value::Array(x) if x.len() == 2 => {
                let f = |v: &Value| match v {
                    Value::Integer(i) => Some(*i as f64),
                    Value::Float(f) if f.is_finite() => Some(*f),
                    _ => None,
                };
                match (f(&x[0]), f(&x[1])) {
                    (Some(a), Some(b)) => Ok((a, b)),
                    _ => Err(refuse("two finite numbers")),
                }
            }
            _ => Err(refuse("an array of two numbers")),
        }
    };
    match name.as_str() {
        "uniform" => {
            let (lo, hi) = pair(arg)?;
            if lo > hi {
                return Err(refuse("lo <= hi"));
            }
            Ok(Draw::Uniform(lo, hi))
        }
        "normal" => {
            let (m, s) = pair(arg)?;
            if s < 0.0 {
                return Err(refuse("a standard deviation >= 0"));
            }
            Ok(Draw::Normal(m, s))
        }
        "integers" => match arg {
            Value::Array(x) if x.len() == 2 => match (&x[0], &x[1]) {
                (Value::Integer(a), Value::Integer(b)) if a <= b => Ok(Draw::Integers(*a, *b)),
                _ => Err(refuse("two integers lo <= hi")),
            },
            _ => Err(refuse("an array of two integers")),
        },
        "choice" => match arg {
            Value::Array(x) if !x.is_empty() => Ok(Draw::Choice(x.clone())),
            _ => Err(refuse("a non-empty array of values")),
        },
        _ => Err(bad(&v)),
    }
}
