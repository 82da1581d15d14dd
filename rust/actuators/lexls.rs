//! Lexicographic bounded least squares: a sequence of bounded least-squares levels in which
//! every earlier level's optimum is an equality for the later ones.
//!
//! The rows of all levels are stacked in one matrix `G` (`m x n`) with a right-hand side `g`;
//! level `k` owns the rows `offsets[k]..offsets[k + 1]`. Level `k` solves
//!
//! `min ||G_k x - g_k||^2` subject to `E_k (x - x_{k-1}) = 0`, `lower <= x <= upper`,
//!
//! where `E_k = G[0..offsets[k]]` (every earlier level's rows) and `x_{k-1}` is the previous
//! level's solution. Because a least-squares cost is strictly convex in `G_j x`, every
//! minimiser of level `j` has the same `G_j x`; so "among the minimisers of level j" is exactly
//! the equality `G_j x = G_j x_j`, and the sequence is the lexicographic problem.
//!
//! Each level is a primal active-set method (the bounded-variable method of Stark and Parker,
//! as in [`super::bvls`]) from the feasible start `x_{k-1}`, in which the equalities are kept by
//! working in the null space of the free columns of `E_k` (the null-space method of Lawson and
//! Hanson, "Solving Least Squares Problems", 1974, ch. 20):
//!
//! 1. with `F` the free variables, factor `E_F^T P = Q R` (Householder, column pivoting); its
//!    numerical rank `rho` counts `|R_kk| > 1e-12 |R_00|`, and the last `|F| - rho` columns of
//!    `Q` are an orthonormal basis `Z` of the null space of `E_F`;
//! 2. the step is `p_F = Z y`, `y = argmin ||G_k,F Z y - (g_k - G_k x)||` (pivoted QR, the
//!    basic solution when rank deficient); step toward `x + p` until a free variable meets its
//!    bound, hold it, repeat; once `x + p` is in the box, move there;
//! 3. the equality multipliers `lambda` solve `E_F^T lambda = -grad_F` (the same
//!    factorization) and a held variable's reduced gradient is `grad_j + E_j^T lambda`; the one
//!    that most wants to leave its bound is freed. If its first step does not move it inward
//!    (its column lies outside the range of `E_F`, so the equalities pin it, or round-off), it
//!    is held again and not retried until `x` moves (Lawson and Hanson's safeguard).
//!
//! Moves stay in the null space of `E_k` exactly (to round-off), so each level leaves the
//! earlier levels' `G_j x` where they were. All storage is sized in [`LexLs::new`];
//! [`LexLs::solve_level`] allocates nothing.
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    Lower,
    Upper,
    Free,
}

/// Relative rank threshold of the pivoted QR factorizations.
const RANK_TOL: f64 = 1e-12;

/// Workspace for up to `m` stacked rows and `n` unknowns.
#[derive(Clone, Debug)]
pub struct LexLs {
    m: usize,
    n: usize,
    status: Vec<Status>,
    excluded: Vec<bool>,
    free: Vec<usize>,
    /// `E_F^T` (n x m) and its factorization: reflectors below the diagonal, `R` above,
    /// `R_kk` in `ediag`, `beta` in `ebeta`, the column order in `eperm`.
    et: DMatrix<f64>,
    ediag: Vec<f64>,
    ebeta: Vec<f64>,
    eperm: Vec<usize>,
    /// `Z` (n x n, the first `nz` columns used) and `B = G_k,F Z` (m x n) with its QR.
    zb: DMatrix<f64>,
    b: DMatrix<f64>,
    bdiag: Vec<f64>,
    bbeta: Vec<f64>,
    bperm: Vec<usize>,
    /// Residual `g_k - G_k x` (m), its transform, the step and gradient (n), multipliers (m).
    r: DVector<f64>,
    rt: DVector<f64>,
    y: Vec<f64>,
    p: Vec<f64>,
    grad: Vec<f64>,
    lam: Vec<f64>,
    mu: Vec<f64>,
    col: Vec<f64>,
    /// Cap on least-squares solves per level.
    pub max_iterations: usize,
}

/// What one level did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LevelInfo {
    pub iterations: usize,
    /// The optimality conditions hold (false only if the iteration cap was hit).
    pub converged: bool,
    /// `||G_k x - g_k||^2` at the returned `x`.
    pub cost: f64,
}

impl LexLs {
    pub fn new(m: usize, n: usize) -> LexLs {
        let mm = m.max(1);
        LexLs {
            m,
            n,
            status: vec![Status::Free; n],
            excluded: vec![false; n],
            free: Vec::with_capacity(n),
            et: DMatrix::zeros(n, mm),
            ediag: vec![0.0; n.max(mm)],
            ebeta: vec![0.0; n.max(mm)],
            eperm: vec![0; mm],
            zb: DMatrix::zeros(n, n),
            b: DMatrix::zeros(mm, n),
            bdiag: vec![0.0; n],
            bbeta: vec![0.0; n],
            bperm: vec![0; n],
            r: DVector::zeros(mm),
            rt: DVector::zeros(mm.max(n)),
            y: vec![0.0; n],
            p: vec![0.0; n],
            grad: vec![0.0; n],
            lam: vec![0.0; mm],
            mu: vec![0.0; mm],
            col: vec![0.0; mm.max(n)],
            max_iterations: 30 * n.max(1),
        }
    }

    /// Rows `rows` of `G` as the objective, rows `0..rows.start` as equalities at `x`.
    /// `x` (length n) must be inside the box on entry (a feasible start; the earlier levels'
    /// solution), and receives this level's solution. `G` must be `m x n`, `g` of length `m`.
    pub fn solve_level(
        &mut self,
        G: &DMatrix<f64>,
        g: &DVector<f64>,
        rows: std::ops::Range<usize>,
        lower: &[f64],
        upper: &[f64],
        x: &mut [f64],
    ) -> LevelInfo {
        let n = self.n;
        assert!(G.nrows() == self.m && G.ncols() == n && g.len() == self.m, "lexls: shapes");
        assert!(rows.end <= self.m && lower.len() == n && upper.len() == n && x.len() == n, "lexls: lengths");
        let me = rows.start;
        let mut cscale = 0.0f64;
        for j in 0..n {
            let mut s = 0.0;
            for i in rows.clone() {
                s += G[(i, j)] * G[(i, j)];
            }
            cscale = cscale.max(s.sqrt());
        }
        // Start: variables at a bound (or with no room) are held, the rest free.
        self.free.clear();
        for j in 0..n {
            self.excluded[j] = false;
            let xj = x[j].max(lower[j]).min(upper[j]);
            x[j] = xj;
            self.status[j] = if !(lower[j] < upper[j]) || xj <= lower[j] {
                x[j] = lower[j];
                Status::Lower
            } else if xj >= upper[j] {
                Status::Upper
            } else {
                self.free.push(j);
                Status::Free
            };
        }
        let mut iterations = 0;
        let mut converged = false;
        let mut just_freed: Option<(usize, Status)> = None;
        'outer: loop {
            // Subspace minimisation over the free set, within the box.
            loop {
                iterations += 1;
                if iterations > self.max_iterations {
                    break 'outer;
                }
                self.step_direction(G, g, rows.clone(), me, x);
                if let Some((j, before)) = just_freed.take() {
                    let span = (upper[j] - lower[j]).min(1.0 + x[j].abs());
                    let tiny = 1e-12 * span.max(f64::MIN_POSITIVE);
                    let inward = match before {
                        Status::Lower => self.p[j] > tiny,
                        Status::Upper => self.p[j] < -tiny,
                        Status::Free => true,
                    };
                    if !inward {
                        let k = self.free.iter().position(|&f| f == j).unwrap_or(self.free.len() - 1);
                        self.free.remove(k);
                        self.status[j] = before;
                        self.excluded[j] = true;
                        break;
                    }
                }
                let mut alpha = 1.0f64;
                for &j in &self.free {
                    let (pj, xj) = (self.p[j], x[j]);
                    if xj + pj > upper[j] {
                        alpha = alpha.min((upper[j] - xj) / pj);
                    } else if xj + pj < lower[j] {
                        alpha = alpha.min((lower[j] - xj) / pj);
                    }
                }
                let alpha = alpha.clamp(0.0, 1.0);
                let moved = alpha > 0.0 && self.free.iter().any(|&j| self.p[j] != 0.0);
                for k in 0..self.free.len() {
                    let j = self.free[k];
                    x[j] += alpha * self.p[j];
                }
                if moved {
                    for e in self.excluded.iter_mut() {
                        *e = false;
                    }
                }
                if alpha >= 1.0 {
                    break;
                }
                // Hold every free variable that reached (or, by round-off, crossed) a bound.
                let mut k = 0;
                while k < self.free.len() {
                    let j = self.free[k];
                    let span = (upper[j] - lower[j]).min(1.0 + x[j].abs());
                    let near = 1e-12 * span.max(f64::MIN_POSITIVE);
                    if self.p[j] > 0.0 && x[j] >= upper[j] - near {
                        x[j] = upper[j];
                        self.status[j] = Status::Upper;
                        self.free.remove(k);
                    } else if self.p[j] < 0.0 && x[j] <= lower[j] + near {
                        x[j] = lower[j];
                        self.status[j] = Status::Lower;
                        self.free.remove(k);
                    } else {
                        k += 1;
                    }
                }
            }
            // Optimality: the reduced gradient of every held variable points outward.
            let rnorm = self.residual(G, g, rows.clone(), x);
            let nf = self.free.len();
            let rank = self.factor_equalities(G, me);
            self.multipliers(nf, me, rank);
            let tol = 1e-12 * cscale.max(f64::MIN_POSITIVE) * rnorm;
            let mut best = usize::MAX;
            let mut best_w = 0.0;
            for j in 0..n {
                if self.status[j] == Status::Free || self.excluded[j] || !(lower[j] < upper[j]) {
                    continue;
                }
                let mut gr = self.grad[j];
                for i in 0..me {
                    gr += G[(i, j)] * self.lam[i];
                }
                let can = match self.status[j] {
                    Status::Lower => gr < -tol,
                    Status::Upper => gr > tol,
                    Status::Free => false,
                };
                if can && gr.abs() > best_w {
                    best_w = gr.abs();
                    best = j;
                }
            }
            if best == usize::MAX {
                converged = true;
                break;
            }
            just_freed = Some((best, self.status[best]));
            self.status[best] = Status::Free;
            self.free.push(best);
        }
        let rn = self.residual(G, g, rows, x);
        LevelInfo { iterations, converged, cost: rn * rn }
    }

    /// `r = g_k - G_k x` (rows of the level), `grad = G_k^T (G_k x - g_k)`; returns `||r||`.
    fn residual(
        &mut self,
        G: &DMatrix<f64>,
        g: &DVector<f64>,
        rows: std::ops::Range<usize>,
        x: &[f64],
    ) -> f64 {
        let n = self.n;
        let mut s2 = 0.0;
        for (k, i) in rows.clone().enumerate() {
            let mut s = g[i];
            for j in 0..n {
                s -= G[(i, j)] * x[j];
            }
            self.r[k] = s;
            s2 += s * s;
        }
        for j in 0..n {
            let mut s = 0.0;
            for (k, i) in rows.clone().enumerate() {
                s -= G[(i, j)] * self.r[k];
            }
            self.grad[j] = s;
        }
        s2.sqrt()
    }

    /// Factor `E_F^T` (nf x me) with column pivoting; returns its numerical rank.
    fn factor_equalities(&mut self, G: &DMatrix<f64>, me: usize) -> usize {
        let nf = self.free.len();
        if me == 0 || nf == 0 {
            return 0;
        }
        for i in 0..me {
            for (k, &j) in self.free.iter().enumerate() {
                self.et[(k, i)] = G[(i, j)];
            }
        }
        let ld = self.n;
        pivoted_qr(
            self.et.as_mut_slice(),
            ld,
            nf,
            me,
            &mut self.ediag,
            &mut self.ebeta,
            &mut self.eperm,
            &mut self.col,
        )
    }

    /// `lambda` with `E_F^T lambda = -grad_F` (the basic least-squares solution).
    fn multipliers(&mut self, nf: usize, me: usize, rank: usize) {
        for i in 0..me {
            self.lam[i] = 0.0;
        }
        if rank == 0 {
            return;
        }
        for (k, &j) in self.free.iter().enumerate() {
            self.rt[k] = -self.grad[j];
        }
        let ld = self.n;
        apply_qt(self.et.as_slice(), ld, nf, rank, &self.ebeta, self.rt.as_mut_slice());
        back_substitute(self.et.as_slice(), ld, rank, &self.ediag, self.rt.as_slice(), &mut self.mu);
        for k in 0..rank {
            self.lam[self.eperm[k]] = self.mu[k];
        }
    }

    /// `p` (n, zero off the free set): the least-squares step within the null space of `E_F`.
    fn step_direction(
        &mut self,
        G: &DMatrix<f64>,
        g: &DVector<f64>,
        rows: std::ops::Range<usize>,
        me: usize,
        x: &[f64],
    ) {
        let n = self.n;
        for v in self.p.iter_mut() {
            *v = 0.0;
        }
        let nf = self.free.len();
        if nf == 0 {
            return;
        }
        let _ = self.residual(G, g, rows.clone(), x);
        let rank = self.factor_equalities(G, me);
        let nz = nf - rank;
        if nz == 0 {
            return;
        }
        // Z: columns rank..nf of Q (nf x nf).
        let ld = self.n;
        for c in 0..nz {
            for k in 0..nf {
                self.col[k] = if k == rank + c { 1.0 } else { 0.0 };
            }
            apply_q(self.et.as_slice(), ld, nf, rank, &self.ebeta, &mut self.col[..nf]);
            for k in 0..nf {
                self.zb[(k, c)] = self.col[k];
            }
        }
        // B = G_k,F Z (mc x nz).
        let mc = rows.len();
        for c in 0..nz {
            for (ri, i) in rows.clone().enumerate() {
                let mut s = 0.0;
                for (k, &j) in self.free.iter().enumerate() {
                    s += G[(i, j)] * self.zb[(k, c)];
                }
                self.b[(ri, c)] = s;
            }
        }
        if mc == 0 {
            return;
        }
        let ldb = self.b.nrows();
        let rb = pivoted_qr(
            self.b.as_mut_slice(),
            ldb,
            mc,
            nz,
            &mut self.bdiag,
            &mut self.bbeta,
            &mut self.bperm,
            &mut self.col,
        );
        if rb == 0 {
            return;
        }
        for k in 0..mc {
            self.rt[k] = self.r[k];
        }
        apply_qt(self.b.as_slice(), ldb, mc, rb, &self.bbeta, self.rt.as_mut_slice());
        back_substitute(self.b.as_slice(), ldb, rb, &self.bdiag, self.rt.as_slice(), &mut self.mu);
        for v in self.y.iter_mut() {
            *v = 0.0;
        }
        for k in 0..rb {
            self.y[self.bperm[k]] = self.mu[k];
        }
        for (k, &j) in self.free.iter().enumerate() {
            let mut s = 0.0;
            for c in 0..nz {
                s += self.zb[(k, c)] * self.y[c];
            }
            self.p[j] = s;
        }
        let _ = n;
    }
}

/// Householder QR with column pivoting of the `rows x cols` matrix held column-major in `a`
/// (leading dimension `ld`), in place: reflector `k` is `v_k` in rows `k..rows` of column `k`
/// (`H_k = I - v_k v_k^T / beta_k`), `R` above the diagonal with `R_kk = diag[k]`, and `perm[k]`
/// the original index of column `k`. Stops at the first pivot at or below `RANK_TOL` times
/// the first; returns the rank. `norms` is scratch of length `cols`.
#[allow(clippy::too_many_arguments)]
fn pivoted_qr(
    a: &mut [f64],
    ld: usize,
    rows: usize,
    cols: usize,
    diag: &mut [f64],
    beta: &mut [f64],
    perm: &mut [usize],
    norms: &mut [f64],
) -> usize {
    for (c, p) in perm.iter_mut().enumerate().take(cols) {
        *p = c;
    }
    let kmax = rows.min(cols);
    let mut first = 0.0f64;
    for k in 0..kmax {
        // Pivot: the column with the largest remaining norm (recomputed, for robustness).
        let mut best = k;
        let mut best_n = -1.0;
        for c in k..cols {
            let mut s = 0.0;
            for i in k..rows {
                s += a[i + ld * c] * a[i + ld * c];
            }
            norms[c] = s;
            if s > best_n {
                best_n = s;
                best = c;
            }
        }
        let norm = best_n.max(0.0).sqrt();
        if k == 0 {
            first = norm;
        }
        if !(norm > RANK_TOL * first) || norm == 0.0 {
            return k;
        }
        if best != k {
            for i in 0..rows {
                a.swap(i + ld * k, i + ld * best);
            }
            perm.swap(k, best);
        }
        let akk = a[k + ld * k];
        let alpha = if akk > 0.0 { -norm } else { norm };
        a[k + ld * k] = akk - alpha;
        let bk = best_n - alpha * akk;
        beta[k] = bk;
        diag[k] = alpha;
        for c in (k + 1)..cols {
            let mut s = 0.0;
            for i in k..rows {
                s += a[i + ld * k] * a[i + ld * c];
            }
            let f = s / bk;
            for i in k..rows {
                a[i + ld * c] -= f * a[i + ld * k];
            }
        }
    }
    kmax
}

/// `v <- Q^T v` with the first `rank` reflectors of [`pivoted_qr`].
fn apply_qt(a: &[f64], ld: usize, rows: usize, rank: usize, beta: &[f64], v: &mut [f64]) {
    for k in 0..rank {
        reflect(a, ld, rows, k, beta[k], v);
    }
}

/// `v <- Q v`.
fn apply_q(a: &[f64], ld: usize, rows: usize, rank: usize, beta: &[f64], v: &mut [f64]) {
    for k in (0..rank).rev() {
        reflect(a, ld, rows, k, beta[k], v);
    }
}

#[inline]
fn reflect(a: &[f64], ld: usize, rows: usize, k: usize, beta: f64, v: &mut [f64]) {
    let mut s = 0.0;
    for i in k..rows {
        s += a[i + ld * k] * v[i];
    }
    let f = s / beta;
    for i in k..rows {
        v[i] -= f * a[i + ld * k];
    }
}

/// `out[0..rank] = R^-1 rhs[0..rank]` with the upper triangle of [`pivoted_qr`].
fn back_substitute(a: &[f64], ld: usize, rank: usize, diag: &[f64], rhs: &[f64], out: &mut [f64]) {
    for k in (0..rank).rev() {
        let mut s = rhs[k];
        for c in (k + 1)..rank {
            s -= a[k + ld * c] * out[c];
        }
        out[k] = s / diag[k];
    }
}
