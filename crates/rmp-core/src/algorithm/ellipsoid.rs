//! The equimomental ellipsoid of the centroidal CRB inertia (section 3.2, eq. 18).

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use super::crb_inertia::{crb_inertia_from_kinematics, InertiaFrame};
use super::kinematics::forward_kinematics;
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
    /// Ordering and sign rule: axes sorted by decreasing semi-axis; each of
    /// the first two axes has its largest-magnitude component positive (ties
    /// within `1e-12`: z, then y, then x), the third is their cross product.
    /// Unlike a rule on one component, this is stable under rounding noise at
    /// the axes of an upright robot (vertical `e1 = +z`, horizontal `e2` along
    /// `+x` or `+y`); it can only flip an axis whose two largest components
    /// are equal in magnitude and opposite in sign.
    ///
    /// Near-equal moments: when two principal moments are within
    /// [`DEGENERATE_MOMENT_GAP`] (relative to the largest), their axes are
    /// undetermined within their plane and an eigen-solver returns any pair;
    /// the pair closest to the world axes in their slots is taken instead
    /// (see [`align_degenerate_axes`]), and with all three equal the world
    /// axes. The result is then deterministic under rounding noise, and
    /// reproduces the inertia to within that gap. [`Ellipsoid::moment_gap`]
    /// reports how close the moments are.
    ///
    /// # Errors
    /// [`RmpError::Undefined`] if `mass <= 0` or the inertia is not physical.
    pub fn from_inertia(mass: f64, center: Vector3<f64>, inertia: &Matrix3<f64>) -> Result<Self> {
        if mass.is_nan() || mass <= 0.0 || inertia.iter().any(|x| !x.is_finite()) {
            return Err(RmpError::Undefined(
                "an ellipsoid needs a positive mass and a finite inertia".into(),
            ));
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
        let v = |k: usize| eig.eigenvectors.column(order[k]).into_owned();
        let sorted = Matrix3::from_columns(&[v(0), v(1), v(2)]);
        let aligned = align_degenerate_axes(&sorted, &sigma, &Matrix3::identity(), true);
        let axes = [0, 1].map(|k| {
            let v = aligned.column(k).into_owned();
            if canonical_sign(&v) {
                v
            } else {
                -v
            }
        });
        let rotation = Matrix3::from_columns(&[axes[0], axes[1], axes[0].cross(&axes[1])]);
        Ok(Self {
            mass,
            center,
            semi_axes,
            principal_moments: sigma,
            rotation,
        })
    }

    /// The smallest relative gap between the principal moments,
    /// `min(sigma_2 - sigma_1, sigma_3 - sigma_2) / sigma_3` (see [`moment_gap`]).
    pub fn moment_gap(&self) -> f64 {
        moment_gap(&self.principal_moments)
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

/// Two principal moments closer than this, relative to the largest, are
/// treated as equal: their axes are free to rotate in their plane.
pub const DEGENERATE_MOMENT_GAP: f64 = 1e-9;

/// The smallest relative gap between principal moments (any order):
/// `min_{i != j} |sigma_i - sigma_j| / max_k |sigma_k|`; `0` for a zero
/// inertia. Below [`DEGENERATE_MOMENT_GAP`] the axes of the close pair are
/// chosen by continuity (or a fixed rule), not by the inertia; a small gap
/// (say below `1e-3`) warns that the axes turn fast in their plane for small
/// changes of the inertia (by `|dI| / (gap sigma_max)` radians).
pub fn moment_gap(moments: &Vector3<f64>) -> f64 {
    let scale = moments.amax();
    if scale <= 0.0 {
        return 0.0;
    }
    let (a, b, c) = (moments[0], moments[1], moments[2]);
    (a - b).abs().min((b - c).abs()).min((a - c).abs()) / scale
}

/// Within each plane of near-equal moments (relative gap below
/// [`DEGENERATE_MOMENT_GAP`]), the axes of `rotation` (columns, matching
/// `moments`) turned about the third axis to those closest to the columns of
/// `reference` in the same slots: `(a, b) -> (c a + s b, -s a + c b)` with the
/// angle maximizing `p_i . a' + p_j . b'`, i.e.
/// `atan2(p_i . b - p_j . a, p_i . a + p_j . b)`. With `allow_reflection`
/// the pair `(a, -b)` is tried too (the caller then restores `det = +1`),
/// which makes the result independent of the order and signs of the input
/// pair. All three moments near-equal: `reference` itself.
pub fn align_degenerate_axes(
    rotation: &Matrix3<f64>,
    moments: &Vector3<f64>,
    reference: &Matrix3<f64>,
    allow_reflection: bool,
) -> Matrix3<f64> {
    let scale = moments.amax();
    let close = |i: usize, j: usize| (moments[i] - moments[j]).abs() <= DEGENERATE_MOMENT_GAP * scale;
    let pairs = [(0, 1), (1, 2), (0, 2)];
    let count = pairs.iter().filter(|&&(i, j)| close(i, j)).count();
    if count == 0 {
        return *rotation;
    }
    if count >= 2 {
        return *reference;
    }
    let (i, j) = pairs.into_iter().find(|&(i, j)| close(i, j)).unwrap_or((0, 1));
    let (pi, pj) = (reference.column(i), reference.column(j));
    let a = rotation.column(i).into_owned();
    let mut best = (f64::NEG_INFINITY, a, a);
    let signs: &[f64] = if allow_reflection { &[1.0, -1.0] } else { &[1.0] };
    for &sign in signs {
        let b = rotation.column(j) * sign;
        let (cos_part, sin_part) = (pi.dot(&a) + pj.dot(&b), pi.dot(&b) - pj.dot(&a));
        let score = cos_part.hypot(sin_part);
        if score > best.0 {
            let angle = sin_part.atan2(cos_part);
            let (s, c) = angle.sin_cos();
            best = (score, a * c + b * s, b * c - a * s);
        }
    }
    let mut out = *rotation;
    out.set_column(i, &best.1);
    out.set_column(j, &best.2);
    out
}

/// The sign rule of [`Ellipsoid::from_inertia`]: is the largest-magnitude
/// component (ties within 1e-12: z, then y, then x) positive?
fn canonical_sign(v: &Vector3<f64>) -> bool {
    const EPS: f64 = 1e-12;
    let m = v.amax();
    if (v.z.abs() - m).abs() <= EPS {
        v.z > 0.0
    } else if (v.y.abs() - m).abs() <= EPS {
        v.y > 0.0
    } else {
        v.x >= 0.0
    }
}

/// The equimomental ellipsoid of the robot's centroidal CRB inertia (eq. 18).
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for a massless robot or one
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
    forward_kinematics(model, ws, q, base)?;
    equimomental_ellipsoid_from_kinematics(model, ws)
}

/// [`equimomental_ellipsoid`] from the last [`forward_kinematics`] on `ws`.
///
/// # Errors
/// As [`equimomental_ellipsoid`], but for the inputs' checks.
pub fn equimomental_ellipsoid_from_kinematics(model: &Model, ws: &Workspace) -> Result<Ellipsoid> {
    let world = crb_inertia_from_kinematics(model, ws, InertiaFrame::World)?;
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
