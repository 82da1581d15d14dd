//! `SimState`: everything one closed-loop run needs, preallocated; `step` allocates nothing.
//!
//! **Layout** (as the controller's `Controller` / `ControllerData`, and MuJoCo's
//! `mjModel` / `mjData`): [`SimModel`] describes the loop and does not change while it runs
//! (the plant, the controller's model, the controller, the laws' parameters, the
//! references, the run options, the actuator chain's settings); [`SimData`] is everything
//! the loop writes (the state, the laws' states, the held control output, the actuators'
//! state and the recording). Shapes: `nq = 7 + n`, `nv = 6 + n` for `n` joints, `r` tasks of
//! dimensions `d_i`, `D = sum_i d_i`; task i owns the stacked rows
//! `task_row[i]..task_row[i + 1]` of the controller ([`ControllerData::task_row`]), and its
//! reference and value columns are `value_row[i]..value_row[i + 1]` (`V = value_row[r]`).
//!
//! **Stages of one step** (`SimState::step`; the control stages run every
//! `control_every` steps, their output is held in between):
//! 1. task values: `(xi, zeta, x_d(t), x_dot_d(t)) => (x, e, e_dot)` and the estimate's
//!    `J`, `J_dot zeta`, `M^-1`, `n`;
//! 2. task accelerations: `(e, e_dot, x_ddot_d, v) => a` (eqs. 23–28);
//! 3. control force: `a => tau` (eqs. 9–18, on the estimate);
//! 4. allocation: `tau => u_command` and which integrators are held (anti-windup); then
//!    the laws' states advance over the control period;
//! 5. applied force: `u_command => u_actual` (lag and limits) `=> A_plant(xi) u_actual`
//!    (or `tau` itself without actuators);
//! 6. integration: `(xi, zeta, applied tau, current) => (xi, zeta)` over `dt`.
use super::laws::LawState;
use super::{Law, Reference};
use crate::actuators::{
    apply_faults, ActuatorLag, Allocator, AllocatorData, CommandStage, Priority, ThrusterFault,
};
use crate::algorithms::{actuation_matrix, forward_kinematics, step_in as integrate, Integrator};
use crate::control::{small, Controller, ControllerData, Projectors, TaskKind};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::hydro::current::{Current, Flow};
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// Row-major time series, one row per recorded step (the state at the start of the step):
/// every control update by default, every integration step with `record_steps`. On an
/// integration step between two control updates the task columns, `tau`, `u_command` and
/// `residual` repeat the last update's (they are held); `t`, `xi`, `zeta`, `u_actual` and
/// `tau_applied` are the step's own. Every task quantity is one flat buffer whose row holds
/// all tasks side by side: task i's columns are the controller's `task_row[i]..task_row[i + 1]`
/// (of `D`) for `error` .. `v`, and `value_row[i]..value_row[i + 1]` (of `V`) for `reference`
/// and `value`; `rank` has `r` columns.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// rows: the time `t` of the row.
    pub t: Vec<f64>,
    /// rows x nq: the configuration `xi = [p; q; theta]` (eq. 1a).
    pub xi: Vec<f64>,
    /// rows x nv: the velocity `zeta = [v; w; theta_dot]` (eq. 1a).
    pub zeta: Vec<f64>,
    /// rows x nv: the controller's `tau` (eq. 18), held between control updates.
    pub tau: Vec<f64>,
    /// rows x V: each task's desired value `x_d` (`[p_d; q_d]`, `p_d` or `theta_d`).
    pub reference: Vec<f64>,
    /// rows x V: each task's value `x` (the same layout).
    pub value: Vec<f64>,
    /// rows x D: the task errors `e_i = x_i - x_d,i` (design.md, "Tasks").
    pub error: Vec<f64>,
    /// rows x D: the error rates `e_dot_i = J_i zeta - x_dot_d,i`.
    pub error_rate: Vec<f64>,
    /// rows x D: the task accelerations `a_i` the laws command (eqs. 23, 28).
    pub acceleration: Vec<f64>,
    /// rows x D if some law has a state (GSTA), else empty: the sliding variables `sigma_i`
    /// (eq. 26); the columns of stateless laws (PD) stay zero.
    pub sigma: Vec<f64>,
    /// rows x D (as `sigma`): GSTA's integrator states `v_i` (eq. 28).
    pub v: Vec<f64>,
    /// rows x r: each task's rank `m_i` (Remark 1).
    pub rank: Vec<i64>,
    /// rows x n_actuators with actuators (empty without): the commands sent, `u_command`.
    pub u_command: Vec<f64>,
    /// rows x n_actuators: the lagged and clipped actuator outputs `u_actual`.
    pub u_actual: Vec<f64>,
    /// rows x nv: the allocation residual `A u - tau` (the allocator's `u`).
    pub residual: Vec<f64>,
    /// rows x nv: the generalized force the plant received, `A_plant(xi) u_actual`.
    pub tau_applied: Vec<f64>,
    /// With actuators (r per row): each task's acceleration miss `|J_i M^-1 (A u - tau)|` of
    /// the allocation (the square roots of the allocator's level costs).
    pub allocation_miss: Vec<f64>,
}

/// The actuator chain's description: allocation on the controller's model, then the plant's
/// actuator lag and limits, then `A_plant(xi) u_actual` into the plant.
#[derive(Clone, Debug)]
pub struct ActuationModel {
    /// The allocator, on the controller's model (its nominal limits are `alloc.lower/upper`).
    pub alloc: Allocator,
    /// Thruster faults on the plant (each with its time and kind).
    pub faults: Vec<ThrusterFault>,
    /// Whether the allocator is told of a fault (solves within the faulted limits).
    pub tell_allocator: bool,
    /// What is sent to the actuators given the allocation ([`CommandStage`]).
    pub stage: CommandStage,
    /// n_actuators: the controller's model's lag gains over the control period,
    /// `1 - exp(-control_dt / T)` (1 without lag).
    pub gain_est: Vec<f64>,
    /// n_actuators: the plant's actuator lower limits before any fault.
    plant_lower0: Vec<f64>,
    /// n_actuators: the plant's actuator upper limits before any fault.
    plant_upper0: Vec<f64>,
}

/// The actuator chain's data.
#[derive(Clone, Debug)]
pub struct ActuationData {
    /// The allocator's output record (`u`, residual, saturation, level costs) and workspace.
    pub ad: AllocatorData,
    /// The plant's actuator lag: its state `u_actual` (n_actuators) and its current limits
    /// (the plant's, changed by faults).
    pub lag: ActuatorLag,
    /// nv x n_actuators: the plant's actuation matrix `A_plant(xi)`.
    pub A_plant: DMatrix<f64>,
    /// nv: the force the plant receives, `A_plant(xi) u_actual`.
    pub tau_applied: DVector<f64>,
    /// Per fault: whether it acts yet.
    pub fault_active: Vec<bool>,
    /// n_actuators: the command sent, `u_command`, held until the next control update.
    pub command: Vec<f64>,
    /// n_actuators: the controller's copy of the lag state (on its model's lag gains).
    pub u_est: Vec<f64>,
    /// n_actuators: the lower and upper bounds the allocator knows (nominal, or after the
    /// faults it is told).
    pub known_lower: Vec<f64>,
    pub known_upper: Vec<f64>,
    /// n_actuators: this allocation's lower and upper bounds (the known ones, or what the lag
    /// can reach by the end of the control period).
    bound_lower: Vec<f64>,
    bound_upper: Vec<f64>,
}

/// Relative allocation residual above which a saturated allocation holds the integrators
/// (`uvms_osc.simulation.SATURATION_TOL`).
pub const SATURATION_TOL: f64 = crate::actuators::allocator::REALIZED_TOL;

/// The relative slack allowed in `control_dt / dt` being an integer (as
/// `uvms_osc.options`: 0.01 / 0.002 = 4.999999999999999).
const RATIO_SLACK: f64 = 1e-9;

/// `round(control_dt / dt)`, or an error naming `control_dt` if it is not a positive
/// integer multiple of `dt`.
pub fn control_every(control_dt: f64, dt: f64) -> Result<usize> {
    let ratio = control_dt / dt;
    let k = ratio.round();
    if !(control_dt.is_finite() && control_dt > 0.0) || k < 1.0 || (ratio - k).abs() > RATIO_SLACK * ratio {
        return Err(Error::Input(format!(
            "control_dt: expected an integer multiple of dt = {dt} s, got {control_dt} s ({ratio:.6} steps)"
        )));
    }
    Ok(k as usize)
}

/// `r` tasks need `r` laws and `r` references: the one count check of a native loop.
pub fn check_counts(tasks: usize, laws: usize, references: usize) -> Result<()> {
    if laws != tasks || references != tasks {
        return Err(Error::Input(format!(
            "{tasks} tasks, {laws} laws and {references} references: expected equal numbers"
        )));
    }
    Ok(())
}

impl ActuationData {
    /// Faults whose time has come change the plant's limits (the lag's clip) and, if the
    /// allocator is told, the bounds it knows.
    pub fn apply_faults(&mut self, am: &ActuationModel, t: f64, dt: f64) {
        if am.faults.is_empty() {
            return;
        }
        let changed = apply_faults(
            &am.faults,
            &mut self.fault_active,
            t,
            dt,
            &am.plant_lower0,
            &am.plant_upper0,
            &mut self.lag.lower,
            &mut self.lag.upper,
        );
        if changed && am.tell_allocator {
            self.known_lower.copy_from_slice(&self.lag.lower);
            self.known_upper.copy_from_slice(&self.lag.upper);
        }
    }

    /// The bounds of this allocation: the known limits, or (lag-aware allocation) the thrust
    /// the lag can deliver by the end of the control period from the controller's copy of its
    /// state.
    pub fn allocation_bounds(&mut self, am: &ActuationModel) {
        for j in 0..self.u_est.len() {
            let (lo, hi) = (self.known_lower[j], self.known_upper[j]);
            let u = self.u_est[j].max(lo).min(hi);
            self.u_est[j] = u;
            let g = am.gain_est[j];
            if am.stage == CommandStage::LagAllocate && g < 1.0 {
                self.bound_lower[j] = (u + g * (lo - u)).max(lo);
                self.bound_upper[j] = (u + g * (hi - u)).min(hi);
            } else {
                self.bound_lower[j] = lo;
                self.bound_upper[j] = hi;
            }
        }
        self.ad.set_limits(&self.bound_lower, &self.bound_upper);
    }

    /// The command for the allocation `ad.u`, and the controller's lag copy advanced by it.
    /// The command is held for a control period, `control_every` steps of the exact discrete
    /// lag, so `gain_est` is the lag's gain over the period, `1 - exp(-control_dt / T)`
    /// (the one-step gain when `control_dt = dt`).
    pub fn command_stage(&mut self, am: &ActuationModel) {
        for j in 0..self.command.len() {
            let (lo, hi) = (self.known_lower[j], self.known_upper[j]);
            let (u, g) = (self.u_est[j], am.gain_est[j]);
            let target = self.ad.u[j];
            let c = match am.stage {
                CommandStage::Hold => target,
                _ if g >= 1.0 => target,
                _ => (u + (target - u) / g).max(lo).min(hi),
            };
            self.command[j] = c;
            let next = if g >= 1.0 { c } else { u + g * (c - u) };
            self.u_est[j] = next.max(lo).min(hi);
        }
    }

    /// The allocation hit a limit and could not realize `tau`:
    /// `|A u - tau|_inf > SATURATION_TOL max(1, |tau|_inf)` with some actuator saturated.
    pub fn saturated_allocation(&self, tau: &[f64]) -> bool {
        let scale = tau.iter().fold(1.0f64, |a, x| a.max(x.abs()));
        self.ad.saturated.iter().any(|&s| s) && self.ad.residual.amax() > SATURATION_TOL * scale
    }

    /// Back to the start of a run: nominal limits, no fault active, the lag and its copy at
    /// rest (clipped to the limits), the allocator's warm start dropped.
    fn reset(&mut self, am: &ActuationModel) {
        self.lag.lower.copy_from_slice(&am.plant_lower0);
        self.lag.upper.copy_from_slice(&am.plant_upper0);
        self.lag.reset();
        self.known_lower.copy_from_slice(&am.alloc.lower);
        self.known_upper.copy_from_slice(&am.alloc.upper);
        for a in self.fault_active.iter_mut() {
            *a = false;
        }
        for j in 0..self.u_est.len() {
            self.u_est[j] = 0.0f64.max(self.known_lower[j]).min(self.known_upper[j]);
        }
        self.ad.reset();
    }
}

/// True when `forward_kinematics` (and so every pose, Jacobian and actuation matrix) of `a` and
/// `b` is bitwise the same at every `xi`: the same parents, joint placements `X_PJ`, axes and
/// thrusters (link and unit wrench). Inertia, buoyancy and hydrodynamics may differ.
pub fn same_kinematics(a: &Model, b: &Model) -> bool {
    a.nq == b.nq
        && a.links.len() == b.links.len()
        && a.links.iter().zip(&b.links).all(|(x, y)| {
            x.parent == y.parent && x.X_PJ.R == y.X_PJ.R && x.X_PJ.p == y.X_PJ.p && x.axis == y.axis
        })
        && a.thrusters.len() == b.thrusters.len()
        && a.thrusters.iter().zip(&b.thrusters).all(|(x, y)| x.link == y.link && x.wrench == y.wrench)
}

/// The description of one closed-loop run: fixed once the run is built (the builder methods
/// of [`SimState`] set it up), read by every step.
#[derive(Clone, Debug)]
pub struct SimModel {
    /// The plant the loop integrates: eq. (1)'s `M(xi)`, `n(xi, zeta)` of the real vehicle.
    pub plant: Arc<Model>,
    /// The controller's model, the estimate `M_hat`, `n_hat` of eqs. (6)–(18).
    pub estimate: Arc<Model>,
    /// The controller's settings: the r tasks, `d_i`, rank thresholds `eps_i`, transition.
    pub ctrl: Controller,
    /// Per task (r): the law's parameters (eq. 23 PD or eqs. 24–28 GSTA).
    pub laws: Vec<Law>,
    /// Per task (r): the reference `x_d(t)`, `x_dot_d(t)`, `x_ddot_d(t)`.
    pub refs: Vec<Reference>,
    /// nq: the initial configuration `xi(0)` (eq. 1a).
    pub xi0: Vec<f64>,
    /// nv: the initial velocity `zeta(0)`.
    pub zeta0: Vec<f64>,
    /// The integration step `dt` (s).
    pub dt: f64,
    /// The plant's integrator (explicit Euler, the paper's ODE1, by default).
    pub integrator: Integrator,
    /// Integration steps per control update (`control_dt / dt`, 1: the paper's loop).
    pub control_every: usize,
    /// The control period `control_dt` (s) the laws advance by (`dt` when `control_every = 1`).
    pub control_dt: f64,
    /// Record every integration step (`record="step"`) instead of every control update.
    pub record_steps: bool,
    /// The horizon in integration steps.
    pub n_steps: usize,
    /// The rows of the recording the horizon needs.
    pub n_rows: usize,
    /// The sea current the plant moves in (None: still water). The controller's model does
    /// not know it. Sampled at the start of each step and held over it.
    pub current: Option<Current>,
    /// Per task (r): the width of its reference/value columns ([`TaskKind::value_dim`]: 7 for
    /// poses, 3 for positions, n for joints).
    pub value_dims: Vec<usize>,
    /// r + 1 offsets: task i's reference/value columns are `value_row[i]..value_row[i + 1]`,
    /// `value_row[r] = V`.
    pub value_row: Vec<usize>,
    /// The actuator chain between the controller and the plant; None applies `tau` directly
    /// (ideal actuation, the paper's).
    pub actuation: Option<ActuationModel>,
    /// The plant and the estimate have the same tree, joint placements, axes and thrusters
    /// ([`same_kinematics`], checked at construction; the study's perturbed plant differs in
    /// inertia and hydrodynamics only), so the estimate's `forward_kinematics` at `xi`, which
    /// `prepare` computes, is bitwise the plant's, and the plant's actuation matrix is formed
    /// from it instead of a second `forward_kinematics`. Setting it false always recomputes.
    pub share_kinematics: bool,
}

/// Everything a run writes: the state, the laws' states, the control output held between
/// updates, the actuators' state and the recording.
#[derive(Clone, Debug)]
pub struct SimData {
    /// nq: the plant's configuration `xi` at step `k` (eq. 1a).
    pub xi: Vec<f64>,
    /// nv: the plant's velocity `zeta` at step `k`.
    pub zeta: Vec<f64>,
    /// Integration steps taken.
    pub k: usize,
    /// Rows recorded so far.
    pub rows: usize,
    /// None while running; why the run stopped early (a non-finite value, a failed solve).
    pub status: Option<String>,
    /// The plant's kinematics and dynamics workspace.
    pub pdata: Data,
    /// The estimate's kinematics and dynamics workspace (`prepare` fills it).
    pub edata: Data,
    /// The controller's output record (`J`, `Lambda_i`, `U_i`, ranks, weights, `tau`): held
    /// between control updates.
    pub cd: ControllerData,
    /// Per task (r): the law's state (GSTA's integrator `v`).
    pub laws: Vec<LawState>,
    /// The actuator chain's state (with [`SimModel::actuation`]).
    pub actuation: Option<ActuationData>,
    pub rec: Recording,
    /// Per task: the reference's value `x_d` at the last update (7 for a pose, even for a
    /// position task; n for the joints).
    rv: Vec<Vec<f64>>,
    /// Per task: the reference's rate `x_dot_d` (6 for a pose, d_i otherwise).
    rr: Vec<Vec<f64>>,
    /// Per task: the reference's acceleration `x_ddot_d` (6 for a pose, d_i otherwise).
    ra: Vec<Vec<f64>>,
    /// D: the task errors `e` (rows `task_row[i]..`, as the controller stacks them); held
    /// between updates.
    e: Vec<f64>,
    /// D: the error rates `e_dot = J zeta - x_dot_d`.
    ed: Vec<f64>,
    /// D: the task accelerations `a` the laws command (eqs. 23, 28), the controller's input.
    a: Vec<f64>,
    /// V: the task values `x` (columns `value_row[i]..`).
    val: Vec<f64>,
    /// Per task: its integrators are held this update (anti-windup).
    held_tasks: Vec<bool>,
    /// max d_i zeros: the weights of a held task's integrator.
    zero_weights: Vec<f64>,
}

/// One closed-loop run: its description and its data.
#[derive(Clone, Debug)]
pub struct SimState {
    /// What the run is (fixed while it runs).
    pub model: SimModel,
    /// What the run writes.
    pub data: SimData,
}

impl SimState {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        plant: Arc<Model>,
        estimate: Arc<Model>,
        ctrl: Controller,
        laws: Vec<Law>,
        refs: Vec<Reference>,
        xi0: Vec<f64>,
        zeta0: Vec<f64>,
        dt: f64,
        n_steps: usize,
        integrator: Integrator,
    ) -> Result<SimState> {
        let r = ctrl.tasks.len();
        check_counts(r, laws.len(), refs.len())?;
        if plant.nv != estimate.nv {
            return Err(Error::Input(format!(
                "plant has nv = {}, the controller's model nv = {}",
                plant.nv, estimate.nv
            )));
        }
        if xi0.len() != plant.nq || zeta0.len() != plant.nv {
            return Err(Error::Input(format!(
                "xi0, zeta0: expected {} and {} numbers, got {} and {}",
                plant.nq,
                plant.nv,
                xi0.len(),
                zeta0.len()
            )));
        }
        let mut value_dims = Vec::with_capacity(r);
        for (i, t) in ctrl.tasks.iter().enumerate() {
            if let TaskKind::External(_) = t {
                return Err(Error::Input(format!(
                    "tasks[{i}]: only built-in tasks run natively; use uvms_osc.simulate"
                )));
            }
            if !t.accepts(&estimate, &refs[i]) {
                if let (TaskKind::Joint, Reference::Joint { theta, .. }) = (t, &refs[i]) {
                    return Err(Error::Input(format!(
                        "references[{i}]: {} joint angles for {} joints",
                        theta.len(),
                        estimate.n_joints
                    )));
                }
                return Err(Error::Input(format!(
                    "references[{i}]: does not fit task {t:?} (pose tasks take MinJerkWaypoints or PoseReference, the joint task a JointReference); use uvms_osc.simulate for others"
                )));
            }
            value_dims.push(t.value_dim(&estimate));
        }
        let dims = &ctrl.dims;
        for (i, l) in laws.iter().enumerate() {
            if l.dim() != dims[i] {
                return Err(Error::Input(format!(
                    "task_laws[{i}]: sized for {} coordinates, the task has {}",
                    l.dim(),
                    dims[i]
                )));
            }
        }
        let mut value_row = vec![0];
        for &vd in &value_dims {
            value_row.push(value_row.last().copied().unwrap_or(0) + vd);
        }
        // A reference evaluates a full pose (7 values, 6 rates) even for a position task.
        let per = |f: &dyn Fn(&TaskKind, usize) -> usize| {
            ctrl.tasks.iter().zip(dims).map(|(t, &d)| vec![0.0; f(t, d)]).collect::<Vec<_>>()
        };
        let is_pos = |t: &TaskKind| matches!(t, TaskKind::Position(_));
        let rv = per(&|t, _| if is_pos(t) { 7 } else { t.value_dim(&estimate) });
        let rr = per(&|t, d| if is_pos(t) { 6 } else { d });
        let ra = per(&|t, d| if is_pos(t) { 6 } else { d });
        let D = ctrl.total_dim();
        let data = SimData {
            xi: xi0.clone(),
            zeta: zeta0.clone(),
            k: 0,
            rows: 0,
            status: None,
            pdata: Data::new(&plant),
            edata: Data::new(&estimate),
            cd: ctrl.data(&estimate),
            laws: laws.iter().map(Law::state).collect(),
            actuation: None,
            rec: Recording::default(),
            rv,
            rr,
            ra,
            e: vec![0.0; D],
            ed: vec![0.0; D],
            a: vec![0.0; D],
            val: vec![0.0; value_row[r]],
            held_tasks: vec![false; r],
            zero_weights: vec![0.0; dims.iter().copied().max().unwrap_or(0)],
        };
        let model = SimModel {
            share_kinematics: same_kinematics(&plant, &estimate),
            plant,
            estimate,
            ctrl,
            laws,
            refs,
            xi0,
            zeta0,
            dt,
            integrator,
            control_every: 1,
            control_dt: dt,
            record_steps: false,
            n_steps,
            n_rows: n_steps,
            current: None,
            value_dims,
            value_row,
            actuation: None,
        };
        Ok(SimState { model, data }.sized())
    }

    /// Size the recording for `n_rows` rows.
    fn sized(mut self) -> SimState {
        let m = &self.model;
        let (n, nq, nv) = (m.n_rows, m.plant.nq, m.plant.nv);
        let (r, D, V) = (m.ctrl.tasks.len(), m.ctrl.total_dim(), m.value_row[m.ctrl.tasks.len()]);
        let stateful = if m.laws.iter().any(Law::is_stateful) { n * D } else { 0 };
        let act = |w: usize| if m.actuation.is_some() { vec![0.0; n * w] } else { vec![] };
        let na = m.plant.n_actuators();
        self.data.rec = Recording {
            t: vec![0.0; n],
            xi: vec![0.0; n * nq],
            zeta: vec![0.0; n * nv],
            tau: vec![0.0; n * nv],
            reference: vec![0.0; n * V],
            value: vec![0.0; n * V],
            error: vec![0.0; n * D],
            error_rate: vec![0.0; n * D],
            acceleration: vec![0.0; n * D],
            sigma: vec![0.0; stateful],
            v: vec![0.0; stateful],
            rank: vec![0; n * r],
            u_command: act(na),
            u_actual: act(na),
            residual: act(nv),
            tau_applied: act(nv),
            allocation_miss: act(r),
        };
        self
    }

    /// Run the controller, the laws and the allocation every `control_dt` (an integer
    /// multiple of `dt`; None: every step) with their output held in between, and record
    /// every integration step (`record_steps`) or every control update.
    pub fn with_control(mut self, control_dt: Option<f64>, record_steps: bool) -> Result<SimState> {
        let m = &mut self.model;
        let every = match control_dt {
            None => 1,
            Some(c) => control_every(c, m.dt)?,
        };
        m.control_every = every;
        m.control_dt = if every == 1 { m.dt } else { control_dt.unwrap_or(m.dt) };
        m.record_steps = record_steps;
        m.n_rows = if record_steps { m.n_steps } else { m.n_steps.div_ceil(every) };
        if let Some(am) = &mut m.actuation {
            am.gain_est = ActuatorLag::new(&m.estimate, m.control_dt).gain;
        }
        Ok(self.sized())
    }

    /// Put `allocator` (on the controller's model) and the plant's actuator lag and limits
    /// between the controller and the plant.
    pub fn with_actuators(mut self, allocator: Allocator) -> Result<SimState> {
        let m = &mut self.model;
        let na = allocator.n_actuators();
        if allocator.weights.len() != m.estimate.nv || na != m.estimate.n_actuators() {
            return Err(Error::Input(
                "allocator: its model's size or actuators differ from the controller's model".into(),
            ));
        }
        if m.plant.n_actuators() != na {
            return Err(Error::Input(format!(
                "allocator: has {na} actuators, the plant {}",
                m.plant.n_actuators()
            )));
        }
        let nv = m.plant.nv;
        let lag = ActuatorLag::new(&m.plant, m.dt);
        // The controller's copy of the lag over the hold interval `control_dt` (see
        // `ActuationData::command_stage`; `with_control` sets it again).
        let est_lag = ActuatorLag::new(&m.estimate, m.control_dt);
        self.data.actuation = Some(ActuationData {
            ad: allocator.data_tasks(&m.estimate, &m.ctrl.dims),
            known_lower: allocator.lower.clone(),
            known_upper: allocator.upper.clone(),
            bound_lower: allocator.lower.clone(),
            bound_upper: allocator.upper.clone(),
            u_est: est_lag.u.clone(),
            A_plant: DMatrix::zeros(nv, na),
            tau_applied: DVector::zeros(nv),
            fault_active: vec![],
            command: vec![0.0; na],
            lag: lag.clone(),
        });
        m.actuation = Some(ActuationModel {
            alloc: allocator,
            faults: vec![],
            tell_allocator: true,
            stage: CommandStage::Hold,
            gain_est: est_lag.gain,
            plant_lower0: lag.lower,
            plant_upper0: lag.upper,
        });
        Ok(self.sized())
    }

    /// Thruster faults on the plant (after [`SimState::with_actuators`]); `tell_allocator`:
    /// the allocator solves within the faulted limits from the fault's time on.
    pub fn with_faults(mut self, faults: Vec<ThrusterFault>, tell_allocator: bool) -> Result<SimState> {
        for (i, f) in faults.iter().enumerate() {
            f.check(&self.model.plant, &format!("faults[{i}]"))?;
        }
        let (Some(am), Some(ad)) = (&mut self.model.actuation, &mut self.data.actuation) else {
            if faults.is_empty() {
                return Ok(self);
            }
            return Err(Error::Input("faults: need actuators (an allocator)".into()));
        };
        ad.fault_active = vec![false; faults.len()];
        am.faults = faults;
        am.tell_allocator = tell_allocator;
        Ok(self)
    }

    /// The command stage between the allocation and the lagged actuators.
    pub fn with_command_stage(mut self, stage: CommandStage) -> Result<SimState> {
        match &mut self.model.actuation {
            Some(am) => am.stage = stage,
            None if stage == CommandStage::Hold => {}
            None => return Err(Error::Input("command_stage: needs actuators (an allocator)".into())),
        }
        Ok(self)
    }

    /// The sea current the plant moves in (None: still water).
    pub fn with_current(mut self, current: Option<Current>) -> SimState {
        self.model.current = current;
        self
    }

    /// Back to the initial state, laws and actuators reset; the recording is overwritten
    /// from row 0.
    pub fn reset(&mut self) {
        let (m, d) = (&self.model, &mut self.data);
        if let (Some(am), Some(ad)) = (&m.actuation, &mut d.actuation) {
            ad.reset(am);
        }
        d.xi.copy_from_slice(&m.xi0);
        d.zeta.copy_from_slice(&m.zeta0);
        d.k = 0;
        d.rows = 0;
        d.status = None;
        for (l, st) in m.laws.iter().zip(&mut d.laws) {
            l.reset(st);
        }
    }

    pub fn done(&self) -> bool {
        self.data.k >= self.model.n_steps || self.data.status.is_some()
    }

    /// One integration step of the closed loop (the order of `uvms_osc.simulate`), with a
    /// control update first when `k` is a multiple of `control_every`. Returns false when the
    /// run is over (the horizon reached or a non-finite value stopped it).
    pub fn step(&mut self) -> bool {
        if self.done() {
            return false;
        }
        let (m, d) = (&self.model, &mut self.data);
        let k = d.k;
        let t = k as f64 * m.dt;
        let control = k % m.control_every == 0;
        let record = control || m.record_steps;
        let row = d.rows;
        // (t, fault times) => the plant's actuator limits: every integration step (the
        // allocator, if told, sees them at the next control update)
        if let (Some(am), Some(ad)) = (&m.actuation, &mut d.actuation) {
            ad.apply_faults(am, t, m.dt);
        }
        if control {
            // 1. (xi, zeta, x_d(t)) => (x, e, e_dot), the estimate's J, J_dot zeta, M^-1, n
            if let Err(e) = d.task_values(m, t) {
                d.status = Some(format!("{e} at t={t:.4}"));
                return false;
            }
            d.task_accelerations(m); // 2. (e, e_dot, x_ddot_d, v) => a
            d.record_tasks(m, row); //    (the task columns, v before its advance)
            d.control_force(m); // 3. a => tau
            d.allocation(m); // 4. tau => u_command, held integrators
            d.advance_laws(m); //    (held, h_k, U_i) => v over control_dt
        } else if record {
            // a held step: the task columns repeat the last update's numbers
            d.record_tasks(m, row);
        }
        if record {
            d.record_state(m, row, t);
        }
        d.k = k + 1;
        if control && d.cd.tau.iter().any(|x| !x.is_finite()) {
            d.status = Some(format!("non-finite control force at t={t:.4}"));
            return false;
        }
        let flow = m.current.as_ref().map(|c| c.at(t));
        d.applied_force(m, control, record.then_some(row)); // 5. u_command => u_actual => A u_actual
                                                            // 6. (xi, zeta, applied tau, current) => (xi, zeta) after dt
        if let Err(e) = d.integration(m, flow.as_ref()) {
            d.status = Some(format!("{e} after t={t:.4}"));
            return false;
        }
        if d.xi.iter().chain(d.zeta.iter()).any(|x| !x.is_finite()) {
            d.status = Some(format!("non-finite state after t={t:.4}"));
            return false;
        }
        true
    }

    /// Up to `n` steps; returns how many were taken.
    pub fn run(&mut self, n: usize) -> usize {
        let mut taken = 0;
        while taken < n && self.step() {
            taken += 1;
        }
        taken
    }
}

impl SimData {
    /// (xi, zeta, x_d(t), x_dot_d(t)) => (x, e, e_dot), and the estimate's kinematics,
    /// `J`, `J_dot zeta`, `M^-1`, `n` (the controller's `prepare`).
    fn task_values(&mut self, m: &SimModel, t: f64) -> Result<()> {
        let (est, nv) = (&*m.estimate, m.estimate.nv);
        m.ctrl.prepare(est, &mut self.edata, &mut self.cd, &self.xi, &self.zeta)?;
        for (i, task) in m.ctrl.tasks.iter().enumerate() {
            m.refs[i].evaluate(t, &mut self.rv[i], &mut self.rr[i], &mut self.ra[i]);
            let rows = self.cd.rows(i);
            task.error(est, &self.edata, &self.xi, &self.rv[i], &mut self.e[rows.clone()]);
            // error rate: J zeta - x_dot_d
            let jt = &self.cd.Jt.as_slice()[nv * rows.start..nv * rows.end];
            for (r, jr) in jt.chunks_exact(nv).enumerate() {
                self.ed[rows.start + r] = small::dot(jr, &self.zeta) - self.rr[i][r];
            }
            let vals = m.value_row[i]..m.value_row[i + 1];
            task.value(est, &self.edata, &self.xi, &mut self.val[vals]); // the logged task value
        }
        Ok(())
    }

    /// (e, e_dot, x_ddot_d, law states) => a (eqs. 23–28), and GSTA's `sigma_i`, `v_dot_i`.
    fn task_accelerations(&mut self, m: &SimModel) {
        for (i, law) in m.laws.iter().enumerate() {
            let rows = self.cd.rows(i);
            let (e, ed) = (&self.e[rows.clone()], &self.ed[rows.clone()]);
            law.command(&mut self.laws[i], e, ed, &self.ra[i], &mut self.a[rows]);
        }
    }

    /// a => tau (eqs. 9–18, on the estimate).
    fn control_force(&mut self, m: &SimModel) {
        m.ctrl.solve(&mut self.cd, &self.a, Projectors::Skip);
    }

    /// tau => u_command (held until the next update), and which tasks' integrators are held:
    /// a saturated allocation that cannot realize tau holds them (conditional-integration
    /// anti-windup, as uvms_osc.simulate). A flat allocation's miss is everyone's; a
    /// prioritized one says which tasks it served and holds only those it missed (by more
    /// than SATURATION_TOL).
    fn allocation(&mut self, m: &SimModel) {
        let mut held = false;
        if let (Some(am), Some(ad)) = (&m.actuation, &mut self.actuation) {
            if self.cd.tau.iter().all(|x| x.is_finite()) {
                ad.allocation_bounds(am);
                let (tau, cd) = (self.cd.tau.as_slice(), &self.cd);
                am.alloc.allocate_tasks(
                    &m.estimate,
                    &self.edata,
                    &mut ad.ad,
                    tau,
                    &cd.Jt,
                    &cd.task_row,
                    &cd.Minv,
                );
                held = ad.saturated_allocation(tau);
                // u => the command, held until the next control update
                ad.command_stage(am);
            }
        }
        for i in 0..m.laws.len() {
            self.held_tasks[i] = held
                && match (&m.actuation, &self.actuation) {
                    (Some(am), Some(ad)) if am.alloc.priority == Priority::Tasks => {
                        ad.ad.task_missed(i, SATURATION_TOL)
                    }
                    _ => true,
                };
        }
    }

    /// (held tasks, weights h_k, bases U_i, ranks m_i) => law states advanced over the
    /// control period.
    fn advance_laws(&mut self, m: &SimModel) {
        for (i, law) in m.laws.iter().enumerate() {
            let w = if self.held_tasks[i] {
                &self.zero_weights[..m.ctrl.dims[i]]
            } else {
                self.cd.weights[i].as_slice()
            };
            law.advance(&mut self.laws[i], m.control_dt, &self.cd.U[i], w, self.cd.rank[i]);
        }
    }

    /// u_command (held) => u_actual (the plant's lag toward it, clipped) => the applied force
    /// `A_plant(xi) u_actual`; nothing without actuators (tau is applied). On a control step
    /// the estimate's kinematics at xi, from `prepare`, serve when they are the plant's.
    fn applied_force(&mut self, m: &SimModel, control: bool, record_row: Option<usize>) {
        let (Some(ad), Some(_)) = (&mut self.actuation, &m.actuation) else { return };
        let nv = m.plant.nv;
        ad.lag.update(&ad.command);
        if m.share_kinematics && control {
            // the same thrusters on the same kinematics: the allocation's A(xi) is the plant's
            ad.A_plant.copy_from(&ad.ad.A);
        } else {
            forward_kinematics(&m.plant, &mut self.pdata, &self.xi);
            actuation_matrix(&m.plant, &self.pdata, &mut ad.A_plant);
        }
        let na = ad.lag.u.len();
        for r in 0..nv {
            let mut s = 0.0;
            for c in 0..na {
                s += ad.A_plant[(r, c)] * ad.lag.u[c];
            }
            ad.tau_applied[r] = s;
        }
        if let Some(row) = record_row {
            let rec = &mut self.rec;
            rec.u_command[row * na..(row + 1) * na].copy_from_slice(&ad.command);
            let nt = m.ctrl.tasks.len();
            let r = ad.ad.level_costs.len().saturating_sub(1).min(nt);
            for i in 0..r {
                rec.allocation_miss[row * nt + i] = ad.ad.level_costs[i].sqrt();
            }
            rec.u_actual[row * na..(row + 1) * na].copy_from_slice(&ad.lag.u);
            rec.residual[row * nv..(row + 1) * nv].copy_from_slice(ad.ad.residual.as_slice());
            rec.tau_applied[row * nv..(row + 1) * nv].copy_from_slice(ad.tau_applied.as_slice());
        }
    }

    /// (xi, zeta, applied tau, flow) => (xi, zeta) after dt.
    fn integration(&mut self, m: &SimModel, flow: Option<&Flow>) -> Result<()> {
        let applied = match &self.actuation {
            Some(ad) => ad.tau_applied.as_slice(),
            None => self.cd.tau.as_slice(),
        };
        integrate(&m.plant, &mut self.pdata, &mut self.xi, &mut self.zeta, applied, m.dt, m.integrator, flow)
    }

    /// (x_d, x, e, e_dot, a, sigma_i, v_i) => row `row` of the task columns (the current task
    /// numbers: this update's, or the held ones between updates).
    fn record_tasks(&mut self, m: &SimModel, row: usize) {
        let rec = &mut self.rec;
        let (D, V) = (self.a.len(), self.val.len());
        rec.value[row * V..(row + 1) * V].copy_from_slice(&self.val);
        for (i, &vd) in m.value_dims.iter().enumerate() {
            let c = row * V + m.value_row[i];
            rec.reference[c..c + vd].copy_from_slice(&self.rv[i][..vd]);
        }
        rec.error[row * D..(row + 1) * D].copy_from_slice(&self.e);
        rec.error_rate[row * D..(row + 1) * D].copy_from_slice(&self.ed);
        rec.acceleration[row * D..(row + 1) * D].copy_from_slice(&self.a);
        if !rec.sigma.is_empty() {
            for (i, law) in m.laws.iter().enumerate() {
                if law.is_stateful() {
                    let rows = self.cd.rows(i);
                    let c = row * D + rows.start..row * D + rows.end;
                    rec.sigma[c.clone()].copy_from_slice(&self.laws[i].sigma);
                    rec.v[c].copy_from_slice(&self.laws[i].v);
                }
            }
        }
    }

    /// (t, xi, zeta, tau, m_i) => row `row`'s time, state, `tau` and task ranks.
    fn record_state(&mut self, m: &SimModel, row: usize, t: f64) {
        let (nq, nv, r) = (m.plant.nq, m.plant.nv, m.ctrl.tasks.len());
        let rec = &mut self.rec;
        rec.t[row] = t;
        rec.xi[row * nq..(row + 1) * nq].copy_from_slice(&self.xi);
        rec.zeta[row * nv..(row + 1) * nv].copy_from_slice(&self.zeta);
        rec.tau[row * nv..(row + 1) * nv].copy_from_slice(self.cd.tau.as_slice());
        for i in 0..r {
            rec.rank[row * r + i] = self.cd.rank[i] as i64;
        }
        self.rows = row + 1;
    }
}
