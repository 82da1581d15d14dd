//! `SimState`: everything one closed-loop run needs, preallocated; `step` allocates nothing.
use super::{Law, Reference};
use crate::actuators::{
    apply_faults, ActuatorLag, Allocator, AllocatorData, CommandStage, Priority, ThrusterFault,
};
use crate::algorithms::{actuation_matrix, forward_kinematics, step_in as integrate, Integrator};
use crate::control::{small, Controller, ControllerData, Projectors, TaskKind};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::hydro::current::Current;
use crate::model::Model;
use nalgebra::{DMatrix, DVector};
use std::sync::Arc;

/// Row-major time series, one row per recorded step (the state at the start of the step):
/// every control update by default, every integration step with `record_steps`. On an
/// integration step between two control updates the task rows, `tau`, `u_command` and
/// `residual` repeat the last update's (they are held); `t`, `xi`, `zeta`, `u_actual` and
/// `tau_applied` are the step's own.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub t: Vec<f64>,
    pub xi: Vec<f64>,
    pub zeta: Vec<f64>,
    pub tau: Vec<f64>,
    /// Per task: `[reference value, value, error, error_rate, acceleration, sigma, v]`, rank.
    pub reference: Vec<Vec<f64>>,
    pub value: Vec<Vec<f64>>,
    pub error: Vec<Vec<f64>>,
    pub error_rate: Vec<Vec<f64>>,
    pub acceleration: Vec<Vec<f64>>,
    pub sigma: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    pub rank: Vec<Vec<i64>>,
    /// With actuators (n_actuators per row): the allocator's commands, the lagged and
    /// clipped actuator outputs, the allocation residual `A u_command - tau` (nv) and the
    /// generalized force the plant received, `A u_actual` (nv). Empty without actuators.
    pub u_command: Vec<f64>,
    pub u_actual: Vec<f64>,
    pub residual: Vec<f64>,
    pub tau_applied: Vec<f64>,
    /// With actuators (r per row): each task's acceleration miss `|J_i M^-1 (A u - tau)|` of
    /// the allocation (the square roots of the allocator's level costs).
    pub allocation_miss: Vec<f64>,
}

/// The actuator chain of the loop: allocation on the controller's model, then the plant's
/// actuator lag and limits, then `A_plant(xi) u_actual` into the plant.
#[derive(Clone, Debug)]
pub struct Actuation {
    pub alloc: Allocator,
    pub ad: AllocatorData,
    pub lag: ActuatorLag,
    /// `A(xi)` of the plant, nv x n_actuators, and the force it receives.
    pub A_plant: DMatrix<f64>,
    pub tau_applied: DVector<f64>,
    /// Thruster faults, which of them act, and whether the allocator is told of them.
    pub faults: Vec<ThrusterFault>,
    pub fault_active: Vec<bool>,
    pub tell_allocator: bool,
    /// What is sent to the actuators given the allocation ([`CommandStage`]).
    pub stage: CommandStage,
    /// The command sent (n_actuators), the controller's copy of the lag state (its model's
    /// lag gains over the control period), and the bounds the allocator knows (nominal, or
    /// after the faults it is told).
    pub command: Vec<f64>,
    pub u_est: Vec<f64>,
    pub gain_est: Vec<f64>,
    pub known_lower: Vec<f64>,
    pub known_upper: Vec<f64>,
    plant_lower0: Vec<f64>,
    plant_upper0: Vec<f64>,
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

impl Actuation {
    /// Faults whose time has come change the plant's limits (the lag's clip) and, if the
    /// allocator is told, the bounds it knows.
    pub fn apply_faults(&mut self, t: f64, dt: f64) {
        if self.faults.is_empty() {
            return;
        }
        let (lo0, hi0) = (&self.plant_lower0, &self.plant_upper0);
        let mut active = std::mem::take(&mut self.fault_active);
        let changed = apply_faults(
            &self.faults,
            &mut active,
            t,
            dt,
            lo0,
            hi0,
            &mut self.lag.lower,
            &mut self.lag.upper,
        );
        if changed && self.tell_allocator {
            self.known_lower.copy_from_slice(&self.lag.lower);
            self.known_upper.copy_from_slice(&self.lag.upper);
        }
        self.fault_active = active;
    }

    /// The bounds of this allocation: the known limits, or (lag-aware allocation) the thrust
    /// the lag can deliver by the end of the control period from the controller's copy of its
    /// state.
    pub fn allocation_bounds(&mut self) {
        for j in 0..self.u_est.len() {
            let (lo, hi) = (self.known_lower[j], self.known_upper[j]);
            let u = self.u_est[j].max(lo).min(hi);
            self.u_est[j] = u;
            let g = self.gain_est[j];
            if self.stage == CommandStage::LagAllocate && g < 1.0 {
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
    pub fn command_stage(&mut self) {
        for j in 0..self.command.len() {
            let (lo, hi) = (self.known_lower[j], self.known_upper[j]);
            let (u, g) = (self.u_est[j], self.gain_est[j]);
            let target = self.ad.u[j];
            let c = match self.stage {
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

#[derive(Clone, Debug)]
pub struct SimState {
    pub plant: Arc<Model>,
    pub pdata: Data,
    pub estimate: Arc<Model>,
    pub edata: Data,
    pub ctrl: Controller,
    pub cd: ControllerData,
    pub laws: Vec<Law>,
    pub refs: Vec<Reference>,
    pub xi0: Vec<f64>,
    pub zeta0: Vec<f64>,
    pub xi: Vec<f64>,
    pub zeta: Vec<f64>,
    pub dt: f64,
    pub integrator: Integrator,
    /// Integration steps per control update (`control_dt / dt`, 1: the paper's loop) and the
    /// control period `control_dt` the laws advance by (`dt` when 1).
    pub control_every: usize,
    pub control_dt: f64,
    /// Record every integration step (`record="step"`) instead of every control update.
    pub record_steps: bool,
    /// Integration steps taken and the horizon in steps.
    pub k: usize,
    pub n_steps: usize,
    /// Rows recorded so far and the capacity of the recording.
    pub rows: usize,
    pub n_rows: usize,
    pub status: Option<String>,
    pub rec: Recording,
    /// The sea current the plant moves in (None: still water). The controller's model does
    /// not know it. Sampled at the start of each step and held over it.
    pub current: Option<Current>,
    /// Width of each task's reference/value row (7 for poses, 3 for positions, n for joints).
    pub value_dims: Vec<usize>,
    /// Thruster allocation and dynamics between the controller and the plant; None applies
    /// `tau` directly (ideal actuation, the paper's).
    pub actuation: Option<Actuation>,
    /// The plant and the estimate have the same tree, joint placements, axes and thrusters
    /// ([`same_kinematics`], checked at construction; the study's perturbed plant differs in
    /// inertia and hydrodynamics only), so the estimate's `forward_kinematics` at `xi`, which
    /// `prepare` computes, is bitwise the plant's, and the plant's actuation matrix is formed
    /// from it instead of a second `forward_kinematics`. Setting it false always recomputes.
    pub share_kinematics: bool,
    zero_weights: Vec<f64>,
    /// Per task: its integrators are held this step (anti-windup).
    held_tasks: Vec<bool>,
    // per-task scratch
    rv: Vec<Vec<f64>>,
    rr: Vec<Vec<f64>>,
    ra: Vec<Vec<f64>>,
    e: Vec<Vec<f64>>,
    ed: Vec<Vec<f64>>,
    /// The task accelerations the laws command, stacked as the controller takes them (D).
    a: Vec<f64>,
    val: Vec<Vec<f64>>,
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
        if laws.len() != r || refs.len() != r {
            return Err(Error::Input(format!(
                "{r} tasks, {} laws and {} references: expected equal numbers",
                laws.len(),
                refs.len()
            )));
        }
        if plant.nv != estimate.nv {
            return Err(Error::Input(format!(
                "plant has nv = {}, the controller's model nv = {}",
                plant.nv, estimate.nv
            )));
        }
        let mut value_dims = Vec::new();
        for (i, t) in ctrl.tasks.iter().enumerate() {
            let vd = match t {
                TaskKind::Frame(_) => 7,
                TaskKind::Position(_) => 3,
                TaskKind::Joint => estimate.n_joints,
                TaskKind::External(_) => {
                    return Err(Error::Input(format!(
                        "tasks[{i}]: only built-in tasks run natively; use uvms_osc.simulate"
                    )))
                }
            };
            let ok = matches!(
                (t, &refs[i]),
                (
                    TaskKind::Frame(_) | TaskKind::Position(_),
                    Reference::MinJerk { .. } | Reference::Pose { .. }
                ) | (TaskKind::Joint, Reference::Joint { .. })
            );
            if !ok {
                return Err(Error::Input(format!(
                    "references[{i}]: does not fit task {t:?} (pose tasks take MinJerkWaypoints or PoseReference, the joint task a JointReference); use uvms_osc.simulate for others"
                )));
            }
            if let (TaskKind::Joint, Reference::Joint { theta, .. }) = (t, &refs[i]) {
                if theta.len() != estimate.n_joints {
                    return Err(Error::Input(format!(
                        "references[{i}]: {} joint angles for {} joints",
                        theta.len(),
                        estimate.n_joints
                    )));
                }
            }
            value_dims.push(vd);
        }
        let dims = ctrl.dims.clone();
        for (i, l) in laws.iter().enumerate() {
            let n = match l {
                Law::Pd { kp, kd } => kp.len().max(kd.len()),
                Law::Gsta { v, .. } => v.len(),
            };
            if n != dims[i] {
                return Err(Error::Input(format!(
                    "task_laws[{i}]: sized for {n} coordinates, the task has {}",
                    dims[i]
                )));
            }
        }
        let per = |d: &[usize]| d.iter().map(|&x| vec![0.0; x]).collect::<Vec<_>>();
        // A reference evaluates a full pose (7 values, 6 rates) even for a position task.
        let ref_dims: Vec<usize> = value_dims
            .iter()
            .zip(&ctrl.tasks)
            .map(|(&d, t)| if matches!(t, TaskKind::Position(_)) { 7 } else { d })
            .collect();
        let rate_dims: Vec<usize> = ctrl
            .dims
            .iter()
            .zip(&ctrl.tasks)
            .map(|(&d, t)| if matches!(t, TaskKind::Position(_)) { 6 } else { d })
            .collect();
        let cd = ctrl.data(&estimate);
        Ok(SimState {
            pdata: Data::new(&plant),
            edata: Data::new(&estimate),
            cd,
            rv: per(&ref_dims),
            rr: per(&rate_dims),
            ra: per(&rate_dims),
            e: per(&dims),
            ed: per(&dims),
            a: vec![0.0; ctrl.total_dim()],
            val: per(&value_dims),
            value_dims,
            actuation: None,
            share_kinematics: same_kinematics(&plant, &estimate),
            zero_weights: vec![0.0; dims.iter().copied().max().unwrap_or(0)],
            held_tasks: vec![false; dims.len()],
            plant,
            estimate,
            ctrl,
            laws,
            refs,
            xi: xi0.clone(),
            zeta: zeta0.clone(),
            xi0,
            zeta0,
            dt,
            integrator,
            control_every: 1,
            control_dt: dt,
            record_steps: false,
            k: 0,
            n_steps,
            rows: 0,
            n_rows: n_steps,
            status: None,
            rec: Recording::default(),
            current: None,
        }
        .sized())
    }

    /// The recording sized for `n_rows` rows (and the actuators, if any).
    fn sized(mut self) -> SimState {
        let (n, nq, nv) = (self.n_rows, self.plant.nq, self.plant.nv);
        let dims = &self.ctrl.dims;
        let stateful = |l: &Law, d: usize| if l.state().is_some() { vec![0.0; n * d] } else { vec![] };
        let na = if self.actuation.is_some() { self.plant.n_actuators() } else { 0 };
        let act = |w: usize| if self.actuation.is_some() { vec![0.0; n * w] } else { vec![] };
        self.rec = Recording {
            t: vec![0.0; n],
            xi: vec![0.0; n * nq],
            zeta: vec![0.0; n * nv],
            tau: vec![0.0; n * nv],
            reference: self.value_dims.iter().map(|&d| vec![0.0; n * d]).collect(),
            value: self.value_dims.iter().map(|&d| vec![0.0; n * d]).collect(),
            error: dims.iter().map(|&d| vec![0.0; n * d]).collect(),
            error_rate: dims.iter().map(|&d| vec![0.0; n * d]).collect(),
            acceleration: dims.iter().map(|&d| vec![0.0; n * d]).collect(),
            sigma: self.laws.iter().zip(dims).map(|(l, &d)| stateful(l, d)).collect(),
            v: self.laws.iter().zip(dims).map(|(l, &d)| stateful(l, d)).collect(),
            rank: dims.iter().map(|_| vec![0; n]).collect(),
            u_command: act(na),
            u_actual: act(na),
            residual: act(nv),
            tau_applied: act(nv),
            allocation_miss: act(self.ctrl.tasks.len()),
        };
        self
    }

    /// Run the controller, the laws and the allocation every `control_dt` (an integer
    /// multiple of `dt`; None: every step) with their output held in between, and record
    /// every integration step (`record_steps`) or every control update.
    pub fn with_control(mut self, control_dt: Option<f64>, record_steps: bool) -> Result<SimState> {
        let every = match control_dt {
            None => 1,
            Some(c) => control_every(c, self.dt)?,
        };
        self.control_every = every;
        self.control_dt = if every == 1 { self.dt } else { control_dt.unwrap_or(self.dt) };
        self.record_steps = record_steps;
        self.n_rows = if record_steps { self.n_steps } else { self.n_steps.div_ceil(every) };
        if let Some(act) = &mut self.actuation {
            act.gain_est = ActuatorLag::new(&self.estimate, self.control_dt).gain;
        }
        Ok(self.sized())
    }

    /// Put `allocator` (on the controller's model) and the plant's actuator lag and limits
    /// between the controller and the plant.
    pub fn with_actuators(mut self, allocator: Allocator) -> Result<SimState> {
        let na = allocator.n_actuators();
        if self.plant.n_actuators() != na {
            return Err(Error::Input(format!(
                "allocator: has {na} actuators, the plant {}",
                self.plant.n_actuators()
            )));
        }
        let nv = self.plant.nv;
        let lag = ActuatorLag::new(&self.plant, self.dt);
        // The controller's copy of the lag over the hold interval `control_dt` (see
        // `Actuation::command_stage`; `with_control` sets it again).
        let est_lag = ActuatorLag::new(&self.estimate, self.control_dt);
        self.actuation = Some(Actuation {
            ad: allocator.data_tasks(&self.estimate, &self.ctrl.dims),
            known_lower: allocator.lower.clone(),
            known_upper: allocator.upper.clone(),
            bound_lower: allocator.lower.clone(),
            bound_upper: allocator.upper.clone(),
            alloc: allocator,
            plant_lower0: lag.lower.clone(),
            plant_upper0: lag.upper.clone(),
            u_est: est_lag.u.clone(),
            gain_est: est_lag.gain,
            lag,
            A_plant: DMatrix::zeros(nv, na),
            tau_applied: DVector::zeros(nv),
            faults: vec![],
            fault_active: vec![],
            tell_allocator: true,
            stage: CommandStage::Hold,
            command: vec![0.0; na],
        });
        Ok(self.sized())
    }

    /// Thruster faults on the plant (after [`SimState::with_actuators`]); `tell_allocator`:
    /// the allocator solves within the faulted limits from the fault's time on.
    pub fn with_faults(mut self, faults: Vec<ThrusterFault>, tell_allocator: bool) -> Result<SimState> {
        for (i, f) in faults.iter().enumerate() {
            f.check(&self.plant, &format!("faults[{i}]"))?;
        }
        let Some(act) = &mut self.actuation else {
            if faults.is_empty() {
                return Ok(self);
            }
            return Err(Error::Input("faults: need actuators (an allocator)".into()));
        };
        act.fault_active = vec![false; faults.len()];
        act.faults = faults;
        act.tell_allocator = tell_allocator;
        Ok(self)
    }

    /// The command stage between the allocation and the lagged actuators.
    pub fn with_command_stage(mut self, stage: CommandStage) -> Result<SimState> {
        match &mut self.actuation {
            Some(act) => act.stage = stage,
            None if stage == CommandStage::Hold => {}
            None => return Err(Error::Input("command_stage: needs actuators (an allocator)".into())),
        }
        Ok(self)
    }

    pub fn reset(&mut self) {
        if let Some(act) = &mut self.actuation {
            act.lag.lower.copy_from_slice(&act.plant_lower0);
            act.lag.upper.copy_from_slice(&act.plant_upper0);
            act.lag.reset();
            act.known_lower.copy_from_slice(&act.alloc.lower);
            act.known_upper.copy_from_slice(&act.alloc.upper);
            for a in act.fault_active.iter_mut() {
                *a = false;
            }
            let est_lag = &mut act.u_est;
            for j in 0..est_lag.len() {
                est_lag[j] = 0.0f64.max(act.known_lower[j]).min(act.known_upper[j]);
            }
            act.ad.reset();
        }
        self.xi.copy_from_slice(&self.xi0);
        self.zeta.copy_from_slice(&self.zeta0);
        self.k = 0;
        self.rows = 0;
        self.status = None;
        for l in &mut self.laws {
            l.reset();
        }
    }

    pub fn done(&self) -> bool {
        self.k >= self.n_steps || self.status.is_some()
    }

    /// One integration step of the closed loop (the order of `uvms_osc.simulate`), with a
    /// control update first when `k` is a multiple of `control_every`. Returns false when the
    /// run is over (the horizon reached or a non-finite value stopped it).
    pub fn step(&mut self) -> bool {
        if self.done() {
            return false;
        }
        let k = self.k;
        let t = k as f64 * self.dt;
        let (nq, nv) = (self.plant.nq, self.plant.nv);
        let control = k % self.control_every == 0;
        let record = control || self.record_steps;
        let row = self.rows;
        // Faults act on the plant's actuators: applied at every integration step (the
        // allocator, if told, sees them at the next control update).
        if let Some(act) = &mut self.actuation {
            act.apply_faults(t, self.dt);
        }
        if control {
            // (xi, zeta, references at t) => task errors and rates => task accelerations a
            let m = &*self.estimate;
            if let Err(e) = self.ctrl.prepare(m, &mut self.edata, &mut self.cd, &self.xi, &self.zeta) {
                self.status = Some(format!("{e} at t={t:.4}"));
                return false;
            }
            for i in 0..self.ctrl.tasks.len() {
                self.refs[i].evaluate(t, &mut self.rv[i], &mut self.rr[i], &mut self.ra[i]);
                let task = self.ctrl.tasks[i];
                task.error(m, &self.edata, &self.xi, &self.rv[i], &mut self.e[i]);
                // error rate: J zeta - x_dot_d
                let rows = self.cd.rows(i);
                let jt = &self.cd.Jt.as_slice()[nv * rows.start..nv * rows.end];
                for (r, jr) in jt.chunks_exact(nv).enumerate() {
                    self.ed[i][r] = small::dot(jr, &self.zeta) - self.rr[i][r];
                }
                let a = &mut self.a[rows];
                self.laws[i].command(&self.e[i], &self.ed[i], &self.ra[i], a);
                task.value(m, &self.edata, &self.xi, &mut self.val[i]); // the logged task value
            }
            self.record_tasks(row);
            // a => tau (eqs. 9-18, on the estimate)
            self.ctrl.solve(&mut self.cd, &self.a, Projectors::Skip);
            // tau => u_command: with actuators, allocate first; a saturated allocation that
            // cannot realize tau holds the laws' integrators (conditional-integration
            // anti-windup, as uvms_osc.simulate).
            let mut held = false;
            if let Some(act) = &mut self.actuation {
                if self.cd.tau.iter().all(|x| x.is_finite()) {
                    act.allocation_bounds();
                    let (tau, cd) = (self.cd.tau.as_slice(), &self.cd);
                    act.alloc.allocate_tasks(
                        &self.estimate,
                        &self.edata,
                        &mut act.ad,
                        tau,
                        &cd.Jt,
                        &cd.task_row,
                        &cd.Minv,
                    );
                    held = act.saturated_allocation(tau);
                    // u => the command, held until the next control update
                    act.command_stage();
                }
            }
            // A flat allocation's miss is everyone's: hold every integrator. A prioritized
            // one says which tasks it served: hold only those it missed (by more than
            // SATURATION_TOL).
            for i in 0..self.laws.len() {
                self.held_tasks[i] = held
                    && match &self.actuation {
                        Some(act) if act.alloc.priority == Priority::Tasks => {
                            act.ad.task_missed(i, SATURATION_TOL)
                        }
                        _ => true,
                    };
            }
            // weights, bases => law states advanced over the control period
            for i in 0..self.laws.len() {
                let w = if self.held_tasks[i] {
                    &self.zero_weights[..self.ctrl.dims[i]]
                } else {
                    self.cd.weights[i].as_slice()
                };
                self.laws[i].advance(self.control_dt, &self.cd.U[i], w, self.cd.rank[i]);
                self.rec.rank[i][row] = self.cd.rank[i] as i64;
            }
        } else if record {
            // a held step: the task rows repeat the last update's numbers
            self.record_tasks(row);
            for i in 0..self.laws.len() {
                self.rec.rank[i][row] = self.cd.rank[i] as i64;
            }
        }
        if record {
            let rec = &mut self.rec;
            rec.t[row] = t;
            rec.xi[row * nq..(row + 1) * nq].copy_from_slice(&self.xi);
            rec.zeta[row * nv..(row + 1) * nv].copy_from_slice(&self.zeta);
            rec.tau[row * nv..(row + 1) * nv].copy_from_slice(self.cd.tau.as_slice());
            self.rows = row + 1;
        }
        self.k = k + 1;
        if control && self.cd.tau.iter().any(|x| !x.is_finite()) {
            self.status = Some(format!("non-finite control force at t={t:.4}"));
            return false;
        }
        let flow = self.current.as_ref().map(|c| c.at(t));
        if let Some(act) = &mut self.actuation {
            // u_command (held) => actuator lag toward it, clipped => u_actual
            // => the plant gets A_plant(xi) u_actual. On a control step the estimate's
            // kinematics at xi, from `prepare`, serve when they are the plant's.
            act.lag.update(&act.command);
            if self.share_kinematics && control {
                // the same thrusters on the same kinematics: the allocation's A(xi) is the plant's
                act.A_plant.copy_from(&act.ad.A);
            } else {
                forward_kinematics(&self.plant, &mut self.pdata, &self.xi);
                actuation_matrix(&self.plant, &self.pdata, &mut act.A_plant);
            }
            let na = act.lag.u.len();
            for r in 0..nv {
                let mut s = 0.0;
                for c in 0..na {
                    s += act.A_plant[(r, c)] * act.lag.u[c];
                }
                act.tau_applied[r] = s;
            }
            if record {
                let rec = &mut self.rec;
                rec.u_command[row * na..(row + 1) * na].copy_from_slice(&act.command);
                let nt = self.ctrl.tasks.len();
                let r = act.ad.level_costs.len().saturating_sub(1).min(nt);
                for i in 0..r {
                    rec.allocation_miss[row * nt + i] = act.ad.level_costs[i].sqrt();
                }
                rec.u_actual[row * na..(row + 1) * na].copy_from_slice(&act.lag.u);
                rec.residual[row * nv..(row + 1) * nv].copy_from_slice(act.ad.residual.as_slice());
                rec.tau_applied[row * nv..(row + 1) * nv].copy_from_slice(act.tau_applied.as_slice());
            }
        }
        // applied tau, flow => (xi, zeta) over dt
        let applied = match &self.actuation {
            Some(act) => act.tau_applied.as_slice(),
            None => self.cd.tau.as_slice(),
        };
        if let Err(e) = integrate(
            &self.plant,
            &mut self.pdata,
            &mut self.xi,
            &mut self.zeta,
            applied,
            self.dt,
            self.integrator,
            flow.as_ref(),
        ) {
            self.status = Some(format!("{e} after t={t:.4}"));
            return false;
        }
        if self.xi.iter().chain(self.zeta.iter()).any(|x| !x.is_finite()) {
            self.status = Some(format!("non-finite state after t={t:.4}"));
            return false;
        }
        true
    }

    /// Row `row` of every task's recording from the current task numbers: the reference and
    /// value, error, rate, acceleration and (GSTA) `sigma`, `v`.
    fn record_tasks(&mut self, row: usize) {
        let rec = &mut self.rec;
        for i in 0..self.ctrl.tasks.len() {
            let (d, vd) = (self.ctrl.dims[i], self.value_dims[i]);
            rec.reference[i][row * vd..(row + 1) * vd].copy_from_slice(&self.rv[i][..vd]);
            rec.value[i][row * vd..(row + 1) * vd].copy_from_slice(&self.val[i][..vd]);
            rec.error[i][row * d..(row + 1) * d].copy_from_slice(&self.e[i]);
            rec.error_rate[i][row * d..(row + 1) * d].copy_from_slice(&self.ed[i]);
            rec.acceleration[i][row * d..(row + 1) * d].copy_from_slice(&self.a[self.cd.rows(i)]);
            if let Some((sigma, v)) = self.laws[i].state() {
                rec.sigma[i][row * d..(row + 1) * d].copy_from_slice(sigma);
                rec.v[i][row * d..(row + 1) * d].copy_from_slice(v);
            }
        }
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
