//! Hostile URDF input: each gives its typed error, with a short message,
//! within 10 s (measured; the inputs are made here). What they once did:
//! 13 000 nested elements overflowed the stack, 1 000 000 ran for minutes
//! with growing memory, a 10 MB list of links gave a 6 MB message.

use std::time::{Duration, Instant};

use zfd_core::{ModelError, Robot, MAX_DOF, MAX_URDF_BYTES, MAX_URDF_DEPTH};

/// The deadline of the issue: a user waits at most this long for a refusal.
const LIMIT: Duration = Duration::from_secs(10);
/// A message a terminal shows in a few lines.
const SHORT: usize = 400;

/// Loads `text`, returns the error, checks the time and the message length.
fn refused(what: &str, text: &str) -> ModelError {
    let t = Instant::now();
    let r = Robot::from_urdf_str(text);
    let dt = t.elapsed();
    let e = match r {
        Ok(_) => panic!("{what}: loaded"),
        Err(e) => e,
    };
    assert!(dt < LIMIT, "{what}: {dt:?}");
    let msg = e.to_string();
    assert!(msg.len() < SHORT, "{what}: message of {} bytes", msg.len());
    eprintln!("{what}: {dt:?}: {msg}");
    e
}

fn nested(depth: usize) -> String {
    let mut s = String::with_capacity(depth * 7 + 64);
    s.push_str("<robot name=\"deep\">\n");
    s.push_str(&"<a>".repeat(depth));
    s.push_str(&"</a>".repeat(depth));
    s.push_str("</robot>\n");
    s
}

#[test]
fn deep_nesting_is_refused_with_its_line() {
    for depth in [13_000, 1_000_000] {
        let e = refused(&format!("nesting {depth}"), &nested(depth));
        assert!(
            matches!(e, ModelError::UrdfTooDeep { line: 2, limit } if limit == MAX_URDF_DEPTH),
            "{e}"
        );
    }
    // unclosed, too
    let mut s = String::from("<robot>");
    s.push_str(&"<a>".repeat(1_000_000));
    let e = refused("unclosed nesting", &s);
    assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
}

#[test]
fn ten_megabytes_of_unconnected_links_give_a_short_message() {
    let mut s = String::from("<robot name=\"many\">\n");
    let mut n = 0usize;
    while s.len() < 10_000_000 {
        s.push_str(&format!("  <link name=\"l{n}\"/>\n"));
        n += 1;
    }
    s.push_str("</robot>\n");
    let e = refused("10 MB of links", &s);
    let msg = e.to_string();
    assert!(matches!(e, ModelError::NotATree(_)), "{e}");
    assert!(msg.contains(&format!("{n} root links")), "{msg}");
    assert!(
        msg.contains(&format!("l0, l1, l2 and {} more", n - 3)),
        "{msg}"
    );
}

#[test]
fn entity_expansion_is_refused() {
    // the billion laughs: 10 levels of 10 references
    let mut s = String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE robot [\n<!ENTITY l0 \"lol\">\n");
    for i in 1..10 {
        s.push_str(&format!(
            "<!ENTITY l{i} \"{}\">\n",
            format!("&l{};", i - 1).repeat(10)
        ));
    }
    s.push_str("]>\n<robot name=\"&l9;\"><link name=\"&l9;\"/></robot>\n");
    let e = refused("billion laughs", &s);
    assert!(matches!(e, ModelError::UrdfXml { line: 4, .. }), "{e}");
    // wide instead of deep: 1 kB, 250 times, 250 times (62 MB a reference)
    let mut s = String::from("<!DOCTYPE robot [\n");
    s.push_str(&format!("<!ENTITY a \"{}\">\n", "x".repeat(1000)));
    s.push_str(&format!("<!ENTITY b \"{}\">\n", "&a;".repeat(250)));
    s.push_str(&format!("<!ENTITY c \"{}\">\n", "&b;".repeat(250)));
    s.push_str(&format!(
        "]>\n<robot name=\"r\">{}</robot>\n",
        "&c;".repeat(20)
    ));
    let e = refused("wide entities", &s);
    assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
}

#[test]
fn too_large_is_refused_before_reading() {
    let big = " ".repeat(MAX_URDF_BYTES + 1);
    let e = refused("text over the limit", &big);
    assert!(
        matches!(e, ModelError::UrdfTooLarge { bytes, .. } if bytes == MAX_URDF_BYTES + 1),
        "{e}"
    );
    // a 1 TB sparse file: its size is checked before it is read
    let path = std::env::temp_dir().join(format!("zfd-huge-{}.urdf", std::process::id()));
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(1 << 40).unwrap();
    drop(f);
    let t = Instant::now();
    let e = Robot::from_urdf_file(&path).unwrap_err();
    let _ = std::fs::remove_file(&path);
    assert!(t.elapsed() < LIMIT);
    assert!(matches!(e, ModelError::UrdfTooLarge { .. }), "{e}");
}

#[test]
fn too_many_nodes_is_refused() {
    let mut s = String::from("<robot name=\"r\">");
    s.push_str(&"<a/>".repeat(3_000_000));
    s.push_str("</robot>");
    let e = refused("3 000 000 elements", &s);
    assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
    assert!(e.to_string().contains("XML nodes"), "{e}");
}

#[test]
fn truncated_and_garbage_text_is_refused_with_a_position() {
    let good = Robot::paper_arm().to_urdf();
    for cut in [10, good.len() / 3, good.len() / 2, good.len() - 3] {
        let e = refused(&format!("truncated at {cut}"), &good[..cut]);
        assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
    }
    // deterministic garbage: an LCG's bytes as (lossy) text
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let bytes: Vec<u8> = (0..200_000)
        .map(|_| {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            (x >> 56) as u8
        })
        .collect();
    let text = String::from_utf8_lossy(&bytes);
    let e = refused("garbage", &text);
    assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
    for t in [
        "",
        "   ",
        "not xml",
        "<robot",
        "<robot><link name=\"a\"></robot>",
    ] {
        let e = refused(&format!("{t:?}"), t);
        assert!(matches!(e, ModelError::UrdfXml { .. }), "{t:?}: {e}");
    }
    // a file that is not UTF-8
    let path = std::env::temp_dir().join(format!("zfd-garbage-{}.urdf", std::process::id()));
    std::fs::write(&path, &bytes).unwrap();
    let e = Robot::from_urdf_file(&path).unwrap_err();
    let _ = std::fs::remove_file(&path);
    assert!(matches!(e, ModelError::Io { .. }), "{e}");
}

#[test]
fn a_very_long_chain_and_very_many_fixed_links_do_not_recurse_or_crawl() {
    let body = "<inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" \
                iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>";
    // 100 000 revolute joints in a chain (massless links, to stay under
    // the size limit): refused by the joint count
    let n = 100_000;
    let mut s = String::from("<robot name=\"chain\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        s.push_str(&format!(
            "<link name=\"l{i}\"/><joint name=\"j{i}\" type=\"continuous\">\
             <parent link=\"l{}\"/><child link=\"l{i}\"/></joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    let e = refused("100 000 joints", &s);
    assert!(
        matches!(e, ModelError::UnsupportedDof { found, max } if found == n && max == MAX_DOF),
        "{e}"
    );
    // 100 000 fixed joints and one that moves: loads
    let mut s = String::from("<robot name=\"fixed\">\n<link name=\"l0\"/>\n");
    s.push_str(&format!(
        "<link name=\"l1\">{body}</link><joint name=\"j1\" type=\"continuous\">\
         <parent link=\"l0\"/><child link=\"l1\"/></joint>\n"
    ));
    for i in 2..=100_001 {
        s.push_str(&format!(
            "<link name=\"l{i}\">{body}</link><joint name=\"j{i}\" type=\"fixed\">\
             <parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0 0 0.001\"/></joint>\n",
            i - 1
        ));
    }
    s.push_str("</robot>\n");
    let t = Instant::now();
    let r = Robot::from_urdf_str(&s).unwrap();
    assert!(t.elapsed() < LIMIT, "{:?}", t.elapsed());
    assert_eq!(r.dof(), 1);
    assert!((r.total_mass() - 100_001.0).abs() < 1e-6);
}

#[test]
fn undeclared_prefixes_cost_one_parse_more_not_one_per_prefix() {
    // 30 MB of links, then eight undeclared prefixes: read in one retry
    let mut s = String::from("<robot name=\"r\">\n<link name=\"base\"/>\n");
    while s.len() < 30_000_000 {
        s.push_str("<!-- padding padding padding padding padding padding -->\n");
    }
    for p in ["a", "b", "c", "d", "e", "f", "g", "h", "i", "j"] {
        s.push_str(&format!("<{p}:x/>\n"));
    }
    s.push_str("</robot>\n");
    let t = Instant::now();
    let e = Robot::from_urdf_str(&s).unwrap_err();
    assert!(t.elapsed() < LIMIT, "{:?}", t.elapsed());
    // eight declared, the ninth is the reader's error
    assert!(matches!(e, ModelError::UrdfXml { .. }), "{e}");
    assert!(e.to_string().contains("'i'"), "{e}");
}
