//! The equimomental ellipsoid (eq. 18) reproduces the centroidal inertia.

mod common;
use common::*;
use nalgebra::Vector3;
use rmp_core::algorithm::ellipsoid::semi_axes_from_density;
use rmp_core::algorithm::{crb_inertia, equimomental_ellipsoid};
use rmp_core::{InertiaFrame, Model, Workspace};

#[test]
fn ellipsoid_reproduces_the_centroidal_inertia() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(21);
    for _ in 0..10 {
        let (q, base) = (rng.q(&model), rng.base());
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal).unwrap();
        let e = equimomental_ellipsoid(&model, &mut ws, &q, &base).unwrap();
        let (a, m) = (e.semi_axes, model.total_mass());
        // sigma_i = M (a_j^2 + a_k^2) / 5, then R diag(sigma) R^T = I_G.
        let sigma = Vector3::new(a[1] * a[1] + a[2] * a[2], a[0] * a[0] + a[2] * a[2], a[0] * a[0] + a[1] * a[1]) * (m / 5.0);
        let rebuilt = e.rotation * nalgebra::Matrix3::from_diagonal(&sigma) * e.rotation.transpose();
        assert!((rebuilt - ig.rotational).norm() < 1e-12 * ig.rotational.norm());
        assert!((e.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!((e.rotation.transpose() * e.rotation - nalgebra::Matrix3::identity()).norm() < 1e-12);
        assert!(a[0] >= a[1] && a[1] >= a[2]);
        assert!((e.center - brute_com(&model, &q, &base)).norm() < 1e-12);
        // The density form of eq. 18 agrees at the mean density.
        let from_density = semi_axes_from_density(&e.principal_moments, e.mean_density());
        assert!((from_density - a).norm() < 1e-10 * a.norm(), "{from_density} vs {a}");
    }
}

#[test]
fn a_solid_box_gets_its_own_semi_axes_back() {
    // A uniform solid ellipsoid of semi-axes (3, 2, 1) and mass 5 has
    // sigma_x = m (b^2 + c^2) / 5 = 5, sigma_y = 10, sigma_z = 13.
    let inertia = nalgebra::Matrix3::from_diagonal(&Vector3::new(5.0, 10.0, 13.0));
    let e = rmp_core::algorithm::Ellipsoid::from_inertia(5.0, Vector3::zeros(), &inertia).unwrap();
    assert!((e.semi_axes - Vector3::new(3.0, 2.0, 1.0)).norm() < 1e-12);
    assert!((e.rotation.column(0).abs() - Vector3::x()).norm() < 1e-12);
}
