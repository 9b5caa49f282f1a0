//! What every output shares: the [`Sink`] trait, the run's provenance
//! ([`RunInfo`]), atomic file output ([`AtomicFile`]), and the sinks that wrap
//! or replace a file: in memory ([`Collected`]) and on a writer thread
//! ([`ThreadedSink`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tempfile::TempPath;

use crate::error::{ReduceError, Result};
use crate::record::RmpRecord;

/// What a reduction run used and did, for the output's metadata.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunInfo {
    /// The program that wrote it (`rmp-cli 0.1.0`).
    pub tool: String,
    /// The input log (file name).
    pub input: String,
    /// Where the URDF came from (`--urdf PATH` or `/robot_description`).
    pub urdf_source: String,
    /// SHA-256 of the URDF text, hex.
    pub urdf_sha256: String,
    /// Robot name from the URDF.
    pub robot: String,
    /// Joint-state topics (merged).
    pub joints_topics: Vec<String>,
    /// Base-pose source (`/tf`, a topic, or `fixed`).
    pub base_source: String,
    /// Every topic read.
    pub topics: Vec<String>,
    /// World frame of the output.
    pub world_frame: String,
    /// Base frame.
    pub base_frame: String,
    /// Samples written.
    pub samples: u64,
    /// Of them, samples in flight (no CoP).
    pub flight_samples: u64,
    /// Samples skipped, by reason.
    pub skipped: BTreeMap<String, u64>,
    /// Damage that ended the read early, if any.
    pub damage: Option<String>,
}

impl RunInfo {
    /// The metadata as string pairs (for an MCAP metadata record).
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("tool".into(), self.tool.clone());
        m.insert("input".into(), self.input.clone());
        m.insert("urdf_source".into(), self.urdf_source.clone());
        m.insert("urdf_sha256".into(), self.urdf_sha256.clone());
        m.insert("robot".into(), self.robot.clone());
        m.insert("joints_topics".into(), self.joints_topics.join(","));
        m.insert("base_source".into(), self.base_source.clone());
        m.insert("world_frame".into(), self.world_frame.clone());
        m.insert("base_frame".into(), self.base_frame.clone());
        m.insert("topics_used".into(), self.topics.join(","));
        m.insert("samples".into(), self.samples.to_string());
        m.insert("flight_samples".into(), self.flight_samples.to_string());
        let skipped: Vec<String> = self.skipped.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        m.insert("skipped".into(), skipped.join("; "));
        if let Some(d) = &self.damage {
            m.insert("damage".into(), d.clone());
        }
        m
    }
}

/// Receives the reduced states in time order.
pub trait Sink {
    /// What the sink gives back when the run is over (`()` for files).
    type Output;

    /// One state, posed in `frame` (the world frame).
    ///
    /// # Errors
    /// I/O errors.
    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()>;

    /// The run is over: write the metadata and make the output visible.
    ///
    /// # Errors
    /// I/O errors.
    fn finish(self, info: &RunInfo) -> Result<Self::Output>;
}

/// A file that only appears under its final name when committed: it is
/// written as a temporary file in the destination's directory (so the final
/// rename stays on one file system) and deleted if dropped uncommitted.
#[derive(Debug)]
pub struct AtomicFile {
    file: Option<File>,
    temp: TempPath,
    dest: PathBuf,
}

impl AtomicFile {
    /// Creates the temporary file for `dest`.
    ///
    /// # Errors
    /// The directory does not exist or is not writable.
    pub fn create(dest: &Path) -> Result<Self> {
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // an ordinary file once renamed (tempfile's default is 0600)
            builder.permissions(std::fs::Permissions::from_mode(0o644));
        }
        let tmp = builder
            .tempfile_in(&dir)
            .map_err(|e| ReduceError::io(format!("cannot create a file in {}", dir.display()), e))?;
        let (file, temp) = tmp.into_parts();
        Ok(Self {
            file: Some(file),
            temp,
            dest: dest.to_path_buf(),
        })
    }

    /// The open file, for writing; [`Self::commit`] takes it back.
    ///
    /// # Errors
    /// It was taken already.
    pub fn take_file(&mut self) -> Result<File> {
        self.file
            .take()
            .ok_or_else(|| ReduceError::Output(format!("the output file {} was taken twice", self.dest.display())))
    }

    /// Syncs and renames the file to its destination.
    ///
    /// # Errors
    /// The rename failed.
    pub fn commit(self, file: File) -> Result<()> {
        file.sync_all().ok();
        drop(file);
        let dest = self.dest.clone();
        self.temp
            .persist(&dest)
            .map_err(|e| ReduceError::io_at("write", &dest, e.error))?;
        Ok(())
    }
}

/// Collects the states in memory (for library users such as the Python
/// bindings, which return arrays). Memory grows with the number of samples.
#[derive(Debug, Default, Clone)]
pub struct Collected {
    /// The states, in time order.
    pub records: Vec<RmpRecord>,
    /// The world frame they are in.
    pub frame: String,
}

/// A [`Sink`] that keeps every state in memory and gives them back.
impl Sink for Collected {
    type Output = Collected;

    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        if self.frame != frame {
            self.frame = frame.to_string();
        }
        self.records.push(record.clone());
        Ok(())
    }

    fn finish(self, _info: &RunInfo) -> Result<Collected> {
        Ok(self)
    }
}

/// What the reducing thread sends the writing thread.
// The records travel by value: boxing them would allocate once per sample.
#[allow(clippy::large_enum_variant)]
enum ToWriter {
    /// The world frame changed (rare: sent only when it does).
    Frame(String),
    /// One state, in order (by value: the queue's buffer is allocated once).
    Record(RmpRecord),
}

/// A [`Sink`] that encodes and writes on a thread of its own (JSON, protobuf
/// and zstd overlap the math), in the order the states come: the output is
/// byte for byte that of the inner sink on one thread.
///
/// The states go through a bounded queue ([`ThreadedSink::QUEUE`] deep), so
/// memory stays bounded when the writer is the slower side.
pub struct ThreadedSink<S: Sink> {
    tx: Option<std::sync::mpsc::SyncSender<ToWriter>>,
    frame: String,
    done: Option<std::thread::JoinHandle<Result<S>>>,
}

impl<S> ThreadedSink<S>
where
    S: Sink + Send + 'static,
{
    /// States queued between the threads, at most.
    pub const QUEUE: usize = 1024;

    /// Moves `inner` to a writer thread.
    ///
    /// # Errors
    /// The thread cannot be started.
    pub fn spawn(inner: S) -> Result<Self> {
        let (tx, rx) = std::sync::mpsc::sync_channel::<ToWriter>(Self::QUEUE);
        let done = std::thread::Builder::new()
            .name("rmp-writer".into())
            .spawn(move || {
                let mut inner = inner;
                let mut frame = String::new();
                for msg in rx {
                    match msg {
                        ToWriter::Frame(f) => frame = f,
                        ToWriter::Record(r) => inner.write(&r, &frame)?,
                    }
                }
                Ok(inner)
            })
            .map_err(|e| ReduceError::io("cannot start the writer thread", e))?;
        Ok(Self {
            tx: Some(tx),
            frame: String::new(),
            done: Some(done),
        })
    }

    /// Stops the writer thread and returns the inner sink, or the first error
    /// it met.
    fn join(&mut self) -> Result<S> {
        self.tx = None; // closes the queue: the thread drains it and returns
        let handle = self
            .done
            .take()
            .ok_or_else(|| ReduceError::Output("the writer thread was joined twice".into()))?;
        handle
            .join()
            .unwrap_or_else(|_| Err(ReduceError::Output("the writer thread panicked".into())))
    }
}

impl<S> Sink for ThreadedSink<S>
where
    S: Sink + Send + 'static,
{
    type Output = S::Output;

    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        let Some(tx) = &self.tx else {
            return Err(ReduceError::Output("the writer thread has stopped".into()));
        };
        let mut sent = Ok(());
        if self.frame != frame {
            self.frame = frame.to_string();
            sent = tx.send(ToWriter::Frame(self.frame.clone()));
        }
        if sent.is_ok() {
            sent = tx.send(ToWriter::Record(record.clone()));
        }
        match sent {
            Ok(()) => Ok(()),
            // the writer stopped on an error: report it
            Err(_) => Err(self
                .join()
                .err()
                .unwrap_or_else(|| ReduceError::Output("the writer thread stopped".into()))),
        }
    }

    fn finish(mut self, info: &RunInfo) -> Result<S::Output> {
        self.join()?.finish(info)
    }
}
