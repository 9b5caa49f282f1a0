//! Small dense kernels that never allocate: products and column writes.
//!
//! nalgebra's `gemm` hands dynamically sized products to `matrixmultiply`,
//! which allocates packing buffers; these plain loops do not, and for the
//! sizes here (a few rows by `6 + n` columns) they are as fast.

use nalgebra::{Dim, Matrix, RawStorage, RawStorageMut, SVector};

/// `c = alpha a b + beta c` (or `a^T b` with `transpose_a`).
pub(crate) fn gemm<R1: Dim, C1: Dim, S1, R2: Dim, C2: Dim, S2, R3: Dim, C3: Dim, S3>(
    c: &mut Matrix<f64, R1, C1, S1>,
    alpha: f64,
    a: &Matrix<f64, R2, C2, S2>,
    transpose_a: bool,
    b: &Matrix<f64, R3, C3, S3>,
    beta: f64,
) where
    S1: RawStorageMut<f64, R1, C1>,
    S2: RawStorage<f64, R2, C2>,
    S3: RawStorage<f64, R3, C3>,
{
    let inner = b.nrows();
    debug_assert_eq!(if transpose_a { a.nrows() } else { a.ncols() }, inner);
    for j in 0..c.ncols() {
        for i in 0..c.nrows() {
            let mut sum = 0.0;
            for k in 0..inner {
                let aik = if transpose_a { a[(k, i)] } else { a[(i, k)] };
                sum += aik * b[(k, j)];
            }
            c[(i, j)] = alpha * sum + if beta == 0.0 { 0.0 } else { beta * c[(i, j)] };
        }
    }
}

/// Adds `v` to column `col` of a column-major matrix with `R` rows stored in
/// `buf` (a slice loop: nalgebra's column views go through its generic
/// iterators, which cost more than the arithmetic here).
#[inline(always)]
pub(crate) fn add_to_column<const R: usize>(buf: &mut [f64], col: usize, v: &SVector<f64, R>) {
    for (d, x) in buf[R * col..R * (col + 1)].iter_mut().zip(v.as_slice()) {
        *d += *x;
    }
}

/// Writes `v` into column `col` of a column-major matrix with `R` rows stored in `buf`.
#[inline(always)]
pub(crate) fn set_column<const R: usize>(buf: &mut [f64], col: usize, v: &SVector<f64, R>) {
    buf[R * col..R * (col + 1)].copy_from_slice(v.as_slice());
}
