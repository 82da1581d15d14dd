//! The task-priority controller (seed eqs. 9–18) on the Eelume: with the perfect model the
//! compatible tasks get exactly the commanded accelerations, the null-space projectors are
//! dynamically consistent, lower priorities cannot disturb higher ones, and a task that
//! loses rank (the straight vehicle) degrades gracefully.
#![allow(non_snake_case)]
mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use uvms_osc_core::algorithms::{
    forward_dynamics, forward_kinematics, forward_velocity, frame_bias_acceleration, frame_jacobian,
};
use uvms_osc_core::control::{Controller, ControllerData, Projectors};
use uvms_osc_core::{Data, Model};

struct Setup {
    model: Model,
    data: Data,
    ctrl: Controller,
    cd: ControllerData,
}

fn setup() -> Setup {
    let model = eelume_nominal();
    let data = Data::new(&model);
    let ctrl = study_controller(&model);
    let cd = ctrl.data(&model);
    Setup { model, data, ctrl, cd }
}

fn s_shape(rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let (xi, _) = eelume_initial_state();
    let zeta = rng.vec(14, -0.3, 0.3);
    (xi, zeta)
}

fn straight(rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let mut xi = vec![0.0; 15];
    xi[3] = 1.0;
    (xi, rng.vec(14, -0.3, 0.3))
}

fn random_accelerations(rng: &mut Rng, dims: &[usize]) -> Vec<Vec<f64>> {
    dims.iter().map(|&d| rng.vec(d, -1.0, 1.0)).collect()
}

/// `tau` of the controller for the accelerations `a`.
fn control(s: &mut Setup, xi: &[f64], zeta: &[f64], a: &[Vec<f64>]) -> Vec<f64> {
    s.ctrl.prepare(&s.model, &mut s.data, &mut s.cd, xi, zeta).unwrap();
    s.ctrl.solve(&mut s.cd, &a.concat(), Projectors::Form);
    s.cd.tau.as_slice().to_vec()
}

/// The realised task accelerations `J_i zeta_dot + J_dot_i zeta` of the two pose tasks when
/// `tau` drives the (perfect-model) plant, with `J_i`, `J_dot_i zeta` recomputed here.
fn pose_task_accelerations(model: &Model, xi: &[f64], zeta: &[f64], tau: &[f64]) -> [DVector<f64>; 2] {
    let mut d = Data::new(model);
    let mut zd = vec![0.0; model.nv];
    forward_dynamics(model, &mut d, xi, zeta, tau, &mut zd).unwrap();
    let zd = DVector::from_vec(zd);
    forward_kinematics(model, &mut d, xi);
    forward_velocity(model, &mut d, zeta);
    let mut J = DMatrix::zeros(6, model.nv);
    let mut out = [DVector::zeros(6), DVector::zeros(6)];
    for (k, name) in ["base", "end_effector"].iter().enumerate() {
        let f = model.frame_index(name).unwrap();
        frame_jacobian(model, &d, f, &mut J);
        let b = frame_bias_acceleration(model, &mut d, f);
        out[k] = &J * &zd + DVector::from_column_slice(b.as_slice());
    }
    out
}

#[test]
fn perfect_model_achieves_the_compatible_task_accelerations() {
    let mut rng = Rng::new(11);
    let mut s = setup();
    for trial in 0..5 {
        let (xi, zeta) = s_shape(&mut rng);
        let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
        let tau = control(&mut s, &xi, &zeta, &a);
        // 14 = 6 + 6 + 2: the joint task keeps what the two pose tasks leave.
        assert_eq!(&s.cd.rank, &[6, 6, 2], "trial {trial}: both pose tasks are compatible at the S-shape");
        if trial == 0 {
            eprintln!("S-shape eigenvalues of Phi_2: {:?}", s.cd.eigenvalues[1].as_slice());
        }
        let got = pose_task_accelerations(&s.model, &xi, &zeta, &tau);
        for i in 0..2 {
            let err = max_abs_diff(got[i].as_slice(), &a[i]);
            assert!(err < 1e-9, "trial {trial}: task {i}: J zeta_dot + J_dot zeta - a = {err:e}");
        }
    }
}

#[test]
fn null_space_projectors_are_dynamically_consistent() {
    let mut rng = Rng::new(12);
    let mut s = setup();
    for (label, (xi, zeta)) in
        [("S-shape", s_shape(&mut rng)), ("S-shape", s_shape(&mut rng)), ("straight", straight(&mut rng))]
    {
        let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
        control(&mut s, &xi, &zeta, &a);
        let r = s.ctrl.tasks.len();
        for i in 0..r {
            // Only a full-rank task is exactly decoupled from the ones below it.
            if s.cd.rank[i] < s.ctrl.dims[i] && label != "straight" {
                continue;
            }
            for j in (i + 1)..r {
                let J = s.cd.jacobian(i);
                let X = &J * &s.cd.Minv * &s.cd.N[j];
                let scale = max_abs(&J) * max_abs(&s.cd.Minv) * max_abs(&s.cd.N[j]);
                let err = max_abs(&X);
                assert!(err <= 1e-12 * scale, "{label}: |J_{i} M^-1 N_{j}| = {err:e} (scale {scale:e})");
            }
        }
        // N_1 = I, and M^-1 is the inverse of the estimate's M.
        assert!(max_abs(&(&s.cd.N[0] - DMatrix::identity(14, 14))) == 0.0);
        assert!(max_abs(&(&s.cd.Minv * &s.data.M - DMatrix::identity(14, 14))) < 1e-10);
    }
}

#[test]
fn lower_priorities_cannot_disturb_higher_ones() {
    let mut rng = Rng::new(13);
    let mut s = setup();
    for (label, (xi, zeta)) in [("S-shape", s_shape(&mut rng)), ("straight", straight(&mut rng))] {
        let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
        let tau = control(&mut s, &xi, &zeta, &a);
        let base = pose_task_accelerations(&s.model, &xi, &zeta, &tau);
        // A different end-effector acceleration: the base task's is unchanged.
        let mut a2 = a.clone();
        a2[1] = rng.vec(6, -1.0, 1.0);
        let tau2 = control(&mut s, &xi, &zeta, &a2);
        assert!(max_abs_diff(&tau, &tau2) > 1e-3, "{label}: the end-effector command had no effect");
        let got = pose_task_accelerations(&s.model, &xi, &zeta, &tau2);
        let err = max_abs_diff(got[0].as_slice(), base[0].as_slice());
        assert!(err < 1e-9, "{label}: changing a_2 moved task 1 by {err:e}");
        // A different joint acceleration: neither pose task's acceleration changes.
        let mut a3 = a.clone();
        a3[2] = rng.vec(8, -1.0, 1.0);
        let tau3 = control(&mut s, &xi, &zeta, &a3);
        assert!(max_abs_diff(&tau, &tau3) > 1e-3, "{label}: the joint command had no effect");
        let got = pose_task_accelerations(&s.model, &xi, &zeta, &tau3);
        for i in 0..2 {
            let err = max_abs_diff(got[i].as_slice(), base[i].as_slice());
            assert!(err < 1e-9, "{label}: changing a_3 moved task {} by {err:e}", i + 1);
        }
    }
}

#[test]
fn straight_vehicle_end_effector_task_loses_rank_gracefully() {
    // Straight, no joint axis points along x: relative to the base the head tip can neither
    // advance along the body nor roll, so the end-effector task keeps 6 - 2 = 4 directions.
    let mut rng = Rng::new(14);
    let mut s = setup();
    for _ in 0..3 {
        let (xi, zeta) = straight(&mut rng);
        let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
        let tau = control(&mut s, &xi, &zeta, &a);
        eprintln!(
            "straight: ranks {:?}, eigenvalues of Phi_2 {:?}",
            s.cd.rank,
            s.cd.eigenvalues[1].as_slice()
        );
        assert_eq!(s.cd.rank[0], 6);
        assert!(s.cd.rank[1] < 6, "rank {}", s.cd.rank[1]);
        assert_eq!(s.cd.rank[1], 4);
        assert!(tau.iter().all(|x| x.is_finite()));
        // The dropped directions are truly uncontrollable (eigenvalues at round-off level).
        for k in s.cd.rank[1]..6 {
            assert!(s.cd.eigenvalues[1][k].abs() < 1e-12, "dropped eigenvalue {:e}", s.cd.eigenvalues[1][k]);
        }
        let got = pose_task_accelerations(&s.model, &xi, &zeta, &tau);
        let err = max_abs_diff(got[0].as_slice(), &a[0]);
        assert!(err < 1e-9, "the base task missed a_1 by {err:e}");
        // In its controllable directions the end-effector still gets a_2: U_k^T (x_ddot - a_2) = 0.
        let Uk = s.cd.U[1].columns(0, s.cd.rank[1]);
        let miss = Uk.transpose() * (&got[1] - DVector::from_column_slice(&a[1]));
        assert!(miss.amax() < 1e-9, "end-effector, controllable part: {:e}", miss.amax());
    }
}

#[test]
fn tau_is_the_same_with_or_without_forming_the_projectors() {
    // The native simulator and the Python binding apply N_i factor by factor instead of
    // forming it; the binding forms N_i afterwards from the factors, bitwise as `Form` does.
    let mut rng = Rng::new(15);
    let mut s = setup();
    let mut lazy = s.ctrl.data(&s.model);
    for (xi, zeta) in [s_shape(&mut rng), straight(&mut rng)] {
        let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
        let tau = control(&mut s, &xi, &zeta, &a);
        s.ctrl.prepare(&s.model, &mut s.data, &mut lazy, &xi, &zeta).unwrap();
        s.ctrl.solve(&mut lazy, &a.concat(), Projectors::Skip);
        let err = max_abs_diff(lazy.tau.as_slice(), &tau);
        assert!(err < 1e-10 * (1.0 + norm(&tau)), "tau differs by {err:e}");
        assert_eq!(lazy.rank, s.cd.rank);
        lazy.form_projectors(&s.ctrl);
        for i in 0..s.ctrl.tasks.len() {
            assert_eq!(lazy.N[i], s.cd.N[i], "N_{i} formed afterwards differs from Form's");
        }
    }
}

#[test]
fn stacked_rows_hold_each_tasks_jacobian_and_respect_its_structure() {
    // J_i from the stacked J^T equals frame_jacobian of the task's frame (and the joint
    // selection), and the column structure the products rely on holds.
    let mut rng = Rng::new(16);
    let mut s = setup();
    let (xi, zeta) = s_shape(&mut rng);
    let a = random_accelerations(&mut rng, &s.ctrl.dims.clone());
    control(&mut s, &xi, &zeta, &a);
    let mut d = Data::new(&s.model);
    forward_kinematics(&s.model, &mut d, &xi);
    let mut J = DMatrix::zeros(6, s.model.nv);
    for (i, name) in ["base", "end_effector"].iter().enumerate() {
        frame_jacobian(&s.model, &d, s.model.frame_index(name).unwrap(), &mut J);
        assert_eq!(s.cd.jacobian(i), J, "task {i}");
    }
    let mut sel = DMatrix::zeros(8, 14);
    for k in 0..8 {
        sel[(k, 6 + k)] = 1.0;
    }
    assert_eq!(s.cd.jacobian(2), sel);
    assert_eq!(s.cd.task_row, vec![0, 6, 12, 20]);
    // The base task touches only the base columns.
    assert!(s.cd.jacobian(0).columns(6, 8).iter().all(|&x| x == 0.0));
    assert!(s.cd.jacobian(1).columns(6, 8).iter().any(|&x| x != 0.0));
    // tau_i = J_i^T Lambda_i b_i lies in the row space of J_i: the base task's is zero on
    // the joints.
    assert!(s.cd.tau_i.column(0).rows(6, 8).iter().all(|&x| x == 0.0));
}

#[test]
fn the_actuated_loop_shares_the_estimates_kinematics_only_where_they_are_the_plants() {
    use std::sync::Arc;
    use uvms_osc_core::actuators::Allocator;
    use uvms_osc_core::algorithms::Integrator;
    use uvms_osc_core::sim::same_kinematics;
    // The study's plant differs from the estimate in inertia and hydrodynamics only.
    let (nominal, perturbed) = (eelume_nominal(), eelume_perturbed());
    assert!(same_kinematics(&nominal, &perturbed));
    // A moved joint placement, axis or thruster breaks it.
    let mut moved = perturbed.clone();
    moved.links[3].X_PJ.p[0] += 1e-12;
    assert!(!same_kinematics(&nominal, &moved));
    let mut turned = perturbed.clone();
    turned.links[5].axis = -turned.links[5].axis;
    assert!(!same_kinematics(&nominal, &turned));
    let mut thruster = perturbed.clone();
    thruster.thrusters[0].wrench *= 0.5;
    assert!(!same_kinematics(&nominal, &thruster));
    // Sharing gives bitwise the closed loop that recomputes the plant's kinematics.
    let (plant, estimate) = (Arc::new(perturbed), Arc::new(nominal));
    let run = |share: bool| {
        let mut sim = study_sim(plant.clone(), estimate.clone(), true, 200, Integrator::Euler)
            .with_actuators(Allocator::new(&estimate, None, 1e-6).unwrap())
            .unwrap();
        assert!(sim.model.share_kinematics);
        sim.model.share_kinematics = share;
        assert_eq!(sim.run(200), 200, "{:?}", sim.data.status);
        sim.data.rec
    };
    let (shared, recomputed) = (run(true), run(false));
    assert_eq!(shared.xi, recomputed.xi);
    assert_eq!(shared.tau_applied, recomputed.tau_applied);
    assert_eq!(shared.u_actual, recomputed.u_actual);
}

#[test]
fn the_recording_lays_each_task_out_at_the_controllers_task_rows() {
    // The flat recording: task i's error .. v columns are the controller's
    // `task_row[i]..task_row[i + 1]`, its reference/value columns `value_row[i]..`. Checked
    // against numbers computed here from the recorded state: the joint task's value and error
    // from xi and the reference angles, the frame tasks' positions from their frame poses,
    // and GSTA's sliding variable `sigma = e_dot + Omega e` (Omega = 1) from the recorded
    // error and rate.
    use std::sync::Arc;
    use uvms_osc_core::algorithms::{frame_pose, Integrator};
    let model = Arc::new(eelume_nominal());
    let mut sim = study_sim(model.clone(), model.clone(), true, 30, Integrator::Euler);
    assert_eq!(sim.run(30), 30, "{:?}", sim.data.status);
    let (m, d) = (&sim.model, &sim.data);
    let (nq, nt, D) = (model.nq, m.ctrl.tasks.len(), m.ctrl.total_dim());
    let V = m.value_row[nt];
    assert_eq!(m.value_dims, vec![7, 7, model.n_joints]);
    assert_eq!(d.cd.task_row, vec![0, 6, 12, 12 + model.n_joints]);
    assert_eq!((d.rec.error.len(), d.rec.value.len(), d.rec.rank.len()), (30 * D, 30 * V, 30 * nt));
    let theta0 = eelume_theta0();
    let mut data = Data::new(&model);
    for t in [0, 7, 29] {
        let xi = &d.rec.xi[t * nq..(t + 1) * nq];
        forward_kinematics(&model, &mut data, xi);
        // the joint task (i = 2)
        let (rows, vals) = (d.cd.rows(2), m.value_row[2]..m.value_row[3]);
        for k in 0..model.n_joints {
            assert_eq!(d.rec.value[t * V + vals.start + k], xi[7 + k]);
            assert_eq!(d.rec.reference[t * V + vals.start + k], theta0[k]);
            assert_eq!(d.rec.error[t * D + rows.start + k], xi[7 + k] - theta0[k]);
            assert_eq!(d.rec.sigma[t * D + rows.start + k], 0.0, "PD has no sigma");
        }
        // the frame tasks (base, end effector): position value and error
        for (i, frame) in [(0, "base"), (1, "end_effector")] {
            let X = frame_pose(&model, &data, model.frame_index(frame).unwrap());
            let (rows, vals) = (d.cd.rows(i), m.value_row[i]..m.value_row[i + 1]);
            for c in 0..3 {
                assert_eq!(d.rec.value[t * V + vals.start + c], X.p[c]);
                let e = X.p[c] - d.rec.reference[t * V + vals.start + c];
                assert_eq!(d.rec.error[t * D + rows.start + c], e);
            }
            for c in rows.clone() {
                let (e, ed) = (d.rec.error[t * D + c], d.rec.error_rate[t * D + c]);
                assert_eq!(d.rec.sigma[t * D + c], ed + e);
            }
            assert!(d.rec.rank[t * nt + i] >= 0 && d.rec.rank[t * nt + i] <= 6);
        }
    }
}
