//! Bounded-variable least squares: `min ||A x - b||^2` subject to `lower <= x <= upper`,
//! for the small dense problems of thruster allocation (a few dozen rows, ~15 unknowns).
//!
//! The active-set method of Lawson and Hanson ("Solving Least Squares Problems", 1974,
//! ch. 23, algorithm NNLS), with the two-sided bounds of Stark and Parker ("Bounded-Variable
//! Least-Squares: an Algorithm and Applications", Computational Statistics 10, 1995):
//!
//! 1. start from a feasible `x` (0 clipped into the box); every variable is *held*;
//! 2. `w = A^T (b - A x)`, the negative half-gradient; if no held variable can move in the
//!    direction of its `w_j` (at a lower bound `w_j > 0`, at an upper bound `w_j < 0`, inside
//!    the box `w_j != 0`), `x` satisfies the KKT conditions and is optimal;
//! 3. otherwise free the variable with the largest such `|w_j|` and solve the least-squares
//!    problem of the free variables with the held ones fixed (Householder QR); if the solution
//!    `z` leaves the box, step from `x` toward `z` until the first free variable reaches its
//!    bound, hold it there, and solve again; once `z` is inside the box, `x = z`, go to 2.
//!
//! As in NNLS, a variable is freed only when its column has a component orthogonal to the
//! span of the free columns (its `w_j` is not zero), so the free columns stay linearly
//! independent: the method needs no rank assumption on `A`, which matters here because
//! `[B(xi), S^T]` has more columns than rows and loses rank in singular configurations.
//! A freed variable whose column is numerically dependent, or whose sub-solution moves it
//! out of the box at once (round-off), is held again and not retried until `x` changes
//! (Lawson and Hanson's safeguard). Before all that, one QR of every non-fixed column is
//! tried: when that unconstrained solution is unique and inside the box, it is the answer
//! (the common case of an allocation within the limits).
//!
//! All storage is sized in [`Bvls::new`]; [`Bvls::solve`] allocates nothing.
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Status {
    /// Held at its lower bound.
    Lower,
    /// Held at its upper bound.
    Upper,
    /// Held at its starting value, strictly inside the box.
    Held,
    /// In the free set.
    Free,
}

/// What one solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BvlsInfo {
    /// Least-squares solves (QR factorizations) performed.
    pub iterations: usize,
    /// The KKT conditions hold at the returned `x` (false only if the iteration cap was hit;
    /// `x` is then feasible but possibly suboptimal).
    pub converged: bool,
    /// `||A x - b||^2` at the returned `x`.
    pub cost: f64,
}

/// Workspace for problems of up to `m` rows and `n` unknowns.
#[derive(Clone, Debug)]
pub struct Bvls {
    m: usize,
    n: usize,
    qr: DMatrix<f64>,
    rhs: DVector<f64>,
    r: DVector<f64>,
    w: DVector<f64>,
    z: DVector<f64>,
    status: Vec<Status>,
    excluded: Vec<bool>,
    free: Vec<usize>,
    /// Rows `diagonal_from..m` are a diagonal block (row `diagonal_from + j` is zero but in
    /// column `j`; then `m - diagonal_from = n`), such as a regularization `sqrt(rho) I`: the
    /// QR skips its zeros. `m` (the default): every row is dense.
    pub diagonal_from: usize,
    /// Start each solve from the previous one's active set ([`Bvls::reset`] forgets it).
    /// The result then depends on the last solve through round-off, and a closed loop
    /// amplifies that: off by default, so that a saturated allocation is bitwise the cold
    /// Lawson-Hanson one the committed study summaries hold.
    pub warm_start: bool,
    warm: bool,
    pub max_iterations: usize,
}

impl Bvls {
    pub fn new(m: usize, n: usize) -> Bvls {
        Bvls {
            m,
            n,
            qr: DMatrix::zeros(m, n),
            rhs: DVector::zeros(m),
            r: DVector::zeros(m),
            w: DVector::zeros(n),
            z: DVector::zeros(n),
            status: vec![Status::Held; n],
            excluded: vec![false; n],
            free: Vec::with_capacity(n),
            diagonal_from: m,
            warm_start: false,
            warm: false,
            max_iterations: 30 * n.max(1),
        }
    }

    /// Solves in place: `x` (length n) receives the solution. `lower[j] <= upper[j]` must
    /// hold; infinite bounds are allowed. Afterwards [`Bvls::at_bound`] tells which variables
    /// are held at a finite bound.
    pub fn solve(
        &mut self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        lower: &[f64],
        upper: &[f64],
        x: &mut [f64],
    ) -> BvlsInfo {
        let (m, n) = (self.m, self.n);
        assert!(a.nrows() == m && a.ncols() == n && b.len() == m, "bvls: shapes");
        assert!(lower.len() == n && upper.len() == n && x.len() == n, "bvls: bound lengths");
        let mut col_scale = 0.0f64;
        for j in 0..n {
            col_scale = col_scale.max(a.column(j).norm());
        }
        let col_scale = col_scale.max(f64::MIN_POSITIVE);
        let mut iterations = 0;

        // Warm start: the previous solve's active set, with today's bounds. When the solution
        // of its free variables is inside the box and the held ones satisfy the KKT
        // conditions, it is the optimum (one QR); inside the box but not optimal, it is a
        // feasible start for Lawson-Hanson.
        let mut warm = false;
        if self.warm {
            self.free.clear();
            let mut held = 0;
            for j in 0..n {
                if !(lower[j] < upper[j]) {
                    x[j] = lower[j];
                    self.status[j] = Status::Lower;
                    continue;
                }
                match self.status[j] {
                    Status::Lower => x[j] = lower[j],
                    Status::Upper => x[j] = upper[j],
                    _ => {
                        self.status[j] = Status::Free;
                        self.free.push(j);
                        continue;
                    }
                }
                held += 1;
            }
            if held > 0 && self.free.len() <= m {
                iterations += 1;
                if self.solve_free(a, b, x, col_scale)
                    && self.free.iter().all(|&j| inside(self.z[j], lower[j], upper[j]))
                {
                    for &j in &self.free {
                        x[j] = self.z[j];
                    }
                    self.residual(a, b, x);
                    let tol = 1e-12 * col_scale * self.r.norm();
                    let optimal = (0..n).all(|j| match self.status[j] {
                        _ if !(lower[j] < upper[j]) => true,
                        Status::Lower => self.w[j] <= tol,
                        Status::Upper => self.w[j] >= -tol,
                        _ => true,
                    });
                    if optimal {
                        return BvlsInfo { iterations, converged: true, cost: self.r.norm_squared() };
                    }
                    for e in self.excluded.iter_mut() {
                        *e = false;
                    }
                    warm = true;
                }
            }
        }
        self.warm = false;

        if !warm {
            // Fast path: every variable with room to move is free.
            self.free.clear();
            for j in 0..n {
                if lower[j] < upper[j] {
                    self.status[j] = Status::Free;
                    self.free.push(j);
                } else {
                    x[j] = lower[j];
                    self.status[j] = Status::Lower;
                }
            }
            if self.free.len() <= m {
                iterations += 1;
                if self.solve_free(a, b, x, col_scale)
                    && self.free.iter().all(|&j| inside(self.z[j], lower[j], upper[j]))
                {
                    for &j in &self.free {
                        x[j] = self.z[j];
                    }
                    self.warm = self.warm_start;
                    return BvlsInfo { iterations, converged: true, cost: self.cost(a, b, x) };
                }
            }

            // Lawson-Hanson from a feasible start.
            self.free.clear();
            for j in 0..n {
                x[j] = 0.0f64.max(lower[j]).min(upper[j]);
                self.status[j] = if x[j] == lower[j] {
                    Status::Lower
                } else if x[j] == upper[j] {
                    Status::Upper
                } else {
                    Status::Held
                };
                self.excluded[j] = false;
            }
        }
        let mut converged = false;
        'outer: loop {
            self.residual(a, b, x);
            let rnorm = self.r.norm();
            // An entry of w below this changes the cost by a relative 1e-24 at most.
            let tol = 1e-12 * col_scale * rnorm;
            let mut best = usize::MAX;
            let mut best_w = 0.0;
            for j in 0..n {
                if self.status[j] == Status::Free || self.excluded[j] || !(lower[j] < upper[j]) {
                    continue;
                }
                let wj = self.w[j];
                let can = match self.status[j] {
                    Status::Lower => wj > tol,
                    Status::Upper => wj < -tol,
                    Status::Held => wj.abs() > tol,
                    Status::Free => false,
                };
                if can && wj.abs() > best_w {
                    best_w = wj.abs();
                    best = j;
                }
            }
            if best == usize::MAX {
                converged = true;
                break;
            }
            let j_new = best;
            let before = self.status[j_new];
            self.status[j_new] = Status::Free;
            self.free.push(j_new);
            let mut first = true;
            loop {
                iterations += 1;
                if iterations > self.max_iterations {
                    break 'outer;
                }
                let ok = self.free.len() <= m && self.solve_free(a, b, x, col_scale);
                if first {
                    first = false;
                    let wrong_way = match before {
                        Status::Lower => !(self.z[j_new] > x[j_new]),
                        Status::Upper => !(self.z[j_new] < x[j_new]),
                        _ => false,
                    };
                    if !ok || wrong_way {
                        // Dependent column or round-off: hold it again, do not retry it until x moves.
                        self.free.pop();
                        self.status[j_new] = before;
                        self.excluded[j_new] = true;
                        continue 'outer;
                    }
                } else if !ok {
                    // Dropping columns cannot lose rank; reaching here means a breakdown.
                    break 'outer;
                }
                if self.free.iter().all(|&j| inside(self.z[j], lower[j], upper[j])) {
                    for &j in &self.free {
                        x[j] = self.z[j];
                    }
                    for e in self.excluded.iter_mut() {
                        *e = false;
                    }
                    break;
                }
                // Step toward z until the first free variable meets its bound.
                let mut alpha = 1.0f64;
                for &j in &self.free {
                    let (zj, xj) = (self.z[j], x[j]);
                    if zj > upper[j] {
                        alpha = alpha.min((upper[j] - xj) / (zj - xj));
                    } else if zj < lower[j] {
                        alpha = alpha.min((lower[j] - xj) / (zj - xj));
                    }
                }
                let alpha = alpha.clamp(0.0, 1.0);
                for k in 0..self.free.len() {
                    let j = self.free[k];
                    x[j] += alpha * (self.z[j] - x[j]);
                }
                // Hold every free variable that reached (or, by round-off, crossed) a bound.
                let mut k = 0;
                while k < self.free.len() {
                    let j = self.free[k];
                    let (zj, xj) = (self.z[j], x[j]);
                    let span = (upper[j] - lower[j]).min(1.0 + xj.abs());
                    let near = 1e-12 * span.max(f64::MIN_POSITIVE);
                    if zj > upper[j] && xj >= upper[j] - near {
                        x[j] = upper[j];
                        self.status[j] = Status::Upper;
                        self.free.remove(k);
                    } else if zj < lower[j] && xj <= lower[j] + near {
                        x[j] = lower[j];
                        self.status[j] = Status::Lower;
                        self.free.remove(k);
                    } else {
                        k += 1;
                    }
                }
                for e in self.excluded.iter_mut() {
                    *e = false;
                }
            }
        }
        self.warm = converged && self.warm_start;
        BvlsInfo { iterations, converged, cost: self.cost(a, b, x) }
    }

    /// Forget the previous active set (the next solve starts cold).
    pub fn reset(&mut self) {
        self.warm = false;
    }

    /// `true` where the last solution holds `x[j]` at a finite bound.
    pub fn at_bound(&self, j: usize) -> bool {
        matches!(self.status[j], Status::Lower | Status::Upper)
    }

    /// `r = b - A x`; returns `||r||^2`.
    fn cost(&mut self, a: &DMatrix<f64>, b: &DVector<f64>, x: &[f64]) -> f64 {
        let r = self.r.as_mut_slice();
        r.copy_from_slice(b.as_slice());
        for (xj, col) in x.iter().zip(a.as_slice().chunks_exact(self.m)) {
            if *xj != 0.0 {
                for (r, c) in r.iter_mut().zip(col) {
                    *r -= c * xj;
                }
            }
        }
        self.r.norm_squared()
    }

    /// `r = b - A x`, `w = A^T r`.
    fn residual(&mut self, a: &DMatrix<f64>, b: &DVector<f64>, x: &[f64]) {
        self.cost(a, b, x);
        for j in 0..self.n {
            self.w[j] = a.column(j).dot(&self.r);
        }
    }

    /// `z[free] = argmin ||A_F z - (b - A_H x_H)||` by Householder QR of the free columns, in
    /// the order of `free`. Returns false if a column is numerically dependent on the
    /// earlier ones.
    ///
    /// With a diagonal block ([`Bvls::diagonal_from`] `= d < m`) the QR works on the `d`
    /// dense rows and, below them, the diagonal row of each free column in the order of
    /// `free`: the other diagonal rows are zero in every free column and do not change `z`.
    /// Reflector `k` then touches rows `k..d + k + 1` only (the rest are exact zeros, so
    /// every sum is the one over all rows).
    fn solve_free(&mut self, a: &DMatrix<f64>, b: &DVector<f64>, x: &[f64], col_scale: f64) -> bool {
        let m = self.m;
        let nf = self.free.len();
        // The compact rows keep the diagonal rows' order only when `free` is increasing (the
        // first solve; Lawson-Hanson frees in any order): otherwise every row is taken, so
        // that each sum runs over the rows in their order.
        let d = if self.free.windows(2).all(|w| w[0] < w[1]) { self.diagonal_from.min(m) } else { m };
        let diag = d < m;
        let p = if diag { d + nf } else { m };
        let (a, b) = (a.as_slice(), b.as_slice());
        let rhs = self.rhs.as_mut_slice();
        rhs[..d].copy_from_slice(&b[..d]);
        for j in 0..self.n {
            let xj = x[j];
            if self.status[j] != Status::Free && xj != 0.0 {
                for (r, c) in rhs[..d].iter_mut().zip(&a[m * j..m * j + d]) {
                    *r -= c * xj;
                }
            }
        }
        let q = &mut self.qr.as_mut_slice()[..p * nf]; // column-major, leading dimension p
        for (k, (&j, col)) in self.free.iter().zip(q.chunks_exact_mut(p)).enumerate() {
            col[..d].copy_from_slice(&a[m * j..m * j + d]);
            if diag {
                col[d..].fill(0.0);
                col[d + k] = a[m * j + d + j];
                rhs[d + k] = b[d + j];
            }
        }
        for k in 0..nf {
            // Householder reflector H = I - v v^T / beta on rows k..hi of column k.
            let hi = if diag { d + k + 1 } else { m };
            let (left, right) = q.split_at_mut(p * (k + 1));
            let vk = &mut left[p * k + k..p * k + hi];
            let mut norm2 = 0.0;
            for x in vk.iter() {
                norm2 += x * x;
            }
            let norm = norm2.sqrt();
            if !(norm > 1e-12 * col_scale) {
                return false;
            }
            let akk = vk[0];
            let alpha = if akk > 0.0 { -norm } else { norm };
            // v = x - alpha e1, stored in place; beta = v^T v / 2 = norm^2 - alpha akk.
            vk[0] = akk - alpha;
            let beta = norm2 - alpha * akk;
            let vk = &*vk;
            for col in right.chunks_exact_mut(p).take(nf - k - 1) {
                reflect(vk, &mut col[k..hi], beta);
            }
            reflect(vk, &mut rhs[k..hi], beta);
            // R_kk = alpha; keep it on the diagonal for the back substitution.
            // The reflector's tail is no longer needed: the R columns above are final.
            left[p * k + k] = alpha;
        }
        for k in (0..nf).rev() {
            let mut s = rhs[k];
            for c in (k + 1)..nf {
                s -= q[k + p * c] * self.z[self.free[c]];
            }
            self.z[self.free[k]] = s / q[k + p * k];
        }
        true
    }
}

/// `y -= (v^T y / beta) v`: one Householder reflection.
#[inline]
fn reflect(v: &[f64], y: &mut [f64], beta: f64) {
    let mut s = 0.0;
    for (a, b) in v.iter().zip(y.iter()) {
        s += a * b;
    }
    let f = s / beta;
    for (b, a) in y.iter_mut().zip(v) {
        *b -= f * a;
    }
}

#[inline]
fn inside(z: f64, lo: f64, hi: f64) -> bool {
    z >= lo && z <= hi
}
