//! One level of the hierarchy: a least-squares task under the contact
//! equalities, the joint velocity bounds and the frozen optima of the levels
//! above, solved exactly by a dense active-set method checked by the KKT
//! conditions, else by [clarabel](https://docs.rs/clarabel) (interior point).
//!
//! ```text
//! min_x  |J x - e|^2 + mu |x|^2
//! s.t.   C x = 0                       (contacts, level 1)
//!        lo <= x_joints <= hi          (position and velocity limits)
//!        F_j x = f_j                   (each level j above, frozen at its optimum f_j)
//! ```
//!
//! For clarabel the matrices are stored dense (every entry a structural
//! non-zero), so the sparsity pattern never changes: the solver is set up
//! once, on the first solve it gets (which allocates), and later solves
//! overwrite its data in place.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrixView;

use crate::dense::{axpy, dot, two_columns};

use rmp_core::{Result, RmpError};

/// Tikhonov regularization `mu` of every level (in the squared task units):
/// it makes `P` positive definite and picks the smallest velocity among a
/// task's optima, at a bias of `mu |x|` on the task.
pub const REGULARIZATION: f64 = 1e-9;

/// The regularization of the posture level, which only the base twist
/// feels (the joints have weight 1): larger, because clarabel fails on some
/// ticks with `1e-9` there; the base twist is fixed by the contacts anyway.
pub const POSTURE_REGULARIZATION: f64 = 1e-6;

/// The interior-point tolerances (clarabel's `tol_gap_abs`, `tol_gap_rel`, `tol_feas`).
pub const SOLVER_TOLERANCE: f64 = 1e-9;

/// One level's data. `task` (`rows x nx`, weighted) and `target` give the
/// cost; `contacts` the equality rows; `lo`, `hi` the joint velocity bounds;
/// `frozen` the frozen task rows and `frozen_values` their optima
/// (equalities); the columns with `fixed` set keep their value in `values`
/// (joints held at a bound by a level above: see the module docs of
/// `control`).
#[derive(Clone, Copy)]
pub(crate) struct Level<'a> {
    pub task: DMatrixView<'a, f64>,
    pub target: &'a [f64],
    pub contacts: DMatrixView<'a, f64>,
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    pub frozen: DMatrixView<'a, f64>,
    pub frozen_values: &'a [f64],
    pub fixed: &'a [bool],
    pub values: &'a [f64],
}

/// A level's QP: its data in the solver's (CSC) order and the solver.
pub(crate) struct LevelQp {
    nx: usize,
    /// Joint columns start here (6 with a floating base, else 0).
    offset: usize,
    contact_rows: usize,
    /// Rows of the frozen levels (each frozen row gives two inequalities).
    frozen_rows: usize,
    /// `P` dense (upper triangle) or diagonal.
    dense_p: bool,
    /// `mu`.
    regularization: f64,
    p_pattern: CscMatrix<f64>,
    a_pattern: CscMatrix<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    solver: Option<DefaultSolver<f64>>,
    direct: Direct,
    /// The solution of the last solve.
    pub x: Vec<f64>,
    /// Interior-point iterations of the last solve.
    pub iterations: u32,
}

impl std::fmt::Debug for LevelQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LevelQp")
            .field("nx", &self.nx)
            .field("contact_rows", &self.contact_rows)
            .field("frozen_rows", &self.frozen_rows)
            .field("set_up", &self.solver.is_some())
            .finish()
    }
}

impl Clone for LevelQp {
    /// A clone sets its own solver up on its first solve.
    fn clone(&self) -> Self {
        Self {
            nx: self.nx,
            offset: self.offset,
            contact_rows: self.contact_rows,
            frozen_rows: self.frozen_rows,
            dense_p: self.dense_p,
            regularization: self.regularization,
            p_pattern: self.p_pattern.clone(),
            a_pattern: self.a_pattern.clone(),
            p: self.p.clone(),
            q: self.q.clone(),
            a: self.a.clone(),
            b: self.b.clone(),
            cones: self.cones.clone(),
            solver: None,
            direct: self.direct.clone(),
            x: self.x.clone(),
            iterations: self.iterations,
        }
    }
}

fn settings() -> Result<DefaultSettings<f64>> {
    // Data updates need presolve off and structural zeros kept.
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(50)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(SOLVER_TOLERANCE)
        .tol_gap_rel(SOLVER_TOLERANCE)
        .tol_feas(SOLVER_TOLERANCE)
        .build()
        .map_err(|e| RmpError::Undefined(format!("the balance QP settings are invalid: {e}")))
}

impl LevelQp {
    /// A level with `nx` variables (joint columns from `offset`),
    /// `contact_rows` equalities and `frozen_rows` frozen task rows; the
    /// posture level has a diagonal `P` and [`POSTURE_REGULARIZATION`].
    pub fn new(nx: usize, offset: usize, contact_rows: usize, frozen_rows: usize, posture: bool) -> Self {
        let dense_p = !posture;
        let regularization = if posture {
            POSTURE_REGULARIZATION
        } else {
            REGULARIZATION
        };
        let n = nx - offset;
        let equalities = contact_rows + frozen_rows;
        let m = equalities + 2 * n;
        // P: the upper triangle, column by column.
        let (mut colptr, mut rowval) = (vec![0], Vec::new());
        for j in 0..nx {
            if dense_p {
                rowval.extend(0..=j);
            } else {
                rowval.push(j);
            }
            colptr.push(rowval.len());
        }
        let nnz_p = rowval.len();
        let p_pattern = CscMatrix::new(nx, nx, colptr, rowval, vec![0.0; nnz_p]);
        // A: the contact and frozen rows (equalities), this column's two bound rows.
        let (mut colptr, mut rowval) = (vec![0], Vec::new());
        for j in 0..nx {
            rowval.extend(0..equalities);
            if j >= offset {
                let r = equalities + 2 * (j - offset);
                rowval.extend([r, r + 1]);
            }
            colptr.push(rowval.len());
        }
        let nnz_a = rowval.len();
        let a_pattern = CscMatrix::new(m, nx, colptr, rowval, vec![0.0; nnz_a]);
        let mut cones = Vec::with_capacity(2);
        if equalities > 0 {
            cones.push(SupportedConeT::ZeroConeT(equalities));
        }
        cones.push(SupportedConeT::NonnegativeConeT(2 * n));
        Self {
            nx,
            offset,
            contact_rows,
            frozen_rows,
            dense_p,
            regularization,
            p_pattern,
            a_pattern,
            p: vec![0.0; nnz_p],
            q: vec![0.0; nx],
            a: vec![0.0; nnz_a],
            b: vec![0.0; m],
            cones,
            solver: None,
            direct: Direct::new(nx, equalities),
            x: vec![0.0; nx],
            iterations: 0,
        }
    }

    /// The same level with regularization `mu` instead (a damped
    /// least-squares level).
    pub fn with_regularization(mut self, mu: f64) -> Self {
        self.regularization = mu;
        self
    }

    /// The exact solve (see [`Direct`]) into `x`; `false`: not certified.
    fn solve_direct(&mut self, level: &Level<'_>) -> bool {
        let Level {
            task,
            target,
            contacts,
            lo,
            hi,
            frozen,
            frozen_values,
            fixed,
            values,
        } = *level;
        let d = &mut self.direct;
        let cost = Cost {
            task,
            target,
            mu: self.regularization,
        };
        if !d.solve(
            &cost,
            self.offset,
            &contacts,
            &frozen,
            frozen_values,
            lo,
            hi,
            fixed,
            values,
        ) {
            return false;
        }
        self.x.copy_from_slice(&d.x);
        self.iterations = 0;
        true
    }

    /// Fills the data of `level` and solves it. Returns the solver status.
    pub fn solve(&mut self, level: &Level<'_>) -> Result<SolverStatus> {
        debug_assert_eq!(level.task.ncols(), self.nx);
        if self.solve_direct(level) {
            return Ok(SolverStatus::Solved);
        }
        self.solve_interior(level)
    }

    /// The same QP by clarabel.
    fn solve_interior(&mut self, level: &Level<'_>) -> Result<SolverStatus> {
        let Level {
            task,
            target,
            contacts,
            lo,
            hi,
            frozen,
            frozen_values,
            fixed,
            values,
        } = *level;
        let (nx, rc, nf) = (self.nx, self.contact_rows, self.frozen_rows);
        // `M x_fixed` for row r of a matrix: moved to the right-hand side.
        let fixed_part = |m: &DMatrixView<'_, f64>, r: usize| -> f64 {
            (0..nx).filter(|&j| fixed[j]).map(|j| m[(r, j)] * values[j]).sum()
        };
        // P = J^T J + mu 1, q = -J^T (e - J x_fixed) on the free columns; a
        // fixed column is decoupled, with P = 1 and q = -value.
        let mut k = 0;
        for j in 0..nx {
            let rows = if self.dense_p { 0..j + 1 } else { j..j + 1 };
            for i in rows {
                let mut s = if i == j { self.regularization } else { 0.0 };
                if fixed[i] || fixed[j] {
                    s = if i == j { 1.0 } else { 0.0 };
                } else {
                    for r in 0..task.nrows() {
                        s += task[(r, i)] * task[(r, j)];
                    }
                }
                self.p[k] = s;
                k += 1;
            }
        }
        self.q.fill(0.0);
        for r in 0..task.nrows() {
            let e = target[r] - fixed_part(&task, r);
            for j in 0..nx {
                if !fixed[j] {
                    self.q[j] -= task[(r, j)] * e;
                }
            }
        }
        for j in 0..nx {
            if fixed[j] {
                self.q[j] = -values[j];
            }
        }
        // A, b in the pattern's order.
        let mut k = 0;
        for j in 0..nx {
            let keep = if fixed[j] { 0.0 } else { 1.0 };
            for r in 0..rc {
                self.a[k] = keep * contacts[(r, j)];
                k += 1;
            }
            for r in 0..nf {
                self.a[k] = keep * frozen[(r, j)];
                k += 1;
            }
            if j >= self.offset {
                self.a[k] = 1.0;
                self.a[k + 1] = -1.0;
                k += 2;
            }
        }
        for r in 0..rc {
            self.b[r] = -fixed_part(&contacts, r);
        }
        // Frozen rows past `frozen_values` are zero (see `freeze`): `0 = 0`.
        for r in 0..nf {
            self.b[rc + r] = frozen_values.get(r).map_or(0.0, |f| f - fixed_part(&frozen, r));
        }
        let b0 = rc + nf;
        for (j, (l, h)) in lo.iter().zip(hi).enumerate() {
            let col = self.offset + j;
            // A fixed joint's bounds: a unit box about its value (its column is decoupled).
            let (l, h) = if fixed[col] {
                (values[col] - 1.0, values[col] + 1.0)
            } else {
                (*l, *h)
            };
            self.b[b0 + 2 * j] = h;
            self.b[b0 + 2 * j + 1] = -l;
        }
        let update_error = |e: clarabel::solver::implementations::default::DataUpdateError| {
            RmpError::Undefined(format!("the balance QP rejected its data update: {e}"))
        };
        let solver = match &mut self.solver {
            Some(solver) => {
                solver.update_P(&self.p).map_err(update_error)?;
                solver.update_q(&self.q).map_err(update_error)?;
                solver.update_A(&self.a).map_err(update_error)?;
                solver.update_b(&self.b).map_err(update_error)?;
                solver
            }
            None => {
                self.p_pattern.nzval.copy_from_slice(&self.p);
                self.a_pattern.nzval.copy_from_slice(&self.a);
                let solver = DefaultSolver::new(
                    &self.p_pattern,
                    &self.q,
                    &self.a_pattern,
                    &self.b,
                    &self.cones,
                    settings()?,
                )
                .map_err(|e| RmpError::Undefined(format!("the balance QP could not be set up: {e}")))?;
                self.solver.insert(solver)
            }
        };
        solver.solve();
        self.x.copy_from_slice(&solver.solution.x);
        for j in 0..nx {
            if fixed[j] {
                self.x[j] = values[j];
            }
        }
        self.iterations = solver.solution.iterations;
        Ok(solver.solution.status)
    }
}

/// The exact solve of a level: a primal active-set method (Nocedal and
/// Wright, Numerical Optimization, algorithm 16.3) whose answer the KKT
/// conditions certify.
///
/// The joints of the working set sit at a bound (or keep the value a level
/// above fixed); on the others the QP is an equality-constrained least
/// squares problem, solved in the null space of the equality rows
/// (Householder QR with column pivoting, rank-revealing). From a feasible
/// start (the optimum of the level above, else zero) each iteration steps
/// toward that face's optimum up to the first bound in the way, which joins
/// the working set; at a face's optimum, a joint whose multiplier has the
/// wrong sign leaves it. A feasible point with every multiplier of the right
/// sign is the QP's optimum (the problem is convex). After
/// [`ACTIVE_SET_ITERATIONS`] iterations, or on inconsistent equalities, the
/// level goes to clarabel instead. Every buffer is allocated once, in
/// [`LevelQp::new`].
#[derive(Clone)]
struct Direct {
    /// Each column's place in the working set.
    state: Vec<ColumnState>,
    /// The value of every non-free column; the solution.
    x: Vec<f64>,
    /// The current (feasible) point of the active-set iteration.
    current: Vec<f64>,
    free: Vec<usize>,
    /// `A = E_F^T` (free columns x equality rows), then its QR factors.
    a: Vec<f64>,
    rhs: Vec<f64>,
    rdiag: Vec<f64>,
    tau: Vec<f64>,
    perm: Vec<usize>,
    /// The rank of `A`.
    rank: usize,
    /// The null-space basis `N` (free x d), `J_F N` (task rows x d), `N^T P_FF N`.
    basis: Vec<f64>,
    jn: Vec<f64>,
    h: Vec<f64>,
    /// The task residual `J x - e`.
    residual: Vec<f64>,
    /// Scratch vectors of the free columns, the null space and the rows.
    y: Vec<f64>,
    g: Vec<f64>,
    z: Vec<f64>,
    lambda: Vec<f64>,
}

/// Where a column of the exact solve stands in the active-set iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ColumnState {
    /// Free: solved for by the equality-constrained least squares.
    Free,
    /// Fixed by a level above (a joint it left at a bound).
    Fixed,
    /// Held at its lower bound (in the working set).
    AtLower,
    /// Held at its upper bound (in the working set).
    AtUpper,
}

/// Active-set iterations (at least; `nx` with more variables) before a level goes to clarabel.
const ACTIVE_SET_ITERATIONS: usize = 10;

/// The rank decision of the QR: a pivot below this (relative to the first) is zero.
const RANK_TOLERANCE: f64 = 1e-10;

/// Equalities consistent, bounds held and multipliers signed to this
/// (relative to the data): below the interior-point tolerance.
const KKT_TOLERANCE: f64 = 1e-11;

impl Direct {
    fn new(nx: usize, m: usize) -> Self {
        Self {
            state: vec![ColumnState::Free; nx],
            x: vec![0.0; nx],
            current: vec![0.0; nx],
            free: Vec::with_capacity(nx),
            a: vec![0.0; nx * m],
            rhs: vec![0.0; m],
            rdiag: vec![0.0; m],
            tau: vec![0.0; m],
            perm: vec![0; m],
            rank: 0,
            basis: vec![0.0; nx * nx],
            jn: vec![0.0; nx.max(6) * nx],
            residual: vec![0.0; nx.max(6)],
            h: vec![0.0; nx * nx],
            y: vec![0.0; nx],
            g: vec![0.0; nx],
            z: vec![0.0; nx],
            lambda: vec![0.0; m],
        }
    }

    /// Row `k` of the equalities `[contacts; frozen]` at column `j`.
    fn e(contacts: &DMatrixView<'_, f64>, frozen: &DMatrixView<'_, f64>, k: usize, j: usize) -> f64 {
        let rc = contacts.nrows();
        if k < rc {
            contacts[(k, j)]
        } else {
            frozen[(k - rc, j)]
        }
    }

    /// The optimum of the level (`cost`) s.t. `E x = f`, `lo <= x_joints
    /// <= hi` and the `fixed` columns at `values`, into `x`; `false` when no
    /// point is certified.
    #[allow(clippy::too_many_arguments)]
    fn solve(
        &mut self,
        cost: &Cost,
        offset: usize,
        contacts: &DMatrixView<'_, f64>,
        frozen: &DMatrixView<'_, f64>,
        frozen_values: &[f64],
        lo: &[f64],
        hi: &[f64],
        fixed: &[bool],
        values: &[f64],
    ) -> bool {
        let nx = self.x.len();
        let m = contacts.nrows() + frozen_values.len();
        // The start: the values given when they satisfy the equalities (the
        // optimum of the level above), else zero; within the bounds.
        let mut consistent = true;
        for k in 0..m {
            let f = if k < contacts.nrows() {
                0.0
            } else {
                frozen_values[k - contacts.nrows()]
            };
            let s: f64 = (0..nx).map(|j| Self::e(contacts, frozen, k, j) * values[j]).sum();
            consistent &= (s - f).abs() <= 1e-7 * (1.0 + f.abs());
        }
        for j in 0..nx {
            self.state[j] = if fixed[j] {
                ColumnState::Fixed
            } else {
                ColumnState::Free
            };
            let v = if fixed[j] || consistent { values[j] } else { 0.0 };
            self.current[j] = if j >= offset && !fixed[j] {
                v.clamp(lo[j - offset], hi[j - offset])
            } else {
                v
            };
            self.x[j] = self.current[j];
            // Warm start: a joint that starts at a bound starts in the working set.
            if j >= offset && !fixed[j] {
                if self.current[j] == lo[j - offset] {
                    self.state[j] = ColumnState::AtLower;
                } else if self.current[j] == hi[j - offset] {
                    self.state[j] = ColumnState::AtUpper;
                }
            }
        }
        for _ in 0..nx.max(ACTIVE_SET_ITERATIONS) {
            if !self.equality_solve(cost, contacts, frozen, frozen_values, m) {
                return false;
            }
            // The step toward the face's optimum, up to the first bound it meets.
            let (mut alpha, mut block) = (1.0, None);
            for (i, &j) in self.free.iter().enumerate() {
                if j < offset {
                    continue;
                }
                let (l, h) = (lo[j - offset], hi[j - offset]);
                let (c, v) = (self.current[j], self.y[i]);
                let limit = if v > h + KKT_TOLERANCE * h.abs().max(1.0) {
                    Some((h, ColumnState::AtUpper))
                } else if v < l - KKT_TOLERANCE * l.abs().max(1.0) {
                    Some((l, ColumnState::AtLower))
                } else {
                    None
                };
                if let Some((b, side)) = limit {
                    let a = ((b - c) / (v - c)).clamp(0.0, 1.0);
                    if a < alpha {
                        (alpha, block) = (a, Some((j, b, side)));
                    }
                }
            }
            if let Some((j, b, side)) = block {
                for (i, &k) in self.free.iter().enumerate() {
                    self.current[k] += alpha * (self.y[i] - self.current[k]);
                }
                (self.current[j], self.x[j], self.state[j]) = (b, b, side);
                continue;
            }
            for (i, &j) in self.free.iter().enumerate() {
                (self.x[j], self.current[j]) = (self.y[i], self.y[i]);
            }
            // Multipliers: the gradient G = J^T (J x - e) + mu x, A lambda = -G_F.
            let nf = self.free.len();
            cost.residual(&self.x, &mut self.residual);
            let mut scale: f64 = 1.0;
            for j in 0..nx {
                let s = cost.column_dot(j, &self.residual) + cost.mu * self.x[j];
                self.g[j] = s;
                scale = scale.max(s.abs());
            }
            for (i, &j) in self.free.iter().enumerate() {
                self.z[i] = -self.g[j];
            }
            let r = self.rank;
            apply_reflectors(&self.a, &self.tau, nf, r, &mut self.z[..nf], false);
            for k in (0..r).rev() {
                let mut s = self.z[k];
                for c in k + 1..r {
                    s -= self.a[k + nf * c] * self.lambda[c];
                }
                self.lambda[k] = s / self.rdiag[k];
            }
            // lambda in row order: rows perm[k] for k < r, the rest 0.
            let mut worst = (0.0, usize::MAX);
            for j in offset..nx {
                if !matches!(self.state[j], ColumnState::AtLower | ColumnState::AtUpper) {
                    continue;
                }
                let mut s = self.g[j];
                for k in 0..r {
                    s += Self::e(contacts, frozen, self.perm[k], j) * self.lambda[k];
                }
                // At the upper bound the multiplier is -s, at the lower s.
                let mu = if self.state[j] == ColumnState::AtUpper { -s } else { s };
                if mu < worst.0 {
                    worst = (mu, j);
                }
            }
            if worst.0 >= -KKT_TOLERANCE * scale {
                return true;
            }
            self.state[worst.1] = ColumnState::Free;
        }
        false
    }

    /// The equality-constrained least squares on the free columns into
    /// `y` (free order); `false` when the equalities are inconsistent.
    fn equality_solve(
        &mut self,
        cost: &Cost,
        contacts: &DMatrixView<'_, f64>,
        frozen: &DMatrixView<'_, f64>,
        frozen_values: &[f64],
        m: usize,
    ) -> bool {
        let nx = self.x.len();
        let rc = contacts.nrows();
        self.free.clear();
        self.free
            .extend((0..nx).filter(|&j| self.state[j] == ColumnState::Free));
        let nf = self.free.len();
        // A = E_F^T and the right-hand side f - E_W x_W.
        for k in 0..m {
            let mut f = if k < rc { 0.0 } else { frozen_values[k - rc] };
            for j in 0..nx {
                if self.state[j] != ColumnState::Free {
                    f -= Self::e(contacts, frozen, k, j) * self.x[j];
                }
            }
            self.rhs[k] = f;
            for (i, &j) in self.free.iter().enumerate() {
                self.a[i + nf * k] = Self::e(contacts, frozen, k, j);
            }
        }
        // Householder QR with column pivoting: A Pi = Q R.
        for k in 0..m {
            self.perm[k] = k;
        }
        let mut rank = 0;
        let mut first = 0.0;
        for k in 0..m.min(nf) {
            let (mut best, mut col) = (-1.0, k);
            for c in k..m {
                let column = &self.a[nf * c + k..nf * (c + 1)];
                let s = dot(column, column);
                if s > best {
                    (best, col) = (s, c);
                }
            }
            let norm = best.sqrt();
            if k == 0 {
                first = norm;
            }
            if norm <= RANK_TOLERANCE * first || norm == 0.0 {
                break;
            }
            if col != k {
                for i in 0..nf {
                    self.a.swap(i + nf * k, i + nf * col);
                }
                self.perm.swap(k, col);
            }
            let akk = self.a[k + nf * k];
            let alpha = if akk > 0.0 { -norm } else { norm };
            self.a[k + nf * k] = akk - alpha;
            let vtv = best - akk * akk + (akk - alpha).powi(2);
            self.tau[k] = 2.0 / vtv;
            self.rdiag[k] = alpha;
            for c in k + 1..m {
                let (reflector, column) = two_columns(&mut self.a, nf, k, c);
                let t = self.tau[k] * dot(&reflector[k..], &column[k..]);
                axpy(-t, &reflector[k..], &mut column[k..]);
            }
            rank = k + 1;
        }
        self.rank = rank;
        // R^T u = Pi^T f: the first `rank` rows give u, the others must agree.
        let mut fscale: f64 = 1.0;
        for k in 0..m {
            let mut s = self.rhs[self.perm[k]];
            fscale = fscale.max(s.abs());
            for i in 0..rank.min(k) {
                s -= self.a[i + nf * k] * self.y[i];
            }
            if k < rank {
                self.y[k] = s / self.rdiag[k];
            } else if s.abs() > 1e-9 * fscale {
                return false;
            }
        }
        // x = Q [u; z]: z minimizes the cost over the null space N = Q[:, rank..],
        // H z = b with H = (J_F N)^T (J_F N) + mu 1 (N orthonormal) and
        // b = -(J_F N)^T (J x_p - e), x_p = Q [u; 0] (N^T x_p = 0).
        let d = nf - rank;
        let rows = cost.task.nrows();
        for &j in &self.free {
            self.x[j] = 0.0;
        }
        cost.residual(&self.x, &mut self.residual);
        // `J_F N` at (k, c) is jn[k * stride + start + c * step].
        let (stride, start, step) = if rows <= d {
            // Few task rows: M = J_F Q row by row (Q^T on each row), J_F N = M[:, rank..].
            for k in 0..rows {
                let row = &mut self.jn[nf * k..nf * (k + 1)];
                for (i, &j) in self.free.iter().enumerate() {
                    row[i] = cost.task[(k, j)];
                }
                apply_reflectors(&self.a, &self.tau, nf, rank, row, false);
                self.residual[k] += (0..rank).map(|i| row[i] * self.y[i]).sum::<f64>();
            }
            (nf, rank, 1)
        } else {
            // Many (sparse) task rows: the basis N explicitly, then J_F N and J_F x_p.
            for c in 0..d {
                let col = &mut self.basis[nf * c..nf * (c + 1)];
                col.fill(0.0);
                col[rank + c] = 1.0;
                apply_reflectors(&self.a, &self.tau, nf, rank, col, true);
            }
            self.g[..rank].copy_from_slice(&self.y[..rank]);
            self.g[rank..nf].fill(0.0);
            apply_reflectors(&self.a, &self.tau, nf, rank, &mut self.g[..nf], true);
            let jn = &mut self.jn[..rows * d];
            jn.fill(0.0);
            for (i, &j) in self.free.iter().enumerate() {
                let (column, xi) = (cost.task.column(j), self.g[i]);
                for (k, &t) in column.iter().enumerate() {
                    if t != 0.0 {
                        self.residual[k] += t * xi;
                        for c in 0..d {
                            jn[k + rows * c] += t * self.basis[i + nf * c];
                        }
                    }
                }
            }
            (1, 0, rows)
        };
        let jn = |k: usize, c: usize| self.jn[k * stride + start + c * step];
        for c in 0..d {
            for r in 0..=c {
                let s: f64 = (0..rows).map(|k| jn(k, r) * jn(k, c)).sum();
                self.h[r + d * c] = s;
                self.h[c + d * r] = s;
            }
            self.h[c + d * c] += cost.mu;
            self.z[c] = -(0..rows).map(|k| jn(k, c) * self.residual[k]).sum::<f64>();
        }
        if !cholesky_solve(&mut self.h[..d * d], d, &mut self.z[..d]) {
            return false;
        }
        self.y[rank..nf].copy_from_slice(&self.z[..d]);
        apply_reflectors(&self.a, &self.tau, nf, rank, &mut self.y[..nf], true);
        true
    }
}

/// A level's cost `|J x - e|^2 + mu |x|^2` (halved: `x^T P x / 2 + q^T x`).
struct Cost<'a> {
    task: DMatrixView<'a, f64>,
    target: &'a [f64],
    mu: f64,
}

impl Cost<'_> {
    /// `r := J x - e`.
    fn residual(&self, x: &[f64], r: &mut [f64]) {
        let rows = self.task.nrows();
        r[..rows].copy_from_slice(self.target);
        r[..rows].iter_mut().for_each(|v| *v = -*v);
        for (j, &xj) in x.iter().enumerate() {
            if xj != 0.0 {
                axpy(xj, self.column(j), &mut r[..rows]);
            }
        }
    }

    /// Column `j` of `J`.
    fn column(&self, j: usize) -> &[f64] {
        self.task.column(j).data.into_slice()
    }

    /// Column `j` of `J` times `r`.
    fn column_dot(&self, j: usize, r: &[f64]) -> f64 {
        dot(self.column(j), r)
    }
}

/// `v := Q v` (`forward`) or `Q^T v`, `Q = H_0 ... H_{r-1}` the
/// reflectors stored below the diagonal of `a` (`rows` rows, column-major).
fn apply_reflectors(a: &[f64], tau: &[f64], rows: usize, r: usize, v: &mut [f64], forward: bool) {
    let mut apply = |k: usize| {
        let h = &a[rows * k + k..rows * (k + 1)];
        let t = tau[k] * dot(h, &v[k..rows]);
        axpy(-t, h, &mut v[k..rows]);
    };
    if forward {
        (0..r).rev().for_each(&mut apply);
    } else {
        (0..r).for_each(&mut apply);
    }
}

/// Solves `H z = b` in place (`H` symmetric, `d x d`, column-major) by
/// Cholesky; `false` when `H` is not positive definite.
fn cholesky_solve(h: &mut [f64], d: usize, b: &mut [f64]) -> bool {
    for j in 0..d {
        let mut s = h[j + d * j];
        for k in 0..j {
            s -= h[j + d * k].powi(2);
        }
        if s.is_nan() || s <= 0.0 {
            return false;
        }
        let l = s.sqrt();
        h[j + d * j] = l;
        for i in j + 1..d {
            let mut s = h[i + d * j];
            for k in 0..j {
                s -= h[i + d * k] * h[j + d * k];
            }
            h[i + d * j] = s / l;
        }
    }
    for i in 0..d {
        let mut s = b[i];
        for k in 0..i {
            s -= h[i + d * k] * b[k];
        }
        b[i] = s / h[i + d * i];
    }
    for i in (0..d).rev() {
        let mut s = b[i];
        for k in i + 1..d {
            s -= h[k + d * i] * b[k];
        }
        b[i] = s / h[i + d * i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::Rng;
    use nalgebra::DMatrix;

    /// `|J x - e|^2 + mu |x|^2`.
    fn cost(task: &DMatrix<f64>, target: &[f64], mu: f64, x: &[f64]) -> f64 {
        let x = nalgebra::DVector::from_column_slice(x);
        let r = task * &x - nalgebra::DVector::from_column_slice(target);
        r.norm_squared() + mu * x.norm_squared()
    }

    /// The exact solve is feasible and no worse than clarabel's optimum, on
    /// random levels with and without active bounds, frozen rows, fixed
    /// joints and joints starting at a bound; it certifies most of them, also
    /// with active bounds.
    #[test]
    fn the_direct_solve_matches_the_interior_point_optimum() {
        let mut rng = Rng(0x9e3779b97f4a7c15);
        let (offset, n, rc, rows) = (6, 12, 6, 6);
        let nx = offset + n;
        let (mut direct, mut with_active) = (0, 0);
        for case in 0..60 {
            let scale = [0.1, 1.0, 10.0][case % 3];
            let frozen_rows = if case % 2 == 0 { 0 } else { 3 };
            let contacts = rng.matrix(rc, nx);
            let task = rng.matrix(rows, nx);
            let target: Vec<f64> = (0..rows).map(|_| scale * rng.uniform()).collect();
            let mut lo: Vec<f64> = (0..n).map(|_| -0.6 - 0.4 * rng.uniform()).collect();
            // Joints at a bound where the solve starts (at their position
            // limit: `lo = 0`, the start zero): they start in the working set.
            let at_bound_start = case % 4 == 2;
            if at_bound_start {
                lo[..3].fill(0.0);
            }
            let hi: Vec<f64> = (0..n).map(|_| 0.6 + 0.4 * rng.uniform()).collect();
            // Frozen rows and fixed joints from a level above: its optimum.
            let above = rng.matrix(3, nx);
            let above_target: Vec<f64> = (0..3).map(|_| scale * rng.uniform()).collect();
            let mut first = LevelQp::new(nx, offset, rc, 0, false);
            let none = vec![false; nx];
            let zeros = vec![0.0; nx];
            let empty = DMatrix::zeros(0, nx);
            let status = first
                .solve_interior(&Level {
                    task: above.as_view(),
                    target: &above_target,
                    contacts: contacts.as_view(),
                    lo: &lo,
                    hi: &hi,
                    frozen: empty.as_view(),
                    frozen_values: &[],
                    fixed: &none,
                    values: &zeros,
                })
                .unwrap();
            assert!(
                matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved),
                "{status:?}"
            );
            let x0 = first.x.clone();
            let (frozen, frozen_values, fixed) = if frozen_rows == 0 {
                (empty.clone(), vec![], none.clone())
            } else {
                let values: Vec<f64> = (0..3).map(|r| (0..nx).map(|j| above[(r, j)] * x0[j]).sum()).collect();
                let fixed: Vec<bool> = (0..nx)
                    .map(|j| j >= offset && (x0[j] - lo[j - offset]).min(hi[j - offset] - x0[j]) < 1e-7)
                    .collect();
                (above.clone(), values, fixed)
            };
            let mu = REGULARIZATION;
            let mut a = LevelQp::new(nx, offset, rc, frozen_rows, false);
            let mut b = a.clone();
            let level = Level {
                task: task.as_view(),
                target: &target,
                contacts: contacts.as_view(),
                lo: &lo,
                hi: &hi,
                frozen: frozen.as_view(),
                frozen_values: &frozen_values,
                fixed: &fixed,
                values: if at_bound_start { &zeros } else { &x0 },
            };
            let status = b.solve_interior(&level).unwrap();
            assert!(
                matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved),
                "{status:?}"
            );
            if !a.solve_direct(&level) {
                continue;
            }
            direct += 1;
            let x = &a.x;
            for j in 0..n {
                assert!(
                    x[offset + j] >= lo[j] - 1e-10 && x[offset + j] <= hi[j] + 1e-10,
                    "case {case}: bound"
                );
                if fixed[offset + j] {
                    assert_eq!(x[offset + j], x0[offset + j]);
                }
            }
            let at_bound =
                (0..n).any(|j| (x[offset + j] - lo[j]).min(hi[j] - x[offset + j]) < 1e-12 && !fixed[offset + j]);
            with_active += usize::from(at_bound);
            for r in 0..rc {
                let s: f64 = (0..nx).map(|j| contacts[(r, j)] * x[j]).sum();
                assert!(s.abs() < 1e-10, "case {case}: contact row {r} {s:e}");
            }
            for (r, f) in frozen_values.iter().enumerate() {
                let s: f64 = (0..nx).map(|j| frozen[(r, j)] * x[j]).sum();
                assert!((s - f).abs() < 1e-10 * (1.0 + f.abs()), "case {case}: frozen row {r}");
            }
            let (cd, ci) = (cost(&task, &target, mu, x), cost(&task, &target, mu, &b.x));
            assert!(
                cd <= ci + 1e-8 * (1.0 + ci),
                "case {case}: direct {cd:e} > interior {ci:e}"
            );
        }
        assert!(direct >= 45, "only {direct} of 60 certified");
        assert!(with_active >= 10, "only {with_active} with an active bound");
    }
}
