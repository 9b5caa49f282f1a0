//! OpenSim's functions of one variable, with first and second derivatives,
//! evaluated as OpenSim (`OpenSim::Function::calcValue`, `calcDerivative`)
//! evaluates them.
//!
//! - `Constant`: `c`.
//! - `LinearFunction` (`<coefficients> slope intercept`): `slope x + intercept`.
//! - `PolynomialFunction` (`<coefficients>` in decreasing powers): Horner.
//! - `SimmSpline`: the cubic spline of SIMM (Forsythe, Malcolm and Moler's
//!   `spline`): interpolating, twice continuously differentiable, whose third
//!   derivative on the first and last intervals equals that of the cubic
//!   through the first (last) four points, so data from a cubic is reproduced
//!   exactly; with three points the end intervals have zero third derivative
//!   (data from a parabola is reproduced exactly), with two it is the line.
//!   Outside `[x_0, x_{n-1}]` it extrapolates along the end tangent (second
//!   derivative 0).
//! - `NaturalCubicSpline`: OpenSim reads it as a `SimmSpline` (it renames the
//!   type on load: the old class was never a natural spline), and so does rmp.
//! - `MultiplierFunction` (`<function>`, `<scale>`): `scale f(x)`.

use crate::{Result, RmpError};

/// A function of one variable, as OpenSim evaluates it.
#[derive(Debug, Clone, PartialEq)]
pub enum Function {
    /// `Constant`: `value`.
    Constant(f64),
    /// `LinearFunction`: `slope x + intercept`.
    Linear {
        /// Slope.
        slope: f64,
        /// Value at 0.
        intercept: f64,
    },
    /// `PolynomialFunction`: coefficients in decreasing powers
    /// (`[a, b, c]` is `a x^2 + b x + c`).
    Polynomial(Vec<f64>),
    /// `SimmSpline` (and `NaturalCubicSpline`, which OpenSim reads as one).
    Spline(SimmSpline),
    /// `MultiplierFunction`: `scale f(x)`.
    Multiplier {
        /// The factor.
        scale: f64,
        /// The function it scales.
        function: Box<Function>,
    },
}

impl Function {
    /// `(f(x), f'(x), f''(x))`. No allocation.
    pub fn value_d1_d2(&self, x: f64) -> (f64, f64, f64) {
        match self {
            Self::Constant(c) => (*c, 0.0, 0.0),
            Self::Linear { slope, intercept } => (slope * x + intercept, *slope, 0.0),
            Self::Polynomial(coefficients) => {
                // Horner's rule carried to the first two derivatives.
                let (mut p, mut d1, mut d2) = (0.0, 0.0, 0.0);
                for &a in coefficients {
                    d2 = d2 * x + 2.0 * d1;
                    d1 = d1 * x + p;
                    p = p * x + a;
                }
                (p, d1, d2)
            }
            Self::Spline(spline) => spline.value_d1_d2(x),
            Self::Multiplier { scale, function } => {
                let (v, d1, d2) = function.value_d1_d2(x);
                (scale * v, scale * d1, scale * d2)
            }
        }
    }

    /// `f(x)`.
    pub fn value(&self, x: f64) -> f64 {
        self.value_d1_d2(x).0
    }

    /// The function with every value and derivative multiplied by `scale`
    /// (a `MultiplierFunction` folded in where it is exact to do so).
    pub fn scaled(self, scale: f64) -> Self {
        match self {
            Self::Constant(c) => Self::Constant(scale * c),
            Self::Linear { slope, intercept } => Self::Linear {
                slope: scale * slope,
                intercept: scale * intercept,
            },
            other => Self::Multiplier {
                scale,
                function: Box::new(other),
            },
        }
    }

    /// `Some(c)` when the function is a constant `c`.
    pub fn as_constant(&self) -> Option<f64> {
        match self {
            Self::Constant(c) => Some(*c),
            Self::Multiplier { scale, function } => function.as_constant().map(|c| scale * c),
            Self::Polynomial(a) if a.len() <= 1 => Some(a.first().copied().unwrap_or(0.0)),
            _ => None,
        }
    }

    /// `Some((slope, intercept))` when the function is affine with a constant slope.
    pub fn as_linear(&self) -> Option<(f64, f64)> {
        match self {
            Self::Constant(c) => Some((0.0, *c)),
            Self::Linear { slope, intercept } => Some((*slope, *intercept)),
            Self::Polynomial(a) if a.len() <= 2 => match a.as_slice() {
                [] => Some((0.0, 0.0)),
                [c] => Some((0.0, *c)),
                [m, c] => Some((*m, *c)),
                _ => None,
            },
            Self::Multiplier { scale, function } => function.as_linear().map(|(m, c)| (scale * m, scale * c)),
            _ => None,
        }
    }
}

/// SIMM's cubic spline through `(x_i, y_i)`: on `[x_k, x_{k+1}]`,
/// `s(x) = y_k + b_k t + c_k t^2 + d_k t^3` with `t = x - x_k` (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SimmSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
}

impl SimmSpline {
    /// The spline through the points, `x` strictly increasing.
    ///
    /// The second derivatives `s''(x_i) = 6 sigma_i` solve the tridiagonal
    /// system `h_{i-1} sigma_{i-1} + 2 (h_{i-1} + h_i) sigma_i + h_i sigma_{i+1}
    /// = D_i - D_{i-1}` (`h_i = x_{i+1} - x_i`, `D_i` the divided difference on
    /// interval `i`) with the end rows `sigma_1 - sigma_0 = h_0 D3_0` and
    /// `sigma_{n-1} - sigma_{n-2} = h_{n-2} D3_{n-4}`, `D3` the third divided
    /// differences of the first and last four points (zero when `n = 3`).
    ///
    /// # Errors
    /// [`RmpError::InvalidModel`] for fewer than two points, lengths that
    /// differ, non-finite values or `x` not strictly increasing.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self> {
        let n = x.len();
        let bad = |m: String| Err(RmpError::InvalidModel(format!("spline: {m}")));
        if n != y.len() {
            return bad(format!("{} x values but {} y values", n, y.len()));
        }
        if n < 2 {
            return bad(format!("{n} points; at least 2 are needed"));
        }
        if let Some(v) = x.iter().chain(&y).find(|v| !v.is_finite()) {
            return bad(format!("value {v} is not finite"));
        }
        if let Some(i) = (1..n).find(|&i| x[i] <= x[i - 1]) {
            return bad(format!(
                "x is not strictly increasing: x[{}] = {} after x[{}] = {}",
                i,
                x[i],
                i - 1,
                x[i - 1]
            ));
        }
        if n == 2 {
            let slope = (y[1] - y[0]) / (x[1] - x[0]);
            return Ok(Self {
                x,
                y,
                b: vec![slope; 2],
                c: vec![0.0; 2],
                d: vec![0.0; 2],
            });
        }
        let h: Vec<f64> = (0..n - 1).map(|i| x[i + 1] - x[i]).collect();
        let dd: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
        // Tridiagonal rows: sub[i] sigma_{i-1} + diag[i] sigma_i + sup[i] sigma_{i+1} = rhs[i].
        let (mut diag, mut rhs) = (vec![0.0; n], vec![0.0; n]);
        let mut sup = vec![0.0; n];
        let mut sub = vec![0.0; n];
        for i in 1..n - 1 {
            sub[i] = h[i - 1];
            diag[i] = 2.0 * (h[i - 1] + h[i]);
            sup[i] = h[i];
            rhs[i] = dd[i] - dd[i - 1];
        }
        diag[0] = -h[0];
        sup[0] = h[0];
        diag[n - 1] = -h[n - 2];
        sub[n - 1] = h[n - 2];
        if n > 3 {
            let third = |i: usize| {
                // Third divided difference of points i..i+3.
                let second = |j: usize| (dd[j + 1] - dd[j]) / (x[j + 2] - x[j]);
                (second(i + 1) - second(i)) / (x[i + 3] - x[i])
            };
            rhs[0] = h[0] * h[0] * third(0);
            rhs[n - 1] = -h[n - 2] * h[n - 2] * third(n - 4);
        }
        // Thomas algorithm (the system is what SIMM solves, without pivoting).
        for i in 1..n {
            let t = sub[i] / diag[i - 1];
            diag[i] -= t * sup[i - 1];
            rhs[i] -= t * rhs[i - 1];
        }
        let mut sigma = vec![0.0; n];
        sigma[n - 1] = rhs[n - 1] / diag[n - 1];
        for i in (0..n - 1).rev() {
            sigma[i] = (rhs[i] - sup[i] * sigma[i + 1]) / diag[i];
        }
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        for i in 0..n - 1 {
            b[i] = dd[i] - h[i] * (sigma[i + 1] + 2.0 * sigma[i]);
            c[i] = 3.0 * sigma[i];
            d[i] = (sigma[i + 1] - sigma[i]) / h[i];
        }
        // The end slope and curvature, for extrapolation and evaluation at x_{n-1}.
        b[n - 1] = dd[n - 2] + h[n - 2] * (sigma[n - 2] + 2.0 * sigma[n - 1]);
        c[n - 1] = 3.0 * sigma[n - 1];
        d[n - 1] = d[n - 2];
        Ok(Self { x, y, b, c, d })
    }

    /// The knots.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The values at the knots.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// `(s(x), s'(x), s''(x))`: a binary search for the interval, no allocation.
    pub fn value_d1_d2(&self, x: f64) -> (f64, f64, f64) {
        let n = self.x.len();
        let (first, last) = (self.x[0], self.x[n - 1]);
        if x < first {
            return (self.y[0] + (x - first) * self.b[0], self.b[0], 0.0);
        }
        if x > last {
            return (self.y[n - 1] + (x - last) * self.b[n - 1], self.b[n - 1], 0.0);
        }
        // The interval k with x_k <= x <= x_{k+1}.
        let k = (self.x.partition_point(|&xi| xi <= x).max(1) - 1).min(n - 2);
        let t = x - self.x[k];
        let (b, c, d) = (self.b[k], self.c[k], self.d[k]);
        (
            self.y[k] + t * (b + t * (c + t * d)),
            b + t * (2.0 * c + 3.0 * t * d),
            2.0 * c + 6.0 * t * d,
        )
    }
}

#[cfg(test)]
mod tests;
