//! Normal equations of a column subset of the regressor, accumulated row by
//! row, and their solve with columns scaled to unit norm (condition number,
//! standard errors, the unexcited directions when rank-deficient).

use nalgebra::{DMatrix, DVector};

/// Normal equations of a column subset.
pub(super) struct Normal {
    pub(super) cols: Vec<usize>,
    pub(super) n: DMatrix<f64>,
    pub(super) b: DVector<f64>,
    pub(super) yy: f64,
    pub(super) rows: usize,
}

impl Normal {
    pub(super) fn new(cols: Vec<usize>) -> Self {
        let p = cols.len();
        Self {
            cols,
            n: DMatrix::zeros(p, p),
            b: DVector::zeros(p),
            yy: 0.0,
            rows: 0,
        }
    }

    /// The same equations without the columns `drop` (full-layout
    /// indices): the sub-matrix of the kept ones.
    pub(super) fn without(&self, drop: &[usize]) -> Self {
        let idx: Vec<usize> = (0..self.cols.len())
            .filter(|&a| !drop.contains(&self.cols[a]))
            .collect();
        let p = idx.len();
        let mut out = Normal::new(idx.iter().map(|&a| self.cols[a]).collect());
        for (ia, &a) in idx.iter().enumerate() {
            out.b[ia] = self.b[a];
            // the upper triangle (idx increases, so a <= b)
            for (ib, &b) in idx.iter().enumerate().skip(ia) {
                out.n[(ia, ib)] = self.n[(a, b)];
            }
        }
        debug_assert_eq!(out.n.nrows(), p);
        out.yy = self.yy;
        out.rows = self.rows;
        out
    }

    pub(super) fn add(&mut self, phi: &[f64], y: f64) {
        let p = self.cols.len();
        for a in 0..p {
            let va = phi[self.cols[a]];
            if va == 0.0 {
                continue;
            }
            self.b[a] += va * y;
            for b in a..p {
                self.n[(a, b)] += va * phi[self.cols[b]];
            }
        }
        self.yy += y * y;
        self.rows += 1;
    }

    /// Solves; returns (theta, std errors, condition number, rss) or the
    /// unexcited columns.
    #[allow(clippy::type_complexity)]
    pub(super) fn solve(&self) -> (Option<(Vec<f64>, Vec<f64>, f64)>, f64, Vec<usize>) {
        let p = self.cols.len();
        let mut nm = self.n.clone();
        for a in 0..p {
            for b in 0..a {
                nm[(a, b)] = nm[(b, a)];
            }
        }
        // column scaling: unit-norm columns of W
        let d: Vec<f64> = (0..p).map(|a| nm[(a, a)].max(0.0).sqrt()).collect();
        let dead: Vec<usize> = (0..p).filter(|&a| d[a] <= 1e-12).collect();
        if !dead.is_empty() || self.rows < p {
            return (None, f64::INFINITY, dead);
        }
        let mut s = nm.clone();
        for a in 0..p {
            for b in 0..p {
                s[(a, b)] /= d[a] * d[b];
            }
        }
        let eig = s.clone().symmetric_eigen();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        let mut lo_idx = 0;
        for (k, &l) in eig.eigenvalues.iter().enumerate() {
            if l < lo {
                lo = l;
                lo_idx = k;
            }
            hi = hi.max(l);
        }
        let cond = if lo > 0.0 {
            (hi / lo).sqrt()
        } else {
            f64::INFINITY
        };
        if !(cond.is_finite() && cond < 1e8) {
            // the weakest direction names the unexcited parameters
            let v = eig.eigenvectors.column(lo_idx);
            let mut idx: Vec<usize> = (0..p).filter(|&a| v[a].abs() > 0.3).collect();
            if idx.is_empty() {
                idx.push(v.iamax());
            }
            return (None, cond, idx);
        }
        // solve the scaled system by the eigen-decomposition
        let bs = DVector::from_iterator(p, (0..p).map(|a| self.b[a] / d[a]));
        let vt_b = eig.eigenvectors.transpose() * bs;
        let mut z = DVector::zeros(p);
        for k in 0..p {
            z[k] = vt_b[k] / eig.eigenvalues[k];
        }
        let x_s = &eig.eigenvectors * z;
        let theta: Vec<f64> = (0..p).map(|a| x_s[a] / d[a]).collect();
        let th = DVector::from_vec(theta.clone());
        let rss = (self.yy - 2.0 * th.dot(&self.b) + (th.transpose() * &nm * &th)[(0, 0)]).max(0.0);
        let dof = (self.rows - p).max(1) as f64;
        let sigma2 = rss / dof;
        // (W^T W)^-1 = D^-1 V L^-1 V^T D^-1
        let mut se = vec![0.0; p];
        for a in 0..p {
            let mut acc = 0.0;
            for k in 0..p {
                let v = eig.eigenvectors[(a, k)];
                acc += v * v / eig.eigenvalues[k];
            }
            se[a] = (sigma2 * acc).sqrt() / d[a];
        }
        (Some((theta, se, rss)), cond, Vec::new())
    }
}
