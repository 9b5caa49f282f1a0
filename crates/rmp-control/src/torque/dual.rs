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
//! constraints' normals), updated by Givens rotations. Every buffer is sized
//! at construction for `n` variables and `m` constraints: a solve allocates
//! nothing.

use nalgebra::{DMatrix, DVector};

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
    u: DVector<f64>,
    active: Vec<usize>,
    is_active: Vec<bool>,
    equality_count: usize,
    /// The constraints' normals as columns (equalities, then inequalities):
    /// read once per solve from the row-major rows, so that every product
    /// with a normal walks contiguous memory.
    normals: DMatrix<f64>,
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
            u: DVector::zeros(n + 1),
            active: Vec::with_capacity(n + 1),
            is_active: vec![false; m],
            equality_count: 0,
            normals: DMatrix::zeros(n, meq + m),
            scales: vec![0.0; m],
            x: DVector::zeros(n),
        }
    }

    /// Solves the QP; the rows of `e_rows` (`m_eq x n`) are the equalities'
    /// normals, those of `c_rows` (`m_in x n`) the inequalities'. `h` is
    /// factored in place (its lower triangle).
    pub(crate) fn solve(
        &mut self,
        h: &mut DMatrix<f64>,
        g: &DVector<f64>,
        (e_rows, e): (&DMatrix<f64>, &DVector<f64>),
        (c_rows, c): (&DMatrix<f64>, &DVector<f64>),
    ) -> Result<(), DualFailure> {
        let n = self.n;
        let meq = e_rows.nrows();
        let min = c_rows.nrows();
        self.equality_count = meq;
        for (offset, rows) in [(0, e_rows), (meq, c_rows)] {
            for r in 0..rows.nrows() {
                for k in 0..n {
                    self.normals[(k, offset + r)] = rows[(r, k)];
                }
            }
        }
        for i in 0..min {
            let column = self.normals.column(meq + i);
            self.scales[i] = 1.0 + column.iter().map(|a| a * a).sum::<f64>().sqrt();
        }
        // H = L L^T in the lower triangle of h.
        for col in 0..n {
            let mut diag = h[(col, col)];
            for k in 0..col {
                diag -= h[(col, k)] * h[(col, k)];
            }
            if diag.is_nan() || diag <= 0.0 {
                return Err(DualFailure::NotConvex);
            }
            let diag = diag.sqrt();
            h[(col, col)] = diag;
            for row in col + 1..n {
                let mut s = h[(row, col)];
                for k in 0..col {
                    s -= h[(row, k)] * h[(col, k)];
                }
                h[(row, col)] = s / diag;
            }
        }
        // J = L^-T: solve L^T J = I column by column (J upper triangular).
        self.j.fill(0.0);
        for col in 0..n {
            for row in (0..=col).rev() {
                let mut s = if row == col { 1.0 } else { 0.0 };
                for k in row + 1..=col {
                    s -= h[(k, row)] * self.j[(k, col)];
                }
                self.j[(row, col)] = s / h[(row, row)];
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
    fn direction(&mut self, i: usize) {
        let n = self.n;
        let iq = self.active.len();
        let normal = self.normals.column(i);
        for col in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += self.j[(k, col)] * normal[k];
            }
            self.d[col] = s;
        }
        self.z.fill(0.0);
        for col in iq..n {
            let dk = self.d[col];
            for row in 0..n {
                self.z[row] += self.j[(row, col)] * dk;
            }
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
    fn add(&mut self, id: usize, r_norm: &mut f64) -> bool {
        let n = self.n;
        let iq = self.active.len();
        for col in (iq + 1..n).rev() {
            let (a, b) = (self.d[col - 1], self.d[col]);
            let h = a.hypot(b);
            if h == 0.0 {
                continue;
            }
            self.d[col] = 0.0;
            let (mut cc, mut ss) = (a / h, b / h);
            if cc < 0.0 {
                cc = -cc;
                ss = -ss;
                self.d[col - 1] = -h;
            } else {
                self.d[col - 1] = h;
            }
            let xny = ss / (1.0 + cc);
            for k in 0..n {
                let (t1, t2) = (self.j[(k, col - 1)], self.j[(k, col)]);
                let rotated = t1 * cc + t2 * ss;
                self.j[(k, col - 1)] = rotated;
                self.j[(k, col)] = xny * (t1 + rotated) - t2;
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
            let h = a.hypot(b);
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
            for row in 0..n {
                let (t1, t2) = (self.j[(row, col)], self.j[(row, col + 1)]);
                let rotated = t1 * cc + t2 * ss;
                self.j[(row, col)] = rotated;
                self.j[(row, col + 1)] = xny * (rotated + t1) - t2;
            }
        }
    }

    /// The inequality index of an active constraint's id (`None`: an equality).
    fn inequality_slot(&self, id: usize) -> Option<usize> {
        id.checked_sub(self.equality_count)
    }
}

impl DualSolver {
    /// Constraint `i`'s normal (equalities first) `. v`, in order.
    fn normal_dot(&self, i: usize, v: &DVector<f64>) -> f64 {
        let normal = self.normals.column(i);
        (0..v.len()).map(|k| normal[k] * v[k]).sum()
    }
}
