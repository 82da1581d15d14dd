//! Symmetric eigen-decomposition by cyclic Jacobi rotations, in place on preallocated
//! storage (no allocation), for the small task-space matrices `J_i M^-1 N_i J_i^T` of
//! Remark 1. Jacobi is accurate to working precision for symmetric matrices, including the
//! tiny eigenvalues whose thresholding decides `m_i`.
use nalgebra::{DMatrix, DVector};

/// Decomposes the symmetric `a` (overwritten) into `a = v diag(w) v^T`.
/// `v` must be `n x n`, `w` length `n`. Eigenvalues are not sorted.
pub fn jacobi_eigen(a: &mut DMatrix<f64>, v: &mut DMatrix<f64>, w: &mut DVector<f64>) {
    let n = a.nrows();
    v.fill_with_identity();
    let scale: f64 = (0..n).map(|i| a[(i, i)].abs()).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    for _sweep in 0..64 {
        let mut off = 0.0;
        for p in 0..n {
            for q in (p + 1)..n {
                off += a[(p, q)] * a[(p, q)];
            }
        }
        if off.sqrt() <= 1e-17 * scale {
            break;
        }
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[(p, q)];
                if apq == 0.0 {
                    continue;
                }
                let app = a[(p, p)];
                let aqq = a[(q, q)];
                // Rotation that annihilates a[p][q] (Golub & Van Loan, Alg. 8.5.1).
                let theta = (aqq - app) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let akp = a[(k, p)];
                    let akq = a[(k, q)];
                    a[(k, p)] = c * akp - s * akq;
                    a[(k, q)] = s * akp + c * akq;
                }
                for k in 0..n {
                    let apk = a[(p, k)];
                    let aqk = a[(q, k)];
                    a[(p, k)] = c * apk - s * aqk;
                    a[(q, k)] = s * apk + c * aqk;
                }
                a[(p, q)] = 0.0;
                a[(q, p)] = 0.0;
                for k in 0..n {
                    let vkp = v[(k, p)];
                    let vkq = v[(k, q)];
                    v[(k, p)] = c * vkp - s * vkq;
                    v[(k, q)] = s * vkp + c * vkq;
                }
            }
        }
    }
    for i in 0..n {
        w[i] = a[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn reconstructs_a_random_symmetric_matrix() {
        let n = 7;
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) as f64 * 0.37).sin());
        let a0 = &b * b.transpose() * 1e-3 + DMatrix::from_diagonal_element(n, n, 1e-9);
        let mut a = a0.clone();
        let mut v = DMatrix::zeros(n, n);
        let mut w = DVector::zeros(n);
        jacobi_eigen(&mut a, &mut v, &mut w);
        let rec = &v * DMatrix::from_diagonal(&w) * v.transpose();
        assert!((rec - &a0).norm() < 1e-15);
        assert!((v.transpose() * &v - DMatrix::identity(n, n)).norm() < 1e-13);
    }
}
