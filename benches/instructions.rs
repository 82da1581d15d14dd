//! A driver for instruction counts: runs one of the kernels of `benches/eelume.rs` (same
//! model, state and ids) `n` times inside `run_kernel`, so that callgrind can count only that
//! function. Instruction counts do not depend on the load of a shared machine, which makes
//! them the evidence for a kernel change; wall time stays with criterion (docs/speed.md).
//!
//! ```text
//! cargo bench --bench instructions --no-run
//! valgrind --tool=callgrind --toggle-collect='*run_kernel*' --callgrind-out-file=cg.out \
//!     target/release/deps/instructions-<hash> closed_loop_step 300
//! callgrind_annotate cg.out      # total Ir / n = instructions per call
//! ```
//!
//! Without valgrind it prints the id and the count and exits, so it is harmless to run.
#![allow(non_snake_case)]

#[path = "../tests/rust/common/mod.rs"]
mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::sync::Arc;
use uvms_osc_core::actuators::{Allocator, CommandStage, Priority};
use uvms_osc_core::algorithms::{
    actuation_matrix, crba, forward_dynamics, forward_kinematics, frame_jacobian, rnea, step, Integrator,
    Terms,
};
use uvms_osc_core::control::eigen::symmetric_eigen;
use uvms_osc_core::control::Projectors;
use uvms_osc_core::Data;

/// The only function callgrind counts (`--toggle-collect='*run_kernel*'`).
#[inline(never)]
fn run_kernel(n: usize, f: &mut dyn FnMut()) {
    for _ in 0..n {
        f();
    }
}

const IDS: &str = "mass_matrix bias_forces damping forward_dynamics frame_jacobian osc_torque \
                   osc_torque_projectors eigen_6x6 eigen_8x8 closed_loop_step \
                   closed_loop_step_actuated closed_loop_step_actuated_prioritized allocate \
                   allocate_saturated allocate_prioritized step_euler step_implicit step_rosenbrock2 \
                   closed_loop_step_implicit closed_loop_step_rosenbrock2";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let (Some(id), Some(n)) = (args.first(), args.get(1).and_then(|s| s.parse::<usize>().ok())) else {
        eprintln!("usage: instructions <id> <n>, id one of: {IDS}");
        return;
    };
    let model = eelume_nominal();
    let mut d = Data::new(&model);
    let (xi, _) = eelume_initial_state();
    let mut rng = Rng::new(7);
    let zeta = rng.vec(model.nv, -0.3, 0.3);
    let tau = rng.vec(model.nv, -5.0, 5.0);
    let mut out = vec![0.0; model.nv];
    let ee = model.frame_index("end_effector").unwrap();
    let mut J = DMatrix::zeros(6, model.nv);
    let ctrl = study_controller(&model);
    let mut cd = ctrl.data(&model);
    let a: Vec<f64> = rng.vec(ctrl.total_dim(), -1.0, 1.0);
    match id.as_str() {
        "mass_matrix" => run_kernel(n, &mut || {
            forward_kinematics(&model, &mut d, black_box(&xi));
            crba(&model, &mut d);
            black_box(d.M[(0, 0)]);
        }),
        "bias_forces" => run_kernel(n, &mut || {
            forward_kinematics(&model, &mut d, black_box(&xi));
            rnea(&model, &mut d, black_box(&zeta), None, Terms::ALL, &mut out);
            black_box(out[0]);
        }),
        "damping" => run_kernel(n, &mut || {
            forward_kinematics(&model, &mut d, black_box(&xi));
            rnea(&model, &mut d, black_box(&zeta), None, Terms::DAMPING, &mut out);
            black_box(out[0]);
        }),
        "forward_dynamics" => run_kernel(n, &mut || {
            forward_dynamics(&model, &mut d, black_box(&xi), black_box(&zeta), black_box(&tau), &mut out)
                .unwrap();
            black_box(out[0]);
        }),
        "frame_jacobian" => run_kernel(n, &mut || {
            forward_kinematics(&model, &mut d, black_box(&xi));
            frame_jacobian(&model, &d, ee, &mut J);
            black_box(J[(0, 0)]);
        }),
        "osc_torque" => run_kernel(n, &mut || {
            ctrl.prepare(&model, &mut d, &mut cd, black_box(&xi), black_box(&zeta)).unwrap();
            ctrl.solve(&mut cd, black_box(&a), Projectors::Skip);
            black_box(cd.tau[0]);
        }),
        "osc_torque_projectors" => run_kernel(n, &mut || {
            ctrl.prepare(&model, &mut d, &mut cd, black_box(&xi), black_box(&zeta)).unwrap();
            ctrl.solve(&mut cd, black_box(&a), Projectors::Form);
            black_box(cd.N[2][(0, 0)]);
        }),
        "eigen_6x6" | "eigen_8x8" => {
            ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
            ctrl.solve(&mut cd, &a, Projectors::Form);
            let i = if id == "eigen_6x6" { 1 } else { 2 };
            let J = cd.jacobian(i);
            let p = &J * &cd.Minv * &cd.N[i] * J.transpose();
            let Phi = (&p + p.transpose()) * 0.5;
            let m = Phi.nrows();
            let (mut A, mut V, mut w) = (Phi.clone(), DMatrix::zeros(m, m), DVector::zeros(m));
            run_kernel(n, &mut || {
                A.copy_from(black_box(&Phi));
                symmetric_eigen(&mut A, &mut V, &mut w);
                black_box(w[0]);
            })
        }
        "step_euler" | "step_implicit" | "step_rosenbrock2" => {
            let method = match id.as_str() {
                "step_euler" => Integrator::Euler,
                "step_implicit" => Integrator::Implicit,
                _ => Integrator::Rosenbrock2,
            };
            let (mut x, mut z) = (xi.clone(), zeta.clone());
            run_kernel(n, &mut || {
                x.copy_from_slice(&xi);
                z.copy_from_slice(&zeta);
                step(&model, &mut d, &mut x, &mut z, black_box(&tau), 0.01, method).unwrap();
                black_box(z[0]);
            })
        }
        "closed_loop_step" | "closed_loop_step_implicit" | "closed_loop_step_rosenbrock2" => {
            let plant = Arc::new(eelume_perturbed());
            let estimate = Arc::new(model.clone());
            let method = match id.as_str() {
                "closed_loop_step" => Integrator::Euler,
                "closed_loop_step_implicit" => Integrator::Implicit,
                _ => Integrator::Rosenbrock2,
            };
            let mut sim = study_sim(plant, estimate, true, n.max(1), method);
            run_kernel(n, &mut || {
                black_box(sim.step());
            });
            assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
        }
        "closed_loop_step_actuated" => {
            let plant = Arc::new(eelume_perturbed());
            let estimate = Arc::new(model.clone());
            let mut sim = study_sim(plant, estimate.clone(), true, n.max(1), Integrator::Euler)
                .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap())
                .unwrap();
            // UNSHARED=1 recomputes the plant's kinematics (the comparison of docs/speed.md).
            sim.model.share_kinematics = std::env::var_os("UNSHARED").is_none();
            run_kernel(n, &mut || {
                black_box(sim.step());
            });
            assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
        }
        "closed_loop_step_actuated_prioritized" => {
            let plant = Arc::new(eelume_perturbed());
            let estimate = Arc::new(model.clone());
            let alloc = Allocator::new(&estimate, None, 1e-6).unwrap().with_priority(Priority::Tasks);
            let mut sim = study_sim(plant, estimate.clone(), true, n.max(1), Integrator::Euler)
                .with_actuators(alloc)
                .unwrap()
                .with_command_stage(CommandStage::LagAllocate)
                .unwrap();
            run_kernel(n, &mut || {
                black_box(sim.step());
            });
            assert!(sim.data.status.is_none(), "{:?}", sim.data.status);
        }
        // The problems of benches/eelume.rs: a tau within the limits, the same times 4, and
        // that one prioritized over the study controller's tasks (warm from the last call).
        "allocate" | "allocate_saturated" | "allocate_prioritized" => {
            forward_kinematics(&model, &mut d, &xi);
            let mut A = DMatrix::zeros(model.nv, model.n_actuators());
            actuation_matrix(&model, &d, &mut A);
            let u0 = DVector::from_fn(model.n_actuators(), |j, _| 30.0 * ((j as f64) * 1.7).sin());
            let tau_ok: Vec<f64> = (&A * &u0).iter().copied().collect();
            let tau_big: Vec<f64> = tau_ok.iter().map(|x| 4.0 * x).collect();
            if id == "allocate_prioritized" {
                ctrl.prepare(&model, &mut d, &mut cd, &xi, &zeta).unwrap();
                ctrl.solve(&mut cd, &a, Projectors::Skip);
                let alloc = Allocator::new(&model, None, 1e-6).unwrap().with_priority(Priority::Tasks);
                let mut ad = alloc.data_tasks(&model, &ctrl.dims);
                run_kernel(n, &mut || {
                    forward_kinematics(&model, &mut d, black_box(&xi));
                    alloc.allocate_tasks(
                        &model,
                        &d,
                        &mut ad,
                        black_box(&tau_big),
                        &cd.Jt,
                        &cd.task_row,
                        &cd.Minv,
                    );
                    black_box(ad.u[0]);
                })
            } else {
                let t = if id == "allocate" { &tau_ok } else { &tau_big };
                let alloc = Allocator::new(&model, None, 1e-6).unwrap();
                let mut ad = alloc.data(&model);
                run_kernel(n, &mut || {
                    forward_kinematics(&model, &mut d, black_box(&xi));
                    alloc.allocate(&model, &d, &mut ad, black_box(t));
                    black_box(ad.u[0]);
                })
            }
        }
        _ => {
            eprintln!("unknown id {id}, one of: {IDS}");
            return;
        }
    }
    println!("{id} {n}");
}
