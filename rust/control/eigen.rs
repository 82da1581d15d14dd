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
    let A = a.as_mut_slice(); // column-major: A[r + n c]
    let V = v.as_mut_slice();
    let fro2: f64 = A.iter().map(|x| x * x).sum();
    // Stop when the off-diagonal mass is below (1e-16 |A|_F)^2: further rotations change
    // the eigenvalues by less than rounding.
    let tol2 = fro2 * 1e-32;
    for _sweep in 0..64 {
        let mut off = 0.0;
        for q in 1..n {
            for p in 0..q {
                off += A[p + n * q] * A[p + n * q];
            }
        }
        if off <= tol2 || off == 0.0 {
            break;
        }
        for q in 1..n {
            for p in 0..q {
                let apq = A[p + n * q];
                if apq * apq <= tol2 * 1e-4 {
                    continue;
                }
                let app = A[p + n * p];
                let aqq = A[q + n * q];
                // Rotation that annihilates a[p][q] (Golub & Van Loan, Alg. 8.5.1).
                let theta = (aqq - app) / (2.0 * apq);
                let t = if theta == 0.0 { 1.0 } else { theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt()) };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // columns p and q
                for k in 0..n {
                    let akp = A[k + n * p];
                    let akq = A[k + n * q];
                    A[k + n * p] = c * akp - s * akq;
                    A[k + n * q] = s * akp + c * akq;
                }
                // rows p and q
                for k in 0..n {
                    let apk = A[p + n * k];
                    let aqk = A[q + n * k];
                    A[p + n * k] = c * apk - s * aqk;
                    A[q + n * k] = s * apk + c * aqk;
                }
                A[p + n * q] = 0.0;
                A[q + n * p] = 0.0;
                for k in 0..n {
                    let vkp = V[k + n * p];
                    let vkq = V[k + n * q];
                    V[k + n * p] = c * vkp - s * vkq;
                    V[k + n * q] = s * vkp + c * vkq;
                }
            }
        }
    }
    for i in 0..n {
        w[i] = A[i + n * i];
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
