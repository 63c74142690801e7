//! The log's file: the MCAP writer on `<path>.partial`, from the header,
//! schemas, channels and URDF to the metadata, the end and the rename.
//! What goes in the messages is `encode`'s; when they are written is the
//! writer thread's (`writer`).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions, Writer};

use super::schema::{ChannelSpec, Kind};
use super::URDF_ATTACHMENT;
use super::{LogCompression, LogError, LogOptions, RUN_METADATA, SUMMARY_METADATA};

/// Target uncompressed chunk size \[bytes\] (about 1800 ticks of the paper
/// arm with every channel at every tick): large against zstd's
/// multi-threaded job size, so that little of the compression waits at a
/// chunk's end.
const CHUNK_SIZE: u64 = 8 << 20;

/// zstd level: 1, the fastest non-negative level (the library default, 3,
/// is about 4x slower on these logs for a 15 % smaller file). The negative
/// ("fast") levels drop zstd's entropy coding of literals, which is what
/// compresses the digits: level -3 saves a third of zstd's instructions
/// (callgrind) but makes the file 1.7 times larger.
const ZSTD_LEVEL: u32 = 1;

/// zstd worker threads: 1 moves the compression off the writer thread, so
/// that encoding and compression run side by side (zstd's multi-threaded
/// output does not depend on timing, so files stay deterministic).
const ZSTD_WORKERS: u32 = 1;

/// `<path>.partial`.
pub(super) fn partial_path(path: &Path) -> PathBuf {
    let mut s: OsString = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// The log's file being written.
pub(super) struct FileOut {
    writer: Writer<BufWriter<File>>,
    partial: PathBuf,
    path: PathBuf,
    /// The MCAP channel id of each channel (by the logger's channel index).
    ids: Vec<u16>,
}

impl FileOut {
    /// Creates `<path>.partial` and writes the header, the schemas and
    /// channels of `specs`, the URDF (attachment, and the message
    /// `description` on `/robot_description`) and the early `zfd.run`
    /// record `run`, all at log time `start_ns`.
    pub(super) fn create(
        path: &Path,
        opts: LogOptions,
        specs: &[ChannelSpec],
        urdf: &str,
        description: &[u8],
        start_ns: u64,
        run: BTreeMap<String, String>,
    ) -> Result<Self, LogError> {
        let partial = partial_path(path);
        // reported under the caller's path: `<path>.partial` is our detail,
        // and what fails (a missing directory, no permission) is the same
        let file = File::create(&partial).map_err(|source| LogError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mcap_err = |source| LogError::Mcap {
            path: partial.clone(),
            source,
        };
        let mut writer = open_mcap(file, opts).map_err(mcap_err)?;
        let no_meta = BTreeMap::new();
        let mut ids = Vec::with_capacity(specs.len());
        for c in specs {
            let sid = writer
                .add_schema(c.schema_name, c.schema_encoding, &c.schema)
                .map_err(mcap_err)?;
            let id = writer
                .add_channel(sid, c.topic(), c.message_encoding, &no_meta)
                .map_err(mcap_err)?;
            ids.push(id);
        }
        let desc = specs
            .iter()
            .position(|c| c.kind == Kind::RobotDescription)
            .map_or(0, |k| ids[k]);
        write_robot(&mut writer, urdf, desc, description, start_ns).map_err(mcap_err)?;
        let early = Metadata {
            name: RUN_METADATA.into(),
            metadata: run,
        };
        writer.write_metadata(&early).map_err(mcap_err)?;
        Ok(Self {
            writer,
            partial,
            path: path.to_path_buf(),
            ids,
        })
    }

    /// The `.partial` file.
    pub(super) fn partial(&self) -> &Path {
        &self.partial
    }

    /// Writes message `msg` of channel `k` at log time `ns`.
    pub(super) fn write(
        &mut self,
        k: usize,
        sequence: u32,
        ns: u64,
        msg: &[u8],
    ) -> Result<(), McapError> {
        let header = MessageHeader {
            channel_id: self.ids[k],
            sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.writer.write_to_known_channel(&header, msg)
    }

    /// Writes the metadata `zfd.run` (`run`) and `zfd.summary`, ends the
    /// file and renames it to its final name; that name and the size.
    pub(super) fn close(
        mut self,
        run: BTreeMap<String, String>,
        summary_json: Option<&str>,
    ) -> Result<(PathBuf, u64), LogError> {
        let partial = self.partial.clone();
        let mcap_err = |source| LogError::Mcap {
            path: partial.clone(),
            source,
        };
        let run = Metadata {
            name: RUN_METADATA.into(),
            metadata: run,
        };
        self.writer.write_metadata(&run).map_err(mcap_err)?;
        if let Some(json) = summary_json {
            let mut metadata = BTreeMap::new();
            metadata.insert("json".to_string(), json.to_string());
            self.writer
                .write_metadata(&Metadata {
                    name: SUMMARY_METADATA.into(),
                    metadata,
                })
                .map_err(mcap_err)?;
        }
        self.writer.finish().map_err(mcap_err)?;
        let FileOut {
            writer,
            partial,
            path,
            ..
        } = self;
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| LogError::Io { path: p, source }
        };
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_err(&partial))?;
        let bytes = file.metadata().map_err(io_err(&partial))?.len();
        drop(file);
        std::fs::rename(&partial, &path).map_err(io_err(&path))?;
        Ok((path, bytes))
    }
}

/// The MCAP writer on `file`: header written, chunks as set above.
fn open_mcap(file: File, opts: LogOptions) -> Result<Writer<BufWriter<File>>, McapError> {
    let compression = match opts.compression {
        LogCompression::Lz4 => Some(Compression::Lz4),
        LogCompression::Zstd => Some(Compression::Zstd),
        LogCompression::None => None,
    };
    WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(CHUNK_SIZE))
        .compression_level(ZSTD_LEVEL)
        .compression_threads(ZSTD_WORKERS)
        .library(concat!("zfd ", env!("CARGO_PKG_VERSION"), " (mcap-rs)"))
        .create(BufWriter::with_capacity(1 << 16, file))
}

/// The URDF: attachment `robot.urdf`, and the one message of
/// `/robot_description` (channel `desc`, encoded in `description`) at the
/// run's start.
fn write_robot(
    writer: &mut Writer<BufWriter<File>>,
    urdf: &str,
    desc: u16,
    description: &[u8],
    start_ns: u64,
) -> Result<(), McapError> {
    writer.attach(&Attachment {
        log_time: start_ns,
        create_time: start_ns,
        name: URDF_ATTACHMENT.into(),
        media_type: "application/xml".into(),
        data: Cow::Borrowed(urdf.as_bytes()),
    })?;
    writer.write_to_known_channel(
        &MessageHeader {
            channel_id: desc,
            sequence: 0,
            log_time: start_ns,
            publish_time: start_ns,
        },
        description,
    )
}
