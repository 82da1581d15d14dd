//! `Data`: all scratch space of the algorithms, made once from a `Model`. Every field is
//! sized at construction; the algorithms only overwrite it, so the hot path never allocates.
use crate::model::Model;
use crate::spatial::{Xform, M6, V6};
use nalgebra::DMatrix;

#[derive(Clone, Debug)]
pub struct Data {
    /// `X_P[i]`: pose of link i in its parent (i >= 1); `X_P[0]` is the base in the inertial frame.
    pub X_P: Vec<Xform>,
    /// `X_I[i]`: pose of link i in the inertial frame.
    pub X_I: Vec<Xform>,
    /// `V[i]`: body velocity `[v; w]` of link i at its origin, link axes.
    pub V: Vec<V6>,
    /// `a[i]`: body spatial acceleration of link i, link axes.
    pub a: Vec<V6>,
    /// `f[i]`: wrench transmitted to link i through its joint (RNEA), link axes.
    pub f: Vec<V6>,
    /// `Ic[i]`: composite inertia of the subtree rooted at i (CRBA), link axes; only its upper
    /// triangle is kept up to date (the lower one is scratch).
    pub Ic: Vec<M6>,
    /// `M`: generalized inertia, nv x nv.
    pub M: DMatrix<f64>,
    /// Lower Cholesky factor of `M` (valid after `factor_mass_matrix`).
    pub L: DMatrix<f64>,
    /// Integrator scratch: `6 (nq + nv) + nv^2` numbers (RK4 stages and the trial state; ROS2's
    /// `M` and stages).
    pub integ: Vec<f64>,
    /// `K_i = d(D_i(nu_r) nu_r)/d nu_r` per link (6 x 6, link axes; zero without damping),
    /// then their composites (`damping_derivative`).
    pub Kd: Vec<M6>,
    /// `H = dD(zeta) zeta/d zeta = -dQ/dzeta`, nv x nv, the generalized damping derivative;
    /// the `Rosenbrock2` step leaves the Cholesky factor of its `M + gamma h H` there.
    pub H: DMatrix<f64>,
}

impl Data {
    pub fn new(model: &Model) -> Data {
        let nb = model.n_links();
        let nv = model.nv;
        Data {
            X_P: vec![Xform::default(); nb],
            X_I: vec![Xform::default(); nb],
            V: vec![V6::zeros(); nb],
            a: vec![V6::zeros(); nb],
            f: vec![V6::zeros(); nb],
            Ic: vec![M6::zeros(); nb],
            M: DMatrix::zeros(nv, nv),
            L: DMatrix::zeros(nv, nv),
            integ: vec![0.0; 6 * (model.nq + nv) + nv * nv],
            Kd: vec![M6::zeros(); nb],
            H: DMatrix::zeros(nv, nv),
        }
    }
}
