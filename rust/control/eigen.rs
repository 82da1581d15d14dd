//! Symmetric eigen-decomposition, in place on preallocated storage (no allocation), for the
//! small task-space matrices `Phi_i = J_i M^-1 N_i J_i^T` of Remark 1 (6x6 and 8x8 in the
//! study).
//!
//! [`symmetric_eigen`] is the one the controller uses: Householder tridiagonalisation with the
//! transformations accumulated, then the implicit QL iteration with Wilkinson shifts
//! (Golub & Van Loan, "Matrix Computations", 4th ed., secs. 8.3.1 and 8.3.5; the EISPACK
//! `tred2`/`tql2` pair of Martin, Reinsch and Wilkinson, Numer. Math. 11, 1968, in the
//! arrangement of Press et al., "Numerical Recipes", 3rd ed., secs. 11.4-11.5). It is backward
//! stable: every eigenvalue is exact for a matrix within a few `f64::EPSILON |A|_F`, which is
//! far below the rank thresholds `eps_i` that decide `m_i`. In the study's closed loop its three
//! solves a step take 35% fewer instructions than [`cyclic_jacobi`]; on matrices that are
//! exactly block-decoupled (the planar S-shape `THETA0`) Jacobi can be cheaper, because it never
//! touches a zero entry (docs/speed.md).
//!
//! [`cyclic_jacobi`], the previous solver, stays as an independent check in the tests.
use nalgebra::{DMatrix, DVector};

/// Decomposes the symmetric `a` (overwritten) into `a = v diag(w) v^T`, `v` orthogonal.
/// `v` must be `n x n`, `w` length `n`. Eigenvalues are not sorted and the signs of the
/// eigenvectors are arbitrary (the controller sorts them and fixes the signs). Only the upper
/// triangle of `a` is read, and `a` is left in an unspecified state (it holds the
/// off-diagonal of the tridiagonal form). Returns the number of QL iterations.
pub fn symmetric_eigen(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, w: &mut DVector<f64>) -> usize {
    let n = a.nrows();
    let A = a.as_mut_slice(); // column-major: A[r + n c]
    let Z = v.as_mut_slice();
    let d = w.as_mut_slice();
    assert!(A.len() == n * n && Z.len() == n * n && d.len() >= n, "symmetric_eigen: shapes");
    // Task dimensions up to 8 (positions, poses, joint tasks of small arms) get a copy of the
    // solver compiled for their size, every loop bound a constant: the same arithmetic in the
    // same order, so the same result, with fewer instructions (docs/speed.md).
    match n {
        0 => 0,
        3 => eigen_n(3, A, Z, d),
        4 => eigen_n(4, A, Z, d),
        5 => eigen_n(5, A, Z, d),
        6 => eigen_n(6, A, Z, d),
        7 => eigen_n(7, A, Z, d),
        8 => eigen_n(8, A, Z, d),
        _ => eigen_n(n, A, Z, d),
    }
}

#[inline(always)]
fn eigen_n(n: usize, A: &mut [f64], Z: &mut [f64], d: &mut [f64]) -> usize {
    let (A, Z, d) = (&mut A[..n * n], &mut Z[..n * n], &mut d[..n]);
    // z[r][c] = Z[r + n c]; start from the full symmetric matrix (upper triangle of `a`).
    let mut norm2 = 0.0;
    for c in 0..n {
        for r in 0..c {
            let x = A[r + n * c];
            Z[r + n * c] = x;
            Z[c + n * r] = x;
            norm2 += 2.0 * x * x;
        }
        let x = A[c + n * c];
        Z[c + n * c] = x;
        norm2 += x * x;
    }
    // Off-diagonal entries below this are dropped: they change no eigenvalue beyond the
    // backward error of the method, and it stops the iteration from polishing the
    // numerically zero block of a rank-deficient Phi_i (as the Jacobi solver does).
    let negligible = f64::EPSILON * 0.5 * norm2.sqrt();
    // The sub-diagonal `e` lives in the first column of `a` (free once copied).
    let e = &mut A[0..n];
    tridiagonalize(n, Z, d, e);
    tridiagonal_ql(n, Z, d, e, negligible)
}

/// Householder reduction of the symmetric `z` (n x n, column-major) to tridiagonal form
/// `Q^T z Q = T`: `d` gets the diagonal of T, `e[i]` its sub-diagonal `T[i, i-1]` (`e[0] = 0`),
/// and `z` is overwritten by `Q`. Row i, left of the diagonal, is annihilated for
/// `i = n-1 .. 1` by the reflector `I - u u^T / h`.
#[inline(always)]
fn tridiagonalize(n: usize, Z: &mut [f64], d: &mut [f64], e: &mut [f64]) {
    assert!(Z.len() == n * n && d.len() >= n && e.len() >= n, "tridiagonalize: shapes");
    // SAFETY: every index below is a (row, column) pair < n, or an index < n into d and e,
    // within the lengths asserted above.
    macro_rules! Z {
        ($r:expr, $c:expr) => {
            *Z.get_unchecked_mut($r + n * ($c))
        };
    }
    macro_rules! d {
        ($i:expr) => {
            *d.get_unchecked_mut($i)
        };
    }
    macro_rules! e {
        ($i:expr) => {
            *e.get_unchecked_mut($i)
        };
    }
    unsafe {
        for i in (1..n).rev() {
            let l = i - 1;
            let mut h = 0.0;
            if l > 0 {
                let scale: f64 = (0..i).map(|k| Z!(i, k).abs()).sum();
                if scale == 0.0 {
                    e!(i) = Z!(i, l);
                } else {
                    for k in 0..i {
                        Z!(i, k) /= scale;
                        h += Z!(i, k) * Z!(i, k);
                    }
                    let f = Z!(i, l);
                    let g = if f >= 0.0 { -h.sqrt() } else { h.sqrt() };
                    e!(i) = scale * g;
                    h -= f * g;
                    Z!(i, l) = f - g;
                    // p = A u / h into e[0..i], and K = u^T p / (2 h).
                    let mut f = 0.0;
                    for j in 0..i {
                        Z!(j, i) = Z!(i, j) / h;
                        let mut g = 0.0;
                        for k in 0..=j {
                            g += Z!(j, k) * Z!(i, k);
                        }
                        for k in (j + 1)..i {
                            g += Z!(k, j) * Z!(i, k);
                        }
                        e!(j) = g / h;
                        f += e!(j) * Z!(i, j);
                    }
                    let hh = f / (h + h);
                    // A <- A - q u^T - u q^T with q = p - K u (lower triangle).
                    for j in 0..i {
                        let f = Z!(i, j);
                        let g = e!(j) - hh * f;
                        e!(j) = g;
                        for k in 0..=j {
                            Z!(j, k) -= f * e!(k) + g * Z!(i, k);
                        }
                    }
                }
            } else {
                e!(i) = Z!(i, l);
            }
            d!(i) = h;
        }
        d!(0) = 0.0;
        e!(0) = 0.0;
        // Accumulate Q = P_1 ... P_{n-1} in place; the reflector of row i is stored in row i
        // (u) and column i (u / h).
        for i in 0..n {
            if d!(i) != 0.0 {
                for j in 0..i {
                    let mut g = 0.0;
                    for k in 0..i {
                        g += Z!(i, k) * Z!(k, j);
                    }
                    for k in 0..i {
                        Z!(k, j) -= g * Z!(k, i);
                    }
                }
            }
            d!(i) = Z!(i, i);
            Z!(i, i) = 1.0;
            for j in 0..i {
                Z!(j, i) = 0.0;
                Z!(i, j) = 0.0;
            }
        }
    }
}

/// Implicit QL with Wilkinson shifts on the tridiagonal `(d, e)` (`e[i] = T[i, i-1]`),
/// applying every rotation to the columns of `z`: on return `d` holds the eigenvalues and the
/// columns of `z` the eigenvectors. An off-diagonal entry is zero once it is below
/// `f64::EPSILON` times its two diagonal neighbours, or below `negligible`. The rotation
/// lengths are plain `sqrt(f^2 + g^2)`, not `hypot` (a library call that costs more than the
/// rotation): the entries of `Phi_i` are inverse masses and inertias, far from the 1e154 at
/// which the squares would overflow, and an underflow to zero is the deflation case below.
#[inline(always)]
fn tridiagonal_ql(n: usize, Z: &mut [f64], d: &mut [f64], e: &mut [f64], negligible: f64) -> usize {
    let z = |r: usize, c: usize| r + n * c;
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut iterations = 0;
    for l in 0..n {
        let mut iter = 0;
        loop {
            // The first negligible e[m], m >= l, splits off the block l..=m.
            let mut m = l;
            while m + 1 < n {
                let dd = d[m].abs() + d[m + 1].abs();
                if e[m].abs() <= f64::EPSILON * dd || e[m].abs() <= negligible {
                    break;
                }
                m += 1;
            }
            if m == l || iter == 60 {
                break;
            }
            iter += 1;
            iterations += 1;
            // Wilkinson shift from the leading 2x2 of the block.
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = (g * g + 1.0).sqrt();
            g = d[m] - d[l] + e[l] / (g + if g >= 0.0 { r } else { -r });
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut deflated = false;
            for i in (l..m).rev() {
                let f = s * e[i];
                let b = c * e[i];
                r = (f * f + g * g).sqrt();
                e[i + 1] = r;
                if r == 0.0 {
                    // Underflow: the block splits at i + 1.
                    d[i + 1] -= p;
                    e[m] = 0.0;
                    deflated = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                // SAFETY: i + 1 < m < n and k < n index within the n * n slice.
                let (ci, cj) = (z(0, i), z(0, i + 1));
                for k in 0..n {
                    unsafe {
                        let f = *Z.get_unchecked(cj + k);
                        let x = *Z.get_unchecked(ci + k);
                        *Z.get_unchecked_mut(cj + k) = s * x + c * f;
                        *Z.get_unchecked_mut(ci + k) = c * x - s * f;
                    }
                }
            }
            if deflated {
                continue;
            }
            d[l] -= p;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    iterations
}

/// Decomposes the symmetric `a` (overwritten) into `a = v diag(w) v^T` by cyclic Jacobi.
/// `v` must be `n x n`, `w` length `n`. Eigenvalues are not sorted. Only the upper triangle
/// of `a` is read, and `a` is left in an unspecified state.
///
/// Cyclic Jacobi with the rotation and the thresholds of the classic formulation (Rutishauser
/// 1971; Press et al., "Numerical Recipes", sec. 11.1): each rotation updates the two
/// diagonal entries in closed form and only the off-diagonal entries of rows/columns `p` and
/// `q`; in the first sweeps, small entries are skipped, and later an entry is zeroed when it
/// no longer changes either diagonal entry in floating point.
pub fn cyclic_jacobi(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, w: &mut DVector<f64>) -> usize {
    let n = a.nrows();
    v.fill_with_identity();
    let A = a.as_mut_slice(); // column-major: A[r + n c]
    let V = v.as_mut_slice();
    let W = w.as_mut_slice();
    assert!(A.len() == n * n && V.len() == n * n && W.len() >= n, "cyclic_jacobi: shapes");
    let mut norm2 = 0.0;
    for c in 0..n {
        W[c] = A[c + n * c];
        norm2 += W[c] * W[c];
        for r in 0..c {
            norm2 += 2.0 * A[r + n * c] * A[r + n * c];
        }
    }
    // An entry below f64::EPSILON |A|_F changes no eigenvalue beyond the backward error of any
    // symmetric eigensolver, so it is dropped; this stops the sweeps from polishing the
    // numerically zero block of a rank-deficient Phi_i.
    let negligible = f64::EPSILON * 0.5 * norm2.sqrt();
    let mut sweeps = 0;
    for sweep in 0..64 {
        sweeps = sweep;
        let mut off = 0.0;
        for q in 1..n {
            for p in 0..q {
                off += A[p + n * q].abs();
            }
        }
        if off == 0.0 {
            break;
        }
        let skip_below = if sweep < 3 { 0.2 * off / (n * n) as f64 } else { 0.0 };
        for q in 1..n {
            for p in 0..q {
                let apq = A[p + n * q];
                let g = 100.0 * apq.abs();
                if apq.abs() <= negligible
                    || (sweep > 3 && W[p].abs() + g == W[p].abs() && W[q].abs() + g == W[q].abs())
                {
                    A[p + n * q] = 0.0;
                    continue;
                }
                if apq.abs() <= skip_below || apq == 0.0 {
                    continue;
                }
                let h = W[q] - W[p];
                let t = if h.abs() + g == h.abs() {
                    apq / h
                } else {
                    let theta = 0.5 * h / apq;
                    let t = 1.0 / (theta.abs() + (1.0 + theta * theta).sqrt());
                    if theta < 0.0 {
                        -t
                    } else {
                        t
                    }
                };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                let tau = s / (1.0 + c);
                let dh = t * apq;
                W[p] -= dh;
                W[q] += dh;
                A[p + n * q] = 0.0;
                // Only the upper triangle (row < column) is kept up to date.
                // SAFETY: p < q < n and k < n index within the n * n slices (asserted above).
                unsafe {
                    let rot = |x: f64, y: f64| (x - s * (y + x * tau), y + s * (x - y * tau));
                    for k in 0..p {
                        let (x, y) = rot(*A.get_unchecked(k + n * p), *A.get_unchecked(k + n * q));
                        *A.get_unchecked_mut(k + n * p) = x;
                        *A.get_unchecked_mut(k + n * q) = y;
                    }
                    for k in (p + 1)..q {
                        let (x, y) = rot(*A.get_unchecked(p + n * k), *A.get_unchecked(k + n * q));
                        *A.get_unchecked_mut(p + n * k) = x;
                        *A.get_unchecked_mut(k + n * q) = y;
                    }
                    for k in (q + 1)..n {
                        let (x, y) = rot(*A.get_unchecked(p + n * k), *A.get_unchecked(q + n * k));
                        *A.get_unchecked_mut(p + n * k) = x;
                        *A.get_unchecked_mut(q + n * k) = y;
                    }
                    for k in 0..n {
                        let vkp = *V.get_unchecked(k + n * p);
                        let vkq = *V.get_unchecked(k + n * q);
                        *V.get_unchecked_mut(k + n * p) = vkp - s * (vkq + vkp * tau);
                        *V.get_unchecked_mut(k + n * q) = vkq + s * (vkp - vkq * tau);
                    }
                }
            }
        }
    }
    sweeps
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SymmetricEigen;

    /// A deterministic pseudo-random stream in [-1, 1).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// A random orthogonal n x n matrix: the Q of the QR factorisation (nalgebra) of a random
    /// matrix.
    fn orthogonal(rng: &mut Lcg, n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |_, _| rng.next()).qr().q()
    }

    /// `Q diag(lambda) Q^T` with a random orthogonal `Q`.
    fn with_spectrum(rng: &mut Lcg, lambda: &[f64]) -> DMatrix<f64> {
        let q = orthogonal(rng, lambda.len());
        let a = &q * DMatrix::from_diagonal(&DVector::from_column_slice(lambda)) * q.transpose();
        (&a + a.transpose()) * 0.5
    }

    fn sorted(w: &DVector<f64>) -> Vec<f64> {
        let mut s: Vec<f64> = w.iter().copied().collect();
        s.sort_by(|a, b| b.partial_cmp(a).unwrap());
        s
    }

    /// `A V = V diag(w)` and `V^T V = I`, relative to |A|.
    fn check(
        a0: &DMatrix<f64>,
        solver: fn(&mut DMatrix<f64>, &mut DMatrix<f64>, &mut DVector<f64>) -> usize,
    ) -> DVector<f64> {
        let n = a0.nrows();
        // Only the upper triangle may be read: poison the lower one.
        let mut a = a0.clone();
        for c in 0..n {
            for r in (c + 1)..n {
                a[(r, c)] = f64::NAN;
            }
        }
        let mut v = DMatrix::zeros(n, n);
        let mut w = DVector::zeros(n);
        solver(&mut a, &mut v, &mut w);
        let scale = a0.norm().max(f64::MIN_POSITIVE);
        let res = a0 * &v - &v * DMatrix::from_diagonal(&w);
        assert!(res.norm() <= 1e-12 * scale, "n {n}: |A V - V W| = {:e}, |A| = {scale:e}", res.norm());
        let orth = v.transpose() * &v - DMatrix::identity(n, n);
        assert!(orth.norm() <= 1e-12, "n {n}: |V^T V - I| = {:e}", orth.norm());
        w
    }

    #[test]
    fn eigenpairs_of_random_spd_and_rank_deficient_matrices() {
        let mut rng = Lcg(11);
        for trial in 0..200 {
            let n = 1 + trial % 8;
            // SPD, or B B^T with B n x k (rank k < n), at the magnitudes of Phi_i.
            let k = if trial % 3 == 0 { n } else { (trial / 3) % n };
            let b = DMatrix::from_fn(n, k, |_, _| rng.next());
            let ridge = if k == n { 1e-3 } else { 0.0 };
            let a0 = (&b * b.transpose() + DMatrix::identity(n, n) * ridge) * 1e-2;
            let a0 = (&a0 + a0.transpose()) * 0.5;
            let w = check(&a0, symmetric_eigen);
            // Against an independent solver (nalgebra's) and the Jacobi one.
            let want = sorted(&SymmetricEigen::new(a0.clone()).eigenvalues);
            let jac = sorted(&check(&a0, cyclic_jacobi));
            for ((x, y), z) in sorted(&w).iter().zip(&want).zip(&jac) {
                assert!(
                    (x - y).abs() <= 1e-14 * a0.norm() && (x - z).abs() <= 1e-14 * a0.norm(),
                    "{x} {y} {z}"
                );
            }
        }
    }

    #[test]
    fn known_spectra_with_repeated_and_zero_eigenvalues() {
        let mut rng = Lcg(5);
        let spectra: [&[f64]; 6] = [
            &[3.0, 2.0, 1.0, 0.5, 0.25, 0.125],
            &[1.0, 1.0, 1.0, 1e-3, 0.0, 0.0],
            &[2.0, 1e-9, 1e-9, 0.0, 0.0, 0.0, 0.0, 0.0],
            &[5.0, -1.0, 4.0, 4.0, 0.0, 2.0, 2.0, 1e-12],
            &[0.0; 6],
            &[7.0],
        ];
        for lambda in spectra {
            let a0 = with_spectrum(&mut rng, lambda);
            let got = sorted(&check(&a0, symmetric_eigen));
            let mut want = lambda.to_vec();
            want.sort_by(|a, b| b.partial_cmp(a).unwrap());
            let top = want.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1.0);
            for (x, y) in got.iter().zip(&want) {
                assert!((x - y).abs() <= 1e-14 * top, "{lambda:?}: {got:?}");
            }
        }
    }

    #[test]
    fn diagonal_and_tridiagonal_inputs() {
        // Already diagonal: no iteration, exact eigenvalues, V = identity up to order.
        let a0 = DMatrix::from_diagonal(&DVector::from_column_slice(&[4.0, -2.0, 0.0, 1e-300, 3.0, 3.0]));
        let mut a = a0.clone();
        let (mut v, mut w) = (DMatrix::zeros(6, 6), DVector::zeros(6));
        assert_eq!(symmetric_eigen(&mut a, &mut v, &mut w), 0);
        assert_eq!(sorted(&w), vec![4.0, 3.0, 3.0, 1e-300, 0.0, -2.0]);
        // The 1-2-1 matrix of order n: eigenvalues 2 - 2 cos(k pi / (n + 1)).
        let n = 8;
        let t = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.0
            } else if i.abs_diff(j) == 1 {
                -1.0
            } else {
                0.0
            }
        });
        let got = sorted(&check(&t, symmetric_eigen));
        for (k, x) in got.iter().rev().enumerate() {
            let want = 2.0 - 2.0 * ((k + 1) as f64 * std::f64::consts::PI / (n + 1) as f64).cos();
            assert!((x - want).abs() < 1e-14, "{k}: {x} vs {want}");
        }
    }

    #[test]
    fn jacobi_reconstructs_a_random_symmetric_matrix() {
        let n = 7;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let a0 = &b * b.transpose() * 1e-3 + DMatrix::from_diagonal_element(n, n, 1e-9);
        let mut a = a0.clone();
        let mut v = DMatrix::zeros(n, n);
        let mut w = DVector::zeros(n);
        cyclic_jacobi(&mut a, &mut v, &mut w);
        let rec = &v * DMatrix::from_diagonal(&w) * v.transpose();
        assert!((rec - &a0).norm() < 1e-15);
        assert!((v.transpose() * &v - DMatrix::identity(n, n)).norm() < 1e-13);
    }
}
