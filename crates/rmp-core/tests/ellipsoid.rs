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
        let sigma = Vector3::new(
            a[1] * a[1] + a[2] * a[2],
            a[0] * a[0] + a[2] * a[2],
            a[0] * a[0] + a[1] * a[1],
        ) * (m / 5.0);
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

/// `I + eps |I| N` with `N` a random symmetric matrix, entries in [-1, 1].
fn perturbed(inertia: &nalgebra::Matrix3<f64>, eps: f64, rng: &mut Rng) -> nalgebra::Matrix3<f64> {
    let mut n = nalgebra::Matrix3::from_fn(|_, _| rng.symmetric());
    n = (n + n.transpose()) * 0.5;
    inertia + n * (eps * inertia.norm())
}

#[test]
fn the_upright_robot_gets_the_same_axes_under_rounding_noise() {
    // Upright and world-aligned, the horizontal axes have z-components at
    // rounding level: a sign rule on z would flip them at random.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let ig = crb_inertia(
        &model,
        &mut ws,
        &q,
        &rmp_core::Se3::identity(),
        InertiaFrame::Centroidal,
    )
    .unwrap()
    .rotational;
    let m = model.total_mass();
    let reference = rmp_core::algorithm::Ellipsoid::from_inertia(m, Vector3::zeros(), &ig).unwrap();
    let gap = reference.moment_gap();
    assert!(gap > 1e-3, "the humanoid's moments are well separated: {gap}");
    let mut rng = Rng(5);
    for _ in 0..200 {
        let e = rmp_core::algorithm::Ellipsoid::from_inertia(m, Vector3::zeros(), &perturbed(&ig, 1e-12, &mut rng))
            .unwrap();
        // Eigenvectors move by about |dI| / (gap sigma_max): 1e-12 / gap here.
        let moved = (e.rotation - reference.rotation).norm();
        assert!(moved < 100.0 * 1e-12 / gap, "axes moved by {moved}");
    }
    // Each axis' largest component is positive: e1 = +z (vertical).
    assert!(reference.rotation.column(0).z > 0.99);
}

#[test]
fn near_equal_moments_give_deterministic_axes() {
    use rmp_core::algorithm::ellipsoid::{moment_gap, DEGENERATE_MOMENT_GAP};
    use rmp_core::algorithm::Ellipsoid;
    let mut rng = Rng(77);
    let tilted = rmp_core::spatial::exp_so3(&Vector3::new(0.3, -0.2, 0.5));
    // An axisymmetric body (two equal moments), tilted; and a sphere.
    for (moments, rotation) in [
        (Vector3::new(2.0, 2.0, 3.0), nalgebra::Matrix3::identity()),
        (Vector3::new(2.0, 3.0, 3.0), tilted),
        (Vector3::new(3.0, 3.0, 3.0), tilted),
    ] {
        let inertia = rotation * nalgebra::Matrix3::from_diagonal(&moments) * rotation.transpose();
        let first = Ellipsoid::from_inertia(1.0, Vector3::zeros(), &inertia).unwrap();
        assert!(first.moment_gap() < DEGENERATE_MOMENT_GAP);
        assert!((first.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!((first.inertia() - inertia).norm() < 1e-9 * inertia.norm());
        for _ in 0..100 {
            let noisy = perturbed(&inertia, 1e-12, &mut rng);
            let e = Ellipsoid::from_inertia(1.0, Vector3::zeros(), &noisy).unwrap();
            // The unique axis moves by ~1e-12 / (its gap); the degenerate pair is fixed by the rule.
            assert!(
                (e.rotation - first.rotation).norm() < 1e-9,
                "{} vs {}",
                e.rotation,
                first.rotation
            );
        }
    }
    // The gap is the smallest relative difference.
    assert!((moment_gap(&Vector3::new(1.0, 1.5, 4.0)) - 0.125).abs() < 1e-15);
}
