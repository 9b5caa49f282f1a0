//! # rmp-reduce
//!
//! ROS 2 robot logs in, Reaction Mass Pendulum trajectories out: the library
//! behind `rmp-cli reduce` and Python's `rmp.reduce_mcap`.
//!
//! [`reduce_log`] streams a log (memory bounded whatever its size) through
//! [`mcap_in`] (indexed or linear MCAP reading) → [`ros_msgs`] (bounds-checked
//! CDR) → [`joints`] (names to the model's joint vector) and the base pose
//! ([`tf`], [`interp`]) → [`diff`] (finite differences) → [`record`] (one
//! [`RmpRecord`] per sample, from `rmp-core`) → a [`Sink`] ([`mcap_out`],
//! [`csv_out`], `parquet_out` (feature `parquet`), in memory as
//! [`Collected`], or [`figures`]).
//!
//! Errors are [`ReduceError`]s that name the file, topic or option at fault;
//! samples that cannot be reduced are skipped and counted by [`SkipReason`].
//!
//! ```no_run
//! use rmp_reduce::{reduce_to_records, ReduceOptions};
//!
//! let (collected, summary) = reduce_to_records(&ReduceOptions::new("log.mcap"), &mut |w| eprintln!("{w}"))?;
//! println!("{} samples, first CoM {:?}", summary.info.samples, collected.records[0].com);
//! # Ok::<(), rmp_reduce::ReduceError>(())
//! ```
#![warn(missing_docs)]

pub mod csv_out;
pub mod demo;
pub mod diff;
pub mod error;
pub mod fields;
pub mod figures;
pub mod interp;
pub mod joints;
pub mod log_in;
pub mod mcap_in;
pub mod mcap_out;
pub mod mcap_records;
pub mod output;
#[cfg(feature = "parquet")]
pub mod parquet_out;
pub mod pipeline;
pub mod record;
pub mod reduced_in;
pub mod ros_msgs;
pub mod tf;

pub use error::{ReduceError, Result, SkipReason};
pub use output::{default_output, Collected, FileSink, OutputFormat, RunInfo, Sink, ThreadedSink};
pub use pipeline::{describe_skips, reduce_log, reduce_to_records, ReduceOptions, ReduceSummary};
pub use record::{KinematicSample, Reducer, RmpRecord};
