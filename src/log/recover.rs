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
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::read::{parse_record, ChunkReader};
use mcap::records::{op, ChunkHeader, Header, Metadata, Record};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};
use tempfile::NamedTempFile;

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

/// The recovered file while it is written: its records wait for the
/// input's first chunk, whose compression the new chunks take.
enum Out {
    Waiting(Vec<Record<'static>>),
    Writing(Box<Writer<BufWriter<NamedTempFile>>>),
}

/// Reads the MCAP file `input`, cut short or not, and writes what it holds
/// whole to `output` as a valid MCAP file (summary section and indexes):
/// the header, schemas, channels, attachments, metadata and every complete
/// chunk; a chunk the file ends inside is dropped, and so is a complete one
/// that does not decompress or fails its CRC. Records are kept byte for
/// byte (schema and channel ids, message data, log and publish times,
/// sequences); a metadata record `zfd.recovered` notes the recovery. The
/// new chunks have the compression of the input's first chunk. The input
/// is read one record at a time (a chunk, about 4.5-5 MB of a zfd log, is the
/// most held in memory).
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
    let not_recoverable = |reason: &str| LogError::NotRecoverable {
        path: input.to_path_buf(),
        reason: reason.into(),
    };
    if same_file(input, output) {
        return Err(not_recoverable(&format!(
            "the output {} is the input itself",
            output.display()
        )));
    }
    let io_in = |source| LogError::Io {
        path: input.to_path_buf(),
        source,
    };
    let mut reader = Input::open(input).map_err(io_in)?;
    let header = reader.header().map_err(|e| match e {
        InputError::Io(e) => io_in(e),
        InputError::NotMcap(why) => not_recoverable(why),
    })?;
    let io_out = |source| LogError::Io {
        path: output.to_path_buf(),
        source,
    };
    let mcap_out = |source| LogError::Mcap {
        path: output.to_path_buf(),
        source,
    };
    let tmp = temporary_beside(output).map_err(io_out)?;
    let options = WriteOptions::new()
        .profile(header.profile.clone())
        .library(format!(
            "{}; recovered by zfd {} (mcap-rs)",
            header.library,
            env!("CARGO_PKG_VERSION")
        ));
    let mut stats = RecoverStats::default();
    let mut out = Out::Waiting(Vec::new());
    let mut tmp = Some(tmp);
    while let Some((opcode, body)) = reader.next_record().map_err(io_in)? {
        let Ok(rec) = parse_record(opcode, body) else {
            // a record whose body does not parse: dropped (a chunk counted)
            stats.chunks_dropped += u64::from(opcode == op::CHUNK);
            continue;
        };
        match rec {
            Record::Chunk { header, data } => {
                start(&mut out, Some(&header), &mut tmp, &options, &mut stats).map_err(mcap_out)?;
                let Out::Writing(w) = &mut out else {
                    unreachable!("started above")
                };
                copy_chunk(header, &data, w, &mut stats).map_err(mcap_out)?;
            }
            rec => match &mut out {
                Out::Waiting(v) => v.push(rec.into_owned()),
                Out::Writing(w) => copy_record(rec, w, &mut stats).map_err(mcap_out)?,
            },
        }
    }
    start(&mut out, None, &mut tmp, &options, &mut stats).map_err(mcap_out)?;
    let Out::Writing(mut w) = out else {
        unreachable!("started above")
    };
    stats.was_finished = reader.finished;
    // the chunk the file ends inside (its messages are lost)
    stats.chunks_dropped += u64::from(reader.cut == Some(op::CHUNK));
    stats.bytes_dropped = reader.size - reader.end;
    stats.end = reader.describe_end();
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

/// Target uncompressed size of the recovered file's chunks \[bytes\]: the
/// logger's (a zfd log's first chunk, which holds only its schemas and
/// channels, says nothing of the others).
const CHUNK_SIZE: u64 = 8 << 20;

/// Starts the recovered file at the input's first chunk (`None`: at the
/// end of a file without one), its chunks of that chunk's compression, and
/// writes the records that waited for it.
fn start(
    out: &mut Out,
    chunk: Option<&ChunkHeader>,
    tmp: &mut Option<NamedTempFile>,
    options: &WriteOptions,
    stats: &mut RecoverStats,
) -> Result<(), McapError> {
    let (Out::Waiting(waiting), Some(file)) = (&mut *out, tmp.take()) else {
        return Ok(());
    };
    let compression = chunk.and_then(|c| match c.compression.as_str() {
        "zstd" => Some(Compression::Zstd),
        "lz4" => Some(Compression::Lz4),
        _ => None,
    });
    let mut w = options
        .clone()
        .compression(compression)
        .chunk_size(Some(CHUNK_SIZE))
        .create(BufWriter::with_capacity(1 << 16, file))?;
    for rec in std::mem::take(waiting) {
        copy_record(rec, &mut w, stats)?;
    }
    *out = Out::Writing(Box::new(w));
    Ok(())
}

/// Whether `a` and `b` name one existing file.
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    }
}

/// A temporary file in `path`'s directory, with the mode
/// [`File::create`] gives (0666 less the umask), not tempfile's 0600.
fn temporary_beside(path: &Path) -> std::io::Result<NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".zfd-recover-").suffix(".partial");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    builder.tempfile_in(dir)
}

/// Why the input is not MCAP, or an I/O error reading it.
enum InputError {
    Io(std::io::Error),
    NotMcap(&'static str),
}

/// The input, framed record by record (opcode, u64 length, body) from its
/// magic on, up to its data end or the first record it does not hold whole.
struct Input {
    file: BufReader<File>,
    size: u64,
    /// Offset just past the last whole record.
    end: u64,
    /// The opcode of the record the file ends inside, if it does.
    cut: Option<u8>,
    /// Whether the data end record was reached.
    finished: bool,
    /// The current record's body.
    body: Vec<u8>,
}

impl Input {
    fn open(path: &Path) -> std::io::Result<Self> {
        let file = File::open(path)?;
        let meta = file.metadata()?;
        if meta.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, not a file",
            ));
        }
        Ok(Self {
            file: BufReader::with_capacity(1 << 16, file),
            size: meta.len(),
            end: 0,
            cut: None,
            finished: false,
            body: Vec::new(),
        })
    }

    /// Reads the magic and the header record.
    fn header(&mut self) -> Result<Header, InputError> {
        let magic = mcap::MAGIC;
        if self.size == 0 {
            return Err(InputError::NotMcap("the file is empty: not an MCAP file"));
        }
        let mut head = vec![0; magic.len().min(self.size as usize)];
        self.file.read_exact(&mut head).map_err(InputError::Io)?;
        if !magic.starts_with(&head) {
            return Err(InputError::NotMcap(
                "not an MCAP file (it does not start with the MCAP magic)",
            ));
        }
        if head.len() < magic.len() {
            return Err(InputError::NotMcap(
                "the file is cut inside its MCAP magic: nothing to recover",
            ));
        }
        self.end = magic.len() as u64;
        let cut = "the file is cut inside its MCAP header: nothing to recover";
        match self.next_record().map_err(InputError::Io)? {
            Some((opcode, body)) => match parse_record(opcode, body) {
                Ok(Record::Header(h)) => Ok(h),
                _ => Err(InputError::NotMcap(
                    "not an MCAP file (its first record is not a valid header)",
                )),
            },
            None => Err(InputError::NotMcap(cut)),
        }
    }

    /// The next whole record, or `None` at the data end or where the file
    /// is cut.
    fn next_record(&mut self) -> std::io::Result<Option<(u8, &[u8])>> {
        if self.finished || self.cut.is_some() || self.end == self.size {
            return Ok(None);
        }
        let left = self.size - self.end;
        let mut head = [0u8; 9];
        let n = left.min(9) as usize;
        self.file.read_exact(&mut head[..n])?;
        let opcode = head[0];
        let len = u64::from_le_bytes(head[1..].try_into().expect("8 bytes"));
        if left < 9 || len > left - 9 {
            self.cut = Some(opcode);
            return Ok(None);
        }
        self.body.resize(len as usize, 0);
        self.file.read_exact(&mut self.body)?;
        self.end += 9 + len;
        self.finished = opcode == op::DATA_END;
        Ok(Some((opcode, &self.body)))
    }

    /// How the input ends, in words.
    fn describe_end(&self) -> String {
        match self.cut {
            _ if self.finished => format!("a finished file (data end before byte {})", self.end),
            Some(op::CHUNK) => format!("cut inside a chunk at byte {}", self.end),
            Some(opcode) => format!(
                "cut inside a record (opcode 0x{opcode:02x}) at byte {}",
                self.end
            ),
            None => format!("ends after a whole record at byte {}", self.size),
        }
    }
}

/// The records of a complete chunk written again; a chunk that does not
/// decompress or fails its CRC is dropped whole.
fn copy_chunk<W: Write + Seek>(
    header: ChunkHeader,
    data: &[u8],
    w: &mut Writer<W>,
    stats: &mut RecoverStats,
) -> Result<(), McapError> {
    let inner: Result<Vec<Record<'_>>, McapError> =
        ChunkReader::new(header, data).and_then(|c| c.collect());
    match inner {
        Ok(records) => {
            stats.chunks_kept += 1;
            for rec in records {
                copy_record(rec, w, stats)?;
            }
        }
        Err(_) => stats.chunks_dropped += 1,
    }
    Ok(())
}

/// Writes one record (of a chunk or outside one) as it was; the indexes,
/// statistics and summary records are left to the writer.
fn copy_record<W: Write + Seek>(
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
