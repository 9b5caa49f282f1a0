//! Where reduced states go. The formats' sinks ([`mcap`], [`csv`],
//! `parquet` with the `parquet` feature) build on [`sink`] (the [`Sink`]
//! trait, [`RunInfo`], [`AtomicFile`]); this module picks one by
//! [`OutputFormat`] ([`FileSink`]).

use std::path::{Path, PathBuf};

pub mod csv;
pub mod mcap;
#[cfg(feature = "parquet")]
pub mod parquet;
pub mod protobuf;
pub mod sink;

pub use sink::{AtomicFile, Collected, RunInfo, Sink, ThreadedSink};

#[cfg(not(feature = "parquet"))]
use crate::error::ReduceError;
use crate::error::Result;
use crate::record::RmpRecord;

/// The output file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    /// MCAP for Foxglove: `/rmp/state` and `/rmp/scene`.
    Mcap,
    /// CSV: one row per sample.
    Csv,
    /// Parquet: the CSV's columns, typed, zstd (needs the `parquet` feature).
    Parquet,
}

impl OutputFormat {
    /// The extension of the default output name (`rmp.mcap`, `rmp.csv`).
    pub fn extension(self) -> &'static str {
        match self {
            Self::Mcap => "rmp.mcap",
            Self::Csv => "rmp.csv",
            Self::Parquet => "rmp.parquet",
        }
    }

    /// The format a path's extension names (`.csv` is CSV, `.parquet` Parquet,
    /// anything else MCAP).
    pub fn of_path(path: &Path) -> Self {
        let is = |ext: &str| path.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext));
        if is("csv") {
            Self::Csv
        } else if is("parquet") {
            Self::Parquet
        } else {
            Self::Mcap
        }
    }
}

/// The default output path: beside `LOG` (a file or a bag directory), its
/// stem with `.rmp.mcap` / `.rmp.csv` / `.rmp.parquet`.
pub fn default_output(log: &Path, format: OutputFormat) -> PathBuf {
    let stem = crate::input::log::log_stem(log);
    log.with_file_name(format!("{stem}.{}", format.extension()))
}

/// An output file of either format.
pub enum FileSink {
    /// MCAP output.
    Mcap(Box<mcap::McapSink>),
    /// CSV output.
    Csv(csv::CsvSink),
    /// Parquet output.
    #[cfg(feature = "parquet")]
    Parquet(Box<parquet::ParquetSink>),
}

impl FileSink {
    /// Starts writing `dest` in `format` (a temporary file until finished);
    /// `mcap` applies to MCAP output.
    ///
    /// # Errors
    /// The file cannot be created; bad `mcap` options; Parquet asked of a
    /// build without the `parquet` feature.
    pub fn create(dest: &Path, format: OutputFormat, mcap: &mcap::McapOptions) -> Result<Self> {
        Ok(match format {
            OutputFormat::Mcap => Self::Mcap(Box::new(mcap::McapSink::create_with(dest, mcap)?)),
            OutputFormat::Csv => Self::Csv(csv::CsvSink::create(dest)?),
            #[cfg(feature = "parquet")]
            OutputFormat::Parquet => Self::Parquet(Box::new(parquet::ParquetSink::create(dest)?)),
            #[cfg(not(feature = "parquet"))]
            OutputFormat::Parquet => {
                return Err(ReduceError::InvalidOptions(
                    "Parquet output: this build of rmp-reduce has no `parquet` feature".into(),
                ))
            }
        })
    }
}

impl Sink for FileSink {
    type Output = ();

    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        match self {
            Self::Mcap(s) => s.write(record, frame),
            Self::Csv(s) => s.write(record, frame),
            #[cfg(feature = "parquet")]
            Self::Parquet(s) => s.write(record, frame),
        }
    }

    fn finish(self, info: &RunInfo) -> Result<()> {
        match self {
            Self::Mcap(s) => s.finish(info),
            Self::Csv(s) => s.finish(info),
            #[cfg(feature = "parquet")]
            Self::Parquet(s) => s.finish(info),
        }
    }
}
