//! Thruster allocation as box-constrained weighted least squares:
//!
//! `min_u ||W^(1/2) (A(xi) u - tau)||^2 + rho ||u||^2` subject to `lower <= u <= upper`,
//!
//! with `A = [B(xi), S^T]` (thrusters, then joint motors), `W = diag(weights)` over the `nv`
//! rows of `tau`, and `rho` the regularization. It is the constrained form of the
//! generalized-inverse allocation of Fossen ("Handbook of Marine Craft Hydrodynamics and
//! Motion Control", 2011, sec. 11.2.3); written as the stacked least-squares problem
//! `[W^(1/2) A; sqrt(rho) I] u ~ [W^(1/2) tau; 0]`, it is solved by [`Bvls`].
//!
//! **Prioritized allocation** ([`Priority::Tasks`], [`Allocator::allocate_tasks`]): given the
//! controller's task Jacobians `J_i` and `M^-1`, `u` minimises lexicographically, within the
//! limits, the task acceleration misses `||J_1 M^-1 (A u - tau)||`, then
//! `||J_2 M^-1 (A u - tau)||` among the minimisers, ..., then `||W^(1/2) (A u - tau)||`, then
//! the flat cost `||W^(1/2) (A u - tau)||^2 + rho ||u||^2` ([`LexLs`]). When the flat solve
//! realizes `tau` ([`realized`]: no actuator at a limit, or a residual within
//! [`REALIZED_TOL`], the loop's own test for saturation), its `u` is the answer, unchanged.
use super::bvls::{Bvls, BvlsInfo};
use super::lexls::LexLs;
use crate::algorithms::actuation_matrix;
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};

/// How [`Allocator`] resolves a `tau` it cannot realize within the limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Priority {
    /// One weighted least squares over the rows of `tau` (every task alike).
    Flat,
    /// Lexicographic: task 1's acceleration miss first, then task 2's, ..., then the flat cost.
    Tasks,
}

/// Relative residual up to which a saturated allocation counts as realizing `tau`:
/// `|A u - tau|_inf <= REALIZED_TOL max(1, |tau|_inf)`. The prioritized allocation returns
/// such a flat solution unchanged, and the loop's anti-windup holds the integrators beyond it
/// (`uvms_osc.simulation.SATURATION_TOL`).
pub const REALIZED_TOL: f64 = 1e-3;

/// The allocation `u` realizes `tau`: no actuator held at a limit, or a residual within
/// [`REALIZED_TOL`].
pub fn realized(saturated: &[bool], A: &DMatrix<f64>, u: &[f64], tau: &[f64]) -> bool {
    if !saturated.iter().any(|&s| s) {
        return true;
    }
    let scale = tau.iter().fold(1.0f64, |a, x| a.max(x.abs()));
    let mut worst = 0.0f64;
    for (r, t) in tau.iter().enumerate() {
        let mut s = 0.0;
        for (c, uc) in u.iter().enumerate() {
            s += A[(r, c)] * uc;
        }
        worst = worst.max((s - t).abs());
    }
    worst <= REALIZED_TOL * scale
}

#[derive(Clone, Debug)]
pub struct Allocator {
    /// Row weights of `tau` (nv), all positive.
    pub weights: Vec<f64>,
    pub regularization: f64,
    /// Actuator bounds (n_actuators), from the model.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    pub priority: Priority,
    sqrt_w: Vec<f64>,
}

/// The stacked levels of a prioritized allocation (sized for the controller's task dims).
#[derive(Clone, Debug)]
pub struct Levels {
    /// Task dims `d_i`, and the level row offsets into `G` (tasks, then `W`, then `rho`).
    pub dims: Vec<usize>,
    pub offsets: Vec<usize>,
    /// `G` (m x na), `g` (m): level k's rows are `offsets[k]..offsets[k + 1]`.
    pub G: DMatrix<f64>,
    pub g: DVector<f64>,
    /// `M^-1 A` (nv x na) and `M^-1 tau` (nv).
    MA: DMatrix<f64>,
    mt: DVector<f64>,
    lex: LexLs,
    /// The previous step's `u` (the warm start of level 1), once there is one.
    warm: Vec<f64>,
    has_warm: bool,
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
    /// The bounds in force (n_actuators): the allocator's, or a fault's (`set_limits`).
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// With levels (from [`Allocator::data_tasks`]): per level, `||G_k u - g_k||^2` at the
    /// returned `u` (the squared task acceleration misses, then the flat cost);
    /// filled by both `allocate` and `allocate_tasks`.
    pub level_costs: Vec<f64>,
    pub levels: Option<Levels>,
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
            priority: Priority::Flat,
        })
    }

    pub fn with_priority(mut self, priority: Priority) -> Allocator {
        self.priority = priority;
        self
    }

    pub fn n_actuators(&self) -> usize {
        self.lower.len()
    }

    pub fn data(&self, model: &Model) -> AllocatorData {
        let (nv, na) = (model.nv, self.n_actuators());
        let m = if self.regularization > 0.0 { nv + na } else { nv };
        let mut stacked = DMatrix::zeros(m, na);
        if self.regularization > 0.0 {
            let s = self.regularization.sqrt();
            for c in 0..na {
                stacked[(nv + c, c)] = s;
            }
        }
        let mut bvls = Bvls::new(m, na);
        // Below the nv rows of W^(1/2) A, sqrt(rho) I: the QR skips its zeros.
        bvls.diagonal_from = nv;
        AllocatorData {
            A: DMatrix::zeros(nv, na),
            u: vec![0.0; na],
            tau: DVector::zeros(nv),
            residual: DVector::zeros(nv),
            saturated: vec![false; na],
            info: BvlsInfo { iterations: 0, converged: true, cost: 0.0 },
            lower: self.lower.clone(),
            upper: self.upper.clone(),
            level_costs: vec![],
            levels: None,
            stacked,
            rhs: DVector::zeros(m),
            bvls,
        }
    }

    /// [`Allocator::data`] with the levels of a prioritized allocation for tasks of
    /// dimensions `dims` (also records the per-task misses of a flat allocation).
    pub fn data_tasks(&self, model: &Model, dims: &[usize]) -> AllocatorData {
        let mut ad = self.data(model);
        let (nv, na) = (model.nv, self.n_actuators());
        let mut offsets = vec![0];
        for &d in dims {
            offsets.push(offsets.last().unwrap() + d);
        }
        // The last level is the flat cost itself: W^(1/2) A rows, then sqrt(rho) I rows.
        offsets.push(offsets.last().unwrap() + nv + if self.regularization > 0.0 { na } else { 0 });
        let m = *offsets.last().unwrap();
        let mut G = DMatrix::zeros(m, na);
        if self.regularization > 0.0 {
            let s = self.regularization.sqrt();
            for c in 0..na {
                G[(m - na + c, c)] = s;
            }
        }
        ad.level_costs = vec![0.0; offsets.len() - 1];
        ad.levels = Some(Levels {
            dims: dims.to_vec(),
            offsets,
            G,
            g: DVector::zeros(m),
            MA: DMatrix::zeros(nv, na),
            mt: DVector::zeros(nv),
            lex: LexLs::new(m, na),
            warm: vec![0.0; na],
            has_warm: false,
        });
        ad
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
        // The sqrt(rho) I rows below and their zero right-hand side are set in `data`.
        let m = ad.stacked.nrows();
        for (sc, ac) in ad.stacked.as_mut_slice().chunks_exact_mut(m).zip(ad.A.as_slice().chunks_exact(nv)) {
            for ((s, a), w) in sc.iter_mut().zip(ac).zip(&self.sqrt_w) {
                *s = w * a;
            }
        }
        for ((r, t), w) in ad.rhs.iter_mut().zip(tau).zip(&self.sqrt_w) {
            *r = w * t;
        }
        ad.info = ad.bvls.solve(&ad.stacked, &ad.rhs, &ad.lower, &ad.upper, &mut ad.u);
        for j in 0..na {
            ad.saturated[j] = ad.bvls.at_bound(j);
        }
        finish(ad, tau, false);
    }

    /// Prioritized allocation of `tau` (see the module docs). `jt` is `J^T = [J_1^T ...]`
    /// (nv x D, task i's columns `task_row[i]..task_row[i + 1]`, as `ControllerData::Jt`),
    /// `minv` is `M^-1` (nv x nv). `ad` must come from [`Allocator::data_tasks`] with the same
    /// task dims; without levels (or with other dims) this is the flat allocation.
    #[allow(clippy::too_many_arguments)]
    pub fn allocate_tasks(
        &self,
        model: &Model,
        data: &Data,
        ad: &mut AllocatorData,
        tau: &[f64],
        jt: &DMatrix<f64>,
        task_row: &[usize],
        minv: &DMatrix<f64>,
    ) {
        self.allocate(model, data, ad, tau);
        let nv = model.nv;
        let fits = match &ad.levels {
            Some(lv) => {
                lv.dims.len() + 1 == task_row.len()
                    && lv.dims.iter().enumerate().all(|(i, &d)| task_row[i + 1] - task_row[i] == d)
                    && jt.nrows() == nv
                    && jt.ncols() >= *task_row.last().unwrap_or(&0)
                    && minv.nrows() == nv
                    && minv.ncols() == nv
            }
            None => false,
        };
        if !fits {
            return;
        }
        // Nothing to trade: the flat solve realized tau (as the loop's anti-windup judges it).
        // Then (and for a flat allocation) only the misses are recorded, from the residual.
        let reachable = realized(&ad.saturated, &ad.A, &ad.u, tau);
        if self.priority == Priority::Flat || reachable {
            self.record_misses(ad, tau, jt, task_row, minv);
            if let Some(lv) = &mut ad.levels {
                lv.warm.copy_from_slice(&ad.u);
                lv.has_warm = true;
            }
            return;
        }
        self.build_levels(model, ad, tau, jt, task_row, minv);
        let AllocatorData { A, u, levels, info, lower, upper, .. } = ad;
        let lv = levels.as_mut().expect("levels checked above");
        let (nv, na) = (A.nrows(), A.ncols());
        if lv.has_warm {
            u.copy_from_slice(&lv.warm);
        }
        let mut iterations = info.iterations;
        let mut converged = info.converged;
        for k in 0..lv.offsets.len() - 1 {
            let rows = lv.offsets[k]..lv.offsets[k + 1];
            let li = lv.lex.solve_level(&lv.G, &lv.g, rows, lower, upper, u);
            iterations += li.iterations;
            converged &= li.converged;
        }
        info.iterations = iterations;
        info.converged = converged;
        lv.warm.copy_from_slice(u);
        lv.has_warm = true;
        for j in 0..na {
            ad.saturated[j] = false;
        }
        finish(ad, tau, true);
        // The flat objective at the returned u.
        let mut cost = 0.0;
        for r in 0..nv {
            cost += self.weights[r] * ad.residual[r] * ad.residual[r];
        }
        for j in 0..na {
            cost += self.regularization * ad.u[j] * ad.u[j];
        }
        ad.info.cost = cost;
    }
}

impl Allocator {
    /// The level costs at the flat `u` (in `ad`, `finish` done) without forming `G`: task
    /// `i`'s rows `g = J_i M^-1 tau` and miss `J_i M^-1 (A u - tau)`, then the flat cost.
    fn record_misses(
        &self,
        ad: &mut AllocatorData,
        tau: &[f64],
        jt: &DMatrix<f64>,
        task_row: &[usize],
        minv: &DMatrix<f64>,
    ) {
        let AllocatorData { u, residual, levels, level_costs, .. } = ad;
        let Some(lv) = levels.as_mut() else { return };
        let nv = minv.nrows();
        // mt = M^-1 tau (as build_levels forms it), MA's first column holds M^-1 (A u - tau).
        let mr = lv.MA.as_mut_slice();
        for r in 0..nv {
            let (mut s, mut e) = (0.0, 0.0);
            for c in 0..nv {
                let mrc = minv[(r, c)];
                s += mrc * tau[c];
                e += mrc * residual[c];
            }
            lv.mt[r] = s;
            mr[r] = e;
        }
        let nt = lv.dims.len();
        for i in 0..nt {
            let mut c2 = 0.0;
            for row in task_row[i]..task_row[i + 1] {
                let jr = &jt.as_slice()[nv * row..nv * (row + 1)];
                let (mut g, mut e) = (0.0, 0.0);
                for k in 0..nv {
                    g += jr[k] * lv.mt[k];
                    e += jr[k] * mr[k];
                }
                lv.g[row] = g;
                c2 += e * e;
            }
            level_costs[i] = c2;
        }
        let mut cost = 0.0;
        for (r, w) in residual.iter().zip(&self.sqrt_w) {
            let x = w * r;
            cost += x * x;
        }
        for x in u.iter() {
            cost += self.regularization * x * x;
        }
        level_costs[nt] = cost;
    }

    /// Fill the levels' `G`, `g` from `A` (already in `ad`), `tau`, `J^T` and `M^-1`.
    fn build_levels(
        &self,
        model: &Model,
        ad: &mut AllocatorData,
        tau: &[f64],
        jt: &DMatrix<f64>,
        task_row: &[usize],
        minv: &DMatrix<f64>,
    ) {
        let (nv, na) = (model.nv, self.n_actuators());
        let AllocatorData { A, levels, .. } = ad;
        let Some(lv) = levels.as_mut() else { return };
        // G: task rows J_i M^-1 A, rhs J_i M^-1 tau; then W^(1/2) A, W^(1/2) tau; then sqrt(rho) I, 0.
        // M^-1 A by columns (nalgebra's gemm packs into a fresh buffer: it allocates).
        for c in 0..na {
            for r in 0..nv {
                let mut s = 0.0;
                for k in 0..nv {
                    s += minv[(r, k)] * A[(k, c)];
                }
                lv.MA[(r, c)] = s;
            }
        }
        for r in 0..nv {
            let mut s = 0.0;
            for c in 0..nv {
                s += minv[(r, c)] * tau[c];
            }
            lv.mt[r] = s;
        }
        let d_total = *task_row.last().unwrap_or(&0);
        for row in 0..d_total {
            let jr = jt.column(row);
            for c in 0..na {
                let mut s = 0.0;
                for k in 0..nv {
                    s += jr[k] * lv.MA[(k, c)];
                }
                lv.G[(row, c)] = s;
            }
            lv.g[row] = jr.dot(&lv.mt);
        }
        for r in 0..nv {
            for c in 0..na {
                lv.G[(d_total + r, c)] = self.sqrt_w[r] * A[(r, c)];
            }
            lv.g[d_total + r] = self.sqrt_w[r] * tau[r];
        }
    }
}

impl AllocatorData {
    /// With levels: task `i`'s acceleration miss exceeds `tol` relative to its demand,
    /// `|J_i M^-1 (A u - tau)| > tol max(1, |J_i M^-1 tau|)` (`true` without levels).
    pub fn task_missed(&self, i: usize, tol: f64) -> bool {
        let Some(lv) = &self.levels else { return true };
        if i + 1 >= lv.offsets.len() {
            return true;
        }
        let mut demand2 = 0.0;
        for r in lv.offsets[i]..lv.offsets[i + 1] {
            demand2 += lv.g[r] * lv.g[r];
        }
        self.level_costs[i] > tol * tol * demand2.max(1.0)
    }

    /// The bounds in force from now on (a thruster fault the allocator is told of).
    pub fn set_limits(&mut self, lower: &[f64], upper: &[f64]) {
        self.lower.copy_from_slice(lower);
        self.upper.copy_from_slice(upper);
    }

    /// Forget the warm start (a new run).
    pub fn reset(&mut self) {
        self.bvls.reset();
        if let Some(lv) = &mut self.levels {
            lv.has_warm = false;
        }
    }
}

/// `saturated` (flat), `tau = A u`, `residual`, and the level costs when there are levels.
fn finish(ad: &mut AllocatorData, tau: &[f64], with_levels: bool) {
    let (nv, na) = (ad.A.nrows(), ad.A.ncols());
    for j in 0..na {
        ad.saturated[j] = ad.saturated[j] || ad.u[j] <= ad.lower[j] || ad.u[j] >= ad.upper[j];
    }
    for r in 0..nv {
        let mut s = 0.0;
        for c in 0..na {
            s += ad.A[(r, c)] * ad.u[c];
        }
        ad.tau[r] = s;
        ad.residual[r] = s - tau[r];
    }
    if let (true, Some(lv)) = (with_levels, &ad.levels) {
        for k in 0..lv.offsets.len() - 1 {
            let mut c2 = 0.0;
            for i in lv.offsets[k]..lv.offsets[k + 1] {
                let mut s = -lv.g[i];
                for c in 0..na {
                    s += lv.G[(i, c)] * ad.u[c];
                }
                c2 += s * s;
            }
            ad.level_costs[k] = c2;
        }
    }
}
