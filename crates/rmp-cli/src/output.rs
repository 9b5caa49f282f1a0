//! Where reduced states go: the [`Sink`] trait, the run's provenance
//! ([`RunInfo`]), and atomic file output ([`AtomicFile`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;
use tempfile::TempPath;

use crate::rmp_state::RmpRecord;

/// What a reduction run used and did, for the output's metadata.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunInfo {
    /// `rmp-cli <version>`.
    pub tool: String,
    /// The input log (file name).
    pub input: String,
    /// Where the URDF came from (`--urdf PATH` or `/robot_description`).
    pub urdf_source: String,
    /// SHA-256 of the URDF text, hex.
    pub urdf_sha256: String,
    /// Robot name from the URDF.
    pub robot: String,
    /// Joint-state topic.
    pub joints_topic: String,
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
        m.insert("joints_topic".into(), self.joints_topic.clone());
        m.insert("base_source".into(), self.base_source.clone());
        m.insert("world_frame".into(), self.world_frame.clone());
        m.insert("base_frame".into(), self.base_frame.clone());
        m.insert("topics_used".into(), self.topics.join(","));
        m.insert("samples".into(), self.samples.to_string());
        let skipped: Vec<String> = self
            .skipped
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect();
        m.insert("skipped".into(), skipped.join("; "));
        if let Some(d) = &self.damage {
            m.insert("damage".into(), d.clone());
        }
        m
    }
}

/// Receives the reduced states in time order.
pub trait Sink {
    /// One state, posed in `frame` (the world frame).
    ///
    /// # Errors
    /// I/O errors.
    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()>;

    /// The run is over: write the metadata and make the output visible.
    ///
    /// # Errors
    /// I/O errors.
    fn finish(self: Box<Self>, info: &RunInfo) -> Result<()>;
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
            .with_context(|| format!("cannot create a file in {}", dir.display()))?;
        let (file, temp) = tmp.into_parts();
        Ok(Self {
            file: Some(file),
            temp,
            dest: dest.to_path_buf(),
        })
    }

    /// The open file (`None` if already taken).
    pub fn take_file(&mut self) -> Option<File> {
        self.file.take()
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
            .map_err(|e| e.error)
            .with_context(|| format!("cannot write {}", dest.display()))?;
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

/// A [`Sink`] that appends to a shared [`Collected`].
#[derive(Debug, Clone, Default)]
pub struct VecSink {
    /// Where the states go.
    pub target: std::sync::Arc<std::sync::Mutex<Collected>>,
}

impl Sink for VecSink {
    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        let mut c = self
            .target
            .lock()
            .map_err(|_| anyhow::anyhow!("collector poisoned"))?;
        if c.frame != frame {
            c.frame = frame.to_string();
        }
        c.records.push(record.clone());
        Ok(())
    }

    fn finish(self: Box<Self>, _info: &RunInfo) -> Result<()> {
        Ok(())
    }
}
