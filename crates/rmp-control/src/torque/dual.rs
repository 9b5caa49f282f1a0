//! Goldfarb and Idnani's dual active-set method (Math. Programming 27, 1983)
//! for the strictly convex QP
//!
//! `min 1/2 x^T H x + g^T x  s.t.  E x = e,  C x >= c`.
//!
//! It starts from the unconstrained minimum `-H^-1 g` and adds, one at a
//! time, the most violated constraint (equalities first, with full steps,
//! never dropped), dropping an inequality whose multiplier would turn
//! negative. Every iterate is dual feasible, so the first primal-feasible one
//! is the optimum. The active set is kept as `J = L^-T Q` and the upper
//! triangular `R` of `L^-1 N = Q [R; 0]` (`H = L L^T`, `N` the active
//! constraints' normals), updated by a Householder reflector when a
//! constraint joins and by Givens rotations when one leaves. Every buffer is sized
//! at construction for `n` variables and `m` constraints: a solve allocates
//! nothing.

use nalgebra::{DMatrix, DMatrixViewMut, DVector};

use crate::dense::{axpy, dot, rotate, two_columns};

/// Why the QP has no solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DualFailure {
    /// `H` is not positive definite.
    NotConvex,
    /// The equalities are linearly dependent or inconsistent.
    DependentEqualities,
    /// The constraints admit no point (a violated constraint cannot be added).
    Infeasible,
    /// The iteration limit was reached.
    NotConverged,
}

/// The solver's buffers; `h` and `g` are overwritten by a solve.
#[derive(Clone)]
pub(crate) struct DualSolver {
    n: usize,
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    d: DVector<f64>,
    z: DVector<f64>,
    step_r: DVector<f64>,
    /// `J u` of the reflector that adds a constraint.
    w: DVector<f64>,
    u: DVector<f64>,
    active: Vec<usize>,
    is_active: Vec<bool>,
    equality_count: usize,
    /// The constraints' normals as columns (equalities, then inequalities).
    normals: DMatrix<f64>,
    /// Each normal's non-zero rows `first..last` (a contact's cone rows
    /// touch its wrench only): products with a normal skip the zeros.
    supports: Vec<(usize, usize)>,
    /// `1 + |normal|` of each inequality, the scale of its violation.
    scales: Vec<f64>,
    /// The solution.
    pub x: DVector<f64>,
}

/// Violation below which a constraint counts as satisfied, relative to its
/// normal's norm (and 1).
const FEASIBILITY_TOLERANCE: f64 = 1e-10;

impl DualSolver {
    /// Buffers for `n` variables, `meq` equalities and `m` inequalities.
    pub(crate) fn new(n: usize, meq: usize, m: usize) -> Self {
        Self {
            n,
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            step_r: DVector::zeros(n),
            w: DVector::zeros(n),
            u: DVector::zeros(n + 1),
            active: Vec::with_capacity(n + 1),
            is_active: vec![false; m],
            equality_count: meq,
            normals: DMatrix::zeros(n, meq + m),
            supports: vec![(0, 0); meq + m],
            scales: vec![0.0; m],
            x: DVector::zeros(n),
        }
    }

    /// The constraints' normals, written by the caller before a solve:
    /// column `i` of the first (`n x m_eq`) is equality `i`'s, of the second
    /// (`n x m_in`) inequality `i`'s (columns: every product with a normal
    /// walks contiguous memory).
    pub(crate) fn normals_mut(&mut self) -> (DMatrixViewMut<'_, f64>, DMatrixViewMut<'_, f64>) {
        let meq = self.equality_count;
        self.normals.columns_range_pair_mut(0..meq, meq..)
    }

    /// Solves the QP with the normals of [`DualSolver::normals_mut`], `E x =
    /// e` and `C x >= c`. `h` is factored in place (its lower triangle).
    pub(crate) fn solve(
        &mut self,
        h: &mut DMatrix<f64>,
        g: &DVector<f64>,
        e: &DVector<f64>,
        c: &DVector<f64>,
    ) -> Result<(), DualFailure> {
        solve_dispatched(self, h, g, e, c)
    }

    /// [`DualSolver::solve`]'s body, inlined into [`solve_dispatched`].
    #[inline(always)]
    fn solve_inline(
        &mut self,
        h: &mut DMatrix<f64>,
        g: &DVector<f64>,
        e: &DVector<f64>,
        c: &DVector<f64>,
    ) -> Result<(), DualFailure> {
        let n = self.n;
        let (meq, min) = (self.equality_count, self.scales.len());
        debug_assert_eq!((e.len(), c.len()), (meq, min));
        for (column, support) in self.normals.as_slice().chunks_exact(n).zip(&mut self.supports) {
            let first = column.iter().position(|v| *v != 0.0).unwrap_or(0);
            let last = column.iter().rposition(|v| *v != 0.0).map_or(0, |k| k + 1);
            *support = (first.min(last), last);
        }
        for i in 0..min {
            let column = self.normal(meq + i);
            self.scales[i] = 1.0 + dot(column, column).sqrt();
        }
        // H = L L^T in the lower triangle of h (left-looking, by columns).
        // The trailing variables coupled to no other (a diagonal block of
        // H: the contact wrenches, regularized only) factor on their own:
        // the dense work is on the leading `coupled` columns.
        let hs = h.as_mut_slice();
        let mut coupled = n;
        while coupled > 0 && (0..coupled - 1).all(|i| hs[i * n + coupled - 1] == 0.0) {
            coupled -= 1;
        }
        for col in 0..n {
            // Rows `col..rows` of column `col` of L are its non-zeros.
            let (rows, left_columns) = if col < coupled { (coupled, col) } else { (col + 1, 0) };
            for k in 0..left_columns {
                let (left, this) = two_columns(hs, n, k, col);
                axpy(-left[col], &left[col..rows], &mut this[col..rows]);
            }
            let this = &mut hs[col * n..(col + 1) * n];
            let diag = this[col];
            if diag.is_nan() || diag <= 0.0 {
                return Err(DualFailure::NotConvex);
            }
            let diag = diag.sqrt();
            this[col] = diag;
            this[col + 1..rows].iter_mut().for_each(|v| *v /= diag);
        }
        // J = L^-T: solve L^T J = I column by column (J upper triangular;
        // diagonal on the uncoupled variables).
        self.j.fill(0.0);
        let js = self.j.as_mut_slice();
        for col in 0..n {
            let jc = &mut js[col * n..(col + 1) * n];
            if col >= coupled {
                jc[col] = 1.0 / hs[col * n + col];
                continue;
            }
            for row in (0..=col).rev() {
                let l = &hs[row * n..(row + 1) * n];
                let s = if row == col { 1.0 } else { 0.0 } - dot(&l[row + 1..=col], &jc[row + 1..=col]);
                jc[row] = s / l[row];
            }
        }
        // x = -H^-1 g = -J J^T g.
        self.d.gemv_tr(1.0, &self.j, g, 0.0);
        self.x.gemv(-1.0, &self.j, &self.d, 0.0);
        self.r.fill(0.0);
        self.u.fill(0.0);
        self.active.clear();
        self.is_active.fill(false);
        let mut r_norm = 1.0_f64;

        for i in 0..meq {
            self.direction(i);
            let iq = self.active.len();
            let zn = self.normal_dot(i, &self.z);
            let violation = self.normal_dot(i, &self.x) - e[i];
            if zn.abs() <= f64::EPSILON * r_norm {
                return Err(DualFailure::DependentEqualities);
            }
            let t = -violation / zn;
            self.x.axpy(t, &self.z, 1.0);
            for k in 0..iq {
                self.u[k] -= t * self.step_r[k];
            }
            self.u[iq] = t;
            if !self.add(i, &mut r_norm) {
                return Err(DualFailure::DependentEqualities);
            }
        }

        let max_iterations = 10 * (n + min) + 10;
        for _ in 0..max_iterations {
            // The most violated inequality, relative to its normal's norm.
            let mut worst = None;
            let mut worst_violation = 0.0;
            for i in 0..min {
                if self.is_active[i] {
                    continue;
                }
                let slack = self.normal_dot(meq + i, &self.x) - c[i];
                let scale = self.scales[i];
                if slack < -FEASIBILITY_TOLERANCE * scale && slack / scale < worst_violation {
                    worst_violation = slack / scale;
                    worst = Some(i);
                }
            }
            let Some(p) = worst else {
                return Ok(());
            };
            self.u[self.active.len()] = 0.0;
            loop {
                self.direction(meq + p);
                let iq = self.active.len();
                // Partial step: the largest that keeps the active
                // inequalities' multipliers non-negative.
                let mut partial = f64::INFINITY;
                let mut leaving = None;
                for k in 0..iq {
                    if self.active[k] >= meq && self.step_r[k] > 0.0 {
                        let t = self.u[k] / self.step_r[k];
                        if t < partial {
                            partial = t;
                            leaving = Some(k);
                        }
                    }
                }
                let zn = self.normal_dot(meq + p, &self.z);
                let slack = self.normal_dot(meq + p, &self.x) - c[p];
                let full = if self.z.norm() > 1e-14 * self.scales[p] && zn > 0.0 {
                    -slack / zn
                } else {
                    f64::INFINITY
                };
                let t = partial.min(full);
                if !t.is_finite() {
                    return Err(DualFailure::Infeasible);
                }
                if full.is_finite() {
                    self.x.axpy(t, &self.z, 1.0);
                }
                for k in 0..iq {
                    self.u[k] -= t * self.step_r[k];
                }
                self.u[iq] += t;
                if full <= partial {
                    if !self.add(meq + p, &mut r_norm) {
                        return Err(DualFailure::Infeasible);
                    }
                    break;
                }
                let Some(leaving) = leaving else {
                    return Err(DualFailure::Infeasible);
                };
                self.drop(leaving);
            }
        }
        Err(DualFailure::NotConverged)
    }

    /// `d = J^T normal` (the normal: constraint `i`'s, equalities first),
    /// the primal step `z = J_2 d_2` and the dual step `step_r = R^-1 d_1`
    /// for the current active set.
    #[inline(always)]
    fn direction(&mut self, i: usize) {
        let n = self.n;
        let iq = self.active.len();
        let (first, last) = self.supports[i];
        let (js, normal) = (self.j.as_slice(), &self.normals.as_slice()[i * n + first..i * n + last]);
        for (col, d) in self.d.iter_mut().enumerate() {
            *d = dot(&js[col * n + first..col * n + last], normal);
        }
        let z = self.z.as_mut_slice();
        z.fill(0.0);
        for col in iq..n {
            axpy(self.d[col], &js[col * n..(col + 1) * n], z);
        }
        for row in (0..iq).rev() {
            let mut s = self.d[row];
            for k in row + 1..iq {
                s -= self.r[(row, k)] * self.step_r[k];
            }
            self.step_r[row] = s / self.r[(row, row)];
        }
    }

    /// Adds the constraint whose `d` was last computed (index `id`: an
    /// equality's row, or `meq +` an inequality's); false if it depends on
    /// the active ones.
    #[inline(always)]
    fn add(&mut self, id: usize, r_norm: &mut f64) -> bool {
        let n = self.n;
        let iq = self.active.len();
        // One Householder reflector P (on columns iq..n) with P d = (-s, 0..)
        // (s = sign(d_iq) |d[iq..n]|): J := J P keeps J^T normal = d with
        // zeros below row iq. (One pass of two column sweeps; a Givens sweep
        // would chain n - iq square roots.)
        if iq + 1 < n {
            let tail = &mut self.d.as_mut_slice()[iq..n];
            let norm = dot(tail, tail).sqrt();
            if norm > 0.0 {
                let s = if tail[0] < 0.0 { -norm } else { norm };
                // u = d[iq..n] + s e_1 (in place), u^T u = 2 s u_1.
                tail[0] += s;
                let beta = 1.0 / (s * tail[0]);
                let (js, w) = (self.j.as_mut_slice(), self.w.as_mut_slice());
                w.fill(0.0);
                for (c, u) in tail.iter().enumerate() {
                    axpy(*u, &js[(iq + c) * n..(iq + c + 1) * n], w);
                }
                for (c, u) in tail.iter().enumerate() {
                    axpy(-beta * u, w, &mut js[(iq + c) * n..(iq + c + 1) * n]);
                }
                tail[0] = -s;
                tail[1..].fill(0.0);
            }
        }
        if iq >= n || self.d[iq].abs() <= f64::EPSILON * *r_norm {
            return false;
        }
        for k in 0..=iq {
            self.r[(k, iq)] = self.d[k];
        }
        *r_norm = r_norm.max(self.d[iq].abs());
        self.active.push(id);
        if let Some(slot) = self.inequality_slot(id) {
            self.is_active[slot] = true;
        }
        true
    }

    /// Drops the active constraint at position `k`, shifting the later ones
    /// (and the multiplier of the one being added) down, and restores `R`'s
    /// triangle by Givens rotations.
    #[inline(always)]
    fn drop(&mut self, k: usize) {
        let n = self.n;
        let iq = self.active.len();
        let id = self.active.remove(k);
        if let Some(slot) = self.inequality_slot(id) {
            self.is_active[slot] = false;
        }
        for i in k..iq {
            self.u[i] = self.u[i + 1];
        }
        self.u[iq] = 0.0;
        for col in k..iq - 1 {
            for row in 0..n {
                self.r[(row, col)] = self.r[(row, col + 1)];
            }
        }
        for row in 0..n {
            self.r[(row, iq - 1)] = 0.0;
        }
        let iq = iq - 1;
        for col in k..iq {
            let (a, b) = (self.r[(col, col)], self.r[(col + 1, col)]);
            // (not `hypot`: its care for overflow costs more than the rotation)
            let h = (a * a + b * b).sqrt();
            if h == 0.0 {
                continue;
            }
            let (mut cc, mut ss) = (a / h, b / h);
            self.r[(col + 1, col)] = 0.0;
            if cc < 0.0 {
                self.r[(col, col)] = -h;
                cc = -cc;
                ss = -ss;
            } else {
                self.r[(col, col)] = h;
            }
            let xny = ss / (1.0 + cc);
            for later in col + 1..iq {
                let (t1, t2) = (self.r[(col, later)], self.r[(col + 1, later)]);
                let rotated = t1 * cc + t2 * ss;
                self.r[(col, later)] = rotated;
                self.r[(col + 1, later)] = xny * (t1 + rotated) - t2;
            }
            let (a, b) = two_columns(self.j.as_mut_slice(), n, col, col + 1);
            rotate(cc, ss, a, b);
        }
    }

    /// The inequality index of an active constraint's id (`None`: an equality).
    #[inline(always)]
    fn inequality_slot(&self, id: usize) -> Option<usize> {
        id.checked_sub(self.equality_count)
    }
}

impl DualSolver {
    /// Constraint `i`'s normal (equalities first).
    #[inline(always)]
    fn normal(&self, i: usize) -> &[f64] {
        &self.normals.as_slice()[i * self.n..(i + 1) * self.n]
    }

    /// Constraint `i`'s normal `. v`.
    #[inline(always)]
    fn normal_dot(&self, i: usize, v: &DVector<f64>) -> f64 {
        let (first, last) = self.supports[i];
        dot(&self.normal(i)[first..last], &v.as_slice()[first..last])
    }
}

/// The solve compiled for AVX2 or AVX-512 where the CPU has them (the same
/// arithmetic: the same bits).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn solve_dispatched(
    solver: &mut DualSolver,
    h: &mut DMatrix<f64>,
    g: &DVector<f64>,
    e: &DVector<f64>,
    c: &DVector<f64>,
) -> Result<(), DualFailure> {
    solver.solve_inline(h, g, e, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::Rng;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

    /// The optimum by clarabel's interior point (an independent method):
    /// `E x + s = e, s = 0` and `-C x + s = -c, s >= 0`.
    fn interior(
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        e: (&DMatrix<f64>, &DVector<f64>),
        c: (&DMatrix<f64>, &DVector<f64>),
    ) -> DVector<f64> {
        let n = h.nrows();
        let upper = DMatrix::from_fn(n, n, |i, j| if i <= j { h[(i, j)] } else { 0.0 });
        let a = DMatrix::from_fn(e.0.nrows() + c.0.nrows(), n, |i, j| {
            if i < e.0.nrows() {
                e.0[(i, j)]
            } else {
                -c.0[(i - e.0.nrows(), j)]
            }
        });
        let b: Vec<f64> = e.1.iter().copied().chain(c.1.iter().map(|v| -v)).collect();
        let csc = |m: &DMatrix<f64>| {
            let (mut colptr, mut rowval, mut nzval) = (vec![0], vec![], vec![]);
            for j in 0..m.ncols() {
                for i in 0..m.nrows() {
                    if m[(i, j)] != 0.0 {
                        rowval.push(i);
                        nzval.push(m[(i, j)]);
                    }
                }
                colptr.push(rowval.len());
            }
            CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
        };
        let cones = [
            SupportedConeT::ZeroConeT(e.0.nrows()),
            SupportedConeT::NonnegativeConeT(c.0.nrows()),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-12)
            .tol_feas(1e-12)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&csc(&upper), g.as_slice(), &csc(&a), &b, &cones, settings).unwrap();
        solver.solve();
        assert!(matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ));
        DVector::from_column_slice(&solver.solution.x)
    }

    /// Random strictly convex QPs with equalities and more inequalities
    /// than variables (many active at the optimum, some added then dropped),
    /// half of them with trailing variables coupled to no other (the
    /// contact wrenches' diagonal block): the dual active-set optimum
    /// satisfies the constraints to 1e-10 and equals clarabel's to 1e-7.
    #[test]
    fn the_dual_solve_matches_the_interior_point_optimum() {
        let mut rng = Rng(0x2545f4914f6cdd1d);
        let mut active_seen = 0;
        for case in 0..40 {
            let (n, meq, min) = (10, 3, 24);
            let decoupled = if case % 2 == 0 { 0 } else { 4 };
            let a = rng.matrix(n + 2, n - decoupled);
            let mut h = DMatrix::identity(n, n) * 1e-3;
            h.view_mut((0, 0), (n - decoupled, n - decoupled))
                .gemm_tr(1.0, &a, &a, 1.0);
            let g = DVector::from_fn(n, |_, _| 3.0 * rng.uniform());
            // Feasible by construction: a point x0 meets every constraint.
            let x0 = DVector::from_fn(n, |_, _| rng.uniform());
            let e_rows = rng.matrix(meq, n);
            let e = &e_rows * &x0;
            let c_rows = rng.matrix(min, n);
            let c = &c_rows * &x0 - DVector::from_fn(min, |_, _| 0.5 * (1.0 + rng.uniform()));
            let mut solver = DualSolver::new(n, meq, min);
            let mut factored = h.clone();
            let (mut e_normals, mut c_normals) = solver.normals_mut();
            e_normals.copy_from(&e_rows.transpose());
            c_normals.copy_from(&c_rows.transpose());
            solver.solve(&mut factored, &g, &e, &c).unwrap();
            let x = solver.x.clone();
            assert!((&e_rows * &x - &e).amax() < 1e-10, "case {case}: equalities");
            let slack = &c_rows * &x - &c;
            assert!(slack.min() > -1e-10, "case {case}: inequalities {}", slack.min());
            active_seen += slack.iter().filter(|s| s.abs() < 1e-9).count();
            let reference = interior(&h, &g, (&e_rows, &e), (&c_rows, &c));
            assert!(
                (&x - &reference).amax() < 1e-7,
                "case {case}: {:e}",
                (&x - &reference).amax()
            );
        }
        assert!(
            active_seen >= 160,
            "only {active_seen} active inequalities in 40 optima"
        );
    }
}
