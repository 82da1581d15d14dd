//! Actuators and smooth rank transitions in the core.
//!
//! - BVLS against an independent brute force: every assignment of each variable to its
//!   lower bound, its upper bound or the free set, the free least-squares problem solved by
//!   nalgebra's SVD, the best feasible one kept (exact for small problems).
//! - The allocator on the Eelume: feasible `tau` realized, limits held.
//! - `RankTransition::Smooth` equals `Hard` bit for bit outside the band, and makes `tau`
//!   continuous where the hard threshold jumps.
#![allow(non_snake_case)]
mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use uvms_osc_core::actuators::{ActuatorLag, Allocator, Bvls};
use uvms_osc_core::algorithms::{actuation_matrix, forward_kinematics};
use uvms_osc_core::control::RankTransition;
use uvms_osc_core::Data;

fn brute_force(A: &DMatrix<f64>, b: &DVector<f64>, lo: &[f64], hi: &[f64]) -> f64 {
    let n = A.ncols();
    let mut best = f64::INFINITY;
    for code in 0..3usize.pow(n as u32) {
        let mut x = vec![0.0; n];
        let mut free = Vec::new();
        let mut c = code;
        let mut ok = true;
        for j in 0..n {
            match c % 3 {
                0 => x[j] = lo[j],
                1 => x[j] = hi[j],
                _ => free.push(j),
            }
            if !x[j].is_finite() {
                ok = false;
            }
            c /= 3;
        }
        if !ok {
            continue;
        }
        let mut r = b.clone();
        for j in 0..n {
            if !free.contains(&j) {
                r -= A.column(j) * x[j];
            }
        }
        if !free.is_empty() {
            let Af = DMatrix::from_fn(A.nrows(), free.len(), |i, k| A[(i, free[k])]);
            let z = Af.clone().svd(true, true).solve(&r, 1e-13).unwrap();
            if free.iter().enumerate().any(|(k, &j)| z[k] < lo[j] - 1e-12 || z[k] > hi[j] + 1e-12) {
                continue;
            }
            for (k, &j) in free.iter().enumerate() {
                x[j] = z[k].clamp(lo[j], hi[j]);
            }
        }
        let res = A * DVector::from_column_slice(&x) - b;
        best = best.min(res.norm_squared());
    }
    best
}

#[test]
fn bvls_matches_brute_force_on_random_problems() {
    let mut rng = Rng::new(77);
    let mut worst = 0.0f64;
    for trial in 0..300 {
        let (m, n) = (1 + rng.below(6), 1 + rng.below(6));
        let rank_deficient = trial % 5 == 0 && n >= 2;
        let mut A = DMatrix::from_fn(m, n, |_, _| rng.normal());
        if rank_deficient {
            let c0 = A.column(0).clone_owned();
            A.set_column(1, &(c0 * 2.0));
        }
        let b = DVector::from_fn(m, |_, _| 3.0 * rng.normal());
        let mut lo = vec![0.0; n];
        let mut hi = vec![0.0; n];
        for j in 0..n {
            match rng.below(4) {
                0 => (lo[j], hi[j]) = (f64::NEG_INFINITY, f64::INFINITY),
                1 => (lo[j], hi[j]) = (0.0, rng.uniform(0.0, 2.0)),
                2 => (lo[j], hi[j]) = (rng.uniform(0.1, 1.0), rng.uniform(1.0, 2.0)),
                _ => (lo[j], hi[j]) = (-rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)),
            }
        }
        let mut solver = Bvls::new(m, n);
        let mut x = vec![0.0; n];
        let info = solver.solve(&A, &b, &lo, &hi, &mut x);
        assert!(info.converged, "trial {trial}");
        for j in 0..n {
            assert!(x[j] >= lo[j] && x[j] <= hi[j], "trial {trial}: x[{j}] = {} outside", x[j]);
        }
        let want = brute_force(&A, &b, &lo, &hi);
        let err = (info.cost - want).abs() / want.max(1e-12);
        worst = worst.max(err);
        assert!(err < 1e-9, "trial {trial}: cost {} vs brute force {want}", info.cost);
    }
    eprintln!("worst relative cost difference against brute force: {worst:.2e}");
}

#[test]
fn allocator_realizes_reachable_tau_and_holds_the_limits() {
    let model = eelume_nominal();
    let mut d = Data::new(&model);
    let mut rng = Rng::new(3);
    for reg in [0.0, 1e-6] {
        let alloc = Allocator::new(&model, None, reg).unwrap();
        let mut ad = alloc.data(&model);
        let mut A = DMatrix::zeros(model.nv, model.n_actuators());
        for trial in 0..50 {
            let (mut xi, _) = eelume_initial_state();
            for k in 0..8 {
                xi[7 + k] = rng.uniform(-1.5, 1.5) * [0.0, 0.05, 1.0][trial % 3];
            }
            forward_kinematics(&model, &mut d, &xi);
            actuation_matrix(&model, &d, &mut A);
            let u0: Vec<f64> = (0..15).map(|j| rng.uniform(alloc.lower[j], alloc.upper[j])).collect();
            let tau = (&A * DVector::from_column_slice(&u0)).data.as_vec().clone();
            alloc.allocate(&model, &d, &mut ad, &tau);
            for j in 0..15 {
                assert!(ad.u[j] >= alloc.lower[j] && ad.u[j] <= alloc.upper[j]);
            }
            let scale = tau.iter().fold(1.0f64, |a, x| a.max(x.abs()));
            let tol = if reg == 0.0 { 1e-9 } else { 1e-3 };
            assert!(ad.residual.amax() <= tol * scale, "trial {trial}: residual {}", ad.residual.amax());
        }
    }
}

#[test]
fn lag_is_the_exact_first_order_response_and_is_clipped() {
    let model = eelume_nominal();
    let dt = 0.01;
    let mut lag = ActuatorLag::new(&model, dt);
    let cmd = vec![30.0; 15];
    for _ in 0..10 {
        lag.update(&cmd);
    }
    // thrusters: 30 (1 - exp(-0.1 / 0.1)); joints follow at once
    assert!((lag.u[0] - 30.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    assert_eq!(lag.u[7], 30.0);
    lag.update(&[100.0; 15]);
    assert_eq!(lag.u[14], 40.0);
    assert!(lag.u[0] <= 40.0);
}

#[test]
fn smooth_transition_equals_hard_outside_the_band_and_is_continuous_across_it() {
    let model = eelume_nominal();
    let hard = study_controller(&model);
    let smooth =
        study_controller(&model).with_transition(RankTransition::Smooth, vec![1.0, 1.0, 20.0]).unwrap();
    let mut d = Data::new(&model);
    let (mut ch, mut cs) = (hard.data(&model), smooth.data(&model));
    let mut rng = Rng::new(9);
    let zeta = rng.vec(model.nv, -0.1, 0.1);
    let a: Vec<f64> = rng.vec(hard.total_dim(), -1.0, 1.0);
    let run = |c: &uvms_osc_core::control::Controller,
               cd: &mut uvms_osc_core::control::ControllerData,
               d: &mut Data,
               s: f64| {
        let (mut xi, _) = eelume_initial_state();
        for k in 0..8 {
            xi[7 + k] *= s;
        }
        c.prepare(&model, d, cd, &xi, &zeta).unwrap();
        c.solve(cd, &a, uvms_osc_core::control::Projectors::Form);
        cd.tau.clone()
    };
    // Outside the band (S-shape, eigenvalues >= 1.7e-2 > 2 eps): identical.
    let (th, ts) = (run(&hard, &mut ch, &mut d, 1.0), run(&smooth, &mut cs, &mut d, 1.0));
    assert_eq!(th, ts);
    assert!(cs.weights[1].iter().all(|&w| w == 1.0));
    // Sweep the bend through the end-effector task's threshold crossing: the hard tau jumps,
    // the smooth one moves by a step proportional to the sweep step.
    let (mut max_h, mut max_s) = (0.0f64, 0.0f64);
    let (mut prev_h, mut prev_s) = (run(&hard, &mut ch, &mut d, 0.3), run(&smooth, &mut cs, &mut d, 0.3));
    let n = 2000;
    for k in 1..=n {
        let s = 0.3 - 0.25 * k as f64 / n as f64;
        let (h, sm) = (run(&hard, &mut ch, &mut d, s), run(&smooth, &mut cs, &mut d, s));
        max_h = max_h.max((&h - &prev_h).amax());
        let js = (&sm - &prev_s).amax();
        max_s = max_s.max(js);
        (prev_h, prev_s) = (h, sm);
    }
    eprintln!("largest tau step over the sweep: hard {max_h:.3e}, smooth {max_s:.3e}");
    assert!(max_h > 10.0 * max_s, "hard {max_h} vs smooth {max_s}");
}

/// The opt-in warm start and the diagonal-block QR against the plain cold solver, on a
/// sequence of allocation-shaped problems `[A; s I]` whose right-hand side drifts (so that
/// an active set persists from one solve to the next, and sometimes changes): the same cost
/// to 1e-12 relative and the same point to 1e-9, and a persisting active set costs one QR.
#[test]
fn warm_start_and_diagonal_block_match_the_cold_solver() {
    let mut rng = Rng::new(2024);
    let (nv, na) = (6, 8);
    let m = nv + na;
    let s = 1e-3f64.sqrt();
    let mut A = DMatrix::zeros(m, na);
    for c in 0..na {
        for r in 0..nv {
            A[(r, c)] = rng.normal();
        }
        A[(nv + c, c)] = s;
    }
    let (lo, hi) = (vec![-1.0; na], vec![1.0; na]);
    let mut cold = Bvls::new(m, na);
    let mut warm = Bvls::new(m, na);
    warm.warm_start = true;
    warm.diagonal_from = nv;
    let (mut xc, mut xw) = (vec![0.0; na], vec![0.0; na]);
    let base = DVector::from_fn(m, |r, _| if r < nv { 6.0 * rng.normal() } else { 0.0 });
    let mut one_qr = 0;
    for step in 0..200 {
        let mut b = base.clone();
        for r in 0..nv {
            b[r] *= 0.2 + (step as f64 * 0.05).sin().abs();
        }
        let ic = cold.solve(&A, &b, &lo, &hi, &mut xc);
        let iw = warm.solve(&A, &b, &lo, &hi, &mut xw);
        assert!(ic.converged && iw.converged, "step {step}");
        assert!(
            (ic.cost - iw.cost).abs() <= 1e-12 * ic.cost.max(1e-300),
            "step {step}: {} vs {}",
            ic.cost,
            iw.cost
        );
        for j in 0..na {
            assert!((xc[j] - xw[j]).abs() <= 1e-9, "step {step}: x[{j}] {} vs {}", xc[j], xw[j]);
            assert_eq!(cold.at_bound(j), warm.at_bound(j), "step {step}: actuator {j}");
        }
        if iw.iterations == 1 && (0..na).any(|j| warm.at_bound(j)) {
            one_qr += 1;
        }
    }
    assert!(one_qr > 50, "a persisting saturated set took one QR only {one_qr} times");
    warm.reset();
    let info = warm.solve(&A, &base, &lo, &hi, &mut xw);
    let cold_info = cold.solve(&A, &base, &lo, &hi, &mut xc);
    assert_eq!(info.iterations, cold_info.iterations, "reset: the next solve starts cold");
}
