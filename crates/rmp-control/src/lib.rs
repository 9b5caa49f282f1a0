//! Balance control with the RMP (the chapter's open problem, section 6): a
//! control-rate, prioritized, constrained inertia-shaping controller
//! ([`BalanceController`]) and a regulator that makes the desired RMP motion
//! for balance ([`BalanceRegulator`]).
//!
//! # The controller
//! Each tick it computes the generalized velocity `x = [v0; qd]` (the base
//! body twist `v0` only with a floating base) from four levels of strict
//! priority:
//!
//! 1. the contacts are held: `J_c x = 0`, the body Jacobians of the contact
//!    frames (6 rows per flat foot, the 3 linear rows per point contact);
//! 2. the CoM velocity `J_com x = cd*` and the centroidal angular momentum
//!    `A_G,k x = k*` (rows 1-3 of the centroidal momentum matrix), and
//!    optionally frames' angular and linear velocities (a swing foot's, a
//!    torso's orientation: [`FrameMotion`]);
//! 3. the rate of the centroidal CRB inertia toward its target,
//!    `J_I x = K_I (I* - I_G)` (the CRB inertia Jacobian of eqs. 24-28, its
//!    six rotational rows: inertia shaping of eqs. 30-38 at velocity level);
//! 4. posture: `qd = K_p (q_nom - q)`.
//!
//! At every level the joint velocities stay within bounds that keep the
//! joints within their position limits over the tick,
//! `(q_min + margin - q)/dt <= qd <= (q_max - margin - q)/dt`, and within
//! their velocity limits (the position bound never forces a joint back, so
//! `x = 0` is always feasible).
//!
//! ## Strict priorities: a hierarchy of QPs
//! Level `k` is the QP `min |J_k x - e_k|^2 + mu_k |x|^2` under the contact
//! equalities, the bounds, and the optima of the levels above frozen as
//! equalities, `J_j x = J_j x_j*` for each `j < k`. The optimal set of a
//! least-squares level is exactly `{x feasible : J_j x = J_j x_j*}`, so this
//! is the lexicographic optimum, with inequalities at every level (which a
//! null-space projection cannot give). A joint that a level leaves at one of
//! its bounds keeps that velocity for the levels below (the active-set
//! transfer of hierarchical QPs): the feasible set of the next level then
//! keeps an interior, which the interior-point method needs. `mu_k` is a
//! rounding-level regularization at level 2, a damping at level 3
//! ([`ControllerConfig::inertia_damping`]: an inertia rate reachable only at
//! high joint speeds is given up rather than chased at the velocity limits),
//! and weighs the base twist at level 4 ([`qp::POSTURE_REGULARIZATION`]).
//!
//! Each QP is first solved exactly by a small dense primal active-set
//! method (Nocedal and Wright's algorithm 16.3): the joints of a working set
//! at their bounds, the equality-constrained least squares on the others in
//! the null space of the equality rows (a rank-revealing QR); from the
//! optimum of the level above, steps up to the first bound in the way, which
//! joins the set; a joint whose multiplier has the wrong sign leaves it. A
//! point that is feasible with every multiplier of the right sign is the
//! QP's optimum (the KKT conditions of a convex QP, checked to 1e-11); this
//! settles nearly every level of a tick, in one iteration when no bound is
//! active. A level that is not certified within `max(nx, 10)` iterations (or
//! whose equalities turn out inconsistent) goes to clarabel's
//! interior-point method (tolerance [`qp::SOLVER_TOLERANCE`]): rare, and
//! then only for that level. Should a level 3 or 4 fail there (rare),
//! the result of the level above is kept and [`TickOutput::levels`] says so;
//! a failed level 2 is an error. At the end the velocity is projected on the
//! null space of `J_c`, so the contacts hold to rounding (`|J_c x| ~ 1e-15`),
//! the bounds exactly or to the solver's tolerance.
//!
//! ## Allocation
//! [`BalanceController::new`] allocates every buffer of rmp's own; the
//! Jacobians, the QP data, the exact solve, the bounds and the projection
//! reuse them, and the regulator allocates nothing after its first call: a
//! tick whose levels the exact solve certifies allocates nothing
//! (`tests/tests/alloc_free.rs` counts). clarabel sets a solver up
//! (allocates) on the first tick that falls back to it for a level; later
//! fallbacks overwrite its data in place (its data-update interface:
//! presolve off, structural zeros kept, so the sparsity pattern never
//! changes) and still make a few heap allocations inside clarabel's solve.
//!
//! # The regulator
//! [`BalanceRegulator`] makes a [`DesiredMotion`] from the measured state:
//! capture-point feedback for the CoM, a height hold, damping of `k_G` (and
//! the hip strategy when the CoP would leave the support), and the nominal
//! CRB inertia as the level-3 target.

mod controller;
pub mod qp;
mod regulator;

pub use controller::{BalanceController, Contact, ContactKind, ControllerConfig, LevelStatus, TickOutput};
pub use regulator::{BalanceRegulator, RegulatorGains};

use nalgebra::{Matrix3, Vector3};

use crate::validate::check_finite;
use crate::{Result, RmpError};

/// A desired RMP motion: the input of [`BalanceController::tick`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredMotion {
    /// CoM position reference (m, world); fed back with
    /// [`ControllerConfig::com_gain`] (0 by default).
    pub com: Vector3<f64>,
    /// CoM velocity (m/s, world): the level-2 task, with the feedback above.
    pub com_velocity: Vector3<f64>,
    /// Centroidal angular momentum `k_G` (kg m^2/s, about the CoM, world axes).
    pub angular_momentum: Vector3<f64>,
    /// Target centroidal rotational CRB inertia `I*` (kg m^2, world axes),
    /// approached at the rate [`ControllerConfig::inertia_gain`]; `None`:
    /// level 3 is skipped.
    pub crb_inertia: Option<Matrix3<f64>>,
    /// Frames' motions at level 2, beside the CoM and `k_G`: e.g. a swing
    /// foot's during a step (its contact released by
    /// [`BalanceController::set_contact_active`]) and the torso's
    /// orientation; `None`: an unused slot.
    pub frame_motions: [Option<FrameMotion>; MAX_FRAME_MOTIONS],
}

/// How many [`FrameMotion`]s a [`DesiredMotion`] holds.
pub const MAX_FRAME_MOTIONS: usize = 2;

/// The desired motion of one frame: its angular velocity and its origin's
/// linear velocity, both in world axes (rad/s, m/s), either of them left
/// free with `None` (e.g. a torso's orientation alone). Weighted at level 2
/// by [`ControllerConfig::frame_weight`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameMotion {
    /// Index in [`crate::Model::frames`].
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
