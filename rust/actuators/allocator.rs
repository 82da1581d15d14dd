//! Thruster allocation as box-constrained weighted least squares:
//!
//! `min_u ||W^(1/2) (A(xi) u - tau)||^2 + rho ||u||^2` subject to `lower <= u <= upper`,
//!
//! with `A = [B(xi), S^T]` (thrusters, then joint motors), `W = diag(weights)` over the `nv`
//! rows of `tau`, and `rho` the regularization. It is the constrained form of the
//! generalized-inverse allocation of Fossen ("Handbook of Marine Craft Hydrodynamics and
//! Motion Control", 2011, sec. 11.2.3); written as the stacked least-squares problem
//! `[W^(1/2) A; sqrt(rho) I] u ~ [W^(1/2) tau; 0]`, it is solved by [`Bvls`].
use super::bvls::{Bvls, BvlsInfo};
use crate::algorithms::actuation_matrix;
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Debug)]
pub struct Allocator {
    /// Row weights of `tau` (nv), all positive.
    pub weights: Vec<f64>,
    pub regularization: f64,
    /// Actuator bounds (n_actuators), from the model.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    sqrt_w: Vec<f64>,
}

/// Scratch and results of one allocation. Shapes: `nv`, `na` actuators.
#[derive(Clone, Debug)]
pub struct AllocatorData {
    /// `A(xi)`, nv x na.
    pub A: DMatrix<f64>,
    /// The commands `u` (na), within the bounds.
    pub u: Vec<f64>,
    /// The realized `A u` (nv) and `A u - tau` (nv).
    pub tau: DVector<f64>,
    pub residual: DVector<f64>,
    /// Per actuator: held at a finite bound.
    pub saturated: Vec<bool>,
    /// The solver's report; `info.cost` is the full objective.
    pub info: BvlsInfo,
    stacked: DMatrix<f64>,
    rhs: DVector<f64>,
    bvls: Bvls,
}

impl Allocator {
    pub fn new(model: &Model, weights: Option<Vec<f64>>, regularization: f64) -> Result<Allocator> {
        let nv = model.nv;
        let weights = weights.unwrap_or_else(|| vec![1.0; nv]);
        if weights.len() != nv {
            return Err(Error::Input(format!(
                "weights: expected {nv} values (one per row of tau), got {}",
                weights.len()
            )));
        }
        for (i, w) in weights.iter().enumerate() {
            if !(w.is_finite() && *w > 0.0) {
                return Err(Error::Input(format!("weights[{i}]: must be positive and finite, got {w}")));
            }
        }
        if !(regularization.is_finite() && regularization >= 0.0) {
            return Err(Error::Input(format!(
                "regularization: must be nonnegative and finite, got {regularization}"
            )));
        }
        if model.n_actuators() == 0 {
            return Err(Error::Input("model: has no actuators".into()));
        }
        Ok(Allocator {
            sqrt_w: weights.iter().map(|w| w.sqrt()).collect(),
            weights,
            regularization,
            lower: model.actuator_lower.clone(),
            upper: model.actuator_upper.clone(),
        })
    }

    pub fn n_actuators(&self) -> usize {
        self.lower.len()
    }

    pub fn data(&self, model: &Model) -> AllocatorData {
        let (nv, na) = (model.nv, self.n_actuators());
        let m = if self.regularization > 0.0 { nv + na } else { nv };
        AllocatorData {
            A: DMatrix::zeros(nv, na),
            u: vec![0.0; na],
            tau: DVector::zeros(nv),
            residual: DVector::zeros(nv),
            saturated: vec![false; na],
            info: BvlsInfo { iterations: 0, converged: true, cost: 0.0 },
            stacked: DMatrix::zeros(m, na),
            rhs: DVector::zeros(m),
            bvls: Bvls::new(m, na),
        }
    }

    /// Allocates `tau` (nv) at the configuration whose kinematics `data` holds
    /// (`forward_kinematics` must have run on `model`, `data`).
    pub fn allocate(&self, model: &Model, data: &Data, ad: &mut AllocatorData, tau: &[f64]) {
        debug_assert_eq!(tau.len(), model.nv, "allocate: tau must have nv entries");
        debug_assert!(
            ad.A.shape() == (model.nv, self.n_actuators()),
            "allocate: ad not made by this allocator for this model"
        );
        let (nv, na) = (model.nv, self.n_actuators());
        actuation_matrix(model, data, &mut ad.A);
        ad.stacked.fill(0.0);
        for c in 0..na {
            for r in 0..nv {
                ad.stacked[(r, c)] = self.sqrt_w[r] * ad.A[(r, c)];
            }
        }
        for r in 0..nv {
            ad.rhs[r] = self.sqrt_w[r] * tau[r];
        }
        if self.regularization > 0.0 {
            let s = self.regularization.sqrt();
            for c in 0..na {
                ad.stacked[(nv + c, c)] = s;
                ad.rhs[nv + c] = 0.0;
            }
        }
        ad.info = ad.bvls.solve(&ad.stacked, &ad.rhs, &self.lower, &self.upper, &mut ad.u);
        for j in 0..na {
            ad.saturated[j] = ad.bvls.at_bound(j) || ad.u[j] <= self.lower[j] || ad.u[j] >= self.upper[j];
        }
        for r in 0..nv {
            let mut s = 0.0;
            for c in 0..na {
                s += ad.A[(r, c)] * ad.u[c];
            }
            ad.tau[r] = s;
            ad.residual[r] = s - tau[r];
        }
    }
}
