//! # rmp-reduce
//!
//! ROS 2 robot logs in, Reaction Mass Pendulum trajectories out: the library
//! behind `rmp-cli reduce` and Python's `rmp.reduce_mcap`.
//!
//! [`reduce_log`] streams a log (memory bounded whatever its size) the way
//! the modules are laid out:
//!
//! - [`input`]: [`input::log`] (MCAP files, rosbag2 `.db3` files and bag
//!   directories) over [`input::mcap`] (indexed or linear MCAP reading) →
//!   [`input::ros_msgs`] (bounds-checked CDR) → [`input::joints`] (names to
//!   the model's joint vector) and the base pose ([`input::tf`]);
//!   [`input::reduced`] reads the outputs back;
//! - the reduction: [`interp`] (the base pose at the joint-state times) →
//!   [`diff`] (finite differences) → [`record`] (one [`RmpRecord`] per
//!   sample, from `rmp-core`), driven by [`pipeline`]; [`fields`] is the one
//!   table of what a record writes, [`figures`] a run's summary;
//! - [`output`]: a [`Sink`] ([`output::mcap`], [`output::csv`],
//!   `output::parquet` (feature `parquet`), in memory as [`Collected`], or
//!   [`figures`]).
//!
//! [`motion`] reduces OpenSim motion tables (`.mot` / `.sto`, read by
//! [`input::motion`], with force plates from [`input::grf`]) the same way.
//!
//! [`demo`] writes the synthetic log of `rmp-cli simulate`.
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

pub mod demo;
pub mod diff;
pub mod error;
pub mod fields;
pub mod figures;
pub mod input;
pub mod interp;
pub mod motion;
pub mod output;
pub mod pipeline;
pub mod record;

pub use error::{ReduceError, Result, SkipReason};
pub use output::{default_output, Collected, FileSink, OutputFormat, RunInfo, Sink, ThreadedSink};
pub use pipeline::{describe_skips, reduce_log, reduce_to_records, ReduceOptions, ReduceSummary};
pub use record::{BlockReducer, KinematicSample, Reducer, RmpRecord};
