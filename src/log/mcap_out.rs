//! The log's MCAP writer: [`McapOut`], hand-written for zfd's logs instead
//! of the `mcap` crate's `Writer` because it is measurably faster on the
//! writer thread's hot path. With every channel at every tick (six messages
//! a tick, lz4), on the project's 2-core machine (2026-12-24; the median of
//! 12 to 14 criterion runs of each writer, the two alternating):
//!
//! | | `mcap` 0.26 `Writer` | `McapOut` |
//! | --- | ---: | ---: |
//! | `log/record_all_channels/paper-arm` (the writer thread's tick) | 7.9 us | 5.6 us (0.66 of the other's, run for run) |
//! | `log/record_all_channels_uncompressed/paper-arm` | 4.3 us | 3.9 us |
//! | `loop/tick_logging/paper-arm` over `loop/tick/paper-arm` in one run (the goal: at most 2) | 2.3 | 1.8 (at most 2 in 12 runs of 14) |
//!
//! The crate hands each message record to lz4's frame encoder in seven
//! small writes (42 `LZ4F_compressUpdate` calls a tick) and keeps the
//! frame's content checksum (XXH32 over every byte); no public API of it
//! buffers the writes or takes a chunk built elsewhere. Here a chunk's
//! records are laid out in one reused buffer, the message index entries
//! kept as they go, and the chunk's CRC and compression are one call each
//! at its end, without the content checksum, which the chunk's CRC makes
//! redundant and which was most of the gain ([`LZ4_CONTENT_CHECKSUM`]).
//! docs/logs.md has the rest (file sizes, the CLI's run times, what was
//! tried).
//!
//! What it writes (<https://mcap.dev/spec>): the magic and the header; the
//! schemas, channels and messages in chunks (lz4 frame, zstd or none) of
//! about `chunk_size` uncompressed bytes, each followed by its message
//! index records; the attachments and metadata outside chunks (each ends
//! the chunk being filled); at [`finish`](McapOut::finish) the data end
//! with the data section's CRC, the summary section (schemas, channels,
//! statistics, chunk, attachment and metadata indexes, summary offsets) and
//! the footer with the summary's CRC. Every CRC is there: each chunk's
//! (over its uncompressed records, which `zfd log recover` checks), each
//! attachment's, the data section's and the summary's. The bytes depend
//! only on what is written, never on timing.
//!
//! zstd runs on a worker thread of its own (zstd's multi-threaded mode,
//! whose output does not depend on timing): the buffer is handed to it in
//! pieces of [`ZSTD_FEED`] bytes as the chunk fills, so that it compresses
//! while the writer thread encodes, as it did behind the `mcap` crate.
//!
//! It writes only forwards (no seek: a chunk's header is written once its
//! compressed size is known), and any I/O or compression error is returned
//! (never a panic), after which every call fails. `recover` keeps the
//! `mcap` crate's writer: it copies arbitrary MCAP files (any ids, private
//! records), off the hot path.

use std::collections::BTreeMap;
use std::io::{self, Write};

use lz4::liblz4::{BlockChecksum, BlockMode, BlockSize, ContentChecksum};
use zstd::stream::raw::{CParameter, Encoder as ZstdEncoder, InBuffer, Operation, OutBuffer};

use super::LogCompression;

/// The MCAP magic, at the file's start and end.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Record opcodes (MCAP spec).
mod op {
    pub(super) const HEADER: u8 = 0x01;
    pub(super) const FOOTER: u8 = 0x02;
    pub(super) const SCHEMA: u8 = 0x03;
    pub(super) const CHANNEL: u8 = 0x04;
    pub(super) const MESSAGE: u8 = 0x05;
    pub(super) const CHUNK: u8 = 0x06;
    pub(super) const MESSAGE_INDEX: u8 = 0x07;
    pub(super) const CHUNK_INDEX: u8 = 0x08;
    pub(super) const ATTACHMENT: u8 = 0x09;
    pub(super) const ATTACHMENT_INDEX: u8 = 0x0A;
    pub(super) const STATISTICS: u8 = 0x0B;
    pub(super) const METADATA: u8 = 0x0C;
    pub(super) const METADATA_INDEX: u8 = 0x0D;
    pub(super) const SUMMARY_OFFSET: u8 = 0x0E;
    pub(super) const DATA_END: u8 = 0x0F;
}

/// A message record's fields before its data: channel id, sequence, log
/// time, publish time \[bytes\].
const MESSAGE_FIELDS: u64 = 2 + 4 + 8 + 8;

/// zstd level: 1, the fastest non-negative level (the library default, 3,
/// is about 4x slower on these logs for a 15 % smaller file). The negative
/// ("fast") levels drop zstd's entropy coding of literals, which is what
/// compresses the digits: level -3 saves a third of zstd's instructions
/// (callgrind) but makes the file 1.7 times larger.
const ZSTD_LEVEL: i32 = 1;

/// zstd worker threads: 1 moves the compression off the writer thread, so
/// that encoding and compression run side by side (zstd's multi-threaded
/// output does not depend on timing, so files stay deterministic).
const ZSTD_WORKERS: u32 = 1;

/// Bytes of a filling chunk handed to zstd at a time \[bytes\]: large, so
/// that the calls are few (8 for a chunk of 8 MiB), small against the
/// chunk, so that zstd's worker has its jobs early.
const ZSTD_FEED: usize = 1 << 20;

/// lz4 frame blocks: 4 MB, linked (as the `mcap` crate's), so that a chunk
/// of 8 MiB is compressed in three `LZ4F_compressUpdate` calls. Measured
/// with every channel at every tick (`log/record_all_channels/paper-arm`,
/// no content checksum): 64 kB blocks, LZ4F's default, took 6.7-7.0 us a
/// tick against 5.2-6.1 us (each block saves its 64 kB dictionary).
const LZ4_BLOCK: BlockSize = BlockSize::Max4MB;

/// No lz4 content checksum (XXH32 over every uncompressed byte), nor block
/// checksums: the chunk's CRC covers the same bytes (`zfd log recover` and
/// the readers that validate check it), and the content checksum cost 1.5-2.4
/// us of the writer's tick even as one call per block (7.6 us with it, 5.2-6.1
/// without, in the bench above: XXH32 was 16 % of the profile). The LZ4
/// frame format makes both optional (the frame's header says which are
/// there), so any frame decoder reads the frames; the tests read them with
/// the `mcap` crate and with Python's `mcap` (`lz4.frame`).
const LZ4_CONTENT_CHECKSUM: ContentChecksum = ContentChecksum::NoChecksum;

/// The largest write to the file \[bytes\] (the `mcap` crate's writes were
/// no larger, through the same 64 kB buffer). A whole chunk in one write
/// (8 MiB uncompressed) made the kernel's page-cache allocation cost
/// 0.1-0.6 s more system time per 10 s run with every channel at every tick
/// on the project's (virtual) machine, in 3 runs of 5; in pieces, in none.
const WRITE_PIECE: usize = 1 << 16;

/// A schema as written (its id is its index + 1).
struct Schema {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// A channel as written (its id is its index + 1), its message count and
/// the message index entries (log time, offset in the chunk's records) of
/// the chunk being filled.
struct Channel {
    schema_id: u16,
    topic: String,
    message_encoding: String,
    messages: u64,
    index: Vec<[u64; 2]>,
}

/// How the chunks are compressed.
enum Compressor {
    None,
    Lz4,
    Zstd(Box<Zstd>),
}

/// The zstd stream of the chunk being filled.
struct Zstd {
    enc: ZstdEncoder<'static>,
    /// Bytes of the chunk's records handed to `enc` so far.
    fed: usize,
}

/// The file so far: its writer, the bytes written and the CRC being
/// computed (the data section's, then the summary's).
struct Counted<W> {
    w: W,
    pos: u64,
    crc: crc32fast::Hasher,
}

/// The MCAP file being written to `W` (see the module's doc).
pub(super) struct McapOut<W: Write> {
    out: Counted<W>,
    compressor: Compressor,
    /// Target uncompressed size of a chunk: a chunk ends before the message
    /// that would go into it once it holds more.
    chunk_size: usize,
    /// The records of the chunk being filled (empty: no chunk open).
    records: Vec<u8>,
    /// The first and last log time of the chunk's messages.
    chunk_times: Option<(u64, u64)>,
    /// The compressed chunk (reused).
    compressed: Vec<u8>,
    /// A record being built (reused).
    scratch: Vec<u8>,
    schemas: Vec<Schema>,
    channels: Vec<Channel>,
    /// The first and last log time of all messages.
    times: Option<(u64, u64)>,
    chunks: u32,
    attachments: u32,
    metadata: u32,
    /// The summary's index records, serialised as they are made.
    chunk_indexes: Vec<u8>,
    attachment_indexes: Vec<u8>,
    metadata_indexes: Vec<u8>,
    /// A write or a compression failed: the file is lost, every call fails.
    failed: bool,
}

impl<W: Write> McapOut<W> {
    /// Writes the magic and the header (empty profile, `library`) to `w`;
    /// chunks compressed as `compression`, of about `chunk_size`
    /// uncompressed bytes.
    pub(super) fn new(
        w: W,
        library: &str,
        compression: LogCompression,
        chunk_size: usize,
    ) -> io::Result<Self> {
        let compressor = match compression {
            LogCompression::None => Compressor::None,
            LogCompression::Lz4 => Compressor::Lz4,
            LogCompression::Zstd => Compressor::Zstd(Box::new(Zstd::new()?)),
        };
        let mut out = Self {
            out: Counted {
                w,
                pos: 0,
                crc: crc32fast::Hasher::new(),
            },
            compressor,
            chunk_size,
            records: Vec::with_capacity(chunk_size + (64 << 10)),
            chunk_times: None,
            compressed: Vec::new(),
            scratch: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            times: None,
            chunks: 0,
            attachments: 0,
            metadata: 0,
            chunk_indexes: Vec::new(),
            attachment_indexes: Vec::new(),
            metadata_indexes: Vec::new(),
            failed: false,
        };
        let mut head = MAGIC.to_vec();
        record(&mut head, op::HEADER, |b| {
            put_str(b, "")?;
            put_str(b, library)
        })?;
        out.guard(|o| o.out.put(&head))?;
        Ok(out)
    }

    /// Runs `f`, and marks the writer failed if it fails; fails at once if
    /// it already has.
    fn guard<T>(&mut self, f: impl FnOnce(&mut Self) -> io::Result<T>) -> io::Result<T> {
        if self.failed {
            return Err(io::Error::other(
                "the MCAP file is lost: an earlier write to it failed",
            ));
        }
        let result = f(self);
        self.failed = result.is_err();
        result
    }

    /// Adds a schema (into the chunk being filled) and returns its id; a
    /// schema of the same name, encoding and data has the id given before.
    pub(super) fn add_schema(
        &mut self,
        name: &str,
        encoding: &str,
        data: &[u8],
    ) -> io::Result<u16> {
        if let Some(k) = self
            .schemas
            .iter()
            .position(|s| s.name == name && s.encoding == encoding && s.data == data)
        {
            return Ok(k as u16 + 1);
        }
        let id = u16::try_from(self.schemas.len() + 1)
            .map_err(|_| invalid("more than 65535 schemas"))?;
        let schema = Schema {
            name: name.into(),
            encoding: encoding.into(),
            data: data.into(),
        };
        self.guard(|o| schema_record(&mut o.records, id, &schema))?;
        self.schemas.push(schema);
        Ok(id)
    }

    /// Adds a channel of schema `schema_id` (0: none), without metadata,
    /// into the chunk being filled, and returns its id.
    pub(super) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        message_encoding: &str,
    ) -> io::Result<u16> {
        if usize::from(schema_id) > self.schemas.len() {
            return Err(invalid("a channel of an unknown schema"));
        }
        let id = u16::try_from(self.channels.len() + 1)
            .map_err(|_| invalid("more than 65535 channels"))?;
        let channel = Channel {
            schema_id,
            topic: topic.into(),
            message_encoding: message_encoding.into(),
            messages: 0,
            index: Vec::new(),
        };
        self.guard(|o| channel_record(&mut o.records, id, &channel))?;
        self.channels.push(channel);
        Ok(id)
    }

    /// Writes a message of channel `channel` into the chunk being filled
    /// (which ends first if it is full). The hot path: a copy into the
    /// chunk's buffer and an index entry.
    pub(super) fn message(
        &mut self,
        channel: u16,
        sequence: u32,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> io::Result<()> {
        if self.failed || self.records.len() > self.chunk_size {
            self.guard(Self::end_chunk)?;
        }
        let Some(ch) = usize::from(channel)
            .checked_sub(1)
            .and_then(|k| self.channels.get_mut(k))
        else {
            return Err(invalid("a message of an unknown channel"));
        };
        let r = &mut self.records;
        ch.index.push([log_time, r.len() as u64]);
        ch.messages += 1;
        r.reserve(9 + MESSAGE_FIELDS as usize + data.len());
        r.push(op::MESSAGE);
        r.extend_from_slice(&(MESSAGE_FIELDS + data.len() as u64).to_le_bytes());
        r.extend_from_slice(&channel.to_le_bytes());
        r.extend_from_slice(&sequence.to_le_bytes());
        r.extend_from_slice(&log_time.to_le_bytes());
        r.extend_from_slice(&publish_time.to_le_bytes());
        r.extend_from_slice(data);
        widen(&mut self.chunk_times, log_time);
        widen(&mut self.times, log_time);
        if let Compressor::Zstd(z) = &mut self.compressor {
            if self.records.len() - z.fed >= ZSTD_FEED {
                let (records, compressed) = (&self.records, &mut self.compressed);
                let fed = z.feed(records, compressed);
                self.failed = fed.is_err();
                fed?;
            }
        }
        Ok(())
    }

    /// Writes an attachment (after the chunk being filled, which ends).
    pub(super) fn attachment(
        &mut self,
        log_time: u64,
        create_time: u64,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> io::Result<()> {
        self.guard(|o| {
            o.end_chunk()?;
            let offset = o.out.pos;
            let rec = &mut o.scratch;
            rec.clear();
            record(rec, op::ATTACHMENT, |b| {
                let fields = b.len();
                put_u64(b, log_time);
                put_u64(b, create_time);
                put_str(b, name)?;
                put_str(b, media_type)?;
                put_u64(b, data.len() as u64);
                b.extend_from_slice(data);
                let crc = crc32fast::hash(&b[fields..]);
                put_u32(b, crc);
                Ok(())
            })?;
            o.out.put(rec)?;
            let length = rec.len() as u64;
            record(&mut o.attachment_indexes, op::ATTACHMENT_INDEX, |b| {
                put_u64(b, offset);
                put_u64(b, length);
                put_u64(b, log_time);
                put_u64(b, create_time);
                put_u64(b, data.len() as u64);
                put_str(b, name)?;
                put_str(b, media_type)
            })?;
            o.attachments += 1;
            Ok(())
        })
    }

    /// Writes a metadata record (after the chunk being filled, which ends).
    pub(super) fn metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> io::Result<()> {
        self.guard(|o| {
            o.end_chunk()?;
            let offset = o.out.pos;
            let rec = &mut o.scratch;
            rec.clear();
            record(rec, op::METADATA, |b| {
                put_str(b, name)?;
                put_map(b, metadata)
            })?;
            o.out.put(rec)?;
            let length = rec.len() as u64;
            record(&mut o.metadata_indexes, op::METADATA_INDEX, |b| {
                put_u64(b, offset);
                put_u64(b, length);
                put_str(b, name)
            })?;
            o.metadata += 1;
            Ok(())
        })
    }

    /// Flushes the writer (what is written so far, not the chunk being
    /// filled).
    pub(super) fn flush(&mut self) -> io::Result<()> {
        self.guard(|o| o.out.w.flush())
    }

    /// Ends the chunk being filled, writes the data end, the summary
    /// section, the footer and the magic, and flushes; the writer and the
    /// file's size.
    pub(super) fn finish(mut self) -> io::Result<(W, u64)> {
        self.guard(|o| {
            o.end_chunk()?;
            // zstd's worker thread is not needed any more
            o.compressor = Compressor::None;
            let data_crc = std::mem::take(&mut o.out.crc).finalize();
            let rec = &mut o.scratch;
            rec.clear();
            record(rec, op::DATA_END, |b| {
                put_u32(b, data_crc);
                Ok(())
            })?;
            o.out.put(rec)?;
            let summary_start = o.out.pos;
            let mut summary = std::mem::take(&mut o.scratch);
            summary.clear();
            o.summary(&mut summary, summary_start)?;
            let crc = crc32fast::hash(&summary);
            put_u32(&mut summary, crc);
            summary.extend_from_slice(MAGIC);
            o.out.w.write_all(&summary)?;
            o.out.pos += summary.len() as u64;
            o.out.w.flush()
        })?;
        Ok((self.out.w, self.out.pos))
    }

    /// Writes the chunk being filled, if any: its chunk record (compressed
    /// in one call; zstd: its last piece), its message index records, and
    /// its chunk index for the summary.
    fn end_chunk(&mut self) -> io::Result<()> {
        if self.records.is_empty() {
            return Ok(());
        }
        let records = &self.records;
        let mut crc = crc32fast::Hasher::new();
        crc.update(records);
        let uncompressed_crc = crc.clone().finalize();
        // empty but for zstd's output so far
        let compressed = &mut self.compressed;
        let uncompressed = matches!(self.compressor, Compressor::None);
        let (compression, data): (&str, &[u8]) = match &mut self.compressor {
            Compressor::None => ("", records),
            Compressor::Lz4 => {
                lz4_frame(records, compressed)?;
                ("lz4", compressed)
            }
            Compressor::Zstd(z) => {
                z.finish(records, compressed)?;
                ("zstd", compressed)
            }
        };
        let (start, end) = self.chunk_times.take().unwrap_or((0, 0));
        let chunk_start = self.out.pos;
        let head = &mut self.scratch;
        head.clear();
        head.push(op::CHUNK);
        let len = 8 + 8 + 8 + 4 + 4 + compression.len() as u64 + 8 + data.len() as u64;
        put_u64(head, len);
        put_u64(head, start);
        put_u64(head, end);
        put_u64(head, records.len() as u64);
        put_u32(head, uncompressed_crc);
        put_str(head, compression)?;
        put_u64(head, data.len() as u64);
        self.out.put(head)?;
        if uncompressed {
            // the data section's CRC from the chunk's
            self.out.put_hashed(data, &crc)?;
        } else {
            self.out.put(data)?;
        }
        let chunk_length = self.out.pos - chunk_start;
        let index_start = self.out.pos;
        let mut offsets = Vec::new();
        for (k, ch) in self.channels.iter_mut().enumerate() {
            if ch.index.is_empty() {
                continue;
            }
            let id = k as u16 + 1;
            offsets.push((id, self.out.pos));
            let rec = &mut self.scratch;
            rec.clear();
            record(rec, op::MESSAGE_INDEX, |b| {
                put_u16(b, id);
                prefixed(b, |b| {
                    for &[time, offset] in &ch.index {
                        put_u64(b, time);
                        put_u64(b, offset);
                    }
                    Ok(())
                })
            })?;
            ch.index.clear();
            self.out.put(rec)?;
        }
        let index_length = self.out.pos - index_start;
        let uncompressed_size = records.len() as u64;
        let compressed_size = data.len() as u64;
        record(&mut self.chunk_indexes, op::CHUNK_INDEX, |b| {
            put_u64(b, start);
            put_u64(b, end);
            put_u64(b, chunk_start);
            put_u64(b, chunk_length);
            prefixed(b, |b| {
                for &(id, offset) in &offsets {
                    put_u16(b, id);
                    put_u64(b, offset);
                }
                Ok(())
            })?;
            put_u64(b, index_length);
            put_str(b, compression)?;
            put_u64(b, compressed_size);
            put_u64(b, uncompressed_size);
            Ok(())
        })?;
        self.chunks += 1;
        self.records.clear();
        self.compressed.clear();
        Ok(())
    }

    /// Appends the summary section to `b` (which starts at file offset
    /// `at`), and the footer up to its CRC.
    fn summary(&self, b: &mut Vec<u8>, at: u64) -> io::Result<()> {
        let mut groups = Vec::new();
        let mut group = |b: &mut Vec<u8>, opcode: u8, start: usize| {
            if b.len() > start {
                groups.push((opcode, at + start as u64, (b.len() - start) as u64));
            }
        };
        let start = b.len();
        for (k, s) in self.schemas.iter().enumerate() {
            schema_record(b, k as u16 + 1, s)?;
        }
        group(b, op::SCHEMA, start);
        let start = b.len();
        for (k, c) in self.channels.iter().enumerate() {
            channel_record(b, k as u16 + 1, c)?;
        }
        group(b, op::CHANNEL, start);
        let start = b.len();
        self.statistics(b)?;
        group(b, op::STATISTICS, start);
        for (opcode, records) in [
            (op::CHUNK_INDEX, &self.chunk_indexes),
            (op::ATTACHMENT_INDEX, &self.attachment_indexes),
            (op::METADATA_INDEX, &self.metadata_indexes),
        ] {
            let start = b.len();
            b.extend_from_slice(records);
            group(b, opcode, start);
        }
        let offsets_start = at + b.len() as u64;
        for (opcode, start, length) in groups {
            record(b, op::SUMMARY_OFFSET, |b| {
                b.push(opcode);
                put_u64(b, start);
                put_u64(b, length);
                Ok(())
            })?;
        }
        b.push(op::FOOTER);
        put_u64(b, 8 + 8 + 4);
        put_u64(b, at);
        put_u64(b, offsets_start);
        Ok(())
    }

    /// Appends the statistics record to `b`.
    fn statistics(&self, b: &mut Vec<u8>) -> io::Result<()> {
        let (start, end) = self.times.unwrap_or((0, 0));
        record(b, op::STATISTICS, |b| {
            put_u64(b, self.channels.iter().map(|c| c.messages).sum());
            put_u16(b, self.schemas.len() as u16);
            put_u32(b, self.channels.len() as u32);
            put_u32(b, self.attachments);
            put_u32(b, self.metadata);
            put_u32(b, self.chunks);
            put_u64(b, start);
            put_u64(b, end);
            prefixed(b, |b| {
                for (k, c) in self.channels.iter().enumerate() {
                    if c.messages > 0 {
                        put_u16(b, k as u16 + 1);
                        put_u64(b, c.messages);
                    }
                }
                Ok(())
            })
        })
    }
}

impl<W: Write> Counted<W> {
    /// Writes `bytes`, counted and in the CRC.
    fn put(&mut self, bytes: &[u8]) -> io::Result<()> {
        write_pieces(&mut self.w, bytes)?;
        self.crc.update(bytes);
        self.pos += bytes.len() as u64;
        Ok(())
    }

    /// Writes `bytes`, whose CRC `hashed` has computed already.
    fn put_hashed(&mut self, bytes: &[u8], hashed: &crc32fast::Hasher) -> io::Result<()> {
        write_pieces(&mut self.w, bytes)?;
        self.crc.combine(hashed);
        self.pos += bytes.len() as u64;
        Ok(())
    }
}

/// `bytes` written to `w` in pieces of [`WRITE_PIECE`] bytes at most.
fn write_pieces(w: &mut impl Write, bytes: &[u8]) -> io::Result<()> {
    bytes
        .chunks(WRITE_PIECE)
        .try_for_each(|piece| w.write_all(piece))
}

impl Zstd {
    fn new() -> io::Result<Self> {
        let mut enc = ZstdEncoder::new(ZSTD_LEVEL)?;
        enc.set_parameter(CParameter::NbWorkers(ZSTD_WORKERS))?;
        Ok(Self { enc, fed: 0 })
    }

    /// Hands the records not yet fed to zstd, its output appended to `out`.
    fn feed(&mut self, records: &[u8], out: &mut Vec<u8>) -> io::Result<()> {
        let mut input = InBuffer::around(&records[self.fed..]);
        while input.pos() < records.len() - self.fed {
            out.reserve(zstd::zstd_safe::CCtx::out_size());
            let pos = out.len();
            let mut output = OutBuffer::around_pos(out, pos);
            self.enc.run(&mut input, &mut output)?;
        }
        self.fed = records.len();
        Ok(())
    }

    /// Ends the chunk's zstd frame (its output appended to `out`) and
    /// readies the encoder for the next (its worker thread kept).
    fn finish(&mut self, records: &[u8], out: &mut Vec<u8>) -> io::Result<()> {
        self.feed(records, out)?;
        loop {
            out.reserve(zstd::zstd_safe::CCtx::out_size());
            let pos = out.len();
            let mut output = OutBuffer::around_pos(out, pos);
            if self.enc.finish(&mut output, true)? == 0 {
                break;
            }
        }
        self.enc.reinit()?;
        self.fed = 0;
        Ok(())
    }
}

/// `records` as one lz4 frame (see [`LZ4_BLOCK`]), appended to `out`.
fn lz4_frame(records: &[u8], out: &mut Vec<u8>) -> io::Result<()> {
    let mut enc = lz4::EncoderBuilder::new()
        .block_size(LZ4_BLOCK)
        .block_mode(BlockMode::Linked)
        .block_checksum(BlockChecksum::NoBlockChecksum)
        .checksum(LZ4_CONTENT_CHECKSUM)
        .build(out)?;
    enc.write_all(records)?;
    enc.finish().1
}

/// Appends the schema record of schema `id` to `b`.
fn schema_record(b: &mut Vec<u8>, id: u16, s: &Schema) -> io::Result<()> {
    record(b, op::SCHEMA, |b| {
        put_u16(b, id);
        put_str(b, &s.name)?;
        put_str(b, &s.encoding)?;
        put_u32(b, len32(s.data.len())?);
        b.extend_from_slice(&s.data);
        Ok(())
    })
}

/// Appends the channel record of channel `id` to `b` (no metadata).
fn channel_record(b: &mut Vec<u8>, id: u16, c: &Channel) -> io::Result<()> {
    record(b, op::CHANNEL, |b| {
        put_u16(b, id);
        put_u16(b, c.schema_id);
        put_str(b, &c.topic)?;
        put_str(b, &c.message_encoding)?;
        put_map(b, &BTreeMap::new())
    })
}

/// Appends a record to `b`: `opcode`, its length and the fields `body`
/// appends.
fn record(
    b: &mut Vec<u8>,
    opcode: u8,
    body: impl FnOnce(&mut Vec<u8>) -> io::Result<()>,
) -> io::Result<()> {
    b.push(opcode);
    let at = b.len();
    b.extend_from_slice(&[0; 8]);
    body(b)?;
    let len = (b.len() - at - 8) as u64;
    b[at..at + 8].copy_from_slice(&len.to_le_bytes());
    Ok(())
}

/// Appends what `body` appends, prefixed by its length in bytes (u32: an
/// MCAP array or map).
fn prefixed(b: &mut Vec<u8>, body: impl FnOnce(&mut Vec<u8>) -> io::Result<()>) -> io::Result<()> {
    let at = b.len();
    b.extend_from_slice(&[0; 4]);
    body(b)?;
    let len = len32(b.len() - at - 4)?;
    b[at..at + 4].copy_from_slice(&len.to_le_bytes());
    Ok(())
}

fn put_u16(b: &mut Vec<u8>, v: u16) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_u32(b: &mut Vec<u8>, v: u32) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}

/// An MCAP string: u32 length, UTF-8 bytes.
fn put_str(b: &mut Vec<u8>, s: &str) -> io::Result<()> {
    put_u32(b, len32(s.len())?);
    b.extend_from_slice(s.as_bytes());
    Ok(())
}

/// An MCAP map of strings (in key order).
fn put_map(b: &mut Vec<u8>, map: &BTreeMap<String, String>) -> io::Result<()> {
    prefixed(b, |b| {
        for (k, v) in map {
            put_str(b, k)?;
            put_str(b, v)?;
        }
        Ok(())
    })
}

/// `n` as an MCAP u32 length, or an error past 4 GiB.
fn len32(n: usize) -> io::Result<u32> {
    u32::try_from(n).map_err(|_| invalid("a string, map or array of 4 GiB or more"))
}

fn invalid(what: &str) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, format!("MCAP: {what}"))
}

/// `times` widened to `t`.
fn widen(times: &mut Option<(u64, u64)>, t: u64) {
    *times = Some(match *times {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    });
}

#[cfg(test)]
#[path = "mcap_out_tests.rs"]
mod tests;
