//! One level of the hierarchy: a least-squares task under the contact
//! equalities, the joint velocity bounds and the frozen optima of the levels
//! above, solved by [clarabel](https://docs.rs/clarabel) (interior point).
//!
//! ```text
//! min_x  |J x - e|^2 + mu |x|^2
//! s.t.   C x = 0                       (contacts, level 1)
//!        lo <= x_joints <= hi          (position and velocity limits)
//!        F_j x = f_j                   (each level j above, frozen at its optimum f_j)
//! ```
//!
//! The matrices are stored dense (every entry a structural non-zero), so the
//! sparsity pattern never changes: the solver is set up once, on the first
//! solve (which allocates), and later solves overwrite its data in place.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;

use crate::{Result, RmpError};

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

    /// Fills the data and solves. `task` (`rows x nx`, weighted) and `target`
    /// give the cost; `contacts` the equality rows; `lo`, `hi` the joint
    /// velocity bounds; `frozen` the frozen task rows and `frozen_values`
    /// their optima (equalities); the columns with `fixed` set keep their
    /// value in `values` (joints held at a bound by a level above: see the
    /// module docs of `control`). Returns the solver status.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        task: &DMatrix<f64>,
        target: &[f64],
        contacts: &DMatrix<f64>,
        lo: &[f64],
        hi: &[f64],
        frozen: &DMatrix<f64>,
        frozen_values: &[f64],
        fixed: &[bool],
        values: &[f64],
    ) -> Result<SolverStatus> {
        let (nx, rc, nf) = (self.nx, self.contact_rows, self.frozen_rows);
        debug_assert_eq!(task.ncols(), nx);
        // `M x_fixed` for row r of a matrix: moved to the right-hand side.
        let fixed_part =
            |m: &DMatrix<f64>, r: usize| -> f64 { (0..nx).filter(|&j| fixed[j]).map(|j| m[(r, j)] * values[j]).sum() };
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
            let e = target[r] - fixed_part(task, r);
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
            self.b[r] = -fixed_part(contacts, r);
        }
        for (r, f) in frozen_values.iter().enumerate() {
            self.b[rc + r] = f - fixed_part(frozen, r);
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
