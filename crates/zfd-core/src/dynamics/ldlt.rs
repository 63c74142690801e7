//! `L D L^T` factorisation and solve of the (symmetric positive definite)
//! mass matrix, for forward dynamics.

use crate::error::{ModelError, Result};

/// Factorisation `A = L D L^T` (L unit lower triangular, D diagonal) of
/// the leading n x n block of a column-major n x n buffer, in place: D on the
/// diagonal, L below it, `1/D` into `inv_d`; false if `A` is not positive
/// definite (a pivot `D_j` not > 0, the same test as Cholesky's). No square
/// roots, and one division per column, so the dependency chain from one
/// column to the next is short. Works on flat slices so that the loops
/// carry no matrix-index checks.
pub(crate) fn ldlt_in_place(a: &mut [f64], inv_d: &mut [f64], n: usize) -> bool {
    debug_assert!(a.len() >= n * n && inv_d.len() >= n);
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let col_j = &mut rest[..n];
        // col_j[i] -= sum_k L[i,k] D[k] L[j,k] for i >= j
        for k in 0..j {
            let col_k = &done[k * n..k * n + n];
            let t = col_k[j] * col_k[k];
            if t != 0.0 {
                for i in j..n {
                    col_j[i] -= col_k[i] * t;
                }
            }
        }
        let d = col_j[j];
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        for v in &mut col_j[j + 1..n] {
            *v *= inv;
        }
    }
    true
}

/// Solves `L D L^T x = b` in place given the factor from [`ldlt_in_place`]:
/// multiplications only.
pub(crate) fn ldlt_solve(l: &[f64], inv_d: &[f64], x: &mut [f64], n: usize) {
    // forward: L y = b (unit diagonal, column-oriented)
    for j in 0..n {
        let col = &l[j * n..j * n + n];
        let y = x[j];
        for i in j + 1..n {
            x[i] -= col[i] * y;
        }
    }
    for (x, inv) in x[..n].iter_mut().zip(&inv_d[..n]) {
        *x *= inv;
    }
    // backward: L^T x = z (row i of L^T is column i of L)
    for i in (0..n).rev() {
        let col = &l[i * n..i * n + n];
        let mut s = x[i];
        for k in i + 1..n {
            s -= col[k] * x[k];
        }
        x[i] = s;
    }
}

/// Solves `A x = b` in place for a symmetric positive definite `N x N`
/// matrix `a` (column-major, `a[j][i] = A[i][j]`; only the lower triangle,
/// `i >= j`, is read) and `x = b`: the same L D L^T factorisation as
/// [`ldlt_in_place`] and [`ldlt_solve`] (`a` is overwritten by the factor),
/// on fixed-size arrays so that the loops unroll and carry no index checks.
#[inline(always)]
pub(super) fn ldlt_solve_fixed<const N: usize>(
    a: &mut [[f64; N]; N],
    x: &mut [f64; N],
) -> Result<()> {
    let mut inv_d = [0.0; N];
    for j in 0..N {
        for k in 0..j {
            let t = a[k][j] * a[k][k];
            for i in j..N {
                a[j][i] -= a[k][i] * t;
            }
        }
        let d = a[j][j];
        if d.is_nan() || d <= 0.0 {
            return Err(ModelError::SingularMassMatrix);
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        for i in j + 1..N {
            a[j][i] *= inv;
        }
    }
    for j in 0..N {
        let y = x[j];
        for i in j + 1..N {
            x[i] -= a[j][i] * y;
        }
    }
    for j in 0..N {
        x[j] *= inv_d[j];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in i + 1..N {
            s -= a[i][k] * x[k];
        }
        x[i] = s;
    }
    Ok(())
}
