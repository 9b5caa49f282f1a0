//! Identity tests of the Lie-group algebra and the spatial inertia.

use super::*;
use nalgebra::{Matrix4, Vector3};

/// A tiny deterministic generator (xorshift) so tests need no extra crate.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec3(&mut self) -> Vector3<f64> {
        Vector3::new(self.uniform(), self.uniform(), self.uniform())
    }
    fn twist(&mut self) -> Twist {
        stack(&(2.0 * self.vec3()), &self.vec3())
    }
    fn se3(&mut self) -> Se3 {
        exp_se3(&self.twist())
    }
}

/// The matrix exponential by its power series: independent of Rodrigues.
fn expm_series(m: &Matrix4<f64>) -> Matrix4<f64> {
    let (mut term, mut sum) = (Matrix4::identity(), Matrix4::identity());
    for k in 1..40 {
        term = term * m / k as f64;
        sum += term;
    }
    sum
}

#[test]
fn exp_agrees_with_the_power_series() {
    let mut rng = Rng(7);
    for _ in 0..50 {
        let xi = rng.twist();
        let closed = exp_se3(&xi).to_matrix();
        assert!((closed - expm_series(&hat(&xi))).norm() < 1e-12, "{xi}");
    }
}

#[test]
fn hat_vee_round_trip() {
    let xi = Twist::new(0.1, -0.2, 0.3, 1.0, 2.0, 3.0);
    assert_eq!(vee(&hat(&xi)), xi);
}

#[test]
fn exp_log_round_trip_generic_small_and_near_pi() {
    let mut rng = Rng(11);
    let mut cases = Vec::new();
    for _ in 0..100 {
        cases.push(rng.twist());
    }
    for scale in [0.0, 1e-12, 1e-8, 1e-5, 1e-4, 2e-4, 1e-3] {
        let mut t = rng.twist();
        let w = angular(&t).normalize() * scale;
        t.fixed_rows_mut::<3>(0).copy_from(&w);
        cases.push(t);
    }
    for delta in [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2, 0.3] {
        let mut t = rng.twist();
        let w = angular(&t).normalize() * (std::f64::consts::PI - delta);
        t.fixed_rows_mut::<3>(0).copy_from(&w);
        cases.push(t);
    }
    for xi in cases {
        let t = exp_se3(&xi);
        let back = log_se3(&t);
        // exp(log T) = T always; log(exp xi) = xi while |w| < pi.
        assert!((exp_se3(&back).to_matrix() - t.to_matrix()).norm() < 1e-12, "{xi}");
        if angular(&xi).norm() < std::f64::consts::PI {
            assert!((back - xi).norm() < 1e-9 * (1.0 + xi.norm()), "{xi} -> {back}");
        }
    }
}

#[test]
fn log_of_exact_half_turns() {
    for axis in [
        Vector3::x(),
        Vector3::y(),
        Vector3::z(),
        Vector3::new(1.0, 1.0, 0.0).normalize(),
    ] {
        let r = exp_so3(&(axis * std::f64::consts::PI));
        let w = log_so3(&r);
        assert!((w.norm() - std::f64::consts::PI).abs() < 1e-12);
        assert!((exp_so3(&w) - r).norm() < 1e-12);
    }
}

#[test]
fn adjoint_is_a_homomorphism_and_inverts() {
    let mut rng = Rng(3);
    for _ in 0..20 {
        let (a, b) = (rng.se3(), rng.se3());
        assert!(((a * b).adjoint() - a.adjoint() * b.adjoint()).norm() < 1e-12);
        let inv = a.adjoint().try_inverse().unwrap();
        assert!((inv - a.inverse().adjoint()).norm() < 1e-12);
        // Ad_T xi^ = T xi^ T^-1.
        let xi = rng.twist();
        let lhs = hat(&(a.adjoint() * xi));
        let rhs = a.to_matrix() * hat(&xi) * a.inverse().to_matrix();
        assert!((lhs - rhs).norm() < 1e-12);
        assert!((a.act_twist(&xi) - a.adjoint() * xi).norm() < 1e-12);
        assert!((a.inverse_act_twist(&xi) - a.inverse().adjoint() * xi).norm() < 1e-12);
        assert!((a.act_wrench(&xi) - a.inverse().adjoint_dual() * xi).norm() < 1e-12);
    }
}

#[test]
fn lie_bracket_identities() {
    let mut rng = Rng(5);
    for _ in 0..20 {
        let (v1, v2) = (rng.twist(), rng.twist());
        assert!((ad(&v1) * v1).norm() < 1e-14);
        let commutator = hat(&v1) * hat(&v2) - hat(&v2) * hat(&v1);
        assert!((hat(&(ad(&v1) * v2)) - commutator).norm() < 1e-13);
        assert!((ad_apply(&v1, &v2) - ad(&v1) * v2).norm() < 1e-14);
        assert_eq!(ad_dual(&v1), ad(&v1).transpose());
    }
}

/// d/dt Ad_T = Ad_T ad_v with v = T^-1 dT/dt (footnote 9), by central differences.
#[test]
fn adjoint_derivative_matches_footnote_9() {
    let mut rng = Rng(9);
    let (t, v) = (rng.se3(), rng.twist());
    let h = 1e-6;
    let fd = ((t * exp_se3(&(v * h))).adjoint() - (t * exp_se3(&(-v * h))).adjoint()) / (2.0 * h);
    assert!((fd - t.adjoint() * ad(&v)).norm() < 1e-8);
}

fn random_inertia(rng: &mut Rng) -> SpatialInertia {
    let r = exp_so3(&rng.vec3());
    let d = Vector3::new(
        0.3 + rng.uniform().abs(),
        0.4 + rng.uniform().abs(),
        0.5 + rng.uniform().abs(),
    );
    let i_com = r * Matrix3::from_diagonal(&d) * r.transpose();
    SpatialInertia::from_com(2.0 + rng.uniform(), rng.vec3(), i_com)
}

#[test]
fn transformed_inertia_matches_the_adjoint_sandwich_of_eq_10() {
    let mut rng = Rng(13);
    for _ in 0..20 {
        let (inertia, t) = (random_inertia(&mut rng), rng.se3());
        let ti = t.inverse();
        let sandwich = ti.adjoint_dual() * inertia.matrix() * ti.adjoint();
        assert!((inertia.transformed(&t).matrix() - sandwich).norm() < 1e-12);
    }
}

#[test]
fn kinetic_energy_is_frame_independent_eq_8() {
    let mut rng = Rng(17);
    for _ in 0..20 {
        let (inertia, t, v) = (random_inertia(&mut rng), rng.se3(), rng.twist());
        let e_body = inertia.kinetic_energy(&v);
        let e_other = inertia.transformed(&t).kinetic_energy(&t.act_twist(&v));
        assert!((e_body - e_other).abs() < 1e-12 * e_body.abs().max(1.0));
        // The momentum transforms as a wrench: Ad*_{T^-1} h.
        let h_other = inertia.transformed(&t).momentum(&t.act_twist(&v));
        assert!((h_other - t.act_wrench(&inertia.momentum(&v))).norm() < 1e-12);
    }
}

#[test]
fn com_and_rotational_inertia_round_trip() {
    let mut rng = Rng(19);
    let r = exp_so3(&rng.vec3());
    let i_com = r * Matrix3::from_diagonal(&Vector3::new(0.2, 0.3, 0.4)) * r.transpose();
    let c = rng.vec3();
    let inertia = SpatialInertia::from_com_checked(3.0, c, i_com).unwrap();
    assert!((inertia.com() - c).norm() < 1e-15);
    assert!((inertia.rotational_at_com() - i_com).norm() < 1e-14);
    // Parallel axis theorem about the CoM: moving there makes h = 0.
    assert!(inertia.about_point(&c).first_moment.norm() < 1e-14);
}

#[test]
fn non_physical_inertias_are_rejected_with_a_reason() {
    let c = Vector3::zeros();
    let err = |m: f64, i: Matrix3<f64>| SpatialInertia::from_com_checked(m, c, i).unwrap_err().to_string();
    assert!(err(-1.0, Matrix3::identity()).contains("negative"));
    assert!(err(f64::NAN, Matrix3::identity()).contains("finite"));
    assert!(err(1.0, Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0))).contains("positive semi-definite"));
    assert!(err(1.0, Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))).contains("triangle"));
    let mut asym = Matrix3::identity();
    asym[(0, 1)] = 0.5;
    assert!(err(1.0, asym).contains("symmetric"));
}

#[test]
fn from_matrix_rejects_non_rigid_transforms() {
    let mut m = Matrix4::identity();
    m[(0, 0)] = 1.1;
    assert!(Se3::from_matrix(&m).unwrap_err().to_string().contains("not rigid"));
    let mut m = Matrix4::identity();
    m[(0, 0)] = -1.0; // a reflection
    assert!(Se3::from_matrix(&m).is_err());
    let mut m = Matrix4::identity();
    m[(1, 3)] = f64::NAN;
    assert!(Se3::from_matrix(&m).unwrap_err().to_string().contains("NaN"));
    assert!(Se3::from_matrix(&Rng(1).se3().to_matrix()).is_ok());
}
