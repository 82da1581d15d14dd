//! Task-priority operational space control on an estimated model (seed eqs. 9–18).
//!
//! For tasks `i = 1..r` with Jacobians `J_i` and bias accelerations `J_dot_i zeta`:
//! - `Phi_i = J_i M^-1 N_i J_i^T`; its eigenvalues at or below the task's threshold are
//!   dropped (Remark 1); `m_i` is the number kept, `Lambda_i = U_k diag(1/s_k) U_k^T` (eq. 11);
//! - `N_1 = I`, `N_{i+1} = N_i - N_i J_i^T Lambda_i J_i M^-1 N_i` (eqs. 9–10);
//! - `tau_i = J_i^T Lambda_i (a_i - J_dot_i zeta - J_i M^-1 sum_{j<i} N_j tau_j)` (eq. 17);
//! - `tau = sum_i N_i tau_i + n` (eq. 18).
//!
//! **Rank transitions.** With [`RankTransition::Hard`] (the paper's, the default) an
//! eigen-direction is kept at full weight when `s_k > eps_i` and dropped otherwise, so
//! `Lambda_i` jumps as an eigenvalue crosses `eps_i` (Remark 5). [`RankTransition::Smooth`]
//! weights each kept direction by a C^1 blend `h_k = h((s_k - eps_i) / (eps_i width))`,
//! `h(x) = 3x^2 - 2x^3` on `[0, 1]` (0 below, 1 above), and uses
//! `Lambda_i = U diag(h_k / s_k) U^T`: the spectral function `s -> h(s)/s` is continuous (and
//! C^1), so `Lambda_i`, `N_{i+1}` and `tau` are continuous in the state. This is the
//! activation-matrix idea of Mansard, Remazeilles and Chaumette ("Continuity of
//! varying-feature-set control laws", IEEE TAC 54(11), 2009) applied to the eigen-directions of
//! `Phi_i`, a filtered inverse in the sense of the singularity-robust task priority of
//! Chiaverini ("Singularity-robust task-priority redundancy resolution for real-time kinematic
//! control of robot manipulators", IEEE TRA 13(3), 1997). Outside the band
//! `eps_i < s_k < eps_i (1 + width)` every weight is exactly 0 or 1 and the result is
//! bit-identical to `Hard`. `rank[i]` still counts `s_k > eps_i` (the directions that get any
//! force), and `weights[i][k]` says how much.
//!
//! `P_i = M^-1 N_i` is symmetric and obeys `P_{i+1} = P_i - (P_i J_i^T) Lambda_i (P_i J_i^T)^T`,
//! so `M^-1` is formed once and every later product is with `P_i`. All storage is in
//! `ControllerData` (the output record, every field documented with its shape and symbol) and
//! its private workspace, sized once by [`Controller::data`].
//!
//! **Layout.** The task rows are stacked: `J = [J_1; ...; J_r]` is `D x nv` with
//! `D = sum_i d_i`, task i owns the rows `task_row[i]..task_row[i + 1]`, and `J_dot zeta` and the
//! task accelerations `a` are flat vectors of length `D` with the same offsets. `J` is stored as
//! its transpose (`nv x D`, column-major), so the rows of `J_i` are contiguous and every
//! product is a column operation. The structure of each `J_i` ([`TaskColumns`]: the base task
//! touches the 6 base columns, the joint task is the selection `[0 I]`) is known when the
//! controller is built; products skip the known zeros and a selection is a copy, which changes
//! no result (small.rs).
use super::eigen::symmetric_eigen;
use super::small;
use super::task::{TaskColumns, TaskKind};
use crate::algorithms::{
    crba, factor_mass_matrix, forward_kinematics, forward_velocity, inverse_from_cholesky, rnea, Terms,
};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use std::ops::Range;

/// The default rank threshold `eps_i`: the bound on the eigenvalues of
/// `Phi_i = J_i M^-1 N_i J_i^T` (an inverse task inertia, 1/kg or 1/(kg m^2)) below which a
/// direction counts as uncontrollable. 1e-6 only removes directions singular to numerical
/// precision (task inertias above 1e6 kg); a vehicle should choose a physical value (the
/// Eelume study uses 5e-3). Exported to Python as `uvms_osc._core.DEFAULT_RANK_THRESHOLD`,
/// which the NumPy reference controller takes as its default too.
pub const DEFAULT_RANK_THRESHOLD: f64 = 1e-6;
/// The default width of the smooth rank transition's band, `eps_i .. eps_i (1 + width)`.
/// Exported to Python as `uvms_osc._core.DEFAULT_TRANSITION_WIDTH`.
pub const DEFAULT_TRANSITION_WIDTH: f64 = 1.0;

/// How an eigen-direction of `Phi_i` enters `Lambda_i` as its eigenvalue crosses `eps_i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RankTransition {
    /// The paper's threshold: full weight above `eps_i`, none at or below.
    Hard,
    /// A C^1 blend from weight 0 at `eps_i` to 1 at `eps_i (1 + width_i)`.
    Smooth,
}

/// The smooth transition's weight of a kept eigenvalue `s > eps`: `h(x) = 3x^2 - 2x^3`,
/// `x = (s - eps) / (eps width)` clipped to `[0, 1]`.
#[inline]
pub fn blend_weight(s: f64, eps: f64, width: f64) -> f64 {
    let band = eps * width;
    if !(band > 0.0) || s >= eps + band {
        return 1.0;
    }
    let x = (s - eps) / band;
    if x <= 0.0 {
        0.0
    } else {
        x * x * (3.0 - 2.0 * x)
    }
}

/// Whether [`Controller::solve`] forms the projector matrices `N_i` (eq. 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Projectors {
    /// Form every `N_i` (nv x nv) and accumulate `tau` through them.
    Form,
    /// Apply `N_i tau_i` factor by factor, `N_i = prod_{j<i} (I - J_j^T Lambda_j J_j P_j)`,
    /// which is cheaper than the matrices; `N` keeps stale values (form them afterwards with
    /// [`ControllerData::form_projectors`] if needed). `tau` agrees with `Form` to round-off.
    Skip,
}

#[derive(Clone, Debug)]
pub struct Controller {
    pub tasks: Vec<TaskKind>,
    /// `d_i`, the dimension of each task.
    pub dims: Vec<usize>,
    /// Where each `J_i` can be nonzero (from the task kind and the model's tree).
    pub columns: Vec<TaskColumns>,
    /// Per task: eigenvalues of `Phi_i` at or below this are treated as uncontrollable.
    pub thresholds: Vec<f64>,
    pub transition: RankTransition,
    /// Per task: the smooth blend's band is `eps_i .. eps_i (1 + width_i)`.
    pub transition_widths: Vec<f64>,
}

/// The output record of one `prepare` + `solve` (eqs. 9–18 on the estimate), and a private
/// workspace. Shapes: `nv` generalized velocities, `r` tasks, `d_i` task i's dimension,
/// `D = sum_i d_i`; task i's rows of the stacked arrays are `task_row[i]..task_row[i + 1]`.
#[derive(Clone, Debug)]
pub struct ControllerData {
    /// `r + 1` row offsets: task i's rows are `task_row[i]..task_row[i + 1]`, `task_row[r] = D`.
    pub task_row: Vec<usize>,
    /// `J^T = [J_1^T ... J_r^T]`, nv x D: the stacked task Jacobians of eqs. (3)–(4), stored
    /// transposed so that column `task_row[i] + k` is row k of `J_i`.
    pub Jt: DMatrix<f64>,
    /// `J_dot zeta` stacked, D: the task bias accelerations `J_dot_i zeta` (eq. 4).
    pub Jdz: DVector<f64>,
    /// `M^-1`, nv x nv: the inverse mass matrix of the estimate (`M` of eq. 6).
    pub Minv: DMatrix<f64>,
    /// `n`, nv: Coriolis, damping and restoring forces of the estimate (eq. 6).
    pub n: DVector<f64>,
    /// `P_i J_i^T = M^-1 N_i J_i^T` stacked, nv x D (columns `task_row[i]..`): the factor of
    /// `Phi_i` and of the recursions of `N_i` and `P_i`.
    pub PJt: DMatrix<f64>,
    /// Per task, d_i: the eigenvalues `s_k` of `Phi_i = J_i M^-1 N_i J_i^T` (eq. 11's
    /// `Lambda_i^-1`), decreasing.
    pub eigenvalues: Vec<DVector<f64>>,
    /// Per task, d_i x d_i: the eigenvectors `U_i` of `Phi_i` (columns, in the order of
    /// `eigenvalues`, each with its largest component positive); the first `rank[i]` columns
    /// are the controllable basis (Remark 1).
    pub U: Vec<DMatrix<f64>>,
    /// Per task: `m_i`, the number of eigenvalues of `Phi_i` above `eps_i` (Remark 1).
    pub rank: Vec<usize>,
    /// Per task, d_i: the weight `h_k` of each eigen-direction in `Lambda_i` (1 or 0 with a
    /// hard transition; the blend weight with a smooth one; 0 beyond `rank[i]`).
    pub weights: Vec<DVector<f64>>,
    /// Per task, d_i x d_i: `Lambda_i = U_i diag(h_k / s_k) U_i^T` over the kept directions,
    /// the task inertia of eq. (11), inverted on the controllable directions only.
    pub Lambda: Vec<DMatrix<f64>>,
    /// nv x r: column i is `tau_i` (eq. 17).
    pub tau_i: DMatrix<f64>,
    /// nv: `tau = sum_i N_i tau_i + n` (eq. 18).
    pub tau: DVector<f64>,
    /// Per task, nv x nv: `N_i` (eq. 9), `N_1 = I`. Formed by `solve(.., Projectors::Form)` or
    /// [`ControllerData::form_projectors`]; stale after `solve(.., Projectors::Skip)`.
    pub N: Vec<DMatrix<f64>>,
    ws: Workspace,
}

/// Scratch of `prepare` and `solve`: nothing here is a result.
#[derive(Clone, Debug)]
struct Workspace {
    /// `P_i = M^-1 N_i`, nv x nv (symmetric), the running value of the recursion.
    P: DMatrix<f64>,
    /// `L^-1` of `inverse_from_cholesky`, nv x nv.
    Linv: DMatrix<f64>,
    /// Per task: `Phi_i` (d_i x d_i, destroyed by the eigensolver), its raw eigenvectors and
    /// eigenvalues, and the decreasing order of the latter.
    phi: Vec<DMatrix<f64>>,
    vraw: Vec<DMatrix<f64>>,
    wraw: Vec<DVector<f64>>,
    order: Vec<Vec<usize>>,
    /// D: `b_i = a_i - J_dot_i zeta - J_i M^-1 sum_{j<i} N_j tau_j` and `Lambda_i b_i` (eq. 17);
    /// `J_j P_j y` and `Lambda_j J_j P_j y` of the factor-by-factor `N_i y`.
    b: Vec<f64>,
    lb: Vec<f64>,
    c1: Vec<f64>,
    c2: Vec<f64>,
    /// nv: `sum_{j<i} N_j tau_j`, `M^-1` times it, and the running `N_i tau_i`.
    s: Vec<f64>,
    Ms: Vec<f64>,
    y: Vec<f64>,
    /// max d_i: `h_k / s_k` of the kept directions.
    inv: Vec<f64>,
    /// nv x max d_i: `(P_i J_i^T) Lambda_i`, `N_i J_i^T`; max d_i x nv: `J_i P_i`.
    tmp: Vec<f64>,
    NJt: Vec<f64>,
    JP: Vec<f64>,
    /// 6 x nv: a frame Jacobian, before its rows are copied into `Jt`.
    J6: DMatrix<f64>,
}

impl ControllerData {
    /// Task i's rows of the stacked arrays.
    #[inline]
    pub fn rows(&self, i: usize) -> Range<usize> {
        self.task_row[i]..self.task_row[i + 1]
    }

    /// `J_i`, d_i x nv (a copy; for tests and diagnostics).
    pub fn jacobian(&self, i: usize) -> DMatrix<f64> {
        let r = self.rows(i);
        self.Jt.columns(r.start, r.len()).transpose()
    }

    /// `J_i` row-major (d_i x nv) for the caller to fill (an external task's Jacobian).
    pub fn jacobian_rows_mut(&mut self, i: usize) -> &mut [f64] {
        let (r, nv) = (self.rows(i), self.Jt.nrows());
        &mut self.Jt.as_mut_slice()[nv * r.start..nv * r.end]
    }

    /// `J_dot_i zeta`, d_i, for the caller to fill.
    pub fn bias_mut(&mut self, i: usize) -> &mut [f64] {
        let r = self.rows(i);
        &mut self.Jdz.as_mut_slice()[r]
    }

    /// Forms every `N_i` (eq. 9) from the factors of the last `solve`, bitwise as
    /// `solve(.., Projectors::Form)` does (which calls this).
    pub fn form_projectors(&mut self, ctrl: &Controller) {
        let ws = &mut self.ws;
        form_projectors(
            &ctrl.columns,
            &self.task_row,
            &self.Jt,
            &self.PJt,
            &self.Lambda,
            &mut self.N,
            &mut ws.NJt,
            &mut ws.tmp,
            &mut ws.JP,
        );
    }
}

/// `N_1 = I`, `N_{i+1} = N_i - (N_i J_i^T) Lambda_i (J_i P_i)` (eq. 9, with `J_i P_i` the
/// transpose of the stacked `P_i J_i^T`). Scratch: `NJt`, `tmp` of nv x max d_i, `JP` of
/// max d_i x nv. Used by `solve(.., Projectors::Form)` and, from copies of the factors, by the
/// Python output's lazy `projectors`.
#[allow(clippy::too_many_arguments)]
pub fn form_projectors(
    columns: &[TaskColumns],
    task_row: &[usize],
    Jt: &DMatrix<f64>,
    PJt: &DMatrix<f64>,
    Lambda: &[DMatrix<f64>],
    N: &mut [DMatrix<f64>],
    NJt: &mut [f64],
    tmp: &mut [f64],
    JP: &mut [f64],
) {
    let r = N.len();
    N[0].fill_with_identity();
    for i in 0..r.saturating_sub(1) {
        let (head, tail) = N.split_at_mut(i + 1);
        project_next(
            &columns[i],
            task_row[i]..task_row[i + 1],
            Jt,
            PJt,
            &Lambda[i],
            &head[i],
            &mut tail[0],
            NJt,
            tmp,
            JP,
        );
    }
}

/// `next = N - (N J^T) Lambda (J P)` for one task (its rows `rows` of the stacked arrays).
#[allow(clippy::too_many_arguments)]
fn project_next(
    cols: &TaskColumns,
    rows: Range<usize>,
    Jt: &DMatrix<f64>,
    PJt: &DMatrix<f64>,
    Lambda: &DMatrix<f64>,
    N: &DMatrix<f64>,
    next: &mut DMatrix<f64>,
    NJt: &mut [f64],
    tmp: &mut [f64],
    JP: &mut [f64],
) {
    let (nv, d) = (Jt.nrows(), rows.len());
    let (NJt, tmp, JP) = (&mut NJt[..nv * d], &mut tmp[..nv * d], &mut JP[..nv * d]);
    times_jt(NJt, nv, N.as_slice(), cols, task_cols(Jt, &rows));
    small::gemm(tmp, nv, d, 1.0, NJt, Lambda.as_slice(), d, 0..d, 0.0);
    let pjt = task_cols(PJt, &rows);
    for c in 0..nv {
        for p in 0..d {
            JP[p + d * c] = pjt[c + nv * p];
        }
    }
    next.copy_from(N);
    small::gemm(next.as_mut_slice(), nv, nv, -1.0, tmp, JP, d, 0..d, 1.0);
}

/// The columns `rows` of an nv x D column-major matrix, as one slice.
#[inline]
fn task_cols<'a>(m: &'a DMatrix<f64>, rows: &Range<usize>) -> &'a [f64] {
    let nv = m.nrows();
    &m.as_slice()[nv * rows.start..nv * rows.end]
}

/// `out = A J_i^T` (nv x d_i) for the symmetric-or-not nv x nv `A`, given `J_i^T` (nv x d_i)
/// and its structure: over the nonzero rows of `J_i^T` only, a column copy for a selection.
#[inline]
fn times_jt(out: &mut [f64], nv: usize, A: &[f64], cols: &TaskColumns, jt: &[f64]) {
    let d = out.len() / nv;
    match cols {
        TaskColumns::Range(ks) => small::gemm(out, nv, d, 1.0, A, jt, nv, ks.clone(), 0.0),
        TaskColumns::Select(off) => {
            for (k, oc) in out.chunks_exact_mut(nv).enumerate() {
                oc.copy_from_slice(&A[nv * (off + k)..nv * (off + k + 1)]);
            }
        }
    }
}

/// `y += alpha J_i^T x` (y: nv, x: d_i) over the structure of `J_i`; `x`'s exact zeros skip.
#[inline]
fn add_jt_times(y: &mut [f64], alpha: f64, cols: &TaskColumns, jt: &[f64], x: &[f64]) {
    let nv = y.len();
    match cols {
        TaskColumns::Range(ks) => {
            small::axpy_cols(&mut y[ks.clone()], jt, nv, ks.start, 0, x.len(), |p| alpha * x[p]);
        }
        TaskColumns::Select(off) => {
            for (k, &xv) in x.iter().enumerate() {
                if xv != 0.0 {
                    y[off + k] += alpha * xv;
                }
            }
        }
    }
}

/// Sorts `order` (indices into `w`) by decreasing `w`, stably (an insertion sort: d_i is small).
#[inline]
fn sort_decreasing(order: &mut [usize], w: &[f64]) {
    for k in 1..order.len() {
        let x = order[k];
        let mut j = k;
        while j > 0 && w[order[j - 1]] < w[x] {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = x;
    }
}

impl Controller {
    pub fn new(model: &Model, tasks: Vec<TaskKind>, thresholds: Vec<f64>) -> Result<Controller> {
        if tasks.is_empty() {
            return Err(Error::Input("tasks: at least one task is required".into()));
        }
        if thresholds.len() != tasks.len() {
            return Err(Error::Input(format!(
                "rank_threshold: expected {} values, got {}",
                tasks.len(),
                thresholds.len()
            )));
        }
        for (i, t) in thresholds.iter().enumerate() {
            if !(t.is_finite() && *t >= 0.0) {
                return Err(Error::Input(format!(
                    "rank_threshold[{i}]: must be finite and nonnegative, got {t}"
                )));
            }
        }
        let dims: Vec<usize> = tasks.iter().map(|t| t.dim(model)).collect();
        for (i, d) in dims.iter().enumerate() {
            if *d == 0 {
                return Err(Error::Input(format!("tasks[{i}]: dimension must be positive")));
            }
        }
        let columns = tasks.iter().map(|t| t.columns(model)).collect();
        let r = tasks.len();
        Ok(Controller {
            tasks,
            dims,
            columns,
            thresholds,
            transition: RankTransition::Hard,
            transition_widths: vec![1.0; r],
        })
    }

    /// The same controller with another rank transition and the blend widths (one per
    /// task, finite and positive; used by `Smooth` only).
    pub fn with_transition(mut self, transition: RankTransition, widths: Vec<f64>) -> Result<Controller> {
        if widths.len() != self.tasks.len() {
            return Err(Error::Input(format!(
                "transition_width: expected {} values, got {}",
                self.tasks.len(),
                widths.len()
            )));
        }
        for (i, w) in widths.iter().enumerate() {
            if !(w.is_finite() && *w > 0.0) {
                return Err(Error::Input(format!(
                    "transition_width[{i}]: must be positive and finite, got {w}"
                )));
            }
        }
        self.transition = transition;
        self.transition_widths = widths;
        Ok(self)
    }

    /// `D = sum_i d_i`, the length of the stacked task vectors.
    pub fn total_dim(&self) -> usize {
        self.dims.iter().sum()
    }

    pub fn data(&self, model: &Model) -> ControllerData {
        let nv = model.nv;
        let r = self.dims.len();
        let D = self.total_dim();
        let dmax = self.dims.iter().copied().max().unwrap_or(0);
        let mut task_row = Vec::with_capacity(r + 1);
        task_row.push(0);
        for &d in &self.dims {
            task_row.push(task_row.last().unwrap() + d);
        }
        let per = |f: &dyn Fn(usize) -> DMatrix<f64>| self.dims.iter().map(|&d| f(d)).collect::<Vec<_>>();
        let perv = |f: &dyn Fn(usize) -> DVector<f64>| self.dims.iter().map(|&d| f(d)).collect::<Vec<_>>();
        ControllerData {
            task_row,
            Jt: DMatrix::zeros(nv, D),
            Jdz: DVector::zeros(D),
            Minv: DMatrix::zeros(nv, nv),
            n: DVector::zeros(nv),
            PJt: DMatrix::zeros(nv, D),
            eigenvalues: perv(&|d| DVector::zeros(d)),
            U: per(&|d| DMatrix::zeros(d, d)),
            rank: vec![0; r],
            weights: perv(&|d| DVector::zeros(d)),
            Lambda: per(&|d| DMatrix::zeros(d, d)),
            tau_i: DMatrix::zeros(nv, r),
            tau: DVector::zeros(nv),
            N: self.dims.iter().map(|_| DMatrix::identity(nv, nv)).collect(),
            ws: Workspace {
                P: DMatrix::zeros(nv, nv),
                Linv: DMatrix::zeros(nv, nv),
                phi: per(&|d| DMatrix::zeros(d, d)),
                vraw: per(&|d| DMatrix::zeros(d, d)),
                wraw: perv(&|d| DVector::zeros(d)),
                order: self.dims.iter().map(|&d| (0..d).collect()).collect(),
                b: vec![0.0; D],
                lb: vec![0.0; D],
                c1: vec![0.0; D],
                c2: vec![0.0; D],
                s: vec![0.0; nv],
                Ms: vec![0.0; nv],
                y: vec![0.0; nv],
                inv: vec![0.0; dmax],
                tmp: vec![0.0; nv * dmax],
                NJt: vec![0.0; nv * dmax],
                JP: vec![0.0; nv * dmax],
                J6: DMatrix::zeros(6, nv),
            },
        }
    }

    /// Kinematics, dynamics of the estimate, and the native tasks' `J_i`, `J_dot_i zeta`.
    /// External tasks must have their rows of `cd.Jt` and `cd.Jdz` filled by the caller after
    /// this ([`ControllerData::jacobian_rows_mut`], [`ControllerData::bias_mut`]).
    pub fn prepare(
        &self,
        model: &Model,
        data: &mut Data,
        cd: &mut ControllerData,
        xi: &[f64],
        zeta: &[f64],
    ) -> Result<()> {
        debug_assert!(
            xi.len() == model.nq && zeta.len() == model.nv,
            "prepare: xi must have nq entries, zeta nv"
        );
        debug_assert!(
            cd.task_row.len() == self.tasks.len() + 1 && cd.Minv.nrows() == model.nv,
            "prepare: cd not made by this controller for this model"
        );
        forward_kinematics(model, data, xi);
        forward_velocity(model, data, zeta);
        let nv = model.nv;
        for (i, t) in self.tasks.iter().enumerate() {
            let rows = cd.task_row[i]..cd.task_row[i + 1];
            let Jt = &mut cd.Jt.as_mut_slice()[nv * rows.start..nv * rows.end];
            t.evaluate(model, data, &mut cd.ws.J6, Jt, &mut cd.Jdz.as_mut_slice()[rows]);
        }
        crba(model, data);
        factor_mass_matrix(data)?;
        rnea(model, data, zeta, None, Terms::ALL, cd.n.as_mut_slice());
        inverse_from_cholesky(&data.L, &mut cd.ws.Linv, &mut cd.Minv);
        Ok(())
    }

    /// Projectors, task inertias and torques (eqs. 9–18) from the prepared state and the
    /// desired task accelerations `a` (stacked, length D: task i's are
    /// `a[task_row[i]..task_row[i + 1]]`). `projectors` says whether the `N_i` are formed.
    pub fn solve(&self, cd: &mut ControllerData, a: &[f64], projectors: Projectors) {
        let r = self.tasks.len();
        let nv = cd.Minv.nrows();
        assert!(a.len() == cd.Jdz.len(), "solve: {} task accelerations for D = {}", a.len(), cd.Jdz.len());
        let ControllerData {
            task_row,
            Jt,
            Jdz,
            Minv,
            n,
            PJt,
            eigenvalues,
            U,
            rank,
            weights,
            Lambda,
            tau_i,
            tau,
            N,
            ws,
        } = cd;
        if projectors == Projectors::Form {
            N[0].fill_with_identity();
        }
        ws.P.copy_from(Minv);
        for i in 0..r {
            let d = self.dims[i];
            let rows = task_row[i]..task_row[i + 1];
            let cols = &self.columns[i];
            let jt = &Jt.as_slice()[nv * rows.start..nv * rows.end];
            {
                // PJt = P_i J_i^T ; Phi_i = J_i P_i J_i^T.
                let pjt = &mut PJt.as_mut_slice()[nv * rows.start..nv * rows.end];
                times_jt(pjt, nv, ws.P.as_slice(), cols, jt);
                // Symmetric by construction (P_i is): only the upper triangle is formed, the one
                // symmetric_eigen reads.
                let phi = ws.phi[i].as_mut_slice();
                match cols {
                    TaskColumns::Range(ks) => small::gemm_tn_upper(phi, d, jt, pjt, nv, ks.clone()),
                    TaskColumns::Select(off) => {
                        for q in 0..d {
                            for p in 0..=q {
                                phi[p + d * q] = pjt[off + p + nv * q];
                            }
                        }
                    }
                }
            }
            symmetric_eigen(&mut ws.phi[i], &mut ws.vraw[i], &mut ws.wraw[i]);
            // Sort by decreasing eigenvalue; fix each eigenvector's sign so that its largest
            // component is positive (a deterministic, comparable basis).
            let (w, vraw, order) = (ws.wraw[i].as_slice(), ws.vraw[i].as_slice(), &mut ws.order[i]);
            for (k, o) in order.iter_mut().enumerate() {
                *o = k;
            }
            sort_decreasing(order, w);
            let thr = self.thresholds[i];
            let (ev, u) = (eigenvalues[i].as_mut_slice(), U[i].as_mut_slice());
            let mut m = 0;
            for ((k, &src), uc) in order.iter().enumerate().zip(u.chunks_exact_mut(d)) {
                ev[k] = w[src];
                let col = &vraw[d * src..d * (src + 1)];
                let (mut imax, mut amax) = (0, col[0].abs());
                for (q, x) in col.iter().enumerate().skip(1) {
                    if x.abs() > amax {
                        (imax, amax) = (q, x.abs());
                    }
                }
                let sgn = if col[imax] < 0.0 { -1.0 } else { 1.0 };
                for (o, &x) in uc.iter_mut().zip(col) {
                    *o = sgn * x;
                }
                if w[src] > thr {
                    m += 1;
                }
            }
            rank[i] = m;
            let wt = weights[i].as_mut_slice();
            for k in 0..d {
                wt[k] = match (k < m, self.transition) {
                    (false, _) => 0.0,
                    (true, RankTransition::Hard) => 1.0,
                    (true, RankTransition::Smooth) => blend_weight(ev[k], thr, self.transition_widths[i]),
                };
            }
            // eq. (11), each kept direction weighted (exactly 1 with a hard transition):
            // Lambda_i = sum_{k < m_i} U_k (h_k / s_k) U_k^T.
            // Column q: L[:, q] = sum_k (U[q, k] h_k / s_k) U[:, k], in the order of k.
            let L = Lambda[i].as_mut_slice();
            L.fill(0.0);
            let inv = &mut ws.inv[..d];
            for k in 0..m {
                inv[k] = wt[k] / ev[k];
            }
            for (q, lc) in L.chunks_exact_mut(d).enumerate() {
                small::axpy_cols(lc, u, d, 0, 0, m, |k| u[q + d * k] * inv[k]);
            }
            // eq. (17): b = a_i - J_dot_i zeta - J_i M^-1 sum_{j<i} N_j tau_j
            let (b, lb) = (&mut ws.b[rows.clone()], &mut ws.lb[rows.clone()]);
            for ((bk, &ak), &jk) in b.iter_mut().zip(&a[rows.clone()]).zip(&Jdz.as_slice()[rows.clone()]) {
                *bk = ak - jk;
            }
            if i > 0 {
                small::gemv(&mut ws.Ms, 1.0, Minv.as_slice(), &ws.s, 0.0);
                match cols {
                    TaskColumns::Range(ks) => small::gemv_t_acc(b, -1.0, jt, nv, &ws.Ms, ks.clone()),
                    TaskColumns::Select(off) => {
                        for (k, bk) in b.iter_mut().enumerate() {
                            *bk += -ws.Ms[off + k];
                        }
                    }
                }
            }
            small::gemv(lb, 1.0, L, b, 0.0);
            let ti = &mut tau_i.as_mut_slice()[nv * i..nv * (i + 1)];
            ti.fill(0.0);
            add_jt_times(ti, 1.0, cols, jt, lb);
            // eq. (18): accumulate N_i tau_i
            if i == 0 {
                ws.s.copy_from_slice(ti);
            } else if projectors == Projectors::Form {
                small::gemv(&mut ws.s, 1.0, N[i].as_slice(), ti, 1.0);
            } else {
                ws.y.copy_from_slice(ti);
                for j in (0..i).rev() {
                    let rj = task_row[j]..task_row[j + 1];
                    let pjt = &PJt.as_slice()[nv * rj.start..nv * rj.end];
                    let jtj = &Jt.as_slice()[nv * rj.start..nv * rj.end];
                    // y <- (I - J_j^T Lambda_j J_j P_j) y
                    let (c, c2) = (&mut ws.c1[rj.clone()], &mut ws.c2[rj.clone()]);
                    c.fill(0.0);
                    small::gemv_t_acc(c, 1.0, pjt, nv, &ws.y, 0..nv);
                    small::gemv(c2, 1.0, Lambda[j].as_slice(), c, 0.0);
                    add_jt_times(&mut ws.y, -1.0, &self.columns[j], jtj, c2);
                }
                for (s, &y) in ws.s.iter_mut().zip(&ws.y) {
                    *s += y;
                }
            }
            if i + 1 < r {
                if projectors == Projectors::Form {
                    // eq. (9): N_{i+1} = N_i - (N_i J_i^T) Lambda_i (J_i P_i)
                    let (head, tail) = N.split_at_mut(i + 1);
                    project_next(
                        cols,
                        rows.clone(),
                        Jt,
                        PJt,
                        &Lambda[i],
                        &head[i],
                        &mut tail[0],
                        &mut ws.NJt,
                        &mut ws.tmp,
                        &mut ws.JP,
                    );
                }
                // P_{i+1} = P_i - (P_i J_i^T) Lambda_i (P_i J_i^T)^T
                let pjt = &PJt.as_slice()[nv * rows.start..nv * rows.end];
                let tmp = &mut ws.tmp[..nv * d];
                small::gemm(tmp, nv, d, 1.0, pjt, Lambda[i].as_slice(), d, 0..d, 0.0);
                small::gemm_sym_update(ws.P.as_mut_slice(), nv, d, -1.0, tmp, pjt, nv);
            }
        }
        for ((t, &s), &nk) in tau.iter_mut().zip(&ws.s).zip(n.iter()) {
            *t = s + nk;
        }
    }
}
