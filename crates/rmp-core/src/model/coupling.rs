//! Coupled joints: a body's joint value that is a nonlinear function of one
//! coordinate of `q` (OpenSim's `CustomJoint` transform axes, e.g. the
//! knee's translation as a spline of the knee angle, and coordinates that a
//! `CoordinateCouplerConstraint` makes follow another).
//!
//! The value is a composition `f_m(... f_1(q[leader]))` of [`Function`]s
//! (a transform axis of a coupled coordinate is a function of a function).
//! Algorithms need its value and, by the chain rule, its first two
//! derivatives: the joint rate is `f'(q_l) qd_l` and its acceleration
//! `f'(q_l) qdd_l + f''(q_l) qd_l^2`.

pub use super::osim::functions::{Function, SimmSpline};

/// A joint not in `q` whose value is a function of the coordinate `q[leader]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledJoint {
    /// Joint name (for OpenSim, `joint/axis`, e.g. `knee_r/translation1`).
    pub name: String,
    /// Index of the body it moves.
    pub body: usize,
    /// Index in `q` of the coordinate it follows.
    pub leader: usize,
    /// The functions applied in turn to `q[leader]` (innermost first); never empty.
    pub functions: Vec<Function>,
}

impl CoupledJoint {
    /// `(f(x), f'(x), f''(x))` of the composition at `x = q[leader]`:
    /// `(g o u)' = g'(u) u'`, `(g o u)'' = g''(u) u'^2 + g'(u) u''`. No allocation.
    #[inline]
    pub fn value_d1_d2(&self, x: f64) -> (f64, f64, f64) {
        let (mut v, mut d1, mut d2) = (x, 1.0, 0.0);
        for f in &self.functions {
            let (g, g1, g2) = f.value_d1_d2(v);
            d2 = g2 * d1 * d1 + g1 * d2;
            d1 *= g1;
            v = g;
        }
        (v, d1, d2)
    }
}

#[cfg(test)]
pub(crate) mod tests;
