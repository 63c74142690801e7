//! `zfd log recover` / [`zfd::recover_log`]: a log cut inside a chunk
//! (what a killed run leaves) made valid again, every complete chunk kept
//! record for record; zstd, lz4 and uncompressed chunks; hostile input
//! refused with one line and nothing written.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};

/// A fresh directory for one test.
fn tmp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("recover-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn zfd(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_zfd"))
        .args(args)
        .output()
        .expect("runs")
}

/// A message as the file holds it: channel, sequence, times, bytes.
type Msg = (u16, u32, u64, u64, Vec<u8>);

/// Every message of a finished file, in file order (the mcap crate's reader).
fn messages(data: &[u8]) -> Vec<Msg> {
    mcap::MessageStream::new(data)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (
                m.channel.id,
                m.sequence,
                m.log_time,
                m.publish_time,
                m.data.into_owned(),
            )
        })
        .collect()
}

/// The chunks of a finished file in file order, and the messages each
/// holds (the mcap crate's indexed reader).
fn chunks(data: &[u8]) -> Vec<(mcap::records::ChunkIndex, usize)> {
    let s = mcap::Summary::read(data).unwrap().expect("summary");
    let mut idx = s.chunk_indexes.clone();
    idx.sort_by_key(|c| c.chunk_start_offset);
    idx.into_iter()
        .map(|c| {
            let n = s
                .stream_chunk(data, &c)
                .unwrap()
                .filter(|m| m.is_ok())
                .count();
            (c, n)
        })
        .collect()
}

/// `data` cut in the middle of its chunk `k` (k > 0): the file a run killed
/// while writing that chunk leaves, and the messages of the chunks before.
fn cut_inside_chunk(data: &[u8], k: usize) -> (Vec<u8>, usize) {
    let cs = chunks(data);
    assert!(cs.len() > k && k > 0, "{} chunks", cs.len());
    let c = &cs[k].0;
    let cut = (c.chunk_start_offset + c.chunk_length / 2) as usize;
    let kept = cs[..k].iter().map(|(_, n)| n).sum();
    (data[..cut].to_vec(), kept)
}

/// A zfd log cut inside its middle chunk: `zfd log recover` writes the
/// name without `.partial`, keeps the complete chunks' messages exactly
/// (ids, sequences, times, bytes), drops the cut one; `read_log` and the
/// mcap crate's indexed reader read the result; the input is untouched.
#[test]
fn a_log_cut_inside_a_chunk_is_recovered() {
    let dir = tmp_dir("zfd-log");
    let full = dir.join("full.mcap");
    // every channel at every tick: 8 MB chunks fill every 0.7 s or so
    let out = zfd(&[
        "simulate",
        "--duration",
        "2.5",
        "--diag-rate",
        "all",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let data = std::fs::read(&full).unwrap();
    let k = chunks(&data).len() / 2;
    assert!(k >= 2, "{} chunks", chunks(&data).len());
    let (cut, kept) = cut_inside_chunk(&data, k);
    let partial = dir.join("run.mcap.partial");
    std::fs::write(&partial, &cut).unwrap();

    let out = zfd(&["log", "recover", partial.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains(&format!("kept {k} chunks ({kept} messages)")),
        "{stdout}"
    );
    assert!(stdout.contains("dropped 1 chunk "), "{stdout}");
    assert!(stdout.contains("cut inside a chunk"), "{stdout}");
    assert_eq!(
        std::fs::read(&partial).unwrap(),
        cut,
        "the input is untouched"
    );

    let recovered = dir.join("run.mcap");
    let rdata = std::fs::read(&recovered).unwrap();
    let got = messages(&rdata);
    assert_eq!(got.len(), kept);
    assert_eq!(got[..], messages(&data)[..kept]);
    let s = mcap::Summary::read(&rdata)
        .unwrap()
        .expect("summary section");
    assert_eq!(s.stats.as_ref().unwrap().message_count, kept as u64);
    // the channels and schemas keep their ids
    let orig = mcap::Summary::read(&data).unwrap().unwrap();
    for (id, c) in &orig.channels {
        let r = &s.channels[id];
        assert_eq!(
            (&r.topic, r.schema.as_ref().map(|s| s.id)),
            (&c.topic, c.schema.as_ref().map(|s| s.id))
        );
    }
    let log = zfd::read_log(&recovered).expect("read_log reads it");
    assert!(log.urdf.is_some());
    // the run's description written at the start is kept: the times read
    // back as the run's
    assert_eq!(log.run["status"], "running");
    assert_eq!(log.run["scenario"], "drag-j2");
    let last = log.records.last().expect("records");
    assert!(last.t > 0.1 && last.t < 2.5, "{}", last.t);
    assert_eq!(log.records[0].t, 0.0);
    let meta = mcap::read::LinearReader::new(&rdata)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Metadata(m) if m.name == zfd::RECOVERED_METADATA => {
                Some(m.metadata)
            }
            _ => None,
        })
        .next()
        .expect("zfd.recovered metadata");
    assert_eq!(meta["chunks_kept"], k.to_string());
    assert_eq!(meta["chunks_dropped"], "1");
    assert_eq!(meta["from"], "run.mcap.partial");
}

/// A file of two channels (ids 7 and 9, schemas 3 and 5) in 4 kB chunks
/// of `compression`.
fn small_chunks(path: &Path, compression: Option<Compression>) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(4096))
        .create(f)
        .unwrap();
    let none = BTreeMap::new();
    w.add_schema_with_id(3, "a", "jsonschema", b"{}").unwrap();
    w.add_schema_with_id(5, "b", "jsonschema", b"{\"type\":\"object\"}")
        .unwrap();
    w.add_channel_with_id(7, 3, "/a", "json", &none).unwrap();
    w.add_channel_with_id(9, 5, "/b", "json", &none).unwrap();
    w.attach(&mcap::Attachment {
        log_time: 1,
        create_time: 2,
        name: "x.txt".into(),
        media_type: "text/plain".into(),
        data: Cow::Borrowed(b"attached"),
    })
    .unwrap();
    for i in 0..3000u32 {
        let header = MessageHeader {
            channel_id: if i % 3 == 0 { 9 } else { 7 },
            sequence: i.wrapping_mul(2_654_435_761),
            log_time: u64::from(i) * 1000 + 7,
            publish_time: u64::from(i) * 1000,
        };
        let body = format!(
            "{{\"i\":{i},\"pad\":\"{}\"}}",
            "x".repeat((i % 50) as usize)
        );
        w.write_to_known_channel(&header, body.as_bytes()).unwrap();
    }
    w.finish().unwrap();
}

/// zstd, lz4 and uncompressed chunks, cut inside the third: the first two
/// kept message for message, the attachment too, the new chunks of the
/// input's compression.
#[test]
fn every_chunk_compression_is_recovered() {
    for (name, c) in [
        ("zstd", Some(Compression::Zstd)),
        ("lz4", Some(Compression::Lz4)),
        ("none", None),
    ] {
        let dir = tmp_dir(&format!("compression-{name}"));
        let full = dir.join("full.mcap");
        small_chunks(&full, c);
        let data = std::fs::read(&full).unwrap();
        let (cut, kept) = cut_inside_chunk(&data, 2);
        let partial = dir.join("cut.mcap.partial");
        std::fs::write(&partial, &cut).unwrap();
        let out = dir.join("cut.mcap");
        let s = zfd::recover_log(&partial, &out, false).unwrap();
        assert_eq!((s.chunks_kept, s.chunks_dropped), (2, 1), "{name}");
        assert_eq!(s.messages, kept as u64, "{name}");
        assert_eq!(s.attachments, 1, "{name}");
        assert!(!s.was_finished);
        let rdata = std::fs::read(&out).unwrap();
        assert_eq!(messages(&rdata)[..], messages(&data)[..kept], "{name}");
        for (ci, _) in chunks(&rdata) {
            assert_eq!(ci.compression, name.replace("none", ""), "{name}");
        }
        let sum = mcap::Summary::read(&rdata).unwrap().unwrap();
        assert_eq!(sum.attachment_indexes.len(), 1);
        assert_eq!(sum.schemas.keys().copied().max(), Some(5));
        let mut ids: Vec<u16> = sum.channels.keys().copied().collect();
        ids.sort();
        assert_eq!(ids, [7, 9], "{name}");
    }
}

/// A finished file goes through whole: every message, nothing dropped.
#[test]
fn a_finished_file_is_kept_whole() {
    let dir = tmp_dir("finished");
    let full = dir.join("full.mcap");
    small_chunks(&full, Some(Compression::Zstd));
    let data = std::fs::read(&full).unwrap();
    let out = dir.join("copy.mcap");
    let s = zfd::recover_log(&full, &out, false).unwrap();
    assert!(s.was_finished);
    assert_eq!(s.chunks_dropped, 0);
    assert_eq!(messages(&std::fs::read(&out).unwrap()), messages(&data));
}

/// The files of `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Not MCAP, empty, cut inside the header, a directory, a missing file, a
/// name without `.partial` and no `--out`, an output that exists: one
/// `zfd: error:` line each, exit 2, nothing written.
#[test]
fn hostile_input_is_refused_with_one_line() {
    let dir = tmp_dir("hostile");
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let mut header_cut = mcap::MAGIC.to_vec();
    header_cut.extend_from_slice(&[0x01, 40, 0, 0, 0, 0, 0, 0, 0, 4, 0]);
    let cases: Vec<(PathBuf, &str)> = vec![
        (
            write("text.mcap.partial", b"hello, not mcap\n"),
            "not an MCAP file",
        ),
        (write("empty.mcap.partial", b""), "the file is empty"),
        (
            write("magic.mcap.partial", &mcap::MAGIC[..5]),
            "inside its MCAP magic",
        ),
        (
            write("header.mcap.partial", &header_cut),
            "inside its MCAP header",
        ),
        (dir.join("missing.mcap.partial"), "No such file"),
        (write("run.mcap", b"x"), "does not end in .partial"),
    ];
    std::fs::create_dir(dir.join("adir.mcap.partial")).unwrap();
    let before = listing(&dir);
    for (path, why) in cases
        .into_iter()
        .chain([(dir.join("adir.mcap.partial"), "directory")])
    {
        let out = zfd(&["log", "recover", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.starts_with("zfd: error: "), "{stderr}");
        assert!(stderr.contains(why), "{}: {stderr}", path.display());
        assert_eq!(listing(&dir), before, "{}", path.display());
    }
    // an output that exists is kept, unless --force
    let good = dir.join("good.mcap");
    small_chunks(&good, None);
    let taken = write("taken.mcap", b"mine");
    let out = zfd(&[
        "log",
        "recover",
        good.to_str().unwrap(),
        "--out",
        taken.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--force"));
    assert_eq!(std::fs::read(&taken).unwrap(), b"mine");
    let out = zfd(&[
        "log",
        "recover",
        good.to_str().unwrap(),
        "--out",
        taken.to_str().unwrap(),
        "--force",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        zfd::recover_log(&good, &good, true).is_err(),
        "its own input"
    );
}
