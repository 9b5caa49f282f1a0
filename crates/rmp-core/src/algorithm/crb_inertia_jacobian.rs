//! The CRB inertia Jacobian (section 5.1, eqs. 24-28) and its contact cases
//! (section 5.2, eqs. 29-37).
//!
//! The strung-out 9-vector is `(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)`.
//! A subtree of world inertia `(m, h, Ibar)` moving with world twist `[w; v]`
//! changes at the rate `dI = -(ad*_V I + I ad_V)` (eq. 27), i.e.
//! `dh = w x h + m v` and `dIbar = S(w) Ibar - Ibar S(w) - S(v) S(h) - S(h) S(v)`;
//! joint `j` moves exactly the subtree below it with its world screw, so one
//! backward pass over subtree inertias gives every column in O(n).

use nalgebra::{DMatrix, Vector3, SVD};

use super::crb_inertia::{subtree_inertias, InertiaFrame};
use super::kinematics::{forward_kinematics, frame_pose};
use crate::linalg::{add_to_column, set_column};
use crate::spatial::Matrix9xX;
use crate::spatial::{angular, linear, Se3, SpatialInertia, Twist};
use crate::{Model, Result, RmpError, Workspace};

pub use crate::spatial::Vector9;

/// The rate of the strung-out inertia of `sub` (world frame) moving with world twist `v`:
/// `dIbar = S(w) Ibar - Ibar S(w) - S(v) S(h) - S(h) S(v)`, `dh = w x h + m v`.
///
/// Evaluated on the six entries of the symmetric `dIbar`: with `A = S(w) Ibar`
/// (`Ibar` symmetric), `S(w) Ibar - Ibar S(w) = A + A^T`, and
/// `S(v) S(h) + S(h) S(v) = h v^T + v h^T - 2 (v . h) 1`.
#[inline]
fn inertia_rate(sub: &SpatialInertia, v: &Twist) -> Vector9 {
    let (w, lin, h, i) = (angular(v), linear(v), &sub.first_moment, &sub.rotational);
    // Column k of A = w x (column k of Ibar).
    let a0 = w.cross(&Vector3::new(i[(0, 0)], i[(1, 0)], i[(2, 0)]));
    let a1 = w.cross(&Vector3::new(i[(0, 1)], i[(1, 1)], i[(2, 1)]));
    let a2 = w.cross(&Vector3::new(i[(0, 2)], i[(1, 2)], i[(2, 2)]));
    let diag = 2.0 * lin.dot(h);
    let sym = |ajk: f64, akj: f64, j: usize, k: usize| ajk + akj - (h[j] * lin[k] + lin[j] * h[k]);
    let dh = w.cross(h) + lin * sub.mass;
    Vector9::from_column_slice(&[
        sym(a0[0], a0[0], 0, 0) + diag,
        sym(a1[0], a0[1], 0, 1),
        sym(a2[0], a0[2], 0, 2),
        sym(a1[1], a1[1], 1, 1) + diag,
        sym(a2[1], a1[2], 1, 2),
        sym(a2[2], a2[2], 2, 2) + diag,
        dh.x,
        dh.y,
        dh.z,
    ])
}

/// The strung-out `S(a) S(b) + S(b) S(a) = a b^T + b a^T - 2 (a . b) 1` (rotational rows only).
#[inline]
fn strung_skew_sym(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector9 {
    let d = 2.0 * a.dot(b);
    let e = |j: usize, k: usize| a[j] * b[k] + b[j] * a[k];
    Vector9::from_column_slice(&[
        e(0, 0) - d,
        e(0, 1),
        e(0, 2),
        e(1, 1) - d,
        e(1, 2),
        e(2, 2) - d,
        0.0,
        0.0,
        0.0,
    ])
}

/// A column of the CRB inertia Jacobian in `frame`: the rate of the strung-out
/// inertia when the subtree `sub` (world frame) moves with world twist `v`;
/// `total` is the whole robot's world inertia. Linear in `v`.
#[inline]
fn rate_column(frame: InertiaFrame, total: &SpatialInertia, sub: &SpatialInertia, v: &Twist) -> Vector9 {
    let mut col = inertia_rate(sub, v);
    if frame == InertiaFrame::Centroidal {
        // d(I_G) = d(Ibar) + (S(dh) S(h) + S(h) S(dh)) / M, with the total h.
        let dh = Vector3::new(col[6], col[7], col[8]);
        col += strung_skew_sym(&dh, &total.first_moment) / total.mass;
    }
    col
}

/// Calls `f(column, factor, body)` (the rate factor at `q`) for every body with a joint column on the
/// chain from body `from` towards the root, stopping before body `stop`
/// (`None`: through the root).
#[inline]
fn for_chain(model: &Model, q: &[f64], from: usize, stop: Option<usize>, mut f: impl FnMut(usize, f64, usize)) {
    let mut body = Some(from);
    while let Some(k) = body {
        if Some(k) == stop {
            break;
        }
        if let Some((col, factor)) = model.body_column(k, q) {
            f(col, factor, k);
        }
        body = model.bodies()[k].parent;
    }
}

/// The deepest body on both chains from `a` and from `b` to the root
/// (parents have smaller indices than their children).
fn common_ancestor(model: &Model, mut a: usize, mut b: usize) -> usize {
    while a != b {
        if a > b {
            a = model.bodies()[a].parent.unwrap_or(0);
        } else {
            b = model.bodies()[b].parent.unwrap_or(0);
        }
    }
    a
}

/// The CRB inertia Jacobian `J_I = [J_I,0, J_I,q]` (9 x (6+n), eqs. 24-27):
/// `d(strung I) = J_I,0 (T0^-1 dT0) + J_I,q dq` in `frame`.
///
/// - `World`: the 9-vector of the CRB inertia about the world origin.
/// - `Centroidal`: rotational inertia about the CoM with world axes; the last
///   three rows stay `m c` in world (so they equal `M` times the CoM Jacobian, eq. 28).
/// - `Base`: about and along the base frame; the base columns vanish.
///
/// With a fixed base the base columns are zero in every frame.
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for the centroidal frame of a massless robot.
pub fn crb_inertia_jacobian<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
) -> Result<&'w Matrix9xX> {
    // In the base frame, FK with T0 = 1 makes the world frame the base frame.
    let fk_base = if frame == InertiaFrame::Base {
        Se3::identity()
    } else {
        *base
    };
    forward_kinematics(model, ws, q, &fk_base)?;
    subtree_inertias(model, ws);
    let total = ws.subtree_inertia[0];
    if frame == InertiaFrame::Centroidal && total.mass <= 0.0 {
        return Err(RmpError::Undefined(
            "the robot has no mass, so no centroidal inertia".into(),
        ));
    }
    let column = |sub: &SpatialInertia, v: &Twist| rate_column(frame, &total, sub, v);
    let jac = ws.crb_inertia_jacobian.as_mut_slice();
    jac.fill(0.0);
    if model.is_floating() && frame != InertiaFrame::Base {
        for k in 0..6 {
            let v = base.act_twist(&Twist::from_fn(|i, _| if i == k { 1.0 } else { 0.0 }));
            set_column(jac, k, &column(&total, &v));
        }
    }
    for k in 1..model.bodies().len() {
        if let Some((col, factor)) = model.body_column(k, q) {
            let c = column(&ws.subtree_inertia[k], &ws.world_screw[k]) * factor;
            add_to_column(jac, 6 + col, &c);
        }
    }
    Ok(&ws.crb_inertia_jacobian)
}

pub use crate::workspace::MAX_CONTACTS;

fn check_contacts(model: &Model, contacts: &[usize]) -> Result<()> {
    if contacts.len() > MAX_CONTACTS {
        return Err(RmpError::InvalidInput(format!(
            "at most {MAX_CONTACTS} contacts are supported, got {}",
            contacts.len()
        )));
    }
    for (i, &c) in contacts.iter().enumerate() {
        if c >= model.frames().len() {
            return Err(RmpError::UnknownFrame(format!("#{c}")));
        }
        if contacts[..i].contains(&c) {
            return Err(RmpError::InvalidInput(format!(
                "contact '{}' is listed twice",
                model.frames()[c].name
            )));
        }
    }
    Ok(())
}

/// Fills `ws.base_elimination` with `B = -Ad_{G_c} J_{c,q}` (eq. 33) for the
/// first contact (the base twist that keeps it still, `v0 = B qdot`), and the
/// rows of `ws.contact_constraint` with `J_{ci,0} B + J_{ci,q}` for the other
/// contacts (all contacts with a fixed base). Returns the number of rows.
/// `kinematics_done`: the workspace already holds FK at `(q, base)`.
///
/// In closed form, without the frame Jacobians: with `J_{c,j} = Ad_{T_c^-1} S_j`
/// (`S_j` the world screw, summed over the chain to `c`) and `G_c = T0^-1 T_c`,
/// `B e_j = -Ad_{T0^-1} S_j` on the first contact's chain, and the rows of
/// contact `ci` are `Ad_{T_ci^-1} S_j` on its own chain minus the same on the
/// first contact's chain: the joints the two chains share cancel exactly.
fn contact_rows(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    contacts: &[usize],
    kinematics_done: bool,
) -> Result<usize> {
    check_contacts(model, contacts)?;
    let n = model.nqdot();
    ws.base_elimination.as_mut_slice().fill(0.0);
    if !contacts.is_empty() && !kinematics_done {
        forward_kinematics(model, ws, q, base)?;
    }
    let (first, constrained) = match contacts.split_first() {
        Some((&first, rest)) if model.is_floating() => (Some(model.frames()[first].body), rest),
        _ => (None, contacts),
    };
    let screws = &ws.world_screw;
    if let Some(b1) = first {
        let elimination = ws.base_elimination.as_mut_slice();
        for_chain(model, q, b1, None, |col, factor, k| {
            add_to_column(elimination, col, &(base.inverse_act_twist(&screws[k]) * -factor));
        });
    }
    let stride = ws.contact_constraint.nrows();
    for (i, &c) in constrained.iter().enumerate() {
        let world_from_contact = frame_pose(model, ws, c);
        let bc = model.frames()[c].body;
        let rows = ws.contact_constraint.as_mut_slice();
        for col in 0..n {
            rows[stride * col + 6 * i..stride * col + 6 * i + 6].fill(0.0);
        }
        let mut add = |col: usize, v: &Twist| {
            for (d, x) in rows[stride * col + 6 * i..stride * col + 6 * i + 6]
                .iter_mut()
                .zip(v.as_slice())
            {
                *d += *x;
            }
        };
        match first {
            Some(b1) => {
                let shared = common_ancestor(model, bc, b1);
                for_chain(model, q, bc, Some(shared), |col, factor, k| {
                    add(col, &(world_from_contact.inverse_act_twist(&screws[k]) * factor))
                });
                for_chain(model, q, b1, Some(shared), |col, factor, k| {
                    add(col, &(world_from_contact.inverse_act_twist(&screws[k]) * -factor))
                });
            }
            None => for_chain(model, q, bc, None, |col, factor, k| {
                add(col, &(world_from_contact.inverse_act_twist(&screws[k]) * factor))
            }),
        }
    }
    Ok(6 * constrained.len())
}

/// The CRB inertia Jacobian with `contacts` (frame indices) held fixed in the
/// world, as a function of the joint rates only (9 x n):
/// - no contact: the joint block `J_I,q` (the base is then free: see
///   [`crb_inertia_jacobian`] for the full 9 x (6+n) matrix);
/// - one contact (single support, eqs. 32-35): `J_I,q + J_I,0 B` with the
///   base twist `v0 = B qdot = -Ad_{G_c} J_{c,q} qdot` that keeps the contact still;
/// - more contacts (double support): the same with the base eliminated
///   through the first contact; the others constrain `qdot` to the columns of
///   [`contact_nullspace`], and `J N` is the reduced Jacobian.
///
/// # Errors
/// As [`crb_inertia_jacobian`]; [`RmpError::UnknownFrame`] / [`RmpError::InvalidInput`]
/// for bad or repeated contacts, or more than [`MAX_CONTACTS`].
pub fn crb_inertia_jacobian_with_contacts<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
    contacts: &[usize],
) -> Result<&'w Matrix9xX> {
    crb_inertia_jacobian(model, ws, q, base, frame)?;
    // In the base frame the CRB pass ran FK with T0 = 1; the contacts need T0.
    contact_rows(model, ws, q, base, contacts, frame != InertiaFrame::Base)?;
    let n = model.nqdot();
    ws.reduced_crb_inertia_jacobian
        .copy_from(&ws.crb_inertia_jacobian.columns(6, n));
    // + J_I,0 B: J_I,0 v0 is the whole robot's rate under the world twist
    // Ad_{T0} v0, and Ad_{T0} B e_j = -S_j on the first contact's chain.
    // (J_I,0 = 0 in the base frame and with a fixed base.)
    if let (true, Some(&c1)) = (model.is_floating() && frame != InertiaFrame::Base, contacts.first()) {
        let total = ws.subtree_inertia[0];
        let (screws, reduced) = (&ws.world_screw, ws.reduced_crb_inertia_jacobian.as_mut_slice());
        for_chain(model, q, model.frames()[c1].body, None, |col, factor, k| {
            add_to_column(
                reduced,
                col,
                &(rate_column(frame, &total, &total, &screws[k]) * -factor),
            );
        });
    }
    Ok(&ws.reduced_crb_inertia_jacobian)
}

/// The contact closure constraint `C qdot = 0` (rows: the body twists of the
/// contacts after the first, with the base eliminated through the first),
/// `6 (m - 1) x n` (`6 m x n` with a fixed base). It lives in the workspace.
///
/// # Errors
/// As [`crb_inertia_jacobian_with_contacts`].
pub fn contact_constraint<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
    contacts: &[usize],
) -> Result<nalgebra::DMatrixView<'w, f64>> {
    let rows = contact_rows(model, ws, q, base, contacts, false)?;
    Ok(ws.contact_constraint.view((0, 0), (rows, model.nqdot())))
}

/// An orthonormal basis `N` (n x k) of the joint motions that keep every
/// contact still (the null space of [`contact_constraint`]), by SVD, so it
/// stays right at singular postures such as straight knees. Allocates.
///
/// # Errors
/// As [`contact_constraint`].
pub fn contact_nullspace(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    contacts: &[usize],
) -> Result<DMatrix<f64>> {
    let n = model.nqdot();
    let c = contact_constraint(model, ws, q, base, contacts)?;
    if c.nrows() == 0 {
        return Ok(DMatrix::identity(n, n));
    }
    // Pad to n x n so the thin SVD yields the full right singular basis.
    let mut square = DMatrix::zeros(n.max(c.nrows()), n);
    square.view_mut((0, 0), (c.nrows(), n)).copy_from(&c);
    let svd = SVD::new(square, false, true);
    let v_t = svd.v_t.ok_or_else(|| RmpError::Undefined("SVD failed".into()))?;
    let largest = svd.singular_values.max();
    let tol = 1e-9 * largest.max(1.0);
    let null: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] <= tol)
        .collect();
    let mut basis = DMatrix::zeros(n, null.len());
    for (k, &i) in null.iter().enumerate() {
        basis.set_column(k, &v_t.row(i).transpose());
    }
    Ok(basis)
}

/// Which form [`crb_inertia_jacobian_double_support_explicit`] used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DoubleSupportForm {
    /// The chapter's eqs. 36-37: coordinates are the independent joints.
    Explicit,
    /// The null-space form: coordinates along the orthonormal basis of
    /// [`contact_nullspace`] (the explicit form's assumptions failed).
    NullSpace,
}

/// The double-support CRB inertia Jacobian in some coordinates `z` of the
/// contact-keeping joint motions: `d(strung I) = jacobian dz`, `dq = motion dz`.
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleSupportJacobian {
    /// `9 x k`.
    pub jacobian: DMatrix<f64>,
    /// `n x k`: the joint motion of each coordinate (`C motion = 0`).
    pub motion: DMatrix<f64>,
    /// Explicit (`k = n - 6`, `z` = the independent joints in `q` order, the
    /// dependent leg removed) or the null-space fallback (`z` along the
    /// orthonormal columns of `motion`).
    pub form: DoubleSupportForm,
}

/// The two held contacts of eqs. 36-37 and the leg whose joints they make
/// dependent.
#[derive(Debug, Clone, Copy)]
pub struct DoubleSupport<'a> {
    /// The contact frame the base is eliminated through.
    pub left: usize,
    /// The contact frame at the end of the dependent leg.
    pub right: usize,
    /// The six joints of the leg ending at `right`, any order.
    pub dependent_leg: &'a [usize],
}

/// The chapter's explicit double-support Jacobian (eqs. 36-37) for the
/// contacts of `support`: independent coordinates are every joint but
/// `dependent_leg` (the six joints of the leg ending at `right`); the base
/// is eliminated through `left` and
/// `dq_r = J_r*^-1 J_l* dq_l`, with `J_c* = Ad_{G_c} J_{c,q}`.
///
/// That form assumes the two chains are disjoint: the joints moving `right`
/// are exactly `dependent_leg` (so `J_r*` vanishes on the independent
/// joints) and none of them moves `left` (so `J_l*` vanishes on the dependent
/// ones), and `J_r*` on `dependent_leg` is invertible. This is checked (mimic
/// joints included): when it fails (e.g. two hands sharing the waist, or a
/// straight leg) the null-space form `J N`, `N` = [`contact_nullspace`], is
/// returned instead, flagged [`DoubleSupportForm::NullSpace`]. Allocates (a
/// reference form; [`crb_inertia_jacobian_with_contacts`] is the general one).
///
/// # Errors
/// [`RmpError::InvalidInput`] unless `dependent_leg` has 6 distinct joints and
/// the base is floating; as [`crb_inertia_jacobian`] otherwise.
pub fn crb_inertia_jacobian_double_support_explicit(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
    support: &DoubleSupport<'_>,
) -> Result<DoubleSupportJacobian> {
    let DoubleSupport {
        left,
        right,
        dependent_leg,
    } = *support;
    let n = model.nqdot();
    let mut sorted = dependent_leg.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    if sorted.len() != 6 || sorted.iter().any(|&j| j >= n) {
        return Err(RmpError::InvalidInput(
            "the dependent leg must list 6 distinct joints".into(),
        ));
    }
    if !model.is_floating() {
        return Err(RmpError::InvalidInput("eqs. 36-37 are for a floating base".into()));
    }
    check_contacts(model, &[left, right])?;
    // The columns moving each contact.
    let chain = |c: usize| {
        let mut cols = Vec::new();
        for_chain(model, q, model.frames()[c].body, None, |col, _, _| cols.push(col));
        cols
    };
    let (left_cols, right_cols) = (chain(left), chain(right));
    let disjoint = right_cols.iter().all(|j| sorted.contains(j)) && !left_cols.iter().any(|j| sorted.contains(j));
    let explicit = if disjoint {
        let sorted_support = DoubleSupport {
            dependent_leg: &sorted,
            ..*support
        };
        explicit_form(model, ws, q, base, frame, &sorted_support)?
    } else {
        None
    };
    if let Some(explicit) = explicit {
        return Ok(explicit);
    }
    let basis = contact_nullspace(model, ws, q, base, &[left, right])?;
    let reduced = crb_inertia_jacobian_with_contacts(model, ws, q, base, frame, &[left, right])?.clone_owned();
    Ok(DoubleSupportJacobian {
        jacobian: nalgebra::DMatrix::from_column_slice(9, basis.ncols(), (reduced * &basis).as_slice()),
        motion: basis,
        form: DoubleSupportForm::NullSpace,
    })
}

/// Eqs. 36-37 for disjoint chains, `support.dependent_leg` sorted; `None`
/// when `J_r*` is singular.
fn explicit_form(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
    support: &DoubleSupport<'_>,
) -> Result<Option<DoubleSupportJacobian>> {
    let DoubleSupport {
        left,
        right,
        dependent_leg: sorted,
    } = *support;
    let n = model.nqdot();
    let j_i = crb_inertia_jacobian(model, ws, q, base, frame)?.clone_owned();
    let star = |ws: &mut Workspace, c: usize| -> Result<DMatrix<f64>> {
        let jc = super::jacobian::frame_jacobian(model, ws, q, base, c)?
            .columns(6, n)
            .clone_owned();
        let g = base.inverse_compose(&frame_pose(model, ws, c)).adjoint();
        Ok(DMatrix::from_iterator(6, 6, g.iter().copied()) * jc)
    };
    let (l_star, r_star_full) = (star(ws, left)?, star(ws, right)?);
    let r_star = DMatrix::from_fn(6, 6, |i, k| r_star_full[(i, sorted[k])]);
    // Singular (or nearly: a straight or locked leg): the null-space form instead.
    let svd = r_star.clone().svd(false, false);
    if svd.singular_values.min() <= 1e-9 * svd.singular_values.max().max(1.0) {
        return Ok(None);
    }
    let Some(r_inv) = r_star.try_inverse() else {
        return Ok(None);
    };
    let j0 = j_i.columns(0, 6).clone_owned();
    let jr = DMatrix::from_fn(9, 6, |i, k| j_i[(i, 6 + sorted[k])]);
    let coupling = (jr * &r_inv - j0) * &l_star; // 9 x n, nonzero on the left chain
    let independent: Vec<usize> = (0..n).filter(|j| !sorted.contains(j)).collect();
    let jacobian = DMatrix::from_fn(9, independent.len(), |i, k| {
        let j = independent[k];
        j_i[(i, 6 + j)] + coupling[(i, j)]
    });
    // dq: the independent joints themselves, the dependent leg from dq_r = J_r*^-1 J_l* dq_l.
    let dependent = r_inv * l_star;
    let mut motion = DMatrix::zeros(n, independent.len());
    for (k, &j) in independent.iter().enumerate() {
        motion[(j, k)] = 1.0;
        for (r, &d) in sorted.iter().enumerate() {
            motion[(d, k)] = dependent[(r, j)];
        }
    }
    Ok(Some(DoubleSupportJacobian {
        jacobian,
        motion,
        form: DoubleSupportForm::Explicit,
    }))
}

/// The strung-out 9-vector `(Ibar; h)` of a symmetric inertia-shaped matrix
/// back as its parts (mass 0: the rate of an inertia keeps its mass).
fn rate_as_inertia(rate: &Vector9) -> SpatialInertia {
    SpatialInertia {
        mass: 0.0,
        first_moment: Vector3::new(rate[6], rate[7], rate[8]),
        rotational: nalgebra::Matrix3::new(
            rate[0], rate[1], rate[2], rate[1], rate[3], rate[4], rate[2], rate[4], rate[5],
        ),
    }
}

/// The drift of the CRB inertia's second time derivative, `(dJ_I/dt) nu`
/// (9-vector, `World` or `Centroidal` frame), so that
/// `d^2/dt^2 I = J_I nu_dot + (dJ_I/dt) nu` with `J_I` of
/// [`crb_inertia_jacobian`] and `nu = [v0; qdot]`. Reads the workspace of a
/// [`bias_forces`](crate::algorithm::bias_forces()) call at `(q, base, qdot,
/// v0)` with `gravity` (its world twists and accelerations); allocates
/// nothing, O(n).
///
/// # Derivation
/// Body `i`'s inertia about the world origin, `I_i = Ad_{T_i^-1}^T Ibar_i
/// Ad_{T_i^-1}`, moves with its world twist `V_i` as `dI_i/dt = rho(I_i,
/// V_i)`, `rho(X, V) = -ad_V^T X - X ad_V` (eqs. 26-27 with the footnote's
/// `d/dt Ad_T = ad_V Ad_T`; `rho` is the module's `inertia_rate`, valid for
/// any symmetric `X` of the inertia's form, a rate's mass being 0). `rho` is
/// bilinear, so
///
/// ```text
/// d^2 I_i/dt^2 = rho(I_i, dV_i/dt) + rho(rho(I_i, V_i), V_i).
/// ```
///
/// With `dV_i/dt = J_i nu_dot + A_i^0` (`J_i` the body's world Jacobian,
/// `A_i^0` its acceleration at `nu_dot = 0`: the Newton-Euler forward pass's
/// less the uplift `[0; -g]` it carries), the terms in `nu_dot` sum, body by
/// body, to the columns `rho(subtree, screw)` of eq. 25, i.e. `J_I nu_dot`;
/// the rest is the drift of the world inertia,
/// `sum_i rho(I_i, A_i^0) + rho(rho(I_i, V_i), V_i)`. The centroidal
/// rotational inertia is `I_G = Ibar + S(h) S(h) / M` (`h = M c`, eq. 9), so
/// `d^2 I_G = d^2 Ibar + (S(d^2 h) S(h) + S(h) S(d^2 h) + 2 S(dh) S(dh)) / M`
/// and its drift adds `(S(h_0) S(h) + S(h) S(h_0) + 2 S(dh) S(dh)) / M`
/// (`h_0` the drift of `d^2 h`, `dh = J_G nu` the linear momentum, eq. 28).
/// The last three entries are the drift of `d^2 (m c)`, in both frames.
///
/// # Errors
/// [`RmpError::InvalidInput`] for the base frame (its inertia's drift needs
/// the base's own motion taken out) or a non-finite `gravity`;
/// [`RmpError::Undefined`] for the centroidal frame of a massless robot.
pub fn crb_inertia_drift(
    model: &Model,
    ws: &Workspace,
    gravity: &Vector3<f64>,
    frame: InertiaFrame,
) -> Result<Vector9> {
    if frame == InertiaFrame::Base {
        return Err(RmpError::InvalidInput(
            "the CRB inertia drift is computed in the world or the centroidal frame".into(),
        ));
    }
    crate::validate::check_finite("gravity", gravity.as_slice())?;
    let uplift = crate::spatial::stack(&Vector3::zeros(), &-gravity);
    let mut drift = Vector9::zeros();
    let (mut mass, mut h, mut dh) = (0.0, Vector3::zeros(), Vector3::zeros());
    for (k, body) in model.bodies().iter().enumerate() {
        let inertia = body.inertia.transformed(&ws.world_from_body[k]);
        let (v, a) = (&ws.world_twist[k], ws.world_acceleration[k] - uplift);
        let rate = inertia_rate(&inertia, v);
        drift += inertia_rate(&inertia, &a) + inertia_rate(&rate_as_inertia(&rate), v);
        mass += inertia.mass;
        h += inertia.first_moment;
        dh += Vector3::new(rate[6], rate[7], rate[8]);
    }
    if frame == InertiaFrame::Centroidal {
        if mass <= 0.0 {
            return Err(RmpError::Undefined(
                "the robot has no mass, so no centroidal inertia".into(),
            ));
        }
        let h0 = Vector3::new(drift[6], drift[7], drift[8]);
        drift += (strung_skew_sym(&h0, &h) + strung_skew_sym(&dh, &dh)) / mass;
    }
    Ok(drift)
}
