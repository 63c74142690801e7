//! [`McapOut`]'s files read back with the `mcap` crate's readers (every CRC
//! checked), for each compression; its I/O errors.

use std::collections::BTreeMap;
use std::io::{self, Write};

use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::McapOut;
use crate::log::LogCompression;

const COMPRESSIONS: [(LogCompression, &str); 3] = [
    (LogCompression::Lz4, "lz4"),
    (LogCompression::Zstd, "zstd"),
    (LogCompression::None, ""),
];

/// A message as written: channel, sequence, log time, publish time, data.
type Msg = (u16, u32, u64, u64, Vec<u8>);

/// Messages on channels 1-3, of varying sizes and compressibility, their
/// log times rising but for one that goes back (the times' bounds are the
/// min and max, not the first and last).
fn messages(count: u32) -> Vec<Msg> {
    (0..count)
        .map(|k| {
            let channel = (k % 3) as u16 + 1;
            let len = 10 + (k as usize * 37) % 300;
            let data: Vec<u8> = (0..len)
                .map(|i| (i as u32 * k).wrapping_mul(2_654_435_761).to_le_bytes()[3] % 23)
                .collect();
            let t = if k == 500 {
                7
            } else {
                1_000 + 10 * u64::from(k)
            };
            (channel, k / 3, t, t + 1, data)
        })
        .collect()
}

/// A file of two schemas (one given twice), three channels (one without a
/// schema), an attachment and two metadata records around `msgs`, in
/// chunks of `chunk` bytes; its bytes and the size `finish` reported.
fn write<W: Write>(
    w: W,
    compression: LogCompression,
    chunk: usize,
    msgs: &[Msg],
) -> io::Result<(W, u64)> {
    let mut out = McapOut::new(w, "zfd test", compression, chunk)?;
    let a = out.add_schema("a.A", "protobuf", b"schema a")?;
    let b = out.add_schema("b.B", "jsonschema", b"{}")?;
    assert_eq!(out.add_schema("a.A", "protobuf", b"schema a")?, a);
    out.add_channel(a, "/a", "protobuf")?;
    out.add_channel(b, "/b", "json")?;
    out.add_channel(0, "/raw", "")?;
    out.attachment(5, 6, "robot.urdf", "application/xml", b"<robot/>")?;
    let mut meta = BTreeMap::new();
    meta.insert("status".to_string(), "running".to_string());
    for (k, (channel, seq, log, publish, data)) in msgs.iter().enumerate() {
        if k == msgs.len() / 2 {
            out.metadata("zfd.run", &meta)?;
        }
        out.message(*channel, *seq, *log, *publish, data)?;
    }
    meta.insert("status".to_string(), "complete".to_string());
    out.metadata("zfd.run", &meta)?;
    out.finish()
}

/// Every record of `data` through the `mcap` crate's strictest linear
/// reader (every chunk decompressed and its CRC checked, the data section's
/// and the summary's CRCs, nothing after the end magic), the chunks' inner
/// records included: their opcodes in file order; and the chunks'
/// compressions.
fn strict_records(data: &[u8]) -> (Vec<u8>, Vec<String>) {
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut opcodes = Vec::new();
    let mut rest = data;
    while let Some(event) = reader.next_event() {
        match event.unwrap() {
            LinearReadEvent::ReadRequest(need) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            LinearReadEvent::Record { opcode, .. } => opcodes.push(opcode),
        }
    }
    let compressions = mcap::read::LinearReader::new(data)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Chunk { header, .. } => Some(header.compression),
            _ => None,
        })
        .collect();
    (opcodes, compressions)
}

#[test]
fn every_compression_reads_back_with_the_mcap_crate() {
    let msgs = messages(3000);
    for (compression, name) in COMPRESSIONS {
        let (data, size) = write(Vec::new(), compression, 16 << 10, &msgs).unwrap();
        assert_eq!(size, data.len() as u64, "{name}");
        let (opcodes, compressions) = strict_records(&data);
        let chunks = compressions.len();
        // the schemas' chunk, then chunks of 16 kB either side of the metadata
        assert!(chunks > 10, "{name}: {chunks} chunks");
        assert!(compressions.iter().all(|c| c == name), "{name}");
        assert_eq!(opcodes.first(), Some(&0x01), "{name}: the header first");
        assert_eq!(opcodes.last(), Some(&0x02), "{name}: the footer last");
        let count = |op| opcodes.iter().filter(|&&o| o == op).count();
        // every message, and the schemas and channels in the first chunk and
        // again in the summary
        assert_eq!((count(0x05), count(0x03), count(0x04)), (msgs.len(), 4, 6));

        let summary = mcap::Summary::read(&data).unwrap().expect("a summary");
        let stats = summary.stats.as_ref().expect("statistics");
        assert_eq!(stats.message_count, msgs.len() as u64, "{name}");
        assert_eq!(
            (stats.schema_count, stats.channel_count, stats.chunk_count),
            (2, 3, chunks as u32),
            "{name}"
        );
        assert_eq!((stats.attachment_count, stats.metadata_count), (1, 2));
        assert_eq!(
            (stats.message_start_time, stats.message_end_time),
            (7, 1_000 + 29_990)
        );
        let per_channel: BTreeMap<u16, u64> = [(1, 1000), (2, 1000), (3, 1000)].into();
        assert_eq!(stats.channel_message_counts, per_channel, "{name}");
        let channel = |id: u16| summary.channels[&id].clone();
        assert_eq!(channel(1).topic, "/a");
        assert_eq!(channel(2).schema.as_ref().unwrap().name, "b.B");
        assert_eq!(channel(2).message_encoding, "json");
        assert!(channel(3).schema.is_none());
        assert_eq!(&summary.schemas[&1].data[..], b"schema a");
        assert_eq!(summary.chunk_indexes.len(), chunks, "{name}");

        // every message index entry leads to its message (the chunk of
        // schemas and channels has none: the crate reads that as no index)
        let mut indexed = 0;
        for index in &summary.chunk_indexes {
            assert_eq!(index.compression, name);
            if index.message_index_offsets.is_empty() {
                assert_eq!(index.message_index_length, 0);
                continue;
            }
            for (ch, entries) in summary.read_message_indexes(&data, index).unwrap() {
                for e in entries {
                    let m = summary.seek_message(&data, index, &e).unwrap();
                    assert_eq!((m.channel.id, m.log_time), (ch.id, e.log_time));
                    indexed += 1;
                }
            }
        }
        assert_eq!(indexed, msgs.len(), "{name}");

        let read: Vec<Msg> = mcap::MessageStream::new(&data)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                let (log, publish) = (m.log_time, m.publish_time);
                (m.channel.id, m.sequence, log, publish, m.data.into_owned())
            })
            .collect();
        assert_eq!(read, msgs, "{name}");

        let a = &summary.attachment_indexes[0];
        let att = mcap::read::attachment(&data, a).unwrap();
        assert_eq!(
            (att.name.as_str(), &att.data[..]),
            ("robot.urdf", &b"<robot/>"[..])
        );
        assert_eq!((att.log_time, att.create_time), (5, 6));
        let meta = &summary.metadata_indexes;
        assert_eq!(meta.len(), 2);
        let last = mcap::read::metadata(&data, &meta[1]).unwrap();
        assert_eq!(last.metadata["status"], "complete");
    }
}

/// Chunks larger than zstd's feed: what zstd compressed while the chunk
/// filled is kept (every compression, for the same messages).
#[test]
fn chunks_larger_than_a_feed_read_back() {
    let msgs = messages(60_000);
    for (compression, name) in COMPRESSIONS {
        let (data, _) = write(Vec::new(), compression, 3 << 20, &msgs).unwrap();
        let (opcodes, compressions) = strict_records(&data);
        assert!(compressions.len() >= 4, "{name}: {compressions:?}");
        let messages = opcodes.iter().filter(|&&o| o == 0x05).count();
        assert_eq!(messages, msgs.len(), "{name}");
        let read = mcap::MessageStream::new(&data).unwrap();
        let same = read.zip(&msgs).all(|(m, w)| m.unwrap().data[..] == w.4[..]);
        assert!(same, "{name}");
    }
}

#[test]
fn the_same_input_gives_the_same_bytes() {
    let msgs = messages(2000);
    for (compression, name) in COMPRESSIONS {
        let a = write(Vec::new(), compression, 8 << 10, &msgs).unwrap().0;
        let b = write(Vec::new(), compression, 8 << 10, &msgs).unwrap().0;
        assert!(a == b, "{name}");
    }
}

#[test]
fn a_file_without_messages_is_valid() {
    let out = McapOut::new(Vec::new(), "zfd test", LogCompression::Lz4, 1 << 20).unwrap();
    let (data, _) = out.finish().unwrap();
    assert_eq!(strict_records(&data).1.len(), 0);
    let summary = mcap::Summary::read(&data).unwrap().expect("a summary");
    assert_eq!(summary.stats.unwrap().message_count, 0);
}

/// A disk that takes `room` bytes and then refuses every write.
struct Full {
    room: usize,
}

impl Write for Full {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if self.room == 0 {
            return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
        }
        let n = buf.len().min(self.room);
        self.room -= n;
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// A write that fails anywhere in the file (the header, a chunk, an index,
/// the summary) is returned, never a panic, and every later call fails too.
#[test]
fn io_errors_are_returned_and_stick() {
    let msgs = messages(600);
    for (compression, name) in COMPRESSIONS {
        let (full, size) = write(Vec::new(), compression, 4 << 10, &msgs).unwrap();
        assert_eq!(full.len() as u64, size);
        for room in (0..full.len()).step_by(997).chain([full.len() - 1]) {
            let e = write(Full { room }, compression, 4 << 10, &msgs).map(|_| ());
            let e = e.expect_err(&format!("{name}: {room} bytes of room"));
            assert_eq!(e.kind(), io::ErrorKind::StorageFull, "{name}: {room}: {e}");
        }
        // after the first failure, nothing more is written
        let mut out = McapOut::new(Full { room: 100 }, "t", compression, 64).unwrap();
        let ch = out.add_channel(0, "/x", "").unwrap();
        let failed = (0..100).find_map(|k| out.message(ch, k, 0, 0, &[0; 50]).err());
        assert!(failed.is_some(), "{name}");
        assert!(out.message(ch, 0, 0, 0, b"x").is_err());
        assert!(out.metadata("m", &BTreeMap::new()).is_err());
        assert!(out.flush().is_err());
        assert!(out.finish().is_err());
    }
}
