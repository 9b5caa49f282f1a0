//! The equimomental ellipsoid of the centroidal CRB inertia (section 3.2, eq. 18).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::crb_inertia::{crb_inertia, InertiaFrame};
use crate::spatial::Se3;
use crate::{Model, Result, RmpError, Workspace};

/// A solid ellipsoid of uniform density with the same mass and the same
/// rotational inertia about every axis through its center as the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Total mass `M`.
    pub mass: f64,
    /// Center: the CoM, world coordinates.
    pub center: Vector3<f64>,
    /// Semi-axes `a_1 >= a_2 >= a_3`.
    pub semi_axes: Vector3<f64>,
    /// Principal moments `sigma_k = M (a_i^2 + a_j^2) / 5`, matching `semi_axes`
    /// (so `sigma_1 <= sigma_2 <= sigma_3`).
    pub principal_moments: Vector3<f64>,
    /// Principal axes as the columns of a rotation (right-handed, det +1), world axes.
    pub rotation: Matrix3<f64>,
}

impl Ellipsoid {
    /// The equimomental ellipsoid of a rotational inertia `inertia` about the
    /// CoM of a body of mass `mass`.
    ///
    /// From `sigma_i = M (a_j^2 + a_k^2) / 5`:
    /// `a_i = sqrt(5 (sigma_j + sigma_k - sigma_i) / (2 M))`.
    ///
    /// Ordering and sign rule: axes sorted by decreasing semi-axis; the first
    /// two axes point into the half-space `z >= 0` (ties: `y >= 0`, then
    /// `x >= 0`); the third is their cross product.
    ///
    /// # Errors
    /// [`RmpError::Undefined`] if `mass <= 0` or the inertia is not physical.
    pub fn from_inertia(mass: f64, center: Vector3<f64>, inertia: &Matrix3<f64>) -> Result<Self> {
        if mass.is_nan() || mass <= 0.0 || inertia.iter().any(|x| !x.is_finite()) {
            return Err(RmpError::Undefined("an ellipsoid needs a positive mass and a finite inertia".into()));
        }
        let eig = SymmetricEigen::new(*inertia);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let sigma = Vector3::from_fn(|k, _| eig.eigenvalues[order[k]]);
        let sum = sigma.sum();
        let scale = sum.abs().max(f64::MIN_POSITIVE);
        let mut semi_axes = Vector3::zeros();
        for i in 0..3 {
            let d = sum - 2.0 * sigma[i]; // sigma_j + sigma_k - sigma_i
            if d < -1e-9 * scale || sigma[i] < -1e-9 * scale {
                return Err(RmpError::Undefined(format!(
                    "principal moments {:.6e}, {:.6e}, {:.6e} are not those of a physical body",
                    sigma[0], sigma[1], sigma[2]
                )));
            }
            semi_axes[i] = (5.0 * d.max(0.0) / (2.0 * mass)).sqrt();
        }
        let mut axes = [Vector3::zeros(); 2];
        for (k, axis) in axes.iter_mut().enumerate() {
            let v = eig.eigenvectors.column(order[k]).into_owned();
            *axis = if canonical_sign(&v) { v } else { -v };
        }
        let rotation = Matrix3::from_columns(&[axes[0], axes[1], axes[0].cross(&axes[1])]);
        Ok(Self { mass, center, semi_axes, principal_moments: sigma, rotation })
    }

    /// The rotational inertia the ellipsoid reproduces: `R diag(sigma) R^T`.
    pub fn inertia(&self) -> Matrix3<f64> {
        self.rotation * Matrix3::from_diagonal(&self.principal_moments) * self.rotation.transpose()
    }

    /// The mean density `rho = 3 M / (4 pi a1 a2 a3)`.
    pub fn mean_density(&self) -> f64 {
        3.0 * self.mass / (4.0 * std::f64::consts::PI * self.semi_axes.product())
    }
}

/// The density form of eq. 18: semi-axes from the principal moments and a density `rho`,
/// `a_i = (15 / (8 pi rho))^(1/5) (-s_i + s_j + s_k)^(2/5) / ((s_i - s_j + s_k)(s_i + s_j - s_k))^(1/10)`.
/// It agrees with [`Ellipsoid::from_inertia`] when `rho` is the mean density.
pub fn semi_axes_from_density(principal_moments: &Vector3<f64>, rho: f64) -> Vector3<f64> {
    let s = principal_moments;
    let c = (15.0 / (8.0 * std::f64::consts::PI * rho)).powf(0.2);
    Vector3::from_fn(|i, _| {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let d = |a: usize, b: usize, e: usize| s[b] + s[e] - s[a];
        c * d(i, j, k).powf(0.4) / (d(j, i, k) * d(k, i, j)).powf(0.1)
    })
}

fn canonical_sign(v: &Vector3<f64>) -> bool {
    const EPS: f64 = 1e-12;
    if v.z.abs() > EPS {
        v.z > 0.0
    } else if v.y.abs() > EPS {
        v.y > 0.0
    } else {
        v.x >= 0.0
    }
}

/// The equimomental ellipsoid of the robot's centroidal CRB inertia (eq. 18).
///
/// # Errors
/// As [`crb_inertia`]; [`RmpError::Undefined`] for a massless robot or one
/// whose centroidal inertia is not physical (possible only when non-physical
/// link inertias were loaded, see [`Model::warnings`]).
///
/// # Example
/// ```
/// use rmp_core::{algorithm::equimomental_ellipsoid, Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let e = equimomental_ellipsoid(&model, &mut ws, &vec![0.0; model.nq()], &Se3::identity()).unwrap();
/// // Standing upright, the longest axis is (nearly) vertical.
/// assert!(e.rotation.column(0).z > 0.99);
/// ```
pub fn equimomental_ellipsoid(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3) -> Result<Ellipsoid> {
    let world = crb_inertia(model, ws, q, base, InertiaFrame::World)?;
    if world.mass <= 0.0 {
        return Err(RmpError::Undefined("the robot has no mass, so no ellipsoid".into()));
    }
    let com = world.com();
    // Non-physical link inertias are loaded as given (a load warning), so the
    // sum can be non-physical too: then no ellipsoid has it.
    Ellipsoid::from_inertia(world.mass, com, &world.about_point(&com).rotational).map_err(|e| match e {
        RmpError::Undefined(msg) => RmpError::Undefined(format!(
            "the robot's centroidal inertia is not physical ({msg}; see the model's load warnings), so it has no equimomental ellipsoid"
        )),
        other => other,
    })
}
