//! Inertia shaping (section 5.3, eq. 38): joint angles (and a base pose) that
//! give the robot a desired CRB inertia and/or CoM while its contacts stay put.
//!
//! Each iteration is a damped least-squares step on the CRB inertia Jacobian
//! of the contact case at hand (eqs. 30-37),
//! `dx = (J P)^T ((J P)(J P)^T + lambda^2 1)^-1 W e`,
//! where `W` weights the strung-out 9-vector error `e`, `P` projects on joint
//! motions that keep the contacts after the first still, and `lambda` adapts
//! (Levenberg-Marquardt: it shrinks after a step that lowers the cost and grows
//! after one that does not). Joint limits hold at every iterate (those of mimic
//! joints too: see [`Model::joint_range`]); the base is
//! re-derived from the first contact and the other contacts are corrected by
//! Newton steps (the base re-derived after each), and a step after which a
//! contact is off by more than [`CONTACT_TOLERANCE`] is rejected: every
//! accepted iterate holds its contacts to `1e-12` (m and rad).
//! [`InertiaShaper::step`] allocates nothing.
//!
//! # The cost
//! The weighted Frobenius norm of the inertia error plus the weighted CoM
//! error, each block scaled by the robot's own size so that the cost is
//! dimensionless and `tol` relative:
//!
//! ```text
//! cost = sum_{a,b} (w_ab (I*_ab - I_ab))^2 / (M L^2)^2 + sum_a (w_a M (c*_a - c_a))^2 / (M L)^2
//! ```
//!
//! (the off-diagonal terms of the 3x3 inertia counted twice, as in the
//! Frobenius norm), with `M` the total mass and `L = sqrt(trace(I_G) / (2 M))`
//! the robot's RMS radius about its CoM at the zero pose (the 9 weights `w` of
//! [`ShapingTarget::weights`], 1 by default). A cost of `tol` is thus a
//! relative inertia error of about `sqrt(tol)` of `M L^2`, and a CoM error of
//! about `sqrt(tol) L`.

use nalgebra::{Cholesky, DMatrix, DVector, Matrix3, SMatrix, Vector3};

use super::crb_inertia::{crb_inertia, crb_inertia_from_kinematics, InertiaFrame};
use super::crb_inertia_jacobian::{
    contact_constraint, crb_inertia_jacobian, crb_inertia_jacobian_with_contacts, Vector9,
};
use super::kinematics::{forward_kinematics, frame_pose};
use crate::linalg::gemm;
use crate::spatial::{exp_se3, log_se3, Se3, Twist};
use crate::{Model, Result, RmpError, Workspace};

/// What inertia shaping aims for.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapingTarget {
    /// Desired rotational inertia (3x3) in `frame` (about the world origin,
    /// the base frame or the CoM). `None`: unconstrained.
    pub inertia: Option<Matrix3<f64>>,
    /// Desired CoM in `frame`'s coordinates (world for `World` and
    /// `Centroidal`, base for `Base`). `None`: unconstrained.
    pub com: Option<Vector3<f64>>,
    /// The frame of the targets.
    pub frame: InertiaFrame,
    /// Per-component weights of the strung-out 9-vector
    /// `(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)`; `None`: 1 for every
    /// component of the given targets. A zero deselects a component; weights
    /// of components without a target are ignored.
    pub weights: Option<[f64; 9]>,
}

/// How the solver may move.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapingOptions {
    /// Frames held fixed in the world (indices of [`Model::frames`]).
    pub contacts: Vec<usize>,
    /// Joints that may move (indices in `q`); `None`: all.
    pub active_joints: Option<Vec<usize>>,
    /// Iteration limit.
    pub max_iters: usize,
    /// Converged when the (relative, dimensionless: module docs) cost falls
    /// to `tol`; the default `1e-12` is an error of about `1e-6` of the
    /// robot's scale.
    pub tol: f64,
}

impl Default for ShapingOptions {
    fn default() -> Self {
        Self {
            contacts: Vec::new(),
            active_joints: None,
            max_iters: 200,
            tol: 1e-12,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// The cost reached `tol`.
    Converged,
    /// No step lowers the cost any more (a local minimum, or an unreachable target).
    Stalled,
    /// `max_iters` iterations were made.
    IterationLimit,
    /// The contacts could not be held to [`CONTACT_TOLERANCE`]: at the start
    /// (e.g. `q0` had to be clamped into its limits), or every step tried
    /// since the last accepted one broke them.
    ContactsNotHeld,
}

/// The outcome of [`InertiaShaper::solve`].
#[derive(Debug, Clone)]
pub struct ShapingResult {
    /// Final joint vector.
    pub q: Vec<f64>,
    /// Final base pose.
    pub base: Se3,
    /// Why it stopped.
    pub termination: Termination,
    /// Number of accepted iterations.
    pub iterations: usize,
    /// The cost before the first iteration and after each accepted one.
    pub cost: Vec<f64>,
    /// The largest contact pose error at `(q, base)`: over the contacts, the
    /// largest of the position error (m) and the rotation angle (rad) from the
    /// pose held; at most [`CONTACT_TOLERANCE`] unless
    /// [`Termination::ContactsNotHeld`]. 0 without contacts.
    pub contact_residual: f64,
}

impl ShapingResult {
    /// True when the target was reached to `tol`.
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }
}

/// Damping of the contact projector and of the Newton contact correction.
const CONTACT_DAMPING: f64 = 1e-10;
/// Every accepted iterate holds its contacts to this (m and rad).
pub const CONTACT_TOLERANCE: f64 = 1e-12;
/// The Newton contact correction stops below this error (m and rad)...
const NEWTON_TOLERANCE: f64 = 1e-13;
/// ... or after this many corrections.
const NEWTON_ITERATIONS: usize = 20;
/// A joint closer than this (relative) to a limit counts as at the limit.
const LIMIT_MARGIN: f64 = 1e-12;
/// Largest joint (rad or m) or base change in one iteration.
const MAX_STEP: f64 = 0.3;
/// Rejected steps in a row before the solver calls itself stalled.
const MAX_REJECTIONS: usize = 30;
/// Extra iterations once the cost is below `tol`: the damped Gauss-Newton
/// steps converge fast there, so these cheaply sharpen the result.
const POLISH_ITERATIONS: usize = 2;

/// An inertia-shaping solver for one model, target and set of options; it
/// owns every buffer, so [`InertiaShaper::step`] allocates nothing.
#[derive(Debug, Clone)]
pub struct InertiaShaper {
    ws: Workspace,
    target: Vector9,
    weights: Vector9,
    frame: InertiaFrame,
    options: ShapingOptions,
    /// Column mask of the independent coordinates (base twist first when free).
    active: Vec<bool>,
    /// Whether the base is an independent coordinate (floating, no contacts).
    free_base: bool,
    contact_targets: Vec<Se3>,
    rows: usize,
    lambda2: f64,
    /// Joints held this iteration: at a limit the step would push through.
    blocked: Vec<bool>,
    /// `(W J)^T`, nx x 9 (the 9-row Jacobians are kept transposed, so
    /// their products read contiguous columns), and `C^T`, nx x rows.
    jwt_raw: DMatrix<f64>,
    cst_raw: DMatrix<f64>,
    /// The same with the columns of joints that may not move zeroed: `(W J S)^T`, `(C S)^T`.
    jwt: DMatrix<f64>,
    cst: DMatrix<f64>,
    gram: DMatrix<f64>,
    z: DMatrix<f64>,
    y: DMatrix<f64>,
    yz: DMatrix<f64>,
    jpt: DMatrix<f64>,
    dx: DVector<f64>,
    u: DVector<f64>,
    q_trial: Vec<f64>,
    /// Whether the last rejected step was rejected for breaking the contacts.
    contacts_broken: bool,
}

impl InertiaShaper {
    /// Validates the target and options and allocates every buffer.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a NaN target, a non-physical target
    /// inertia (not positive definite, triangle inequality violated), no
    /// target at all, bad weights, unknown contacts or joints;
    /// [`RmpError::Undefined`] for a robot without mass.
    pub fn new(model: &Model, target: &ShapingTarget, options: ShapingOptions) -> Result<Self> {
        let bad = |m: String| Err(RmpError::InvalidInput(m));
        if model.total_mass() <= 0.0 {
            return Err(RmpError::Undefined(
                "the robot has no mass, so no inertia or CoM to shape".into(),
            ));
        }
        if target.inertia.is_none() && target.com.is_none() {
            return bad("give a target inertia, a target CoM, or both".into());
        }
        let mut goal = Vector9::zeros();
        let mut weights = Vector9::zeros();
        if let Some(i) = &target.inertia {
            check_target_inertia(i)?;
            goal.fixed_rows_mut::<6>(0).copy_from_slice(&[
                i[(0, 0)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 1)],
                i[(1, 2)],
                i[(2, 2)],
            ]);
            weights.fixed_rows_mut::<6>(0).fill(1.0);
        }
        if let Some(c) = &target.com {
            if c.iter().any(|x| !x.is_finite()) {
                return bad("the target CoM is not finite".into());
            }
            goal.fixed_rows_mut::<3>(6).copy_from(&(c * model.total_mass()));
            weights.fixed_rows_mut::<3>(6).fill(1.0);
        }
        if let Some(w) = &target.weights {
            if w.iter().any(|x| !x.is_finite() || *x < 0.0) {
                return bad("weights must be finite and non-negative".into());
            }
            for k in 0..9 {
                weights[k] = if weights[k] > 0.0 { w[k] } else { 0.0 };
            }
            if weights.iter().all(|&x| x == 0.0) {
                return bad("every weighted component has weight 0".into());
            }
        }
        // The relative, Frobenius cost of the module docs: off-diagonals
        // (Ixy, Ixz, Iyz) twice, blocks over M L^2 and M L.
        let (inertia_scale, moment_scale) = robot_scales(model)?;
        for k in 0..9 {
            let frobenius = if matches!(k, 1 | 2 | 4) {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            weights[k] *= if k < 6 {
                frobenius / inertia_scale
            } else {
                1.0 / moment_scale
            };
        }
        if options.tol.is_nan() || options.tol < 0.0 || options.max_iters == 0 {
            return bad("tol must be >= 0 and max_iters >= 1".into());
        }
        let n = model.nqdot();
        let free_base = model.is_floating() && options.contacts.is_empty();
        let offset = if free_base { 6 } else { 0 };
        let nx = offset + n;
        let mut active = vec![true; nx];
        if let Some(joints) = &options.active_joints {
            if let Some(&j) = joints.iter().find(|&&j| j >= n) {
                return bad(format!("active joint index {j} is out of range (nqdot = {n})"));
            }
            for (j, a) in active.iter_mut().skip(offset).enumerate() {
                *a = joints.contains(&j);
            }
        }
        let mut ws = Workspace::new(model);
        let probe = model.neutral();
        let rows = contact_constraint(model, &mut ws, &probe, &Se3::identity(), &options.contacts)?.nrows();
        let shaper = Self {
            ws,
            target: goal,
            weights,
            frame: target.frame,
            active,
            free_base,
            contact_targets: vec![Se3::identity(); options.contacts.len()],
            rows,
            lambda2: 0.0,
            blocked: vec![false; nx],
            jwt_raw: DMatrix::zeros(nx, 9),
            cst_raw: DMatrix::zeros(nx, rows),
            jwt: DMatrix::zeros(nx, 9),
            cst: DMatrix::zeros(nx, rows),
            gram: DMatrix::zeros(rows, rows),
            z: DMatrix::zeros(rows, nx),
            y: DMatrix::zeros(9, rows),
            yz: DMatrix::zeros(9, nx),
            jpt: DMatrix::zeros(nx, 9),
            dx: DVector::zeros(nx),
            u: DVector::zeros(rows),
            q_trial: vec![0.0; model.nq()],
            contacts_broken: false,
            options,
        };
        Ok(shaper)
    }

    /// The 9-vector the target is compared with, at `(q, base)`.
    fn current(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<Vector9> {
        let fk_base = if self.frame == InertiaFrame::Base {
            Se3::identity()
        } else {
            *base
        };
        forward_kinematics(model, &mut self.ws, q, &fk_base)?;
        let world = crb_inertia_from_kinematics(model, &self.ws, InertiaFrame::World)?;
        let mut s = if self.frame == InertiaFrame::Centroidal {
            if world.mass <= 0.0 {
                return Err(RmpError::Undefined(
                    "the robot has no mass, so no centroidal inertia".into(),
                ));
            }
            world.about_point(&world.com()).strung_out()
        } else {
            world.strung_out()
        };
        s.fixed_rows_mut::<3>(6).copy_from(&world.first_moment);
        Ok(s)
    }

    /// The relative cost of the module docs at `(q, base)` (dimensionless).
    pub fn cost(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<f64> {
        Ok(self.weighted_error(model, q, base)?.norm_squared())
    }

    fn weighted_error(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<Vector9> {
        let s = self.current(model, q, base)?;
        Ok((self.target - s).component_mul(&self.weights))
    }

    /// Records the contact poses at `(q, base)` as the poses to hold, clamps
    /// `q` into its limits and restores the contacts. Call before stepping.
    /// Returns the contact residual (m and rad, as
    /// [`ShapingResult::contact_residual`]): above [`CONTACT_TOLERANCE`] the
    /// contacts could not be restored.
    pub fn start(&mut self, model: &Model, q: &mut [f64], base: &mut Se3) -> Result<f64> {
        forward_kinematics(model, &mut self.ws, q, base)?;
        for (k, &c) in self.options.contacts.iter().enumerate() {
            self.contact_targets[k] = frame_pose(model, &self.ws, c);
        }
        clamp_to_limits(model, q);
        let residual = self.hold_contacts(model, q, base)?;
        let scale = self.jacobian_scale(model, q, base)?;
        self.lambda2 = 1e-4 * scale;
        Ok(residual)
    }

    /// The largest contact pose error at `(q, base)`: over the contacts, the
    /// largest of the position error (m) and the rotation angle (rad) from
    /// the poses recorded by [`InertiaShaper::start`].
    ///
    /// # Errors
    /// As [`forward_kinematics`].
    pub fn contact_residual(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<f64> {
        forward_kinematics(model, &mut self.ws, q, base)?;
        Ok(self.residual_from_kinematics(model))
    }

    fn residual_from_kinematics(&self, model: &Model) -> f64 {
        let mut worst: f64 = 0.0;
        for (k, &c) in self.options.contacts.iter().enumerate() {
            let (pose, goal) = (frame_pose(model, &self.ws, c), &self.contact_targets[k]);
            let angle = crate::spatial::log_so3(&(goal.rotation.transpose() * pose.rotation)).norm();
            worst = worst.max((pose.translation - goal.translation).norm()).max(angle);
        }
        worst
    }

    fn jacobian_scale(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<f64> {
        self.build_jacobian(model, q, base)?;
        Ok((self.jwt_raw.norm_squared() / 9.0).max(1e-12))
    }

    /// `jwt_raw = (W J)^T` for the contact case, and `cst_raw = C^T`.
    fn build_jacobian(&mut self, model: &Model, q: &[f64], base: &Se3) -> Result<()> {
        if self.free_base {
            let j = crb_inertia_jacobian(model, &mut self.ws, q, base, self.frame)?;
            self.jwt_raw.tr_copy_from(j);
        } else {
            let j =
                crb_inertia_jacobian_with_contacts(model, &mut self.ws, q, base, self.frame, &self.options.contacts)?;
            self.jwt_raw.tr_copy_from(j);
            self.copy_constraint(model);
        }
        for col in 0..self.jwt_raw.nrows() {
            for r in 0..9 {
                self.jwt_raw[(col, r)] *= self.weights[r];
            }
        }
        Ok(())
    }

    /// `cst_raw = C^T` from the constraint rows in the workspace.
    fn copy_constraint(&mut self, model: &Model) {
        let c = self.ws.contact_constraint.view((0, 0), (self.rows, model.nqdot()));
        self.cst_raw.tr_copy_from(&c);
    }

    /// `jwt`, `cst`: the raw matrices with the rows of inactive (and, with
    /// `use_blocked`, blocked) coordinates zeroed.
    fn apply_masks(&mut self, use_blocked: bool) {
        self.jwt.copy_from(&self.jwt_raw);
        self.cst.copy_from(&self.cst_raw);
        for col in 0..self.active.len() {
            if !self.active[col] || (use_blocked && self.blocked[col]) {
                self.jwt.row_mut(col).fill(0.0);
                self.cst.row_mut(col).fill(0.0);
            }
        }
    }

    /// Cholesky of `C C^T + damping 1` into `self.gram`, reusing its storage.
    fn factor_gram(&mut self) -> Result<Cholesky<f64, nalgebra::Dyn>> {
        let mut gram = std::mem::take(&mut self.gram);
        gemm(&mut gram, 1.0, &self.cst, true, &self.cst, 0.0);
        for i in 0..self.rows {
            gram[(i, i)] += CONTACT_DAMPING;
        }
        Cholesky::new(gram).ok_or_else(|| RmpError::Undefined("contact Gram matrix is not positive definite".into()))
    }

    /// Re-derives the base from the first contact and Newton-corrects the
    /// others, re-deriving the base after each correction; returns the
    /// contact residual at the final `(q, base)`.
    fn hold_contacts(&mut self, model: &Model, q: &mut [f64], base: &mut Se3) -> Result<f64> {
        let m = self.options.contacts.len();
        if m == 0 {
            return Ok(0.0);
        }
        let first = usize::from(model.is_floating());
        let mut iteration = 0;
        loop {
            if model.is_floating() {
                forward_kinematics(model, &mut self.ws, q, &Se3::identity())?;
                *base = self.contact_targets[0] * frame_pose(model, &self.ws, self.options.contacts[0]).inverse();
            }
            forward_kinematics(model, &mut self.ws, q, base)?;
            let worst = self.residual_from_kinematics(model);
            if worst < NEWTON_TOLERANCE || iteration == NEWTON_ITERATIONS || self.rows == 0 {
                return Ok(worst);
            }
            iteration += 1;
            for k in first..m {
                let pose = frame_pose(model, &self.ws, self.options.contacts[k]);
                let err = log_se3(&pose.inverse_compose(&self.contact_targets[k]));
                self.u.fixed_rows_mut::<6>(6 * (k - first)).copy_from(&err);
            }
            contact_constraint(model, &mut self.ws, q, base, &self.options.contacts)?;
            self.copy_constraint(model);
            self.apply_masks(false);
            let chol = self.factor_gram()?;
            chol.solve_mut(&mut self.u);
            self.gram = chol.unpack_dirty();
            // dq = C^T u: the least-norm correction of the contact error.
            self.dx.gemv(1.0, &self.cst, &self.u, 0.0);
            model.integrate(q, self.dx.as_slice(), 1.0);
            clamp_to_limits(model, q);
        }
    }

    /// One damped least-squares iteration from `(q, base)`; on return they
    /// hold the new iterate if it lowered the cost with the contacts held to
    /// [`CONTACT_TOLERANCE`] (`Ok(Some(cost))`), or are unchanged (`Ok(None)`,
    /// and the damping grew). Allocates nothing.
    ///
    /// # Errors
    /// As the algorithms it calls (bad `q`, `base`).
    pub fn step(&mut self, model: &Model, q: &mut [f64], base: &mut Se3) -> Result<Option<f64>> {
        let e = self.weighted_error(model, q, base)?;
        let cost0 = e.norm_squared();
        self.build_jacobian(model, q, base)?;
        // Joints at a limit that the step pushes through are held, and the step
        // recomputed without them (at most n times: each pass holds one more).
        let offset = if self.free_base { 6 } else { 0 };
        self.blocked.fill(false);
        loop {
            self.apply_masks(true);
            self.direction(&e)?;
            let mut held_more = false;
            // A ball joint's quaternion entries are unlimited (and not a column each).
            for (j, &x) in q.iter().enumerate().filter(|&(j, _)| !model.is_ball_coordinate(j)) {
                let (col, (lower, upper)) = (offset + model.velocity_index(j), model.joint_range(j));
                let d = self.dx[col];
                let at_upper = d > 0.0 && x >= upper - LIMIT_MARGIN * (1.0 + upper.abs());
                let at_lower = d < 0.0 && x <= lower + LIMIT_MARGIN * (1.0 + lower.abs());
                if self.active[col] && !self.blocked[col] && (at_upper || at_lower) {
                    self.blocked[col] = true;
                    held_more = true;
                }
            }
            if !held_more {
                break;
            }
        }

        // Step-size control: a trust region; a joint the step would carry past
        // a limit stops at it (the projected step), and is held next time.
        let alpha = (MAX_STEP / self.dx.amax().max(f64::MIN_POSITIVE)).min(1.0);
        self.q_trial.copy_from_slice(q);
        let base0 = *base;
        model.integrate(q, &self.dx.as_slice()[offset..], alpha);
        clamp_to_limits(model, q);
        if self.free_base {
            *base = *base * exp_se3(&(Twist::from_fn(|i, _| self.dx[i]) * alpha));
        }
        let held = self.hold_contacts(model, q, base)? <= CONTACT_TOLERANCE;
        let cost1 = self.cost(model, q, base)?;
        self.contacts_broken = !held;
        if held && cost1 < cost0 {
            self.lambda2 = (self.lambda2 * 0.3).max(1e-14);
            Ok(Some(cost1))
        } else {
            q.copy_from_slice(&self.q_trial);
            *base = base0;
            self.lambda2 = (self.lambda2 * 10.0).min(1e12);
            Ok(None)
        }
    }

    /// The damped least-squares direction `dx` from the masked matrices.
    fn direction(&mut self, e: &Vector9) -> Result<()> {
        // J P = J - (J C^T) (C C^T + d)^-1 C: the Jacobian on contact-feasible motions.
        self.jpt.copy_from(&self.jwt);
        if self.rows > 0 {
            let chol = self.factor_gram()?;
            self.z.tr_copy_from(&self.cst);
            chol.solve_mut(&mut self.z);
            self.gram = chol.unpack_dirty();
            gemm(&mut self.y, 1.0, &self.jwt, true, &self.cst, 0.0);
            gemm(&mut self.yz, 1.0, &self.y, false, &self.z, 0.0);
            for r in 0..9 {
                for c in 0..self.jpt.nrows() {
                    self.jpt[(c, r)] -= self.yz[(r, c)];
                }
            }
        }
        // dx = (J P)^T ((J P)(J P)^T + lambda^2 1)^-1 W e, a 9 x 9 system on the stack.
        let mut a = SMatrix::<f64, 9, 9>::zeros();
        gemm(&mut a, 1.0, &self.jpt, true, &self.jpt, 0.0);
        for i in 0..9 {
            a[(i, i)] += self.lambda2;
        }
        let chol = Cholesky::new(a).ok_or_else(|| RmpError::Undefined("shaping normal matrix is singular".into()))?;
        let y = chol.solve(e);
        self.dx.gemv(1.0, &self.jpt, &y, 0.0);
        Ok(())
    }

    /// Iterates from `(q0, base0)` until the cost reaches `tol`, no step helps
    /// any more, or `max_iters`. An unreachable target is not an error: the
    /// best iterate comes back with [`Termination::Stalled`] or
    /// [`Termination::IterationLimit`].
    ///
    /// # Errors
    /// As [`InertiaShaper::step`].
    pub fn solve(&mut self, model: &Model, q0: &[f64], base0: &Se3) -> Result<ShapingResult> {
        model.check_q(q0)?;
        let (mut q, mut base) = (q0.to_vec(), *base0);
        let start_residual = self.start(model, &mut q, &mut base)?;
        let mut cost = Vec::with_capacity(self.options.max_iters + 1);
        cost.push(self.cost(model, &q, &base)?);
        if start_residual > CONTACT_TOLERANCE {
            let termination = Termination::ContactsNotHeld;
            return Ok(ShapingResult {
                q,
                base,
                termination,
                iterations: 0,
                cost,
                contact_residual: start_residual,
            });
        }
        let (mut iterations, mut rejections, mut polish) = (0, 0, 0);
        let termination = loop {
            if *cost.last().unwrap_or(&f64::INFINITY) <= self.options.tol {
                if polish == POLISH_ITERATIONS || iterations >= self.options.max_iters {
                    break Termination::Converged;
                }
                polish += 1;
                if let Some(c) = self.step(model, &mut q, &mut base)? {
                    cost.push(c);
                    iterations += 1;
                }
                continue;
            }
            if iterations >= self.options.max_iters {
                break Termination::IterationLimit;
            }
            match self.step(model, &mut q, &mut base)? {
                Some(c) => {
                    let previous = cost[cost.len() - 1];
                    cost.push(c);
                    iterations += 1;
                    rejections = 0;
                    if previous - c <= 1e-15 * previous && c > self.options.tol {
                        break Termination::Stalled;
                    }
                }
                None => {
                    rejections += 1;
                    if rejections >= MAX_REJECTIONS {
                        break if self.contacts_broken {
                            Termination::ContactsNotHeld
                        } else {
                            Termination::Stalled
                        };
                    }
                }
            }
        };
        let contact_residual = self.contact_residual(model, &q, &base)?;
        Ok(ShapingResult {
            q,
            base,
            termination,
            iterations,
            cost,
            contact_residual,
        })
    }
}

/// `(M L^2, M L)` with `L = sqrt(trace(I_G) / (2 M))`, the RMS radius about
/// the CoM, at the zero pose (clamped into the limits); `L = 1` m for a
/// robot without extent: the scales of inertias and of first moments that
/// make the shaping's (and the balance controller's) costs unit-free.
/// Allocates a workspace: call it once per model.
///
/// # Errors
/// [`RmpError::InvalidInput`] for a robot without mass.
pub fn robot_scales(model: &Model) -> Result<(f64, f64)> {
    let mut ws = Workspace::new(model);
    let mut q = model.neutral();
    clamp_to_limits(model, &mut q);
    let world = crb_inertia(model, &mut ws, &q, &Se3::identity(), InertiaFrame::World)?;
    if world.mass.is_nan() || world.mass <= 0.0 {
        return Err(RmpError::InvalidInput("inertia shaping needs a robot with mass".into()));
    }
    let m = world.mass;
    let radius2 = world.about_point(&world.com()).rotational.trace() / (2.0 * m);
    let length = if radius2 > 0.0 { radius2.sqrt() } else { 1.0 };
    Ok((m * length * length, m * length))
}

/// Clamps `q` into [`Model::joint_range`]: each joint's limits and those of
/// the mimic joints following it (a leader step that would carry a follower
/// past its limit stops where the follower reaches it).
fn clamp_to_limits(model: &Model, q: &mut [f64]) {
    for (j, x) in q.iter_mut().enumerate() {
        let (lower, upper) = model.joint_range(j);
        *x = x.clamp(lower, upper);
    }
}

/// A target rotational inertia must be finite, symmetric, positive definite
/// and satisfy the triangle inequality.
fn check_target_inertia(i: &Matrix3<f64>) -> Result<()> {
    let bad = |m: String| Err(RmpError::InvalidInput(format!("non-physical target inertia: {m}")));
    if i.iter().any(|x| !x.is_finite()) {
        return bad("it contains NaN or inf".into());
    }
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    if (i - i.transpose()).abs().max() > 1e-9 * scale {
        return bad("it is not symmetric".into());
    }
    let mut s = nalgebra::SymmetricEigen::new(*i).eigenvalues;
    s.as_mut_slice().sort_by(f64::total_cmp);
    if s[0] <= 0.0 {
        return bad(format!(
            "it is not positive definite (principal moments {:.4e}, {:.4e}, {:.4e})",
            s[0], s[1], s[2]
        ));
    }
    if s[0] + s[1] < s[2] * (1.0 - 1e-12) {
        return bad(format!(
            "principal moments {:.4e}, {:.4e}, {:.4e} violate the triangle inequality",
            s[0], s[1], s[2]
        ));
    }
    Ok(())
}
