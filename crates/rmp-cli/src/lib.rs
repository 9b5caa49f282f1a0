//! # rmp-cli
//!
//! The I/O side of the Reaction Mass Pendulum toolkit: ROS 2 MCAP logs in, RMP
//! trajectories out (MCAP for Foxglove, or CSV). The `rmp-cli` binary is a thin
//! shell over this library, and the Python bindings call the same
//! [`reduce::reduce_log`].
//!
//! Pipeline of [`reduce`]: [`mcap_in`] (streaming, indexed or linear) →
//! [`ros_msgs`] (bounds-checked CDR) → joint mapping and base pose
//! ([`tf`], [`interp`]) → finite differences ([`diff`]) → [`rmp_state`] →
//! an [`output::Sink`] ([`mcap_out`], [`csv_out`]).
#![warn(missing_docs)]

pub mod cli;
pub mod csv_out;
pub mod diff;
pub mod exit;
pub mod figures;
pub mod inspect;
pub mod interp;
pub mod mcap_in;
pub mod mcap_out;
pub mod mcap_records;
pub mod output;
pub mod reduce;
pub mod rmp_state;
pub mod ros_msgs;
pub mod simulate;
pub mod tf;
