//! The dense kernels of the QP solvers, on contiguous slices (columns of
//! column-major matrices), written so that the compiler vectorizes them: a
//! dot product keeps four partial sums (a float sum in one accumulator is a
//! chain the compiler may not reorder), the updates are plain loops over
//! equal-length slices. Their rounding differs from a sequential sum by a
//! few ulps; a given input always gives the same bits. They are inlined
//! into the dual solver's [`multiversion`] clones (AVX2 or AVX-512 where the
//! CPU has them; no fused multiply-adds, so the same bits on every CPU).

/// `a . b` (equal lengths).
#[inline(always)]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; 4];
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (a4.remainder(), b4.remainder());
    for (x, y) in a4.zip(b4) {
        for k in 0..4 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut s = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// `y += alpha x` (equal lengths).
#[inline(always)]
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (y, x) in y.iter_mut().zip(x) {
        *y += alpha * x;
    }
}

/// The plane rotation of two columns (equal lengths) by the cosine `c` and
/// sine `s` of a Givens rotation in the symmetric form of Goldfarb and
/// Idnani: `a := c a + s b`, `b := nu (a_old + a) - b` with `nu = s / (1 + c)`
/// (`c >= 0`), which is `b := s a_old - c b`.
#[inline(always)]
pub(crate) fn rotate(c: f64, s: f64, a: &mut [f64], b: &mut [f64]) {
    let nu = s / (1.0 + c);
    for (a, b) in a.iter_mut().zip(b.iter_mut()) {
        let (t1, t2) = (*a, *b);
        let rotated = t1 * c + t2 * s;
        *a = rotated;
        *b = nu * (t1 + rotated) - t2;
    }
}

/// Columns `i < j` of a column-major buffer with `rows` rows, both mutable.
#[inline(always)]
pub(crate) fn two_columns(data: &mut [f64], rows: usize, i: usize, j: usize) -> (&mut [f64], &mut [f64]) {
    debug_assert!(i < j);
    let (head, tail) = data.split_at_mut(j * rows);
    (&mut head[i * rows..(i + 1) * rows], &mut tail[..rows])
}

/// A tiny deterministic generator (xorshift) of the solvers' tests.
#[cfg(test)]
pub(crate) struct Rng(pub(crate) u64);
#[cfg(test)]
impl Rng {
    pub(crate) fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    pub(crate) fn matrix(&mut self, rows: usize, cols: usize) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_fn(rows, cols, |_, _| self.uniform())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kernels_agree_with_their_definitions() {
        // Lengths around the four-lane blocks, integer-valued data (exact sums).
        for n in 0..11 {
            let a: Vec<f64> = (0..n).map(|k| (k as f64) - 3.0).collect();
            let b: Vec<f64> = (0..n).map(|k| 2.0 * (k as f64) + 1.0).collect();
            let expected: f64 = (0..n).map(|k| ((k as f64) - 3.0) * (2.0 * (k as f64) + 1.0)).sum();
            assert_eq!(dot(&a, &b), expected, "n = {n}");
            let mut y = b.clone();
            axpy(-2.0, &a, &mut y);
            for k in 0..n {
                assert_eq!(y[k], b[k] - 2.0 * a[k]);
            }
        }
        // A rotation by 30 degrees: (a, b) -> (c a + s b, s a - c b).
        let (c, s) = (3f64.sqrt() / 2.0, 0.5);
        let (mut a, mut b) = (vec![1.0, 0.0, 2.0], vec![0.0, 1.0, -1.0]);
        rotate(c, s, &mut a, &mut b);
        for (k, (x, y)) in [(1.0, 0.0), (0.0, 1.0), (2.0, -1.0)].into_iter().enumerate() {
            assert!((a[k] - (c * x + s * y)).abs() < 1e-15);
            assert!((b[k] - (s * x - c * y)).abs() < 1e-15);
        }
        let mut m: Vec<f64> = (0..12).map(f64::from).collect();
        let (x, y) = two_columns(&mut m, 3, 1, 3);
        assert_eq!((x.to_vec(), y.to_vec()), (vec![3.0, 4.0, 5.0], vec![9.0, 10.0, 11.0]));
    }
}
