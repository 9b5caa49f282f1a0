//! # rmp-control
//!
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
//! # The torque-level QP
//! [`TorqueQp`] is the core of a torque-controlled balance controller: joint
//! torques from weighted acceleration tasks (CoM, `dk_G/dt`, frames, posture)
//! under the floating base's Newton-Euler equations, held contacts, contact
//! wrench cones and effort limits, by an exact dual active-set method that
//! allocates nothing (see [`torque`]).
//!
//! # The torque-level balance loop
//! [`TorqueBalanceController`] runs the whole loop of a tick on the measured
//! state: the step planner, the regulator, the velocity hierarchy and the
//! torque QP (see [`torque_balance`]).
//!
//! # The reaction mass as a flywheel
//! [`flywheel`] bounds what turning the reaction mass adds to capture: the
//! reach beyond the support of the capture point that a torque-limited,
//! angle-limited upper body can still bring back, with the body's spin at
//! the start (the flywheel LIPM, its optimal bang-bang torque derived).
//!
//! # The regulator
//! [`BalanceRegulator`] makes a [`DesiredMotion`] from the measured state:
//! capture-point feedback for the CoM, a height hold, damping of `k_G` (and
//! the hip strategy when the CoP would leave the support), and the nominal
//! CRB inertia as the level-3 target.

#![warn(missing_docs)]

pub mod config;
mod controller;
mod dense;
pub mod flywheel;
mod motion;
pub mod planner;
pub mod qp;
mod regulator;
pub mod sole;
pub mod swing;
pub mod torque;
pub mod torque_balance;

/// Balance control treats every entry of `q` as a coordinate with its own
/// velocity: a model with ball joints (`nq != nqdot`) is refused.
fn check_one_velocity_per_coordinate(model: &rmp_core::Model) -> Result<(), rmp_core::RmpError> {
    if model.nq() == model.nqdot() {
        return Ok(());
    }
    Err(rmp_core::RmpError::InvalidInput(format!(
        "balance control does not support ball joints yet ('{}' has nq = {} positions, nqdot = {} velocities)",
        model.name(),
        model.nq(),
        model.nqdot()
    )))
}

pub use controller::{BalanceController, Contact, ContactKind, ControllerConfig, LevelStatus, TickOutput};
pub use motion::{DesiredMotion, FrameMotion, MAX_FRAME_MOTIONS};
pub use regulator::{BalanceRegulator, RegulatorGains};
pub use torque::{
    ContactShape, FrameAccelerationTask, TorqueContact, TorqueQp, TorqueQpError, TorqueQpParams, TorqueSolution,
    TorqueState, TorqueTargets,
};
pub use torque_balance::{TorqueBalanceController, TorqueBalanceError, TorqueBalanceSettings, UprightTask};
