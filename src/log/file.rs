//! The log's file: the MCAP writer on `<path>.partial`, from the header,
//! schemas, channels and URDF to the metadata, the end and the rename.
//! What goes in the messages is `encode`'s; when they are written is the
//! writer thread's (`writer`).

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::McapError;

use super::mcap_out::McapOut;
use super::schema::{ChannelSpec, Kind};
use super::URDF_ATTACHMENT;
use super::{LogError, LogOptions, RUN_METADATA, SUMMARY_METADATA};

/// Target uncompressed chunk size \[bytes\] (about 4400 ticks of the paper
/// arm with every channel at every tick, 1.9 kB a tick): large against
/// zstd's multi-threaded job size, so that little of the compression waits
/// at a chunk's end.
const CHUNK_SIZE: usize = 8 << 20;

/// The header's `library`.
const LIBRARY: &str = concat!("zfd ", env!("CARGO_PKG_VERSION"));

/// `<path>.partial`.
pub(super) fn partial_path(path: &Path) -> PathBuf {
    let mut s: OsString = path.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// The log's file being written.
pub(super) struct FileOut {
    out: McapOut<BufWriter<File>>,
    partial: PathBuf,
    path: PathBuf,
    /// The MCAP channel id of each channel (by the logger's channel index).
    ids: Vec<u16>,
}

impl FileOut {
    /// Creates `<path>.partial` and writes the header, the schemas and
    /// channels of `specs`, the URDF (attachment, and the message
    /// `description` on `/robot_description`) and the early `zfd.run`
    /// record `run`, all at log time `start_ns`, and flushes them (so that
    /// a file that cannot be written fails here).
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
            source: McapError::Io(source),
        };
        let w = BufWriter::with_capacity(1 << 16, file);
        let mut out = McapOut::new(w, LIBRARY, opts.compression, CHUNK_SIZE).map_err(mcap_err)?;
        let mut ids = Vec::with_capacity(specs.len());
        for c in specs {
            let sid = out
                .add_schema(c.schema_name, c.schema_encoding, &c.schema)
                .map_err(mcap_err)?;
            let id = out
                .add_channel(sid, c.topic(), c.message_encoding)
                .map_err(mcap_err)?;
            ids.push(id);
        }
        out.attachment(
            start_ns,
            start_ns,
            URDF_ATTACHMENT,
            "application/xml",
            urdf.as_bytes(),
        )
        .map_err(mcap_err)?;
        if let Some(k) = specs.iter().position(|c| c.kind == Kind::RobotDescription) {
            out.message(ids[k], 0, start_ns, start_ns, description)
                .map_err(mcap_err)?;
        }
        out.metadata(RUN_METADATA, &run).map_err(mcap_err)?;
        out.flush().map_err(mcap_err)?;
        Ok(Self {
            out,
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
        self.out
            .message(self.ids[k], sequence, ns, ns, msg)
            .map_err(McapError::Io)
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
            source: McapError::Io(source),
        };
        self.out.metadata(RUN_METADATA, &run).map_err(mcap_err)?;
        if let Some(json) = summary_json {
            let mut metadata = BTreeMap::new();
            metadata.insert("json".to_string(), json.to_string());
            self.out
                .metadata(SUMMARY_METADATA, &metadata)
                .map_err(mcap_err)?;
        }
        let FileOut { out, path, .. } = self;
        let (w, bytes) = out.finish().map_err(mcap_err)?;
        let io_err = |p: &Path| {
            let p = p.to_path_buf();
            move |source| LogError::Io { path: p, source }
        };
        let file = w
            .into_inner()
            .map_err(|e| e.into_error())
            .map_err(io_err(&partial))?;
        drop(file);
        std::fs::rename(&partial, &path).map_err(io_err(&path))?;
        Ok((path, bytes))
    }
}
