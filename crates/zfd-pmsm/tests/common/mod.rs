//! Shared helpers of the integration tests: loading the reference files.
#![allow(dead_code)]

use serde_json::Value;

/// One case of a reference file: parameters from `meta.cases.<case>` and the
/// sampled trajectories from `data.<case>`.
pub struct Case {
    pub j: f64,
    pub b: f64,
    pub locked: bool,
    pub dt: f64,
    pub t: Vec<f64>,
    pub id: Vec<f64>,
    pub iq: Vec<f64>,
    pub w: Vec<f64>,
    pub theta: Vec<f64>,
    pub te: Vec<f64>,
    pub ud: Vec<f64>,
    pub uq: Vec<f64>,
    pub tl: Vec<f64>,
}

pub fn load(motor: char) -> Value {
    let path = match motor {
        'A' => concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/pmsm-A.json"),
        'B' => concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/pmsm-B.json"),
        _ => panic!("no reference for motor {motor}"),
    };
    let text = std::fs::read_to_string(path).expect("reference file readable");
    serde_json::from_str(&text).expect("reference file is JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn case(doc: &Value, name: &str) -> Case {
    let m = &doc["meta"]["cases"][name];
    let d = &doc["data"][name];
    Case {
        j: m["J"].as_f64().unwrap(),
        b: m["b"].as_f64().unwrap(),
        locked: m["rotor_locked"].as_bool().unwrap(),
        dt: m["sample_period"].as_f64().unwrap(),
        t: floats(&d["t"]),
        id: floats(&d["id"]),
        iq: floats(&d["iq"]),
        w: floats(&d["w"]),
        theta: floats(&d["theta"]),
        te: floats(&d["Te"]),
        ud: floats(&d["ud"]),
        uq: floats(&d["uq"]),
        tl: floats(&d["TL"]),
    }
}

/// Motor parameters of a reference file (`meta.motor_parameters`) with the
/// case's `J` and `b`.
pub fn params(doc: &Value, c: &Case) -> zfd_pmsm::MotorParams {
    let m = &doc["meta"]["motor_parameters"];
    zfd_pmsm::MotorParams {
        pole_pairs: m["pole_pairs"].as_u64().unwrap() as u32,
        rs: m["rs"].as_f64().unwrap(),
        ld: m["ld"].as_f64().unwrap(),
        lq: m["lq"].as_f64().unwrap(),
        flux_linkage: m["flux_linkage"].as_f64().unwrap(),
        rotor_inertia: c.j,
        viscous_loss: c.b,
        rated_current: m["rated_current"].as_f64().unwrap(),
        max_current: m["max_current"].as_f64().unwrap(),
        dc_bus_voltage: m["dc_bus_voltage"].as_f64().unwrap(),
    }
}
