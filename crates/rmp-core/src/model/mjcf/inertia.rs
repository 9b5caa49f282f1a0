//! Body inertia the way MuJoCo's compiler computes it (`mjCGeom::GetVolume`,
//! `mjCGeom::SetInertia`, `mjCBody::InertiaFromGeom` and the checks of
//! `mjCBody::Compile` in `src/user/user_objects.cc`).
//!
//! A geom of density `rho` (or of a given `mass`) is a homogeneous solid (or,
//! with `shellinertia`, a thin shell) whose principal axes are the geom's.
//! Several geoms combine by the parallel-axis theorem about their joint CoM;
//! the body's inertial frame is then the principal frame of the sum.

use std::f64::consts::PI;

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::spatial::SpatialInertia;
use crate::RmpError;

/// MuJoCo's `mjEPS`: masses and eigenvalues below it count as zero.
pub(super) const MJ_EPS: f64 = 1e-14;

/// The geom shapes with an inertia of their own.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shape {
    /// `size = [r]`.
    Sphere,
    /// `size = [r, half length of the cylinder part]`, along z.
    Capsule,
    /// `size = [r, half height]`, along z.
    Cylinder,
    /// `size` = the three semi-axes.
    Ellipsoid,
    /// `size` = the three half sides.
    Box,
}

/// The geom's volume, or its surface area when `shell` (`GetVolume`).
pub(super) fn measure(shape: Shape, s: [f64; 3], shell: bool) -> f64 {
    let (r, h) = (s[0], 2.0 * s[1]);
    match (shape, shell) {
        (Shape::Sphere, false) => 4.0 * PI * r.powi(3) / 3.0,
        (Shape::Sphere, true) => 4.0 * PI * r * r,
        (Shape::Capsule, false) => PI * (r * r * h + 4.0 * r.powi(3) / 3.0),
        (Shape::Capsule, true) => 4.0 * PI * r * r + 2.0 * PI * r * h,
        (Shape::Cylinder, false) => PI * r * r * h,
        (Shape::Cylinder, true) => 2.0 * PI * r * r + 2.0 * PI * r * h,
        (Shape::Ellipsoid, false) => 4.0 * PI * s[0] * s[1] * s[2] / 3.0,
        (Shape::Ellipsoid, true) => {
            // Thomsen's approximation of the surface area.
            let p = 1.6075;
            let t = (s[0] * s[1]).powf(p) + (s[1] * s[2]).powf(p) + (s[2] * s[0]).powf(p);
            4.0 * PI * (t / 3.0).powf(1.0 / p)
        }
        (Shape::Box, false) => 8.0 * s[0] * s[1] * s[2],
        (Shape::Box, true) => 8.0 * (s[0] * s[1] + s[1] * s[2] + s[2] * s[0]),
    }
}

/// Principal moments about the geom's centre, along its axes, for mass `m`
/// (`SetInertia`). The solid capsule is a cylinder of length `h` plus two
/// hemispheres of radius `r`, each displaced along z: a hemisphere's moment
/// about its own centre of mass is `(2/5 - 9/64) m_h r^2` transversally and
/// its centroid sits at `h/2 + 3r/8`, which sums to the
/// `2/5 m_s r^2 + m_s h (3r + 2h) / 8` used here (`m_s` = both hemispheres).
pub(super) fn moments(shape: Shape, s: [f64; 3], shell: bool, m: f64) -> [f64; 3] {
    let (r, half, h) = (s[0], s[1], 2.0 * s[1]);
    let (s00, s11, s22) = (s[0] * s[0], s[1] * s[1], s[2] * s[2]);
    match (shape, shell) {
        (Shape::Sphere, false) => [2.0 * m * r * r / 5.0; 3],
        (Shape::Sphere, true) => [2.0 * m * r * r / 3.0; 3],
        (Shape::Capsule, false) => {
            let ms = m * 4.0 * r / (4.0 * r + 3.0 * h);
            let mc = m - ms;
            let t = mc * (3.0 * r * r + h * h) / 12.0 + 2.0 * ms * r * r / 5.0 + ms * h * (3.0 * r + 2.0 * h) / 8.0;
            [t, t, mc * r * r / 2.0 + 2.0 * ms * r * r / 5.0]
        }
        (Shape::Capsule, true) => {
            let (a_sphere, a_cyl) = (4.0 * PI * r * r, 2.0 * PI * r * h);
            let ms = m * a_sphere / (a_sphere + a_cyl);
            let mc = m - ms;
            let (hs_com, hs_pos) = (r / 2.0, half + r / 2.0);
            let si = 2.0 * ms * r * r / 3.0;
            let t = mc * (6.0 * r * r + h * h) / 12.0 + si + ms * (hs_pos * hs_pos - hs_com * hs_com);
            [t, t, mc * r * r + si]
        }
        (Shape::Cylinder, false) => {
            let t = m * (3.0 * r * r + h * h) / 12.0;
            [t, t, m * r * r / 2.0]
        }
        (Shape::Cylinder, true) => {
            let (a_disk, a_cyl) = (PI * r * r, 2.0 * PI * r * h);
            let md = m * a_disk / (2.0 * a_disk + a_cyl);
            let mc = m - 2.0 * md;
            let t = mc * (6.0 * r * r + h * h) / 12.0 + 2.0 * (md * r * r / 4.0 + md * half * half);
            [t, t, mc * r * r + 2.0 * (md * r * r / 2.0)]
        }
        (Shape::Ellipsoid, false) => [m * (s11 + s22) / 5.0, m * (s00 + s22) / 5.0, m * (s00 + s11) / 5.0],
        (Shape::Ellipsoid, true) => {
            // A solid ellipsoid grown by eps, minus the solid one.
            let eps = 1e-6;
            let va = 4.0 * PI * s[0] * s[1] * s[2] / 3.0;
            let (ae, be, ce) = (s[0] + eps, s[1] + eps, s[2] + eps);
            let vb = 4.0 * PI * ae * be * ce / 3.0;
            let rho = m / (vb - va);
            let (ma, mb) = (va * rho, vb * rho);
            [
                mb * (be * be + ce * ce) / 5.0 - ma * (s11 + s22) / 5.0,
                mb * (ae * ae + ce * ce) / 5.0 - ma * (s00 + s22) / 5.0,
                mb * (ae * ae + be * be) / 5.0 - ma * (s00 + s11) / 5.0,
            ]
        }
        (Shape::Box, false) => [m * (s11 + s22) / 3.0, m * (s00 + s22) / 3.0, m * (s00 + s11) / 3.0],
        (Shape::Box, true) => {
            let (lx, ly, lz) = (2.0 * s[0], 2.0 * s[1], 2.0 * s[2]);
            let (a0, a1, a2) = (lx * ly, ly * lz, lz * lx);
            let total = 2.0 * (a0 + a1 + a2);
            let (m0, m1, m2) = (m * a0 / total, m * a1 / total, m * a2 / total);
            let (ix0, iy0, iz0) = (
                m0 * ly * ly / 12.0,
                m0 * lx * lx / 12.0,
                m0 * (lx * lx + ly * ly) / 12.0,
            );
            let (ix1, iy1, iz1) = (
                m1 * (ly * ly + lz * lz) / 12.0,
                m1 * lz * lz / 12.0,
                m1 * ly * ly / 12.0,
            );
            let (ix2, iy2, iz2) = (
                m2 * lz * lz / 12.0,
                m2 * (lx * lx + lz * lz) / 12.0,
                m2 * lx * lx / 12.0,
            );
            [
                2.0 * (m0 * s22 + m2 * s11 + ix0 + ix1 + ix2),
                2.0 * (m0 * s22 + m1 * s00 + iy0 + iy1 + iy2),
                2.0 * (m1 * s00 + m2 * s11 + iz0 + iz1 + iz2),
            ]
        }
    }
}

/// A body's inertial frame: mass, CoM `pos` and principal `axes` (columns,
/// in the body frame), principal `moments`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Inertial {
    pub mass: f64,
    pub pos: Vector3<f64>,
    pub axes: Matrix3<f64>,
    pub moments: [f64; 3],
}

impl Inertial {
    /// Massless, at the body origin.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            pos: Vector3::zeros(),
            axes: Matrix3::identity(),
            moments: [0.0; 3],
        }
    }

    /// From a full inertia matrix about the CoM in body axes (`mjuu_fullInertia`):
    /// its eigenvalues must be positive (above `mjEPS`).
    pub fn from_full(mass: f64, pos: Vector3<f64>, full: Matrix3<f64>) -> std::result::Result<Self, String> {
        if !full.iter().all(|x| x.is_finite()) {
            return Err("the inertia overflows".into());
        }
        let eig = SymmetricEigen::new(full);
        let v = eig.eigenvalues;
        if v.iter().any(|x| !x.is_finite()) || v.min() < MJ_EPS {
            return Err(format!(
                "inertia must have positive eigenvalues (they are {:.6e}, {:.6e}, {:.6e})",
                v[0], v[1], v[2]
            ));
        }
        Ok(Self {
            mass,
            pos,
            axes: eig.eigenvectors,
            moments: [v[0], v[1], v[2]],
        })
    }

    /// The inertia about the CoM in body axes.
    pub fn matrix(&self) -> Matrix3<f64> {
        self.axes * Matrix3::from_diagonal(&Vector3::from(self.moments)) * self.axes.transpose()
    }
}

/// One geom's contribution: mass, centre, orientation (body from geom) and moments.
#[derive(Debug, Clone, Copy)]
pub(super) struct GeomInertia {
    pub mass: f64,
    pub pos: Vector3<f64>,
    pub rotation: Matrix3<f64>,
    pub moments: [f64; 3],
}

/// `InertiaFromGeom`: geoms of mass at most `mjEPS` are left out; one geom is
/// copied; several are summed about their joint CoM and diagonalised.
/// `None` when no geom has mass (the body keeps its other inertia, if any).
pub(super) fn from_geoms(geoms: &[GeomInertia]) -> std::result::Result<Option<Inertial>, String> {
    let sel: Vec<&GeomInertia> = geoms.iter().filter(|g| g.mass > MJ_EPS).collect();
    match sel.as_slice() {
        [] => Ok(None),
        [g] => Ok(Some(Inertial {
            mass: g.mass,
            pos: g.pos,
            axes: g.rotation,
            moments: g.moments,
        })),
        many => {
            let mass: f64 = many.iter().map(|g| g.mass).sum();
            if mass < MJ_EPS {
                return Err("body mass is too small, cannot compute center of mass".into());
            }
            let com = many.iter().map(|g| g.pos * g.mass).sum::<Vector3<f64>>() / mass;
            let mut total = Matrix3::zeros();
            for g in many {
                let d = g.pos - com;
                total += g.rotation * Matrix3::from_diagonal(&Vector3::from(g.moments)) * g.rotation.transpose()
                    + g.mass * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
            }
            Inertial::from_full(mass, com, total).map(Some)
        }
    }
}

/// `<compiler>` options for mass and inertia.
#[derive(Debug, Clone, Copy)]
pub(super) struct Bounds {
    pub boundmass: f64,
    pub boundinertia: f64,
    pub balanceinertia: bool,
}

/// The checks and corrections of `mjCBody::Compile`, then the spatial inertia
/// about and along the MJCF body frame.
pub(super) fn finish(mut inertial: Inertial, bounds: &Bounds) -> std::result::Result<SpatialInertia, String> {
    inertial.mass = inertial.mass.max(bounds.boundmass);
    for m in &mut inertial.moments {
        *m = m.max(bounds.boundinertia);
    }
    let [a, b, c] = inertial.moments;
    if inertial.mass < 0.0 || a < 0.0 || b < 0.0 || c < 0.0 {
        return Err("mass and inertia cannot be negative".into());
    }
    if a + b < c || a + c < b || b + c < a {
        if bounds.balanceinertia {
            inertial.moments = [(a + b + c) / 3.0; 3];
        } else {
            return Err(format!(
                "inertia ({a:.6e}, {b:.6e}, {c:.6e}) must satisfy A + B >= C; use 'balanceinertia' to fix"
            ));
        }
    }
    SpatialInertia::from_com_checked(inertial.mass, inertial.pos, inertial.matrix()).map_err(|e| match e {
        RmpError::NonPhysicalInertia(m) => m,
        other => other.to_string(),
    })
}

/// Scales an inertia by `k` (`<compiler settotalmass>`).
pub(super) fn scaled(s: &SpatialInertia, k: f64) -> SpatialInertia {
    let mut out = *s;
    out.mass *= k;
    out.first_moment *= k;
    out.rotational *= k;
    out
}
