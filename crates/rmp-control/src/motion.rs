//! The desired motion, the input of [`BalanceController::tick`](crate::BalanceController::tick):
//! the RMP's CoM velocity, centroidal angular momentum and CRB inertia target,
//! and frames' motions.

use nalgebra::{Matrix3, Vector3};

use rmp_core::validate::check_finite;
use rmp_core::{Result, RmpError};

/// A desired RMP motion: the input of [`BalanceController::tick`](crate::BalanceController::tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredMotion {
    /// CoM position reference (m, world); fed back with
    /// [`ControllerConfig::com_gain`](crate::ControllerConfig::com_gain) (0 by default).
    pub com: Vector3<f64>,
    /// CoM velocity (m/s, world): the level-2 task, with the feedback above.
    pub com_velocity: Vector3<f64>,
    /// Centroidal angular momentum `k_G` (kg m^2/s, about the CoM, world axes).
    pub angular_momentum: Vector3<f64>,
    /// Target centroidal rotational CRB inertia `I*` (kg m^2, world axes),
    /// approached at the rate [`ControllerConfig::inertia_gain`](crate::ControllerConfig::inertia_gain); `None`:
    /// level 3 is skipped.
    pub crb_inertia: Option<Matrix3<f64>>,
    /// Frames' motions at level 2, beside the CoM and `k_G`: e.g. a swing
    /// foot's during a step (its contact released by
    /// [`BalanceController::set_contact_active`](crate::BalanceController::set_contact_active)) and the torso's
    /// orientation; `None`: an unused slot.
    pub frame_motions: [Option<FrameMotion>; MAX_FRAME_MOTIONS],
}

/// How many [`FrameMotion`]s a [`DesiredMotion`] holds.
pub const MAX_FRAME_MOTIONS: usize = 2;

/// The desired motion of one frame: its angular velocity and its origin's
/// linear velocity, both in world axes (rad/s, m/s), either of them left
/// free with `None` (e.g. a torso's orientation alone). Weighted at level 2
/// by [`ControllerConfig::frame_weight`](crate::ControllerConfig::frame_weight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMotion {
    /// Index in [`rmp_core::Model::frames`].
    pub frame: usize,
    /// Angular velocity (rad/s, world axes); `None`: free.
    pub angular_velocity: Option<Vector3<f64>>,
    /// Velocity of the frame's origin (m/s, world axes); `None`: free.
    pub linear_velocity: Option<Vector3<f64>>,
}

impl DesiredMotion {
    /// Stand still at `com`: zero CoM velocity and angular momentum, no inertia target.
    pub fn at_rest(com: Vector3<f64>) -> Self {
        Self {
            com,
            com_velocity: Vector3::zeros(),
            angular_momentum: Vector3::zeros(),
            crb_inertia: None,
            frame_motions: [None; MAX_FRAME_MOTIONS],
        }
    }

    /// Every entry is finite and the inertia symmetric.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] naming the field.
    pub fn check(&self) -> Result<()> {
        check_finite("desired com", self.com.as_slice())?;
        check_finite("desired com_velocity", self.com_velocity.as_slice())?;
        check_finite("desired angular_momentum", self.angular_momentum.as_slice())?;
        for f in self.frame_motions.iter().flatten() {
            if let Some(w) = &f.angular_velocity {
                check_finite("desired frame angular_velocity", w.as_slice())?;
            }
            if let Some(v) = &f.linear_velocity {
                check_finite("desired frame linear_velocity", v.as_slice())?;
            }
        }
        if let Some(i) = &self.crb_inertia {
            check_finite("desired crb_inertia", i.as_slice())?;
            if (i - i.transpose()).abs().max() > 1e-9 * i.abs().max().max(f64::MIN_POSITIVE) {
                return Err(RmpError::InvalidInput(
                    "the desired crb_inertia is not symmetric".into(),
                ));
            }
        }
        Ok(())
    }
}
