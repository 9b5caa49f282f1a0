//! The joint-space mass matrix `M(q)` by the composite-rigid-body algorithm
//! (CRBA, Featherstone's *Rigid Body Dynamics Algorithms*, ch. 6), in world
//! (spatial) coordinates.
//!
//! The generalized velocity is `nu = [v0; qdot]` (floating base: the base body
//! twist `v0 = T0^-1 dT0/dt`, angular-first, then the joints in
//! [`Model::joint_names`] order) or `nu = qdot` (fixed base), and the kinetic
//! energy is `T = 1/2 nu^T M nu`.
//!
//! With `S_k = Ad_{T_k} s_k` body `k`'s joint screw in world coordinates
//! (`ws.world_screw[k]`), `rho_k` its rate factor (1, or a mimic joint's
//! multiplier: its rate is `rho_k qdot[c_k]`) and `Ic_k` the world inertia of
//! the subtree rooted at `k`, each pair of bodies `j`, `k` with `j` on the
//! path from the base to `k` contributes `rho_j rho_k S_j^T Ic_k S_k` to
//! `M[c_j, c_k]` and to `M[c_k, c_j]` (once when `j = k`): the subtree below
//! the deeper joint is what both move. The base block is the CRB inertia in
//! the base frame, `Ad_{T0}^T Ic_0 Ad_{T0}`, and the base-joint block
//! `Ad_{T0}^T Ic_k S_k rho_k`.

use nalgebra::DMatrix;

use super::crb_inertia::subtree_inertias;
use super::kinematics::forward_kinematics;
use crate::model::NO_PARENT;
use crate::spatial::{Se3, SpatialInertia, Twist};
use crate::validate::check_dynamics_workspace;
use crate::{Model, Result, Workspace};

/// The mass matrix `M(q)`: `(6 + nq) x (6 + nq)` with a floating base (rows
/// and columns: the base body twist, angular-first, then `q`), `nq x nq` with
/// a fixed base. Symmetric positive definite for a robot whose every joint
/// moves some mass. It does not depend on the base pose `T0`, which is taken
/// for the kinematics only.
///
/// The first call on a workspace allocates its `dim x dim` buffer, which
/// the returned reference borrows; later calls allocate nothing.
///
/// # Errors
/// As [`forward_kinematics`].
///
/// # Example
/// ```
/// use rmp_core::{algorithm::mass_matrix, Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let m = mass_matrix(&model, &mut ws, &vec![0.0; model.nq()], &Se3::identity()).unwrap();
/// assert_eq!(m.nrows(), 6 + model.nq());
/// // Translating the whole robot: the linear block is the total mass.
/// assert!((m[(3, 3)] - model.total_mass()).abs() < 1e-12);
/// ```
pub fn mass_matrix<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64], base: &Se3) -> Result<&'w DMatrix<f64>> {
    let dim = check_dynamics_workspace(model, ws)?;
    forward_kinematics(model, ws, q, base)?;
    let mut zeros_hold = ws.mass_matrix.nrows() == dim;
    if !zeros_hold {
        // The first call: the buffer is allocated here, once.
        ws.mass_matrix = DMatrix::zeros(dim, dim);
    }
    subtree_inertias(model, ws);
    let parents = model.parents();
    for (k, column) in ws.body_column.iter_mut().enumerate() {
        *column = model.body_column(k, q).unwrap_or((usize::MAX, 0.0));
        // The entries a call writes depend on the tree and the columns only.
        let pattern = (parents[k], column.0);
        if ws.mass_matrix_pattern[k] != pattern {
            ws.mass_matrix_pattern[k] = pattern;
            zeros_hold = false;
        }
    }
    // With mimic or coupled joints several bodies add into one column;
    // otherwise each entry is written by one pair of bodies, and the entries
    // of bodies off each other's path stay zero from the last fill.
    let shared_columns = !model.mimic_joints().is_empty() || !model.coupled_joints().is_empty();
    let parts = Parts {
        parents,
        dim,
        base_from_world: model.is_floating().then(|| ws.world_from_body[0].inverse()),
        body_column: &ws.body_column,
        subtree_inertia: &ws.subtree_inertia,
        world_screw: &ws.world_screw,
    };
    let m = ws.mass_matrix.as_mut_slice(); // column-major, dim x dim
    if shared_columns || !zeros_hold {
        m.fill(0.0);
    }
    write_entries(&parts, m, shared_columns);
    Ok(&ws.mass_matrix)
}

/// What the entries of `M` are made of, after FK and the subtree inertias.
struct Parts<'a> {
    parents: &'a [usize],
    dim: usize,
    /// `T0^-1` with a floating base.
    base_from_world: Option<Se3>,
    body_column: &'a [(usize, f64)],
    subtree_inertia: &'a [SpatialInertia],
    world_screw: &'a [Twist],
}

/// [`entry_pass`] on AVX2 or AVX-512 where the CPU has them (the same
/// arithmetic, no fused multiply-adds: the same bits).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn write_entries(parts: &Parts, m: &mut [f64], add: bool) {
    entry_pass(parts, m, add);
}

/// Writes every entry of `m` (column-major) a body pair contributes to: added
/// when `add` (columns shared by several bodies, `m` zeroed before), else
/// assigned.
#[inline(always)]
fn entry_pass(parts: &Parts, m: &mut [f64], add: bool) {
    let put = |slot: &mut f64, value: f64| {
        if add {
            *slot += value;
        } else {
            *slot = value;
        }
    };
    let dim = parts.dim;
    let offset = if parts.base_from_world.is_some() { 6 } else { 0 };
    if let Some(base_from_world) = &parts.base_from_world {
        let base_inertia = parts.subtree_inertia[0].transformed(base_from_world).matrix();
        for c in 0..6 {
            m[c * dim..c * dim + 6].copy_from_slice(base_inertia.column(c).as_slice());
        }
    }
    for k in 1..parts.parents.len() {
        let (col_k, rate_k) = parts.body_column[k];
        if col_k == usize::MAX {
            continue;
        }
        let ck = offset + col_k;
        // F_k = Ic_k S_k rho_k: the wrench (world) of the subtree moving with joint k.
        let force = parts.subtree_inertia[k].momentum(&parts.world_screw[k]) * rate_k;
        put(&mut m[ck * dim + ck], rate_k * parts.world_screw[k].dot(&force));
        let mut j = parts.parents[k];
        while j != NO_PARENT {
            let (col_j, rate_j) = parts.body_column[j];
            if col_j != usize::MAX {
                let cj = offset + col_j;
                let entry = rate_j * parts.world_screw[j].dot(&force);
                put(&mut m[ck * dim + cj], entry);
                put(&mut m[cj * dim + ck], entry);
            }
            j = parts.parents[j];
        }
        if let Some(base_from_world) = &parts.base_from_world {
            let base_force = base_from_world.act_wrench(&force);
            for (r, value) in base_force.iter().enumerate() {
                put(&mut m[ck * dim + r], *value);
                put(&mut m[r * dim + ck], *value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dispatched entry pass (AVX2 or AVX-512 on a CPU that has them) and
    /// the baseline build write the same bits.
    #[test]
    fn the_dispatched_and_the_portable_entry_passes_agree_bit_for_bit() {
        let model = Model::humanoid();
        let mut ws = Workspace::new(&model);
        let q: Vec<f64> = (0..model.nq()).map(|i| 0.3 * ((i as f64) * 1.7).sin()).collect();
        let rotation = nalgebra::Rotation3::from_euler_angles(0.2, -0.4, 1.1);
        let base = Se3::new(*rotation.matrix(), nalgebra::Vector3::new(0.3, -1.0, 0.8));
        let dispatched = mass_matrix(&model, &mut ws, &q, &base).unwrap().clone();
        let dim = dispatched.nrows();
        let parts = Parts {
            parents: model.parents(),
            dim,
            base_from_world: Some(ws.world_from_body[0].inverse()),
            body_column: &ws.body_column,
            subtree_inertia: &ws.subtree_inertia,
            world_screw: &ws.world_screw,
        };
        for add in [false, true] {
            let mut portable = vec![0.0; dim * dim];
            entry_pass(&parts, &mut portable, add);
            for (i, (a, b)) in dispatched.as_slice().iter().zip(&portable).enumerate() {
                assert_eq!(
                    a.to_bits(),
                    b.to_bits(),
                    "entry ({}, {}), add = {add}",
                    i % dim,
                    i / dim
                );
            }
        }
        assert!(dispatched[(dim - 1, dim - 1)] > 0.0);
    }
}
