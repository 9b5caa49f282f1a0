//! Finite differences on non-uniform grids: the derivatives of the quadratic
//! through three points `(t0, f0), (t1, f1), (t2, f2)`.
//!
//! With `h1 = t1 - t0`, `h2 = t2 - t1`:
//! - `f'(t1) = -h2/(h1(h1+h2)) f0 + (h2-h1)/(h1 h2) f1 + h1/(h2(h1+h2)) f2`
//!   (central, second-order accurate),
//! - `f'(t0)` and `f'(t2)`: one-sided, second-order accurate,
//! - `f'' = 2 (f0/(h1(h1+h2)) - f1/(h1 h2) + f2/(h2(h1+h2)))` (the same at
//!   every point of the parabola: second-order accurate at `t1` on a uniform
//!   grid, first-order at the ends).

/// Weights `w` with `f'(t_at) = sum_k w[k] f_k` for the quadratic through
/// `t[0] < t[1] < t[2]`.
pub fn first_derivative_weights(t: [f64; 3], at: usize) -> [f64; 3] {
    let h1 = t[1] - t[0];
    let h2 = t[2] - t[1];
    let s = h1 + h2;
    match at {
        0 => [-(2.0 * h1 + h2) / (h1 * s), s / (h1 * h2), -h1 / (h2 * s)],
        1 => [-h2 / (h1 * s), (h2 - h1) / (h1 * h2), h1 / (h2 * s)],
        _ => [h2 / (h1 * s), -s / (h1 * h2), (h1 + 2.0 * h2) / (h2 * s)],
    }
}

/// Weights `w` with `f'' = sum_k w[k] f_k` for the quadratic through `t`.
pub fn second_derivative_weights(t: [f64; 3]) -> [f64; 3] {
    let h1 = t[1] - t[0];
    let h2 = t[2] - t[1];
    let s = h1 + h2;
    [2.0 / (h1 * s), -2.0 / (h1 * h2), 2.0 / (h2 * s)]
}

/// `sum_k w[k] f_k` over equally long slices, written into `out`.
pub fn combine(w: [f64; 3], f: [&[f64]; 3], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = w[0] * f[0][i] + w[1] * f[1][i] + w[2] * f[2][i];
    }
}

/// Fornberg's algorithm: weights `w[m][k]` such that the `m`-th derivative
/// (`m = 0, 1, 2`) at `x0` of the polynomial through `(x[k], f_k)` is
/// `sum_k w[m][k] f_k`. Up to [`MAX_NODES`] distinct nodes, in any order.
pub fn fornberg_weights(x0: f64, x: &[f64]) -> [[f64; MAX_NODES]; 3] {
    let n = x.len().min(MAX_NODES);
    let mut c = [[0.0; MAX_NODES]; 3];
    if n == 0 {
        return c;
    }
    c[0][0] = 1.0;
    let mut c1 = 1.0;
    let mut c4 = x[0] - x0;
    for i in 1..n {
        let mn = i.min(2);
        let mut c2 = 1.0;
        let c5 = c4;
        c4 = x[i] - x0;
        for j in 0..i {
            let c3 = x[i] - x[j];
            c2 *= c3;
            if j == i - 1 {
                for k in (1..=mn).rev() {
                    c[k][i] = c1 * (k as f64 * c[k - 1][i - 1] - c5 * c[k][i - 1]) / c2;
                }
                c[0][i] = -c1 * c5 * c[0][i - 1] / c2;
            }
            for k in (1..=mn).rev() {
                c[k][j] = (c4 * c[k][j] - k as f64 * c[k - 1][j]) / c3;
            }
            c[0][j] = c4 * c[0][j] / c3;
        }
        c1 = c2;
    }
    c
}

/// Most nodes [`fornberg_weights`] takes.
pub const MAX_NODES: usize = 5;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fornberg_matches_three_point_and_is_exact_on_quartics() {
        let t = [0.3, 0.41, 0.6];
        for at in 0..3 {
            let w = fornberg_weights(t[at], &t);
            let w3 = first_derivative_weights(t, at);
            for k in 0..3 {
                assert!((w[1][k] - w3[k]).abs() < 1e-9);
                assert!((w[2][k] - second_derivative_weights(t)[k]).abs() < 1e-7);
            }
        }
        let x = [0.0, 0.013, 0.031, 0.04, 0.062];
        let f = |t: f64| 1.0 - 2.0 * t + 3.0 * t * t - 40.0 * t.powi(3) + 500.0 * t.powi(4);
        let d1 = |t: f64| -2.0 + 6.0 * t - 120.0 * t * t + 2000.0 * t.powi(3);
        let d2 = |t: f64| 6.0 - 240.0 * t + 6000.0 * t * t;
        for &x0 in &[0.0, 0.02, 0.04, 0.062] {
            let w = fornberg_weights(x0, &x);
            let v: [f64; 3] = [0, 1, 2].map(|m| (0..5).map(|k| w[m][k] * f(x[k])).sum());
            assert!((v[0] - f(x0)).abs() < 1e-9);
            assert!((v[1] - d1(x0)).abs() < 1e-6, "{} {}", v[1], d1(x0));
            assert!((v[2] - d2(x0)).abs() < 1e-4, "{} {}", v[2], d2(x0));
        }
    }

    /// Exact for any quadratic, on a non-uniform grid, at every point.
    #[test]
    fn exact_on_quadratics() {
        let t = [0.3, 0.41, 0.6];
        let f = |x: f64| 2.0 - 3.0 * x + 5.0 * x * x;
        let df = |x: f64| -3.0 + 10.0 * x;
        let vals = [f(t[0]), f(t[1]), f(t[2])];
        for at in 0..3 {
            let w = first_derivative_weights(t, at);
            let d: f64 = (0..3).map(|k| w[k] * vals[k]).sum();
            assert!(
                (d - df(t[at])).abs() < 1e-9,
                "at {at}: {d} vs {}",
                df(t[at])
            );
        }
        let w = second_derivative_weights(t);
        let d2: f64 = (0..3).map(|k| w[k] * vals[k]).sum();
        assert!((d2 - 10.0).abs() < 1e-9);
    }

    /// Second-order convergence of the central formulas on sin.
    #[test]
    fn converges_on_sine() {
        let err = |h: f64| {
            let t = [1.0 - h, 1.0, 1.0 + 1.3 * h];
            let v = t.map(f64::sin);
            let w = first_derivative_weights(t, 1);
            ((0..3).map(|k| w[k] * v[k]).sum::<f64>() - 1.0f64.cos()).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!(ratio > 3.5 && ratio < 4.5, "ratio {ratio}");
    }
}
