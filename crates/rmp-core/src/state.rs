//! The robot's state `(q, T0, qdot, v0)` and its generalized acceleration
//! `(qddot, a0)`: the inputs of the algorithms that need velocities
//! (momentum, bias forces) or accelerations (momentum rate, CoP, inverse
//! dynamics).
//!
//! The configuration `q` has one entry per joint coordinate, the rates `qdot`
//! and `qddot` one per joint velocity coordinate; the algorithms check each
//! length against the model separately (see [`RobotState::check_velocity`]).

use crate::spatial::{Se3, Twist};
use crate::validate::check_finite;
use crate::{Model, Result};

/// The robot's state at one instant: configuration `(q, T0)` and velocity
/// `(qdot, v0)`, in [`Model::joint_names`] order.
///
/// # Example
/// ```
/// use rmp_core::{Model, RobotState, Se3, Twist};
/// let model = Model::humanoid();
/// let (q, qdot) = (model.neutral(), vec![0.0; model.nqdot()]);
/// let state = RobotState { q: &q, base: Se3::identity(), qdot: &qdot, v0: Twist::zeros() };
/// assert_eq!(state.q.len(), model.nq());
/// ```
#[derive(Debug, Clone, Copy)]
pub struct RobotState<'a> {
    /// Joint coordinates `q` (length [`Model::nq`], a ball joint's four its unit quaternion).
    pub q: &'a [f64],
    /// Base pose `T0` (world from base).
    pub base: Se3,
    /// Joint rates `qdot` (one per joint velocity coordinate: length
    /// [`Model::nqdot`], a ball joint's three its child-frame angular velocity).
    pub qdot: &'a [f64],
    /// The base body twist `v0 = T0^-1 dT0/dt`, angular-first (checked, unused,
    /// with a fixed base).
    pub v0: Twist,
}

impl RobotState<'_> {
    /// Checks `qdot` (length, finite) and `v0` (finite); the configuration is
    /// checked by forward kinematics.
    ///
    /// # Errors
    /// [`RmpError::Shape`](crate::RmpError::Shape) /
    /// [`RmpError::InvalidInput`](crate::RmpError::InvalidInput) naming the argument.
    pub fn check_velocity(&self, model: &Model) -> Result<()> {
        model.check_qdot("qdot", self.qdot)?;
        check_finite("base twist v0", self.v0.as_slice())
    }
}

/// The time derivative of a [`RobotState`]'s velocity: joint accelerations
/// `qddot` and base acceleration `a0 = dv0/dt`.
#[derive(Debug, Clone, Copy)]
pub struct GeneralizedAcceleration<'a> {
    /// Joint accelerations `qddot` (one per joint velocity coordinate, as `qdot`).
    pub qddot: &'a [f64],
    /// The base acceleration `a0 = dv0/dt`, the time derivative of the base
    /// body twist, angular-first.
    pub a0: Twist,
}

impl GeneralizedAcceleration<'_> {
    /// Checks `qddot` (length as `qdot`, finite) and `a0` (finite).
    ///
    /// # Errors
    /// As [`RobotState::check_velocity`].
    pub fn check(&self, model: &Model) -> Result<()> {
        model.check_qdot("qddot", self.qddot)?;
        check_finite("base acceleration a0", self.a0.as_slice())
    }
}
