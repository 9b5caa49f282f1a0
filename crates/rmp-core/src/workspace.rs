//! [`Workspace`]: every buffer an algorithm needs, allocated once per model
//! (Pinocchio's `Data`). Algorithms write into it and return references to it;
//! after [`Workspace::new`] no algorithm allocates (but the first
//! [`mass_matrix`](crate::algorithm::mass_matrix()) call, once).

use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Vector3};

use crate::model::Model;
use crate::spatial::{Matrix9xX, Se3, SpatialInertia, Twist, Wrench};

/// Most contacts a [`Workspace`] holds buffers for (feet, hands, knees, ...).
pub const MAX_CONTACTS: usize = 8;

/// Mutable per-configuration state of the algorithms, sized for one [`Model`].
#[derive(Debug, Clone)]
pub struct Workspace {
    /// The joint vector `q` of the last forward kinematics (the rate factors
    /// of coupled joints depend on it).
    pub q: Vec<f64>,
    /// Per body: its joint's value `q_i` (zero for the root), and `sin q_i`,
    /// `cos q_i`, of the last forward kinematics.
    pub(crate) joint_value: Vec<f64>,
    pub(crate) joint_sin: Vec<f64>,
    pub(crate) joint_cos: Vec<f64>,
    /// Each body's velocity column and rate factor ([`Model::body_column`]);
    /// `usize::MAX` for the root. Filled by the mass matrix.
    pub(crate) body_column: Vec<(usize, f64)>,
    /// `H_i exp(s_i q_i)`: body `i` in its parent's frame.
    pub parent_from_body: Vec<Se3>,
    /// `G_i = T0^-1 T_i`: body `i` in the base frame, filled by
    /// [`base_kinematics`](crate::algorithm::kinematics::base_kinematics)
    /// (not by forward kinematics, which no longer pays for it: only the
    /// base-frame CRB inertia needs it, and computes it on the fly).
    pub base_from_body: Vec<Se3>,
    /// `T_i`: body `i` in the world.
    pub world_from_body: Vec<Se3>,
    /// `Ad_{T_i} s_i`: each body's joint screw in world coordinates.
    pub world_screw: Vec<Twist>,
    /// Composite inertia of the subtree rooted at each body, about the world origin.
    pub subtree_inertia: Vec<SpatialInertia>,
    /// Mass of the subtree rooted at each body (from the CoM Jacobian's pass).
    pub subtree_mass: Vec<f64>,
    /// First moment `sum m_k p_k` of the subtree rooted at each body, world
    /// coordinates (from the CoM Jacobian's pass).
    pub subtree_first_moment: Vec<Vector3<f64>>,
    /// `V_i`: each body's world (spatial) twist, from the momentum passes.
    pub world_twist: Vec<Twist>,
    /// `dV_i/dt`: each body's world (spatial) acceleration, from the momentum-rate pass.
    pub world_acceleration: Vec<Twist>,
    /// Output of the 6-row Jacobians (link Jacobian, centroidal momentum matrix), `6 x (6+n)`.
    pub jacobian: Matrix6xX<f64>,
    /// Output of the CoM Jacobian, `3 x (6+n)`.
    pub com_jacobian: Matrix3xX<f64>,
    /// Output of the mechanical connection `A(q)`, `6 x nqdot`.
    pub connection: Matrix6xX<f64>,
    /// Output of the CRB inertia Jacobian, `9 x (6+n)`.
    pub crb_inertia_jacobian: Matrix9xX,
    /// The CRB inertia Jacobian with contacts, as a function of `qdot`, `9 x n`.
    pub reduced_crb_inertia_jacobian: Matrix9xX,
    /// `B` with `v0 = B qdot` keeping the first contact still (eq. 33), `6 x n`.
    pub base_elimination: Matrix6xX<f64>,
    /// Contact closure rows `C` (`C qdot = 0`), `6 MAX_CONTACTS x n`; the
    /// algorithms use the top rows.
    pub contact_constraint: DMatrix<f64>,
    /// `f_k`: the net wrench on each body (world coordinates), then on the
    /// subtree it roots, from the Newton-Euler passes.
    pub body_wrench: Vec<Wrench>,
    /// Output of the mass matrix, `(6+n) x (6+n)` (floating base) or `n x n`
    /// (fixed). Empty until the first
    /// [`mass_matrix`](crate::algorithm::mass_matrix()) call, which allocates
    /// it: the only buffer quadratic in `n`, for a model whose users may never
    /// need it (20000 joints would take 3.2 GB). Read it through what that
    /// call returns: the entries it never writes must stay zero.
    pub(crate) mass_matrix: DMatrix<f64>,
    /// Each body's parent and column when `mass_matrix` was last zeroed: the
    /// sparsity its zeros stand for (bodies off each other's path).
    pub(crate) mass_matrix_pattern: Vec<(usize, usize)>,
    /// Output of the bias forces and inverse dynamics, `6+n` (floating base) or `n` (fixed).
    pub generalized_force: DVector<f64>,
}

/// The number of generalized velocities of the dynamics: `6 + nqdot` with a
/// floating base (the base body twist first), `nqdot` with a fixed one.
pub(crate) fn dynamics_dim(model: &Model) -> usize {
    if model.is_floating() {
        model.nv()
    } else {
        model.nqdot()
    }
}

impl Workspace {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let nb = model.bodies().len();
        let nv = model.nv();
        Self {
            q: vec![0.0; model.nq()],
            joint_value: vec![0.0; nb],
            joint_sin: vec![0.0; nb],
            joint_cos: vec![1.0; nb],
            body_column: vec![(usize::MAX, 0.0); nb],
            parent_from_body: vec![Se3::identity(); nb],
            base_from_body: vec![Se3::identity(); nb],
            world_from_body: vec![Se3::identity(); nb],
            world_screw: vec![Twist::zeros(); nb],
            subtree_inertia: vec![SpatialInertia::zero(); nb],
            subtree_mass: vec![0.0; nb],
            subtree_first_moment: vec![Vector3::zeros(); nb],
            world_twist: vec![Twist::zeros(); nb],
            world_acceleration: vec![Twist::zeros(); nb],
            jacobian: Matrix6xX::zeros(nv),
            com_jacobian: Matrix3xX::zeros(nv),
            connection: Matrix6xX::zeros(model.nqdot()),
            crb_inertia_jacobian: Matrix9xX::zeros(nv),
            reduced_crb_inertia_jacobian: Matrix9xX::zeros(model.nqdot()),
            base_elimination: Matrix6xX::zeros(model.nqdot()),
            contact_constraint: DMatrix::zeros(6 * MAX_CONTACTS, model.nqdot()),
            body_wrench: vec![Wrench::zeros(); nb],
            mass_matrix: DMatrix::zeros(0, 0),
            mass_matrix_pattern: vec![(usize::MAX, usize::MAX); nb],
            generalized_force: DVector::zeros(dynamics_dim(model)),
        }
    }
}
