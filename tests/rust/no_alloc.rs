//! The hot path allocates nothing after warm-up. This file is its own test binary, so it can
//! install a counting global allocator. Only allocations made by the thread that is being
//! measured are counted (a thread-local switch), and one thread measures at a time, so the
//! test harness and the other test cannot interfere.
#![allow(non_snake_case)]
mod common;

use common::*;
use nalgebra::DMatrix;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use uvms_osc_core::actuators::{ActuatorLag, Allocator, CommandStage, FaultKind, Priority, ThrusterFault};
use uvms_osc_core::algorithms::{
    crba, factor_mass_matrix, forward_dynamics, forward_dynamics_in, forward_kinematics, forward_velocity,
    frame_bias_acceleration, frame_jacobian, rnea, step, step_in, Integrator, Terms,
};
use uvms_osc_core::control::{Projectors, RankTransition};
use uvms_osc_core::hydro::current::{Current, Flow};
use uvms_osc_core::Data;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static MEASURING: Cell<bool> = const { Cell::new(false) };
}

#[inline]
fn note() {
    if MEASURING.try_with(|m| m.get()).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// One measurement at a time: the counter is global, so two test threads measuring at once
/// would see each other's allocations.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Allocations made by `f` on this thread, after one warm-up call.
fn allocations(mut f: impl FnMut()) -> usize {
    f();
    let _guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    MEASURING.with(|m| m.set(true));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for _ in 0..10 {
        f();
    }
    let n = ALLOCATIONS.load(Ordering::Relaxed) - before;
    MEASURING.with(|m| m.set(false));
    n
}

#[test]
fn the_counter_sees_allocations() {
    let n = allocations(|| {
        std::hint::black_box(vec![1.0f64; 16]);
    });
    assert_eq!(n, 10);
    let (a, b) = (
        DMatrix::<f64>::from_fn(14, 14, |i, j| (i + 2 * j) as f64),
        DMatrix::<f64>::from_fn(14, 6, |i, j| (i * j) as f64),
    );
    let mut c = DMatrix::<f64>::zeros(14, 6);
    // For reference: nalgebra's DMatrix::gemm hands sizes > 5 to matrixmultiply, which
    // allocates its packing buffer on every call; the controller uses control::small instead.
    let n = allocations(|| c.gemm(1.0, &a, &b, 0.0));
    eprintln!("(nalgebra DMatrix::gemm 14x14 * 14x6: {n} allocations in 10 calls)");
}

#[test]
fn hot_path_does_not_allocate() {
    let model = eelume_nominal();
    let plant = eelume_perturbed();
    let mut d = Data::new(&model);
    let mut rng = Rng::new(21);
    let (mut xi, _) = eelume_initial_state();
    xi[0] = 0.3;
    let zeta = rng.vec(model.nv, -0.3, 0.3);
    let tau = rng.vec(model.nv, -5.0, 5.0);
    let mut out = vec![0.0; model.nv];
    let ee = model.frame_index("end_effector").unwrap();
    let mut J = DMatrix::zeros(6, model.nv);
    let mut report: Vec<(&str, usize)> = Vec::new();

    report.push((
        "forward_kinematics + crba + factor_mass_matrix",
        allocations(|| {
            forward_kinematics(&model, &mut d, &xi);
            crba(&model, &mut d);
            factor_mass_matrix(&mut d).unwrap();
        }),
    ));
    report.push((
        "algorithms::forward_dynamics",
        allocations(|| forward_dynamics(&model, &mut d, &xi, &zeta, &tau, &mut out).unwrap()),
    ));
    let flow =
        Flow { v: nalgebra::Vector3::new(0.2, -0.1, 0.05), a: nalgebra::Vector3::new(0.01, 0.02, 0.0) };
    report.push((
        "algorithms::forward_dynamics_in (sea current)",
        allocations(|| forward_dynamics_in(&model, &mut d, &xi, &zeta, &tau, Some(&flow), &mut out).unwrap()),
    ));
    report.push((
        "rnea (Terms::ALL, with zeta_dot)",
        allocations(|| {
            forward_kinematics(&model, &mut d, &xi);
            rnea(&model, &mut d, &zeta, Some(&tau), Terms::ALL, &mut out);
        }),
    ));
    report.push((
        "frame_jacobian",
        allocations(|| {
            forward_kinematics(&model, &mut d, &xi);
            frame_jacobian(&model, &d, ee, &mut J);
        }),
    ));
    report.push((
        "frame_bias_acceleration",
        allocations(|| {
            forward_kinematics(&model, &mut d, &xi);
            forward_velocity(&model, &mut d, &zeta);
            std::hint::black_box(frame_bias_acceleration(&model, &mut d, ee));
        }),
    ));

    let ctrl = study_controller(&model);
    let mut cd = ctrl.data(&model);
    let a: Vec<f64> = rng.vec(ctrl.total_dim(), -1.0, 1.0);
    report.push((
        "Controller::prepare + Controller::solve (Projectors::Form)",
        allocations(|| {
            ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
            ctrl.solve(&mut cd, &a, Projectors::Form);
        }),
    ));
    report.push((
        "Controller::prepare + solve (Projectors::Skip) + form_projectors",
        allocations(|| {
            // as in the native simulator: N_i applied factor by factor; then formed afterwards
            ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
            ctrl.solve(&mut cd, &a, Projectors::Skip);
            cd.form_projectors(&ctrl);
        }),
    ));

    let smooth =
        study_controller(&model).with_transition(RankTransition::Smooth, vec![1.0, 1.0, 20.0]).unwrap();
    let mut cds = smooth.data(&model);
    report.push((
        "Controller::prepare + solve (smooth rank transition)",
        allocations(|| {
            smooth.prepare(&model, &mut d, &mut cds, &xi, &zeta).unwrap();
            smooth.solve(&mut cds, &a, Projectors::Skip);
        }),
    ));

    for (name, reg, scale) in [
        ("Allocator::allocate (within the limits)", 0.0, 1.0),
        ("Allocator::allocate (saturating)", 0.0, 100.0),
        ("Allocator::allocate (saturating, regularized)", 1e-6, 100.0),
    ] {
        let alloc = Allocator::new(&model, None, reg).unwrap();
        let mut ad = alloc.data(&model);
        let t: Vec<f64> = tau.iter().map(|x| x * scale).collect();
        report.push((
            name,
            allocations(|| {
                forward_kinematics(&model, &mut d, &xi);
                alloc.allocate(&model, &d, &mut ad, &t);
            }),
        ));
    }
    // Prioritized allocation with the controller's factors (cd from the study controller).
    ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
    ctrl.solve(&mut cd, &a, Projectors::Skip);
    for (name, reg, scale) in [
        ("Allocator::allocate_tasks (within the limits)", 1e-6, 1.0),
        ("Allocator::allocate_tasks (saturating)", 0.0, 100.0),
        ("Allocator::allocate_tasks (saturating, regularized)", 1e-6, 100.0),
    ] {
        let alloc = Allocator::new(&model, None, reg).unwrap().with_priority(Priority::Tasks);
        let mut ad = alloc.data_tasks(&model, &ctrl.dims);
        let t: Vec<f64> = tau.iter().map(|x| x * scale).collect();
        report.push((
            name,
            allocations(|| {
                forward_kinematics(&model, &mut d, &xi);
                alloc.allocate_tasks(&model, &d, &mut ad, &t, &cd.Jt, &cd.task_row, &cd.Minv);
            }),
        ));
    }
    let mut lag = ActuatorLag::new(&model, 0.01);
    let cmd = rng.vec(model.n_actuators(), -50.0, 50.0);
    report.push(("ActuatorLag::update", allocations(|| lag.update(&cmd))));

    let mut pd = Data::new(&plant);
    for (name, method) in [
        ("algorithms::step (Euler)", Integrator::Euler),
        ("algorithms::step (RK4)", Integrator::Rk4),
        ("algorithms::step (EulerExp)", Integrator::EulerExp),
        ("algorithms::step (Implicit)", Integrator::Implicit),
        ("algorithms::step (Rosenbrock2)", Integrator::Rosenbrock2),
    ] {
        let (mut x, mut z) = (xi.clone(), zeta.clone());
        report
            .push((name, allocations(|| step(&plant, &mut pd, &mut x, &mut z, &tau, 0.01, method).unwrap())));
    }

    let flow = Current::Constant { velocity: nalgebra::Vector3::new(0.2, 0.1, 0.0) }.at(0.0);
    let (mut x, mut z) = (xi.clone(), zeta.clone());
    report.push((
        "algorithms::step_in (Implicit, current)",
        allocations(|| {
            step_in(&plant, &mut pd, &mut x, &mut z, &tau, 0.01, Integrator::Implicit, Some(&flow)).unwrap()
        }),
    ));
    let (mut x, mut z) = (xi.clone(), zeta.clone());
    report.push((
        "algorithms::step_in (Rosenbrock2, current)",
        allocations(|| {
            step_in(&plant, &mut pd, &mut x, &mut z, &tau, 0.01, Integrator::Rosenbrock2, Some(&flow))
                .unwrap()
        }),
    ));

    let (plant, estimate) = (Arc::new(plant), Arc::new(model));
    for (name, gsta, method) in [
        ("sim::SimState::step (GSTA, Euler)", true, Integrator::Euler),
        ("sim::SimState::step (PD, RK4)", false, Integrator::Rk4),
        ("sim::SimState::step (GSTA, Rosenbrock2)", true, Integrator::Rosenbrock2),
    ] {
        let mut sim = study_sim(plant.clone(), estimate.clone(), gsta, 100, method);
        report.push((name, allocations(|| assert!(sim.step(), "{:?}", sim.data.status))));
    }
    let mut sim = study_sim(plant.clone(), estimate.clone(), true, 100, Integrator::Euler);
    sim.model.current = Some(Current::Sinusoid {
        mean: nalgebra::Vector3::new(0.2, 0.1, 0.0),
        amplitude: nalgebra::Vector3::new(0.05, 0.0, 0.02),
        period: 7.0,
        phase: 0.3,
    });
    report.push((
        "sim::SimState::step (GSTA, Euler, sinusoidal current)",
        allocations(|| assert!(sim.step(), "{:?}", sim.data.status)),
    ));

    let mut sim = study_sim(plant.clone(), estimate.clone(), true, 100, Integrator::Euler)
        .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap())
        .unwrap();
    let smooth =
        study_controller(&estimate).with_transition(RankTransition::Smooth, vec![1.0, 1.5, 25.0]).unwrap();
    sim.model.ctrl = smooth;
    report.push((
        "sim::SimState::step (GSTA, smooth, with actuators)",
        allocations(|| assert!(sim.step(), "{:?}", sim.data.status)),
    ));

    let mut sim = study_sim(plant.clone(), estimate.clone(), true, 100, Integrator::Euler)
        .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap().with_priority(Priority::Tasks))
        .unwrap()
        .with_faults(vec![ThrusterFault { thruster: 3, t: 0.02, kind: FaultKind::Dead, value: 0.0 }], true)
        .unwrap()
        .with_command_stage(CommandStage::LagAllocate)
        .unwrap();
    report.push((
        "sim::SimState::step (GSTA, prioritized, lag-aware, dead thruster)",
        allocations(|| assert!(sim.step(), "{:?}", sim.data.status)),
    ));
    // A control period of 5 steps: 10 calls take control updates and held steps.
    for (name, record_steps) in [
        ("sim::SimState::step (GSTA, implicit, control_dt = 5 dt, actuators)", false),
        ("sim::SimState::step (... record every step)", true),
    ] {
        let mut sim = study_sim(plant.clone(), estimate.clone(), true, 100, Integrator::Implicit)
            .with_control(Some(0.05), record_steps)
            .unwrap()
            .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap())
            .unwrap();
        report.push((name, allocations(|| assert!(sim.step(), "{:?}", sim.data.status))));
    }
    // Both at once: a control period of 5 steps with the prioritized, lag-aware allocation and
    // a thruster that dies between two control updates (t = 0.07 s, inside the measured calls;
    // the told allocator sees it at the update of t = 0.1 s, the last measured call).
    let mut sim = study_sim(plant.clone(), estimate.clone(), true, 100, Integrator::Implicit)
        .with_control(Some(0.05), true)
        .unwrap()
        .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap().with_priority(Priority::Tasks))
        .unwrap()
        .with_faults(vec![ThrusterFault { thruster: 3, t: 0.07, kind: FaultKind::Dead, value: 0.0 }], true)
        .unwrap()
        .with_command_stage(CommandStage::LagAllocate)
        .unwrap();
    report.push((
        "sim::SimState::step (control_dt = 5 dt, prioritized, lag-aware, fault between updates)",
        allocations(|| assert!(sim.step(), "{:?}", sim.data.status)),
    ));

    for (name, n) in &report {
        eprintln!("{name:<50} {n} allocations in 10 calls");
    }
    let bad: Vec<_> = report.iter().filter(|(_, n)| *n > 0).collect();
    assert!(bad.is_empty(), "these allocate after warm-up: {bad:?}");
}
