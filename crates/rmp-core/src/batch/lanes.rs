//! Structure-of-arrays arithmetic: [`LANES`] configurations side by side.
//!
//! A [`Lanes`] holds one `f64` per configuration; a [`LanePose`] is a rigid
//! transform whose every entry is a [`Lanes`], and so on. Each operation is a
//! loop over the lanes that the compiler turns into vector instructions (two
//! AVX-512 or four AVX2 instructions per [`Lanes`] operation in the
//! dispatched kernels of [`super`]).
//!
//! Every formula here performs, in each lane, the same floating-point
//! operations in the same order as its single-configuration counterpart
//! (nalgebra's products sum `a_i0 b_0j + a_i1 b_1j + a_i2 b_2j` left to
//! right; [`Se3::compose`], [`SpatialInertia::transformed`],
//! [`SpatialInertia::momentum`], ...), and Rust never fuses a multiply and
//! an add on its own: a lane's result is the single call's, to the bit.

use std::ops::{Add, AddAssign, Mul, Sub};

use nalgebra::{Matrix3, Vector3};

use crate::spatial::{Se3, SpatialInertia, Twist};

/// Configurations evaluated side by side: one AVX-512 register of doubles.
pub const LANES: usize = 8;

/// One `f64` per configuration of a chunk.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Lanes(pub(crate) [f64; LANES]);

impl Lanes {
    /// Every lane `x`.
    #[inline(always)]
    pub(crate) fn splat(x: f64) -> Self {
        Self([x; LANES])
    }

    /// Lane `l` of the result is `f(l)`.
    #[inline(always)]
    pub(crate) fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut out = [0.0; LANES];
        for (l, o) in out.iter_mut().enumerate() {
            *o = f(l);
        }
        Self(out)
    }
}

/// `impl $trait for Lanes`: `$assign` lane by lane (a loop, no closure, so that
/// it compiles into the dispatched kernel's vector instructions).
macro_rules! lanewise {
    ($trait:ident, $method:ident, $assign:tt) => {
        impl $trait for Lanes {
            type Output = Self;
            #[inline(always)]
            fn $method(self, other: Self) -> Self {
                let mut out = self.0;
                for (o, b) in out.iter_mut().zip(other.0) {
                    *o $assign b;
                }
                Self(out)
            }
        }
    };
}

lanewise!(Add, add, +=);
lanewise!(Sub, sub, -=);
lanewise!(Mul, mul, *=);

impl AddAssign for Lanes {
    #[inline(always)]
    fn add_assign(&mut self, other: Self) {
        *self = *self + other;
    }
}

impl Mul<f64> for Lanes {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: f64) -> Self {
        self * Self::splat(k)
    }
}

/// A 3-vector per lane.
pub(crate) type V3 = [Lanes; 3];
/// A twist (or wrench) per lane, angular-first.
pub(crate) type T6 = [Lanes; 6];

/// `a + b`.
#[inline(always)]
pub(crate) fn add3(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
#[inline(always)]
pub(crate) fn sub3(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a k`.
#[inline(always)]
pub(crate) fn scale3(a: &V3, k: Lanes) -> V3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

/// `a x b`, as nalgebra's `cross`.
#[inline(always)]
pub(crate) fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a . b`, as nalgebra's `dot`: `(a0 b0 + a1 b1) + a2 b2`.
#[inline(always)]
pub(crate) fn dot(a: &V3, b: &V3) -> Lanes {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a . v` for a constant `v`, in the order of [`dot`].
#[inline(always)]
pub(crate) fn dot_constant(a: &V3, v: &Vector3<f64>) -> Lanes {
    a[0] * v.x + a[1] * v.y + a[2] * v.z
}

/// Column `j` of `r`.
#[inline(always)]
fn column(r: &[[Lanes; 3]; 3], j: usize) -> V3 {
    [r[0][j], r[1][j], r[2][j]]
}

/// The row `row` of a matrix times the matrix of `columns`: one row of a
/// product, each entry summed as nalgebra's (`a_i0 b_0j + a_i1 b_1j + a_i2 b_2j`).
#[inline(always)]
fn row_times(row: &V3, columns: &[V3; 3]) -> V3 {
    [dot(row, &columns[0]), dot(row, &columns[1]), dot(row, &columns[2])]
}

/// The constant vector `v` in every lane.
#[inline(always)]
pub(crate) fn splat3(v: &Vector3<f64>) -> V3 {
    [Lanes::splat(v.x), Lanes::splat(v.y), Lanes::splat(v.z)]
}

/// `[angular; linear]`.
#[inline(always)]
pub(crate) fn stack(angular: &V3, linear: &V3) -> T6 {
    [angular[0], angular[1], angular[2], linear[0], linear[1], linear[2]]
}

/// The angular (first) part of a twist.
#[inline(always)]
pub(crate) fn angular(v: &T6) -> V3 {
    [v[0], v[1], v[2]]
}

/// The linear (second) part of a twist.
#[inline(always)]
pub(crate) fn linear(v: &T6) -> V3 {
    [v[3], v[4], v[5]]
}

/// Lane `l` of a twist.
#[inline(always)]
pub(crate) fn twist_lane(v: &T6, l: usize) -> Twist {
    Twist::from_fn(|i, _| v[i].0[l])
}

/// Scatters `twist(l)` into lane `l`, for every lane.
#[inline(always)]
pub(crate) fn twist_from_fn(mut twist: impl FnMut(usize) -> Twist) -> T6 {
    let mut out = [Lanes::splat(0.0); 6];
    for l in 0..LANES {
        let t = twist(l);
        for (i, o) in out.iter_mut().enumerate() {
            o.0[l] = t[i];
        }
    }
    out
}

/// `ad_{v1} v2 = [w1 x w2; v1 x w2 + w1 x v2]`, as [`crate::spatial::ad_apply`].
#[inline(always)]
pub(crate) fn ad_apply(v1: &T6, v2: &T6) -> T6 {
    let (w1, l1, w2, l2) = (angular(v1), linear(v1), angular(v2), linear(v2));
    stack(&cross(&w1, &w2), &add3(&cross(&l1, &w2), &cross(&w1, &l2)))
}

/// The dual cross product `V x* f = [w x m + v x f; w x f]`, as the
/// single-configuration momentum pass's.
#[inline(always)]
pub(crate) fn cross_dual(v: &T6, f: &T6) -> T6 {
    let (w, lin, m, force) = (angular(v), linear(v), angular(f), linear(f));
    stack(&add3(&cross(&w, &m), &cross(&lin, &force)), &cross(&w, &force))
}

/// `a + b`, entry by entry.
#[inline(always)]
pub(crate) fn add6(a: &T6, b: &T6) -> T6 {
    let mut out = *a;
    for (o, b) in out.iter_mut().zip(b) {
        *o += *b;
    }
    out
}

/// `a k`, entry by entry.
#[inline(always)]
pub(crate) fn scale6(a: &T6, k: Lanes) -> T6 {
    let mut out = *a;
    for o in out.iter_mut() {
        *o = *o * k;
    }
    out
}

/// A rigid transform `(R, p)` per lane; `r[row][column]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LanePose {
    /// The rotation `R`.
    pub(crate) r: [[Lanes; 3]; 3],
    /// The translation `p`.
    pub(crate) p: V3,
}

impl LanePose {
    /// `t` in every lane.
    #[inline(always)]
    pub(crate) fn splat(t: &Se3) -> Self {
        Self {
            r: [
                splat3(&t.rotation.row(0).transpose()),
                splat3(&t.rotation.row(1).transpose()),
                splat3(&t.rotation.row(2).transpose()),
            ],
            p: splat3(&t.translation),
        }
    }

    /// Lane `l` of the result is `pose(l)`.
    #[inline(always)]
    pub(crate) fn from_fn(mut pose: impl FnMut(usize) -> Se3) -> Self {
        let mut out = Self::splat(&Se3::identity());
        for l in 0..LANES {
            out.set_lane(l, &pose(l));
        }
        out
    }

    /// Lane `l`.
    #[inline(always)]
    pub(crate) fn lane(&self, l: usize) -> Se3 {
        Se3::new(
            Matrix3::from_fn(|i, j| self.r[i][j].0[l]),
            Vector3::new(self.p[0].0[l], self.p[1].0[l], self.p[2].0[l]),
        )
    }

    /// Sets lane `l` to `t`.
    #[inline(always)]
    pub(crate) fn set_lane(&mut self, l: usize, t: &Se3) {
        for i in 0..3 {
            for j in 0..3 {
                self.r[i][j].0[l] = t.rotation[(i, j)];
            }
            self.p[i].0[l] = t.translation[i];
        }
    }

    /// `R v`, as nalgebra's matrix-vector product.
    #[inline(always)]
    pub(crate) fn rotate(&self, v: &V3) -> V3 {
        [dot(&self.r[0], v), dot(&self.r[1], v), dot(&self.r[2], v)]
    }

    /// `R v` for a constant `v`.
    #[inline(always)]
    pub(crate) fn rotate_constant(&self, v: &Vector3<f64>) -> V3 {
        [
            dot_constant(&self.r[0], v),
            dot_constant(&self.r[1], v),
            dot_constant(&self.r[2], v),
        ]
    }

    /// `self * other`, as [`Se3::compose`]: `(R1 R2, R1 p2 + p1)`.
    #[inline(always)]
    pub(crate) fn compose(&self, other: &Self) -> Self {
        let columns = [column(&other.r, 0), column(&other.r, 1), column(&other.r, 2)];
        Self {
            r: [
                row_times(&self.r[0], &columns),
                row_times(&self.r[1], &columns),
                row_times(&self.r[2], &columns),
            ],
            p: add3(&self.rotate(&other.p), &self.p),
        }
    }

    /// `self^-1 * other`, as [`Se3::inverse_compose`]: `(R1^T R2, R1^T (p2 - p1))`.
    #[inline(always)]
    pub(crate) fn inverse_compose(&self, other: &Self) -> Self {
        let d = sub3(&other.p, &self.p);
        let rows = [column(&self.r, 0), column(&self.r, 1), column(&self.r, 2)];
        let columns = [column(&other.r, 0), column(&other.r, 1), column(&other.r, 2)];
        Self {
            r: [
                row_times(&rows[0], &columns),
                row_times(&rows[1], &columns),
                row_times(&rows[2], &columns),
            ],
            p: [dot(&rows[0], &d), dot(&rows[1], &d), dot(&rows[2], &d)],
        }
    }

    /// `H exp(S(sign e_axis) q)` for `(s, c) = (sin q, cos q)` per lane: the
    /// joint transform of a revolute joint about a coordinate axis of its
    /// body frame, as [`crate::model::Body::parent_from_body`] evaluates it
    /// (columns `i`, `j` of `H`'s rotation, `(axis, i, j)` cyclic, become
    /// `R_i c + R_j s'` and `R_j c - R_i s'`, `s' = sign s`).
    #[inline(always)]
    pub(crate) fn revolute_about_axis(h: &Se3, axis: usize, sign: f64, s: Lanes, c: Lanes) -> Self {
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        let s = s * sign;
        let mut out = Self::splat(h);
        for row in 0..3 {
            let (ri, rj) = (Lanes::splat(h.rotation[(row, i)]), Lanes::splat(h.rotation[(row, j)]));
            out.r[row][i] = ri * c + rj * s;
            out.r[row][j] = rj * c - ri * s;
        }
        out
    }
}

/// A spatial inertia per lane (about a frame's origin): the mass (the same
/// in every lane), the first moment and the six entries `(xx, xy, xz, yy,
/// yz, zz)` of the symmetric rotational inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LaneInertia {
    /// `m`.
    pub(crate) mass: f64,
    /// `h = m c`.
    pub(crate) first_moment: V3,
    /// `Ibar`: `xx, xy, xz, yy, yz, zz`.
    pub(crate) rotational: [Lanes; 6],
}

impl LaneInertia {
    /// The inertia of nothing.
    #[inline(always)]
    pub(crate) fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: [Lanes::splat(0.0); 3],
            rotational: [Lanes::splat(0.0); 6],
        }
    }

    /// The body inertia `inertia` (in frame `b`) expressed in frame `a`,
    /// `a_from_b` per lane, as [`SpatialInertia::transformed`] (eq. 10).
    #[inline(always)]
    pub(crate) fn transformed(inertia: &SpatialInertia, a_from_b: &LanePose) -> Self {
        let (r, p, m) = (&a_from_b.r, &a_from_b.p, inertia.mass);
        let rh = a_from_b.rotate_constant(&inertia.first_moment);
        let u = add3(&rh, &scale3(p, Lanes::splat(0.5 * m)));
        let diag = dot(p, &u) * 2.0;
        let i_bar = &inertia.rotational;
        // R Ibar, row by row: the columns of Ibar are constant.
        let i_columns = [
            splat3(&i_bar.column(0).into_owned()),
            splat3(&i_bar.column(1).into_owned()),
            splat3(&i_bar.column(2).into_owned()),
        ];
        let ri = [
            row_times(&r[0], &i_columns),
            row_times(&r[1], &i_columns),
            row_times(&r[2], &i_columns),
        ];
        let e = |i: usize, j: usize| transformed_entry(&ri, r, p, &u, i, j);
        Self {
            mass: m,
            first_moment: add3(&rh, &scale3(p, Lanes::splat(m))),
            rotational: [
                e(0, 0) + diag,
                e(0, 1),
                e(0, 2),
                e(1, 1) + diag,
                e(1, 2),
                e(2, 2) + diag,
            ],
        }
    }

    /// The spatial momentum `I v = [Ibar w + h x v; m v - h x w]` (eq. 11),
    /// as [`SpatialInertia::momentum`].
    #[inline(always)]
    pub(crate) fn momentum(&self, v: &T6) -> T6 {
        let (w, lin) = (angular(v), linear(v));
        let rows = [
            [self.rotational[0], self.rotational[1], self.rotational[2]],
            [self.rotational[1], self.rotational[3], self.rotational[4]],
            [self.rotational[2], self.rotational[4], self.rotational[5]],
        ];
        let iw = [dot(&rows[0], &w), dot(&rows[1], &w), dot(&rows[2], &w)];
        let m = Lanes::splat(self.mass);
        stack(
            &add3(&iw, &cross(&self.first_moment, &lin)),
            &sub3(&scale3(&lin, m), &cross(&self.first_moment, &w)),
        )
    }

    /// Lane `l`.
    #[inline(always)]
    pub(crate) fn lane(&self, l: usize) -> SpatialInertia {
        let e = |k: usize| self.rotational[k].0[l];
        SpatialInertia {
            mass: self.mass,
            first_moment: Vector3::new(
                self.first_moment[0].0[l],
                self.first_moment[1].0[l],
                self.first_moment[2].0[l],
            ),
            rotational: Matrix3::new(e(0), e(1), e(2), e(1), e(3), e(4), e(2), e(4), e(5)),
        }
    }
}

/// Entry `(i, j)` of `R Ibar R^T - (p u^T + u p^T)` ([`SpatialInertia::transformed`]).
#[inline(always)]
fn transformed_entry(ri: &[V3; 3], r: &[V3; 3], p: &V3, u: &V3, i: usize, j: usize) -> Lanes {
    dot(&ri[i], &r[j]) - (p[i] * u[j] + u[i] * p[j])
}

impl AddAssign for LaneInertia {
    #[inline(always)]
    fn add_assign(&mut self, other: Self) {
        self.mass += other.mass;
        self.first_moment = add3(&self.first_moment, &other.first_moment);
        for k in 0..6 {
            self.rotational[k] += other.rotational[k];
        }
    }
}
