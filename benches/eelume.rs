//! Cost of the core's hot path on the Eelume (9 links, nv = 14), at the S-shape `THETA0`
//! with a nonzero velocity. Ids `eelume/<name>`:
//!
//! - `mass_matrix`: forward_kinematics + crba
//! - `bias_forces`: forward_kinematics + rnea (Terms::ALL: Coriolis, damping, restoring)
//! - `damping`: forward_kinematics + rnea (Terms::DAMPING only), to split `bias_forces`
//! - `forward_dynamics`: kinematics, crba, Cholesky, rnea, solve
//! - `frame_jacobian`: forward_kinematics + frame_jacobian of the end-effector
//! - `osc_torque`: Controller::prepare + Controller::solve, tasks base, end-effector, joints
//!   (nominal model; `Projectors::Skip`, as the simulator and the Python API run it: the
//!   Python output forms `N_i` only when they are read)
//! - `osc_torque_projectors`: the same with `Projectors::Form` (every `N_i` formed)
//! - `closed_loop_step`: one study step, `SimState::step` (references, GSTA laws, controller
//!   on the nominal estimate, perturbed plant, Euler dt = 0.01 s, recording)
//! - `eigen_6x6`, `eigen_8x8`: symmetric_eigen (the controller's solver) of the study's Phi_2 (end-effector) and Phi_3
//!   (joints) at `THETA0`
//! - `allocate`: forward_kinematics + Allocator::allocate of a `tau` the 7 thrusters and 8
//!   joint motors can deliver within +-40 N / +-40 N m (the study's regularization 1e-6);
//!   `allocate_saturated`: the same `tau` times 4, beyond the limits (active-set iterations)
//!   `allocate_prioritized`: `allocate_saturated` with `priority = "tasks"` (the lexicographic
//!   levels of the study controller's tasks, warm-started from the previous call)
//! - `closed_loop_step_actuated`: `closed_loop_step` with the allocator and the thruster lag;
//!   `closed_loop_step_actuated_prioritized`: with the prioritized allocation and the
//!   lag-aware command stage (`lag_allocate`), the study's best variant
//! - `step_euler`, `step_implicit`, `step_rosenbrock2`: one plant step `algorithms::step`
//!   (dt = 0.01 s) with `Integrator::Euler`, `Integrator::Implicit` (the linearly implicit
//!   step) and `Integrator::Rosenbrock2` (its second-order two-stage form)
//! - `closed_loop_step_implicit`, `closed_loop_step_rosenbrock2`: `closed_loop_step` with the
//!   plant on `Integrator::Implicit` and `Integrator::Rosenbrock2`
//!
//! Run: `cargo bench --bench eelume -- --warm-up-time 1 --measurement-time 2`.
#![allow(non_snake_case)]

#[path = "../tests/rust/common/mod.rs"]
mod common;

use common::*;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::sync::Arc;
use uvms_osc_core::actuators::{Allocator, CommandStage, Priority};
use uvms_osc_core::algorithms::actuation_matrix;
use uvms_osc_core::algorithms::{
    crba, forward_dynamics, forward_kinematics, frame_jacobian, rnea, step, Integrator, Terms,
};
use uvms_osc_core::control::eigen::symmetric_eigen;
use uvms_osc_core::control::Projectors;
use uvms_osc_core::Data;

fn benches(c: &mut Criterion) {
    let model = eelume_nominal();
    let mut d = Data::new(&model);
    let (xi, _) = eelume_initial_state();
    let mut rng = Rng::new(7);
    let zeta = rng.vec(model.nv, -0.3, 0.3);
    let tau = rng.vec(model.nv, -5.0, 5.0);
    let mut out = vec![0.0; model.nv];
    let ee = model.frame_index("end_effector").unwrap();
    let mut J = DMatrix::zeros(6, model.nv);

    let mut g = c.benchmark_group("eelume");
    g.bench_function("mass_matrix", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut d, black_box(&xi));
            crba(&model, &mut d);
            black_box(d.M[(0, 0)])
        })
    });
    g.bench_function("bias_forces", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut d, black_box(&xi));
            rnea(&model, &mut d, black_box(&zeta), None, Terms::ALL, &mut out);
            black_box(out[0])
        })
    });
    g.bench_function("damping", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut d, black_box(&xi));
            rnea(&model, &mut d, black_box(&zeta), None, Terms::DAMPING, &mut out);
            black_box(out[0])
        })
    });
    g.bench_function("forward_dynamics", |b| {
        b.iter(|| {
            forward_dynamics(&model, &mut d, black_box(&xi), black_box(&zeta), black_box(&tau), &mut out)
                .unwrap();
            black_box(out[0])
        })
    });
    for (name, method) in [
        ("step_euler", Integrator::Euler),
        ("step_implicit", Integrator::Implicit),
        ("step_rosenbrock2", Integrator::Rosenbrock2),
    ] {
        let (mut x, mut z) = (xi.clone(), zeta.clone());
        g.bench_function(name, |b| {
            b.iter(|| {
                x.copy_from_slice(&xi);
                z.copy_from_slice(&zeta);
                step(&model, &mut d, &mut x, &mut z, black_box(&tau), 0.01, method).unwrap();
                black_box(z[0])
            })
        });
    }
    g.bench_function("frame_jacobian", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut d, black_box(&xi));
            frame_jacobian(&model, &d, ee, &mut J);
            black_box(J[(0, 0)])
        })
    });

    let ctrl = study_controller(&model);
    let mut cd = ctrl.data(&model);
    let a: Vec<f64> = rng.vec(ctrl.total_dim(), -1.0, 1.0);
    g.bench_function("osc_torque", |b| {
        b.iter(|| {
            ctrl.prepare(&model, &mut d, &mut cd, black_box(&xi), black_box(&zeta)).unwrap();
            ctrl.solve(&mut cd, black_box(&a), Projectors::Skip);
            black_box(cd.tau[0])
        })
    });
    g.bench_function("osc_torque_projectors", |b| {
        b.iter(|| {
            ctrl.prepare(&model, &mut d, &mut cd, black_box(&xi), black_box(&zeta)).unwrap();
            ctrl.solve(&mut cd, black_box(&a), Projectors::Form);
            black_box(cd.N[2][(0, 0)])
        })
    });

    // Phi_i = J_i M^-1 N_i J_i^T of the study at THETA0 (M^-1 N_i is symmetric).
    ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
    ctrl.solve(&mut cd, &a, Projectors::Form);
    let phi = |i: usize| {
        let J = cd.jacobian(i);
        let p = &J * &cd.Minv * &cd.N[i] * J.transpose();
        (&p + p.transpose()) * 0.5
    };
    for (name, i) in [("eigen_6x6", 1), ("eigen_8x8", 2)] {
        let Phi = phi(i);
        let n = Phi.nrows();
        let (mut A, mut V, mut w) = (Phi.clone(), DMatrix::zeros(n, n), DVector::zeros(n));
        g.bench_function(name, |b| {
            b.iter(|| {
                A.copy_from(black_box(&Phi));
                symmetric_eigen(&mut A, &mut V, &mut w);
                black_box(w[0])
            })
        });
    }

    let alloc = Allocator::new(&model, None, 1e-6).unwrap();
    let mut ad = alloc.data(&model);
    forward_kinematics(&model, &mut d, &xi);
    let mut A = DMatrix::zeros(model.nv, model.n_actuators());
    actuation_matrix(&model, &d, &mut A);
    let u0 = DVector::from_fn(model.n_actuators(), |j, _| 30.0 * ((j as f64) * 1.7).sin());
    let tau_ok: Vec<f64> = (&A * &u0).iter().copied().collect();
    let tau_big: Vec<f64> = tau_ok.iter().map(|x| 4.0 * x).collect();
    for (name, t) in [("allocate", &tau_ok), ("allocate_saturated", &tau_big)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                forward_kinematics(&model, &mut d, black_box(&xi));
                alloc.allocate(&model, &d, &mut ad, black_box(t));
                black_box(ad.u[0])
            })
        });
    }

    ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
    ctrl.solve(&mut cd, &a, Projectors::Skip);
    let prioritized = Allocator::new(&model, None, 1e-6).unwrap().with_priority(Priority::Tasks);
    let mut pad = prioritized.data_tasks(&model, &ctrl.dims);
    g.bench_function("allocate_prioritized", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut d, black_box(&xi));
            prioritized.allocate_tasks(
                &model,
                &d,
                &mut pad,
                black_box(&tau_big),
                &cd.Jt,
                &cd.task_row,
                &cd.Minv,
            );
            black_box(pad.u[0])
        })
    });

    let plant = Arc::new(eelume_perturbed());
    let estimate = Arc::new(model.clone());
    let n_steps = 6000; // the study's 60 s; restarted when full
    let mut sim = study_sim(plant.clone(), estimate.clone(), true, n_steps, Integrator::Euler);
    g.bench_function("closed_loop_step", |b| {
        b.iter(|| {
            if sim.done() {
                assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
                sim.reset();
            }
            black_box(sim.step())
        })
    });
    let mut sim = study_sim(plant.clone(), estimate.clone(), true, n_steps, Integrator::Euler)
        .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap())
        .unwrap();
    g.bench_function("closed_loop_step_actuated", |b| {
        b.iter(|| {
            if sim.done() {
                assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
                sim.reset();
            }
            black_box(sim.step())
        })
    });
    let mut sim = study_sim(plant.clone(), estimate.clone(), true, n_steps, Integrator::Euler)
        .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap().with_priority(Priority::Tasks))
        .unwrap()
        .with_command_stage(CommandStage::LagAllocate)
        .unwrap();
    g.bench_function("closed_loop_step_actuated_prioritized", |b| {
        b.iter(|| {
            if sim.done() {
                assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
                sim.reset();
            }
            black_box(sim.step())
        })
    });
    for (name, method) in [
        ("closed_loop_step_implicit", Integrator::Implicit),
        ("closed_loop_step_rosenbrock2", Integrator::Rosenbrock2),
    ] {
        let mut sim = study_sim(plant.clone(), estimate.clone(), true, n_steps, method);
        g.bench_function(name, |b| {
            b.iter(|| {
                if sim.done() {
                    assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
                    sim.reset();
                }
                black_box(sim.step())
            })
        });
    }
    g.finish();
}

criterion_group!(eelume_benches, benches);
criterion_main!(eelume_benches);
