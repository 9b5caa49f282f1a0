//! OpenSim functions against values by hand, an independent dense spline
//! solve, and central finite differences.

use nalgebra::{DMatrix, DVector, Matrix4, Vector4};

use super::*;

fn spline(x: &[f64], y: &[f64]) -> Function {
    Function::Spline(SimmSpline::new(x.to_vec(), y.to_vec()).unwrap())
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

#[test]
fn constant_linear_polynomial_multiplier_by_hand() {
    assert_eq!(Function::Constant(2.5).value_d1_d2(7.0), (2.5, 0.0, 0.0));
    let lin = Function::Linear {
        slope: -2.0,
        intercept: 0.5,
    };
    assert_eq!(lin.value_d1_d2(3.0), (-5.5, -2.0, 0.0));
    // 2 x^3 - x + 4 at x = 1.5: 6.75 - 1.5 + 4, 6 x^2 - 1, 12 x.
    let p = Function::Polynomial(vec![2.0, 0.0, -1.0, 4.0]);
    assert_eq!(p.value_d1_d2(1.5), (9.25, 12.5, 18.0));
    let m = p.clone().scaled(3.0);
    assert_eq!(m.value_d1_d2(1.5), (27.75, 37.5, 54.0));
    assert_eq!(Function::Constant(2.0).scaled(-1.5), Function::Constant(-3.0));
    assert_eq!(m.as_constant(), None);
    assert_eq!(lin.scaled(2.0).as_linear(), Some((-4.0, 1.0)));
}

#[test]
fn spline_reproduces_a_cubic_and_a_parabola_exactly() {
    let cubic = |x: f64| {
        (
            0.5 * x * x * x - x * x + 2.0 * x - 1.0,
            1.5 * x * x - 2.0 * x + 2.0,
            3.0 * x - 2.0,
        )
    };
    let xs = [-1.0, -0.3, 0.2, 0.9, 1.4, 2.5];
    let s = spline(&xs, &xs.map(|x| cubic(x).0));
    for x in [-1.0, -0.8, 0.0, 0.2, 0.55, 1.3, 2.4, 2.5] {
        let (v, d1, d2) = s.value_d1_d2(x);
        let (ev, e1, e2) = cubic(x);
        assert!(
            close(v, ev, 1e-13) && close(d1, e1, 1e-12) && close(d2, e2, 1e-11),
            "x={x}: {v} {d1} {d2}"
        );
    }
    let parabola = |x: f64| 3.0 * x * x - x + 0.25;
    let xs = [0.0, 0.4, 1.5];
    let s = spline(&xs, &xs.map(parabola));
    for x in [0.0, 0.1, 0.4, 0.9, 1.5] {
        let (v, d1, d2) = s.value_d1_d2(x);
        assert!(close(v, parabola(x), 1e-14) && close(d1, 6.0 * x - 1.0, 1e-13) && close(d2, 6.0, 1e-13));
    }
    let line = spline(&[1.0, 3.0], &[2.0, 6.0]);
    assert_eq!(line.value_d1_d2(2.5), (5.0, 2.0, 0.0));
}

#[test]
fn spline_extrapolates_along_its_end_tangents() {
    let xs = [0.0, 0.5, 1.1, 1.6, 2.0];
    let s = spline(&xs, &[0.0, 0.4, 0.2, -0.3, 0.1]);
    for (edge, dx) in [(0.0, -0.7), (2.0, 0.4)] {
        let (v, d1, _) = s.value_d1_d2(edge);
        let out = s.value_d1_d2(edge + dx);
        assert!(close(out.0, v + dx * d1, 1e-14) && close(out.1, d1, 1e-14) && out.2 == 0.0);
    }
}

/// The SIMM spline solved as one dense system over the polynomial
/// coefficients of every interval: interpolation, C1 and C2 at interior
/// knots, and the third derivative of each end interval equal to that of the
/// cubic through the first (last) four points (a Vandermonde solve).
fn dense_spline(x: &[f64], y: &[f64]) -> Vec<[f64; 4]> {
    let n = x.len();
    let m = n - 1;
    let mut a = DMatrix::zeros(4 * m, 4 * m);
    let mut r = DVector::zeros(4 * m);
    let mut row = 0;
    let pow = |t: f64| [1.0, t, t * t, t * t * t];
    for k in 0..m {
        let t = x[k + 1] - x[k];
        a[(row, 4 * k)] = 1.0;
        r[row] = y[k];
        row += 1;
        for (j, p) in pow(t).iter().enumerate() {
            a[(row, 4 * k + j)] = *p;
        }
        r[row] = y[k + 1];
        row += 1;
    }
    for k in 0..m - 1 {
        let t = x[k + 1] - x[k];
        // s_k'(t) = s_{k+1}'(0), s_k''(t) = s_{k+1}''(0).
        a[(row, 4 * k + 1)] = 1.0;
        a[(row, 4 * k + 2)] = 2.0 * t;
        a[(row, 4 * k + 3)] = 3.0 * t * t;
        a[(row, 4 * k + 5)] = -1.0;
        row += 1;
        a[(row, 4 * k + 2)] = 2.0;
        a[(row, 4 * k + 3)] = 6.0 * t;
        a[(row, 4 * k + 6)] = -2.0;
        row += 1;
    }
    let cubic_d3 = |i: usize| {
        let v = Matrix4::from_fn(|r, c| x[i + r].powi(c as i32));
        let coef = v.lu().solve(&Vector4::new(y[i], y[i + 1], y[i + 2], y[i + 3])).unwrap();
        6.0 * coef[3]
    };
    a[(row, 3)] = 6.0;
    r[row] = cubic_d3(0);
    row += 1;
    a[(row, 4 * (m - 1) + 3)] = 6.0;
    r[row] = cubic_d3(n - 4);
    let c = a.lu().solve(&r).unwrap();
    (0..m)
        .map(|k| [c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]])
        .collect()
}

#[test]
fn spline_matches_an_independent_dense_solve() {
    // The knee's tibial translation of gait2392 (a SimmSpline of the knee angle).
    #[allow(clippy::approx_constant)] // the knots of the file, not pi/3
    let x = [
        -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178, 1.52146,
        2.0944,
    ];
    let y = [
        -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
        -0.00525,
    ];
    let s = spline(&x, &y);
    let pieces = dense_spline(&x, &y);
    for k in 0..x.len() - 1 {
        for f in [0.0, 0.3, 0.77, 1.0] {
            let t = f * (x[k + 1] - x[k]);
            let [c0, c1, c2, c3] = pieces[k];
            let want = (
                c0 + t * (c1 + t * (c2 + t * c3)),
                c1 + t * (2.0 * c2 + 3.0 * t * c3),
                2.0 * c2 + 6.0 * t * c3,
            );
            let got = s.value_d1_d2(x[k] + t);
            assert!((got.0 - want.0).abs() < 1e-12, "{k} {f}: {got:?} {want:?}");
            assert!((got.1 - want.1).abs() < 1e-10, "{k} {f}: {got:?} {want:?}");
            assert!((got.2 - want.2).abs() < 1e-8, "{k} {f}: {got:?} {want:?}");
        }
    }
}

#[test]
fn derivatives_match_central_differences() {
    let funcs = [
        spline(&[-1.0, -0.2, 0.3, 1.1, 1.9, 2.2], &[0.3, -0.1, 0.5, 0.2, 0.9, 1.0]),
        spline(&[0.0, 1.0, 2.5], &[1.0, -1.0, 0.5]),
        Function::Polynomial(vec![0.3, -1.0, 0.0, 2.0, 1.0]),
        spline(&[0.0, 1.0, 2.0, 3.5], &[0.0, 1.0, 0.0, 2.0]).scaled(1.3),
    ];
    let h = 1e-5;
    for f in &funcs {
        for x in [-1.5, -0.7, 0.1, 0.45, 0.8, 1.7, 2.1, 3.0, 4.0] {
            let (_, d1, d2) = f.value_d1_d2(x);
            let fd1 = (f.value(x + h) - f.value(x - h)) / (2.0 * h);
            let fd2 = (f.value_d1_d2(x + h).1 - f.value_d1_d2(x - h).1) / (2.0 * h);
            assert!((d1 - fd1).abs() < 1e-8, "{f:?} x={x}: {d1} vs {fd1}");
            assert!((d2 - fd2).abs() < 1e-6, "{f:?} x={x}: {d2} vs {fd2}");
        }
    }
}

#[test]
fn bad_splines_are_refused() {
    for (x, y, needle) in [
        (vec![0.0], vec![1.0], "at least 2"),
        (vec![0.0, 1.0], vec![1.0], "y values"),
        (vec![0.0, 0.0, 1.0], vec![1.0, 2.0, 3.0], "strictly increasing"),
        (vec![0.0, f64::NAN], vec![1.0, 2.0], "not finite"),
    ] {
        let e = SimmSpline::new(x, y).unwrap_err();
        assert!(matches!(&e, RmpError::InvalidModel(m) if m.contains(needle)), "{e}");
    }
}
