//! The CSV of `zfd sweep`: one row per run, its index, its options (the
//! GRID file's keys, in order) and its summary (every key of
//! [`super::summary_row`] that is no option column: `scenario` and `mode`
//! once).

use serde_json::{Map, Value as Json};
use toml::Value;

/// A CSV cell: strings as they are, numbers in their shortest exact
/// form, `true`/`false`, lists and tables as compact JSON, nothing for
/// `null` (a metric the run does not measure).
fn cell(v: &Json) -> String {
    match v {
        Json::Null => String::new(),
        Json::String(s) => s.clone(),
        Json::Bool(b) => b.to_string(),
        Json::Number(n) => n.to_string(),
        other => other.to_string(),
    }
}

/// The CSV text: header `run, <columns>, <summary keys>` and a row per
/// run (`options[i]` its options, `rows[i]` its summary). Summary keys
/// that not every run has are empty where missing.
pub fn csv_table(
    columns: &[String],
    options: &[Vec<(String, Value)>],
    rows: &[Map<String, Json>],
) -> Result<String, std::io::Error> {
    let mut keys: Vec<String> = Vec::new();
    for r in rows {
        for k in r.keys() {
            if !columns.contains(k) && !keys.contains(k) {
                keys.push(k.clone());
            }
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = std::iter::once("run")
        .chain(columns.iter().map(String::as_str))
        .chain(keys.iter().map(String::as_str));
    w.write_record(header).map_err(std::io::Error::other)?;
    for (i, (opts, row)) in options.iter().zip(rows).enumerate() {
        let mut rec = vec![i.to_string()];
        for c in columns {
            rec.push(match opts.iter().find(|(k, _)| k == c) {
                Some((_, v)) => cell(&serde_json::to_value(v).map_err(std::io::Error::other)?),
                None => String::new(),
            });
        }
        for k in &keys {
            rec.push(row.get(k).map(cell).unwrap_or_default());
        }
        w.write_record(&rec).map_err(std::io::Error::other)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    String::from_utf8(bytes).map_err(std::io::Error::other)
}
