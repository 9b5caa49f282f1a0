//! # rmp-core
//!
//! The Reaction Mass Pendulum (RMP) reduced model of humanoid robots, after
//! Lee & Goswami, "The Reaction Mass Pendulum (RMP) Model for Humanoid Robot
//! Gait and Balance Control" (2009). Equation numbers in doc comments refer to
//! that chapter.
//!
//! Conventions: twists and wrenches are angular-first (`[omega; v]`, `[m; f]`),
//! SI units, the base velocity is the body twist `T0^-1 dT0/dt`, the joint
//! vector `q` follows [`Model::joint_names`].
//!
//! ```
//! use rmp_core::{algorithm::center_of_mass, Model, Se3, Workspace};
//! let model = Model::humanoid();
//! let mut ws = Workspace::new(&model);        // allocate once
//! let q = vec![0.0; model.nq()];
//! let com = center_of_mass(&model, &mut ws, &q, &Se3::identity()).unwrap();
//! assert!(com.z < 0.0 && com.z > -0.3);       // a little below the pelvis
//! ```
#![warn(missing_docs)]

pub mod algorithm;
pub mod batch;
pub mod error;
mod linalg;
pub mod model;
pub mod pendulum;
pub mod spatial;
pub mod state;
pub mod trig;
pub mod validate;
pub mod workspace;

/// The `nalgebra` rmp-core is built with: its vectors and matrices are the
/// ones the API takes and returns, so a dependent crate needs no `nalgebra`
/// dependency of its own (nor a matching version).
pub use nalgebra;

pub use algorithm::InertiaFrame;
pub use error::{Result, RmpError};
pub use model::{BaseKind, LoadOptions, LoadWarning, Model};
pub use spatial::{Se3, SpatialInertia, Twist, Wrench};
pub use state::{GeneralizedAcceleration, RobotState};
pub use workspace::{Workspace, MAX_CONTACTS};
