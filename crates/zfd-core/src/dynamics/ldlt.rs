//! `L D L^T` factorisation and solve of the (symmetric positive definite)
//! mass matrix, for forward dynamics: one implementation on flat
//! column-major slices, for any `n` and, inlined with a constant `n`, for
//! the fixed-size arrays of the 6- and 7-joint paths.
//!
//! Hand-written rather than nalgebra's `Cholesky` because it is inlined
//! into forward dynamics' passes: `forward_dynamics` of the paper arm is
//! 3 926 instructions per call (callgrind, `cargo run --release --example
//! kernel_count -- fd 1000`, per-call difference of 1000 and 2000 calls)
//! against 6 029 for the same result from the public pieces, mass matrix
//! (2 402) and nonlinear effects (about 2 900) then nalgebra's fixed-size
//! 6 x 6 Cholesky and solve (about 700; `kernel_count -- fd-cholesky`).
//! Most of the 35 % is the fused passes the inlined solver allows, not
//! the factorisation alone.

use crate::error::{ModelError, Result};

/// Factorisation `A = L D L^T` (L unit lower triangular, D diagonal) of
/// the leading n x n block of a column-major n x n buffer, in place: D on the
/// diagonal, L below it, `1/D` into `inv_d` (only the lower triangle of `A`,
/// `i >= j`, is read); [`ModelError::SingularMassMatrix`] if `A` is not
/// positive definite (a pivot `D_j` not > 0, the same test as Cholesky's).
/// No square roots, and one division per column, so the dependency chain
/// from one column to the next is short. Works on flat slices so that the
/// loops carry no matrix-index checks; inlined so that with a constant `n`
/// (the fixed-size paths) they unroll.
///
/// With `SKIP_ZEROS`, a column `k` whose `L[j,k] D[k]` is zero is skipped:
/// the structural zeros of a branched tree's `H` (bodies on different
/// branches), the general-`n` path. The fixed-size paths (serial chains
/// mostly, where `H` has no such zeros) leave it off: the test in the
/// unrolled loops made forward dynamics of the paper arm about 8 % slower
/// (`kernel_count fd 200 min`: 392 -> 410-430 ns per call). Either way the
/// arithmetic is the same, but for the sign of a zero entry.
#[inline(always)]
pub(crate) fn ldlt_in_place<const SKIP_ZEROS: bool>(
    a: &mut [f64],
    inv_d: &mut [f64],
    n: usize,
) -> Result<()> {
    debug_assert!(a.len() >= n * n && inv_d.len() >= n);
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let col_j = &mut rest[..n];
        // col_j[i] -= sum_k L[i,k] D[k] L[j,k] for i >= j
        for k in 0..j {
            let col_k = &done[k * n..k * n + n];
            let t = col_k[j] * col_k[k];
            if !SKIP_ZEROS || t != 0.0 {
                for i in j..n {
                    col_j[i] -= col_k[i] * t;
                }
            }
        }
        let d = col_j[j];
        if d.is_nan() || d <= 0.0 {
            return Err(ModelError::SingularMassMatrix);
        }
        let inv = 1.0 / d;
        inv_d[j] = inv;
        for v in &mut col_j[j + 1..n] {
            *v *= inv;
        }
    }
    Ok(())
}

/// Solves `L D L^T x = b` in place given the factor from [`ldlt_in_place`]:
/// multiplications only.
#[inline(always)]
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
/// `i >= j`, is read) and `x = b`: [`ldlt_in_place`] and [`ldlt_solve`] on
/// fixed-size arrays (`a` is overwritten by the factor), so that the loops
/// unroll and carry no index checks.
#[inline(always)]
pub(super) fn ldlt_solve_fixed<const N: usize>(
    a: &mut [[f64; N]; N],
    x: &mut [f64; N],
) -> Result<()> {
    let mut inv_d = [0.0; N];
    ldlt_in_place::<false>(a.as_flattened_mut(), &mut inv_d, N)?;
    ldlt_solve(a.as_flattened(), &inv_d, x, N);
    Ok(())
}
