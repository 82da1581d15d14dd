//! Forward and inverse dynamics of eq. (1b), the configuration rate of eqs. (1a)/(2) and the
//! kinetic energy. Forward dynamics factors `M` by an in-place Cholesky decomposition into
//! preallocated storage (no allocation) and solves `M zeta_dot = tau - n`.
use crate::algorithms::{crba, forward_kinematics, rnea, rnea_in, Terms};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::hydro::current::Flow;
use crate::model::Model;
use crate::spatial::{quat_to_rot, unit_quat};
use nalgebra::DMatrix;

/// Lower Cholesky factor of `data.M` into `data.L`. Fails if `M` is not positive definite.
pub fn factor_mass_matrix(data: &mut Data) -> Result<()> {
    debug_assert!(
        data.M.is_square() && data.L.shape() == data.M.shape(),
        "factor_mass_matrix: M, L must be n x n"
    );
    cholesky_in_place(&data.M, &mut data.L)
}

/// `A = L L^T` for a symmetric positive definite `A` (only its lower triangle is read); the
/// strict upper triangle of `L` is set to zero.
///
/// The Cholesky-Crout (dot-product) form, Golub and Van Loan, Matrix Computations (4th ed.,
/// 2013), sec. 4.2.5: `L[i, j] = (A[i, j] - sum_{k<j} L[i, k] L[j, k]) / L[j, j]`, with the
/// diagonal the square root of the same expression for `i = j`. Rows are taken four (then
/// two) at a time (`L[i, k]`, `L[i+1, k]`, ... are adjacent in the column-major storage and
/// share `L[j, k]`),
/// and every entry subtracts its products in the order `k = 0, 1, ..., j-1`.
pub(crate) fn cholesky_in_place(A: &DMatrix<f64>, L: &mut DMatrix<f64>) -> Result<()> {
    let n = A.nrows();
    let a = A.as_slice();
    let l = L.as_mut_slice();
    assert!(a.len() == n * n && l.len() == n * n, "cholesky: A and L must be n x n");
    let at = |r: usize, c: usize| r + n * c;
    for j in 0..n {
        // SAFETY (every access below): r, c < n, so r + n c < n * n = a.len() = l.len().
        unsafe {
            let mut i = j;
            while i + 3 < n {
                let mut s = [0.0; 4];
                for (r, sr) in s.iter_mut().enumerate() {
                    *sr = *a.get_unchecked(at(i + r, j));
                }
                for k in 0..j {
                    let c = *l.get_unchecked(at(j, k));
                    for (r, sr) in s.iter_mut().enumerate() {
                        *sr -= *l.get_unchecked(at(i + r, k)) * c;
                    }
                }
                for (r, sr) in s.iter().enumerate() {
                    *l.get_unchecked_mut(at(i + r, j)) = *sr;
                }
                i += 4;
            }
            while i + 1 < n {
                let (mut s0, mut s1) = (*a.get_unchecked(at(i, j)), *a.get_unchecked(at(i + 1, j)));
                for k in 0..j {
                    let c = *l.get_unchecked(at(j, k));
                    s0 -= *l.get_unchecked(at(i, k)) * c;
                    s1 -= *l.get_unchecked(at(i + 1, k)) * c;
                }
                *l.get_unchecked_mut(at(i, j)) = s0;
                *l.get_unchecked_mut(at(i + 1, j)) = s1;
                i += 2;
            }
            if i < n {
                let mut s = *a.get_unchecked(at(i, j));
                for k in 0..j {
                    s -= *l.get_unchecked(at(i, k)) * *l.get_unchecked(at(j, k));
                }
                *l.get_unchecked_mut(at(i, j)) = s;
            }
            let d = *l.get_unchecked(at(j, j));
            if !(d > 0.0) {
                return Err(Error::Numerical(format!(
                    "mass matrix is not positive definite (pivot {j} = {d:e})"
                )));
            }
            let d = d.sqrt();
            *l.get_unchecked_mut(at(j, j)) = d;
            for i in (j + 1)..n {
                *l.get_unchecked_mut(at(i, j)) /= d;
            }
            for i in 0..j {
                *l.get_unchecked_mut(at(i, j)) = 0.0;
            }
        }
    }
    Ok(())
}

/// Solves `L L^T x = b` in place: forward substitution `y_i = (b_i - sum_{k<i} L[i, k] y_k)
/// / L[i, i]`, then back substitution `x_i = (y_i - sum_{k>i} L[k, i] x_k) / L[i, i]`.
pub fn solve_mass_matrix(L: &DMatrix<f64>, x: &mut [f64]) {
    let n = L.nrows();
    let l = L.as_slice();
    assert!(l.len() == n * n && x.len() >= n, "solve_mass_matrix: L must be n x n, x of length n");
    let at = |r: usize, c: usize| r + n * c;
    forward_substitution(l, n, x, 0);
    // SAFETY (every access below): r, c, i, k < n.
    unsafe {
        for i in (0..n).rev() {
            let mut s = *x.get_unchecked(i);
            for k in (i + 1)..n {
                s -= *l.get_unchecked(at(k, i)) * *x.get_unchecked(k);
            }
            *x.get_unchecked_mut(i) = s / *l.get_unchecked(at(i, i));
        }
    }
}

/// `x[i] = (x[i] - sum_{k=j}^{i-1} L[i, k] x[k]) / L[i, i]` for `i = j, ..., n-1` in place
/// (`L y = x` on rows `j..n`, the rows above taken as zero). Two rows at a time: `L[i, k]`
/// and `L[i+1, k]` are adjacent in the column-major `l` and share `x[k]`; row `i+1` then
/// adds its `k = i` term, so every row still sums in the order `k = j, j+1, ...`.
#[inline]
fn forward_substitution(l: &[f64], n: usize, x: &mut [f64], j: usize) {
    assert!(l.len() == n * n && x.len() >= n && j <= n, "forward_substitution: shapes");
    let at = |r: usize, c: usize| r + n * c;
    // SAFETY (every access below): j <= k <= i + 1 < n, so every index is below n or n * n.
    unsafe {
        let mut i = j;
        while i + 1 < n {
            let (mut s0, mut s1) = (*x.get_unchecked(i), *x.get_unchecked(i + 1));
            for k in j..i {
                let xk = *x.get_unchecked(k);
                s0 -= *l.get_unchecked(at(i, k)) * xk;
                s1 -= *l.get_unchecked(at(i + 1, k)) * xk;
            }
            let x0 = s0 / *l.get_unchecked(at(i, i));
            *x.get_unchecked_mut(i) = x0;
            s1 -= *l.get_unchecked(at(i + 1, i)) * x0;
            *x.get_unchecked_mut(i + 1) = s1 / *l.get_unchecked(at(i + 1, i + 1));
            i += 2;
        }
        if i < n {
            let mut s = *x.get_unchecked(i);
            for k in j..i {
                s -= *l.get_unchecked(at(i, k)) * *x.get_unchecked(k);
            }
            *x.get_unchecked_mut(i) = s / *l.get_unchecked(at(i, i));
        }
    }
}

/// `M^-1 = L^-T L^-1` from the Cholesky factor (LAPACK's `dpotri`: the triangular inverse,
/// `dtrtri`, then the symmetric product on one triangle, `dlauum`): n^3/3 multiply-adds,
/// against n^3 for n solves. `Linv` receives `L^-1` (strict upper triangle zero); `out` the
/// full `M^-1`, both triangles written from the same number, so it is exactly symmetric.
pub fn inverse_from_cholesky(L: &DMatrix<f64>, Linv: &mut DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = L.nrows();
    let l = L.as_slice();
    let li = Linv.as_mut_slice();
    assert!(
        l.len() == n * n && li.len() == n * n && out.len() == n * n,
        "inverse_from_cholesky: L, Linv and out must be n x n"
    );
    let at = |r: usize, c: usize| r + n * c;
    li.fill(0.0);
    // SAFETY (every access below): r, c < n, so r + n c < n * n.
    unsafe {
        // Column j of L^-1 by forward substitution on e_j:
        // Linv[i, j] = -(sum_{k=j}^{i-1} L[i, k] Linv[k, j]) / L[i, i] for i > j.
        // (The running difference 0 - a - b - ... is -(a + b + ...) to the bit.)
        for j in 0..n {
            let col = &mut li[n * j..n * (j + 1)];
            col[j] = 1.0;
            forward_substitution(l, n, col, j);
        }
        // Minv[i, j] = sum_{k >= j} Linv[k, i] Linv[k, j] (i <= j; Linv lower, so k >= j),
        // four (then two) i at a time (they share Linv[k, j]).
        let o = out.as_mut_slice();
        for j in 0..n {
            let mut i = 0;
            while i + 3 <= j {
                let mut v = [0.0; 4];
                for k in j..n {
                    let c = *li.get_unchecked(at(k, j));
                    for (t, vt) in v.iter_mut().enumerate() {
                        *vt += *li.get_unchecked(at(k, i + t)) * c;
                    }
                }
                for (t, &vt) in v.iter().enumerate() {
                    *o.get_unchecked_mut(at(i + t, j)) = vt;
                    *o.get_unchecked_mut(at(j, i + t)) = vt;
                }
                i += 4;
            }
            while i < j {
                let (mut v0, mut v1) = (0.0, 0.0);
                for k in j..n {
                    let c = *li.get_unchecked(at(k, j));
                    v0 += *li.get_unchecked(at(k, i)) * c;
                    v1 += *li.get_unchecked(at(k, i + 1)) * c;
                }
                *o.get_unchecked_mut(at(i, j)) = v0;
                *o.get_unchecked_mut(at(j, i)) = v0;
                *o.get_unchecked_mut(at(i + 1, j)) = v1;
                *o.get_unchecked_mut(at(j, i + 1)) = v1;
                i += 2;
            }
            if i == j {
                let mut v = 0.0;
                for k in j..n {
                    let c = *li.get_unchecked(at(k, j));
                    v += c * c;
                }
                *o.get_unchecked_mut(at(j, j)) = v;
            }
        }
    }
}

/// `zeta_dot = M^-1 (tau - n)` into `out`.
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    xi: &[f64],
    zeta: &[f64],
    tau: &[f64],
    out: &mut [f64],
) -> Result<()> {
    forward_dynamics_in(model, data, xi, zeta, tau, None, out)
}

/// [`forward_dynamics`] in a sea current `flow`: `n` is then the bias of `rnea_in` (the
/// added-mass and damping terms on the relative velocity, and the current's own wrench).
pub fn forward_dynamics_in(
    model: &Model,
    data: &mut Data,
    xi: &[f64],
    zeta: &[f64],
    tau: &[f64],
    flow: Option<&Flow>,
    out: &mut [f64],
) -> Result<()> {
    debug_assert!(
        xi.len() == model.nq && zeta.len() == model.nv && tau.len() == model.nv && out.len() == model.nv,
        "forward_dynamics: xi must have nq entries, zeta, tau and out nv"
    );
    forward_kinematics(model, data, xi);
    crba(model, data);
    factor_mass_matrix(data)?;
    // n into `out`, then `out = tau - n` in place (the same subtraction, element by element).
    rnea_in(model, data, zeta, None, Terms::ALL, flow, out);
    for i in 0..model.nv {
        out[i] = tau[i] - out[i];
    }
    solve_mass_matrix(&data.L, out);
    Ok(())
}

/// `tau = M zeta_dot + n` into `out`.
pub fn inverse_dynamics(
    model: &Model,
    data: &mut Data,
    xi: &[f64],
    zeta: &[f64],
    zeta_dot: &[f64],
    out: &mut [f64],
) {
    debug_assert!(
        zeta.len() == model.nv && zeta_dot.len() == model.nv && out.len() == model.nv,
        "inverse_dynamics: zeta, zeta_dot, out must have nv entries"
    );
    forward_kinematics(model, data, xi);
    rnea(model, data, zeta, Some(zeta_dot), Terms::ALL, out);
}

/// `xi_dot = J_xi(q) zeta` (eqs. 1a, 2): `[R_IB v; T_q(q) w; theta_dot]`.
pub fn configuration_rate(model: &Model, xi: &[f64], zeta: &[f64], out: &mut [f64]) {
    debug_assert!(
        xi.len() == model.nq && zeta.len() == model.nv && out.len() == model.nq,
        "configuration_rate: xi, out must have nq entries, zeta nv"
    );
    let q = &unit_quat(&xi[3..7]);
    let R = quat_to_rot(q);
    let v = R * nalgebra::Vector3::new(zeta[0], zeta[1], zeta[2]);
    out[0..3].copy_from_slice(v.as_slice());
    let (eta, e1, e2, e3) = (q[0], q[1], q[2], q[3]);
    let (w1, w2, w3) = (zeta[3], zeta[4], zeta[5]);
    // T_q = 1/2 [-e^T; eta I + S(e)]
    out[3] = 0.5 * (-e1 * w1 - e2 * w2 - e3 * w3);
    out[4] = 0.5 * (eta * w1 - e3 * w2 + e2 * w3);
    out[5] = 0.5 * (e3 * w1 + eta * w2 - e1 * w3);
    out[6] = 0.5 * (-e2 * w1 + e1 * w2 + eta * w3);
    let n = model.n_joints;
    out[Model::idx_q(0)..Model::idx_q(n)].copy_from_slice(&zeta[Model::idx_v(0)..Model::idx_v(n)]);
}

/// `1/2 zeta^T M zeta`, summed link by link as `1/2 V_i^T M_i V_i`.
pub fn kinetic_energy(model: &Model, data: &mut Data, xi: &[f64], zeta: &[f64]) -> f64 {
    debug_assert!(
        xi.len() == model.nq && zeta.len() == model.nv,
        "kinetic_energy: xi must have nq entries, zeta nv"
    );
    forward_kinematics(model, data, xi);
    crate::algorithms::forward_velocity(model, data, zeta);
    (0..model.n_links()).map(|i| 0.5 * data.V[i].dot(&(model.links[i].inertia * data.V[i]))).sum()
}
