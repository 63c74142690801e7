//! [`recover_log`]: a log cut short (a `.partial` file left by a crash or a
//! kill) made into a valid MCAP file, every complete chunk kept.
//!
//! It works at the MCAP record level and never decodes a message payload,
//! so it serves any message encoding: the records are framed (opcode, u64
//! length, body) from the magic on, up to the data end or to the first
//! record the file does not hold whole; each complete chunk is decompressed
//! (its CRC checked by the `mcap` crate) and its schemas, channels and
//! messages are written again, with their ids, log and publish times,
//! sequence numbers and bytes as they were, into chunks of the same
//! compression (zstd, lz4 or none); the attachments, metadata and records
//! outside chunks are kept too. The indexes and the summary section are the
//! `mcap` writer's, new. A metadata record `zfd.recovered` says what was
//! kept and dropped. The output is written to a temporary file beside it and
//! renamed when complete: an error leaves nothing.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::read::{parse_record, ChunkReader};
use mcap::records::{op, Metadata, Record};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};

use super::LogError;

/// Name of the metadata record a recovered file gets.
pub const RECOVERED_METADATA: &str = "zfd.recovered";

/// What [`recover_log`] kept and dropped.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RecoverStats {
    /// The file written.
    pub path: PathBuf,
    /// Complete chunks kept.
    pub chunks_kept: u64,
    /// Chunks dropped: the one the file ends inside (if it ends inside a
    /// chunk), and any complete one that fails to decompress or its CRC.
    pub chunks_dropped: u64,
    /// Messages kept (from the kept chunks, and outside chunks).
    pub messages: u64,
    /// Messages of kept chunks dropped because their channel was defined
    /// only in a dropped chunk (none in a file cut at its end).
    pub messages_dropped: u64,
    /// Attachments kept.
    pub attachments: u64,
    /// Metadata records kept (`zfd.recovered` not counted).
    pub metadata: u64,
    /// Whether the input had its data end record (it was a finished file:
    /// nothing was cut).
    pub was_finished: bool,
    /// Bytes of the input after the last record kept (the cut record, or
    /// the summary section of a finished file).
    pub bytes_dropped: u64,
    /// Where the input ends, in words (e.g. "cut inside a chunk (opcode
    /// 0x06) at byte 1234").
    pub end: String,
    /// Size of the file written \[bytes\].
    pub bytes: u64,
}

/// One record of the input: its offset, opcode and body.
struct Framed<'a> {
    offset: usize,
    opcode: u8,
    body: &'a [u8],
}

/// The input's records as framed, and how it ends.
struct Framing<'a> {
    records: Vec<Framed<'a>>,
    /// Offset just past the last whole record.
    end: usize,
    /// The opcode of the record the file ends inside, if it does.
    cut_opcode: Option<u8>,
    finished: bool,
}

/// Reads the MCAP file `input`, cut short or not, and writes what it holds
/// whole to `output` as a valid MCAP file (summary section and indexes):
/// the header, schemas, channels, attachments, metadata and every complete
/// chunk; a chunk the file ends inside is dropped, and so is a complete one
/// that does not decompress or fails its CRC. Records are kept byte for
/// byte (schema and channel ids, message data, log and publish times,
/// sequences); a metadata record `zfd.recovered` notes the recovery. The
/// new chunks have the compression of the input's first chunk.
///
/// `output` is written atomically (a temporary file beside it, renamed when
/// complete); an existing `output` is replaced only with `overwrite`.
///
/// Errors: [`LogError::Io`] if `input` cannot be read (missing, a
/// directory) or `output` cannot be written (or exists, without
/// `overwrite`); [`LogError::NotRecoverable`] if `input` is not an MCAP
/// file (empty, no magic, cut inside its header) or is `output` itself;
/// [`LogError::Mcap`] if writing fails or the input's schemas or channels
/// contradict each other.
pub fn recover_log(input: &Path, output: &Path, overwrite: bool) -> Result<RecoverStats, LogError> {
    let not_recoverable = |reason: String| LogError::NotRecoverable {
        path: input.to_path_buf(),
        reason,
    };
    if same_file(input, output) {
        return Err(not_recoverable(format!(
            "the output {} is the input itself",
            output.display()
        )));
    }
    let data = std::fs::read(input).map_err(|source| LogError::Io {
        path: input.to_path_buf(),
        source,
    })?;
    let framing = frame(&data).map_err(not_recoverable)?;
    let Some(Record::Header(header)) = framing
        .records
        .first()
        .and_then(|r| parse_record(r.opcode, r.body).ok())
    else {
        return Err(not_recoverable(
            "the file is cut inside its MCAP header: nothing to recover".into(),
        ));
    };
    let io_out = |source| LogError::Io {
        path: output.to_path_buf(),
        source,
    };
    let dir = match output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".zfd-recover-").suffix(".partial");
    #[cfg(unix)]
    {
        // the mode File::create gives (0666 less the umask), not tempfile's 0600
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let tmp = builder.tempfile_in(dir).map_err(io_out)?;
    let mcap_out = |source| LogError::Mcap {
        path: output.to_path_buf(),
        source,
    };
    let options = WriteOptions::new()
        .profile(header.profile.clone())
        .library(format!(
            "{}; recovered by zfd {} (mcap-rs)",
            header.library,
            env!("CARGO_PKG_VERSION")
        ))
        .compression(chunk_compression(&framing))
        .chunk_size(Some(chunk_size(&framing)));
    let mut w = options
        .create(BufWriter::with_capacity(1 << 16, tmp))
        .map_err(mcap_out)?;
    let mut stats = copy_records(&framing, &mut w).map_err(mcap_out)?;
    stats.was_finished = framing.finished;
    // the chunk the file ends inside (its messages are lost)
    stats.chunks_dropped += u64::from(framing.cut_opcode == Some(op::CHUNK));
    stats.bytes_dropped = (data.len() - framing.end) as u64;
    stats.end = describe_end(&framing, data.len());
    w.write_metadata(&recovered_metadata(input, &stats))
        .map_err(mcap_out)?;
    w.finish().map_err(mcap_out)?;
    let tmp = w
        .into_inner()
        .into_inner()
        .map_err(|e| io_out(e.into_error()))?;
    tmp.as_file().sync_all().map_err(io_out)?;
    stats.bytes = tmp.as_file().metadata().map_err(io_out)?.len();
    let persisted = if overwrite {
        tmp.persist(output)
    } else {
        tmp.persist_noclobber(output)
    };
    persisted.map_err(|e| io_out(e.error))?;
    stats.path = output.to_path_buf();
    Ok(stats)
}

/// Whether `a` and `b` name one existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// The records of `data` from its magic on, up to its data end or the
/// first record it does not hold whole.
fn frame(data: &[u8]) -> Result<Framing<'_>, String> {
    let magic = mcap::MAGIC;
    if data.is_empty() {
        return Err("the file is empty: not an MCAP file".into());
    }
    if data.len() < magic.len() && magic.starts_with(data) {
        return Err("the file is cut inside its MCAP magic: nothing to recover".into());
    }
    if !data.starts_with(magic) {
        return Err("not an MCAP file (it does not start with the MCAP magic)".into());
    }
    let mut f = Framing {
        records: Vec::new(),
        end: magic.len(),
        cut_opcode: None,
        finished: false,
    };
    let mut pos = magic.len();
    while pos < data.len() {
        let rest = &data[pos..];
        let Some(len) = rest
            .get(1..9)
            .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
        else {
            f.cut_opcode = Some(rest[0]);
            break;
        };
        let opcode = rest[0];
        let body_len = usize::try_from(len).unwrap_or(usize::MAX);
        if body_len > rest.len() - 9 {
            f.cut_opcode = Some(opcode);
            break;
        }
        f.records.push(Framed {
            offset: pos,
            opcode,
            body: &rest[9..9 + body_len],
        });
        pos += 9 + body_len;
        f.end = pos;
        if opcode == op::DATA_END {
            f.finished = true;
            break;
        }
    }
    Ok(f)
}

/// The compression of the input's first chunk (none without chunks, or
/// for a compression the `mcap` crate does not write).
fn chunk_compression(f: &Framing<'_>) -> Option<Compression> {
    let first = f.records.iter().find(|r| r.opcode == op::CHUNK)?;
    match parse_record(first.opcode, first.body) {
        Ok(Record::Chunk { header, .. }) => match header.compression.as_str() {
            "zstd" => Some(Compression::Zstd),
            "lz4" => Some(Compression::Lz4),
            _ => None,
        },
        _ => None,
    }
}

/// The input's largest chunk (uncompressed), at least 64 kB: the new
/// chunks' size.
fn chunk_size(f: &Framing<'_>) -> u64 {
    f.records
        .iter()
        .filter(|r| r.opcode == op::CHUNK)
        .filter_map(|r| match parse_record(r.opcode, r.body) {
            Ok(Record::Chunk { header, .. }) => Some(header.uncompressed_size),
            _ => None,
        })
        .max()
        .unwrap_or(0)
        .max(64 << 10)
}

/// Writes the records of `f` to `w` (the header excepted: `w` wrote its
/// own); counts what it kept and dropped.
fn copy_records<W: Write + std::io::Seek>(
    f: &Framing<'_>,
    w: &mut Writer<W>,
) -> Result<RecoverStats, McapError> {
    let mut stats = RecoverStats::default();
    for r in &f.records[1..] {
        let Ok(rec) = parse_record(r.opcode, r.body) else {
            // a record whose body does not parse: dropped (a chunk counted)
            stats.chunks_dropped += u64::from(r.opcode == op::CHUNK);
            continue;
        };
        match rec {
            Record::Chunk { header, data } => {
                let inner: Result<Vec<Record<'_>>, McapError> =
                    ChunkReader::new(header, &data).and_then(|c| c.collect());
                match inner {
                    Ok(records) => {
                        stats.chunks_kept += 1;
                        for rec in records {
                            copy_record(rec, w, &mut stats)?;
                        }
                    }
                    Err(_) => stats.chunks_dropped += 1,
                }
            }
            rec => copy_record(rec, w, &mut stats)?,
        }
    }
    Ok(stats)
}

/// Writes one record (of a chunk or outside one) as it was; the indexes,
/// statistics and summary records are left to the writer.
fn copy_record<W: Write + std::io::Seek>(
    rec: Record<'_>,
    w: &mut Writer<W>,
    stats: &mut RecoverStats,
) -> Result<(), McapError> {
    match rec {
        Record::Schema { header, data } => {
            w.add_schema_with_id(header.id, &header.name, &header.encoding, &data)?;
        }
        Record::Channel(c) => {
            w.add_channel_with_id(
                c.id,
                c.schema_id,
                &c.topic,
                &c.message_encoding,
                &c.metadata,
            )?;
        }
        Record::Message { header, data } => match w.write_to_known_channel(&header, &data) {
            Ok(()) => stats.messages += 1,
            Err(McapError::UnknownChannel(..)) => stats.messages_dropped += 1,
            Err(e) => return Err(e),
        },
        Record::Attachment { header, data, .. } => {
            w.attach(&Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name,
                media_type: header.media_type,
                data,
            })?;
            stats.attachments += 1;
        }
        Record::Metadata(m) => {
            w.write_metadata(&m)?;
            stats.metadata += 1;
        }
        Record::Unknown { opcode, data } if opcode >= 0x80 => {
            w.write_private_record(opcode, &data, Default::default())?;
        }
        _ => {}
    }
    Ok(())
}

/// How the input ended, in words.
fn describe_end(f: &Framing<'_>, len: usize) -> String {
    let at = f.records.last().map_or(f.end, |r| r.offset);
    match f.cut_opcode {
        _ if f.finished => format!("a finished file (data end at byte {at})"),
        Some(op::CHUNK) => format!("cut inside a chunk at byte {}", f.end),
        Some(opcode) => format!(
            "cut inside a record (opcode 0x{opcode:02x}) at byte {}",
            f.end
        ),
        None => format!("ends after a whole record at byte {len}"),
    }
}

/// The `zfd.recovered` metadata: where from, what was kept and dropped.
fn recovered_metadata(input: &Path, s: &RecoverStats) -> Metadata {
    let mut m = BTreeMap::new();
    let name = input.file_name().map_or_else(
        || input.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    m.insert("from".into(), name);
    m.insert("end".into(), s.end.clone());
    m.insert("chunks_kept".into(), s.chunks_kept.to_string());
    m.insert("chunks_dropped".into(), s.chunks_dropped.to_string());
    m.insert("messages".into(), s.messages.to_string());
    m.insert("messages_dropped".into(), s.messages_dropped.to_string());
    m.insert("bytes_dropped".into(), s.bytes_dropped.to_string());
    m.insert("zfd_version".into(), env!("CARGO_PKG_VERSION").into());
    Metadata {
        name: RECOVERED_METADATA.into(),
        metadata: m,
    }
}
