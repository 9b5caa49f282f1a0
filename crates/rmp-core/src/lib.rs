//! # rmp-core
//!
//! The Reaction Mass Pendulum (RMP) reduced model of humanoid robots, after
//! Lee & Goswami, "The Reaction Mass Pendulum (RMP) Model for Humanoid Robot
//! Gait and Balance Control" (2009). Equation numbers in doc comments refer to
//! that chapter.
//!
//! Conventions: twists and wrenches are angular-first (`[omega; v]`, `[m; f]`),
//! SI units, the base velocity is the body twist `T0^-1 dT0/dt`.
#![warn(missing_docs)]

pub mod error;
pub mod pendulum;

pub use error::{Result, RmpError};
