//! Properties of the dynamics core that hold for every valid model, checked on random models
//! (built here from a deterministic PRNG) and on the Eelume; model validation errors; and
//! Eelume facts worked out by hand.
#![allow(non_snake_case)]
mod common;

use common::*;
use nalgebra::{DMatrix, SymmetricEigen};
use uvms_osc_core::algorithms::{
    configuration_rate, crba, factor_mass_matrix, forward_dynamics, forward_kinematics, forward_velocity,
    frame_bias_acceleration, frame_jacobian, frame_pose, inverse_dynamics, kinetic_energy, rnea, rnea_in,
    step, thruster_matrix, Integrator, Terms,
};
use uvms_osc_core::hydro::current::Flow;
use uvms_osc_core::spatial::{rot_to_quat, JointKind, V3};
use uvms_osc_core::{DampingSpec, Data, Error, FrameSpec, Model, ModelSpec};

const STATES_PER_MODEL: usize = 4;

fn for_each_state(seed: u64, mut f: impl FnMut(&str, &Model, &[f64], &[f64], &mut Rng)) {
    let mut rng = Rng::new(seed);
    for (name, model) in test_models() {
        for _ in 0..STATES_PER_MODEL {
            let (xi, zeta) = random_state(&mut rng, &model);
            f(&name, &model, &xi, &zeta, &mut rng);
        }
    }
}

fn mass_matrix(model: &Model, data: &mut Data, xi: &[f64]) -> DMatrix<f64> {
    forward_kinematics(model, data, xi);
    crba(model, data);
    data.M.clone()
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    for_each_state(1, |name, model, xi, _, _| {
        let mut d = Data::new(model);
        let M = mass_matrix(model, &mut d, xi);
        let scale = max_abs(&M);
        let asym = max_abs(&(&M - M.transpose()));
        assert!(asym <= 1e-13 * scale, "{name}: M not symmetric ({asym:e})");
        let ev = SymmetricEigen::new(M.clone()).eigenvalues;
        let min = ev.min();
        assert!(min > 1e-9 * scale, "{name}: M not positive definite (smallest eigenvalue {min:e})");
        factor_mass_matrix(&mut d).unwrap_or_else(|e| panic!("{name}: {e}"));
        let rec = &d.L * d.L.transpose();
        assert!(max_abs(&(rec - &M)) <= 1e-12 * scale, "{name}: L L^T != M");
    });
}

#[test]
fn mass_matrix_columns_are_rnea_of_unit_accelerations() {
    for_each_state(2, |name, model, xi, _, _| {
        let mut d = Data::new(model);
        let M = mass_matrix(model, &mut d, xi);
        let scale = max_abs(&M);
        let zero = vec![0.0; model.nv];
        let mut out = vec![0.0; model.nv];
        for k in 0..model.nv {
            let mut e = vec![0.0; model.nv];
            e[k] = 1.0;
            rnea(model, &mut d, &zero, Some(&e), Terms::NONE, &mut out);
            let err = max_abs_diff(&out, M.column(k).as_slice());
            assert!(err <= 1e-12 * scale, "{name}: column {k} differs by {err:e}");
        }
    });
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    for_each_state(3, |name, model, xi, zeta, rng| {
        let mut d = Data::new(model);
        let a = rng.vec(model.nv, -2.0, 2.0);
        let mut tau = vec![0.0; model.nv];
        inverse_dynamics(model, &mut d, xi, zeta, &a, &mut tau);
        let mut back = vec![0.0; model.nv];
        forward_dynamics(model, &mut d, xi, zeta, &tau, &mut back).unwrap();
        let err = max_abs_diff(&back, &a);
        assert!(err <= 1e-9 * (1.0 + norm(&a)), "{name}: FD(ID(a)) - a = {err:e}");
    });
}

#[test]
fn kinetic_energy_is_conserved_without_damping_gravity_or_forces() {
    let mut rng = Rng::new(4);
    for (name, model) in test_models() {
        // The same model with damping and gravity (hence the restoring forces) off.
        let mut spec: ModelSpec = model.spec.clone();
        spec.gravity = [0.0; 3];
        for l in &mut spec.links {
            l.damping = None;
        }
        let free = Model::new(spec).unwrap();
        let mut d = Data::new(&free);
        let (mut xi, mut zeta) = random_state(&mut rng, &free);
        let (xi0, zeta0) = (xi.clone(), zeta.clone());
        let tau = vec![0.0; free.nv];
        let e0 = kinetic_energy(&free, &mut d, &xi, &zeta);
        let dt = 1e-3;
        let mut worst = 0.0f64;
        for _ in 0..1000 {
            step(&free, &mut d, &mut xi, &mut zeta, &tau, dt, Integrator::Rk4).unwrap();
            let e = kinetic_energy(&free, &mut d, &xi, &zeta);
            worst = worst.max(((e - e0) / e0).abs());
        }
        // The motion is not trivial: the configuration moved and the velocities changed
        // (Coriolis-centripetal and added-mass coupling at work), yet the energy stayed.
        let moved = max_abs_diff(&xi, &xi0);
        let changed = max_abs_diff(&zeta, &zeta0);
        eprintln!(
            "{name}: relative kinetic-energy drift {worst:.2e} (|dxi| {moved:.2}, |dzeta| {changed:.2})"
        );
        assert!(moved > 0.1, "{name}: the state hardly moved");
        assert!(changed > 1e-3, "{name}: zeta is constant");
        assert!(worst < 1e-9, "{name}: kinetic energy drifted by {worst:e} (relative) over 1 s");
    }
}

#[test]
fn aligned_joint_kernels_match_the_general_ones() {
    // The Eelume's joint frames are parallel to their parents and its axes are z and y
    // (eelume.md), so the kernels take the coordinate-plane path (JointKind::Aligned). The
    // same model forced onto the general path (a full Rodrigues rotation, 3x3 products) must
    // give the same poses, M, bias forces and Jacobians up to round-off.
    // A variant turns joint 3 about -z, joint 4 about +x and joint 5 about -x, so that every
    // plane and both signs are covered, and tilts joint 6's frame (general again).
    let mut spec = eelume_nominal_spec();
    for (k, axis) in [(3, [0.0, 0.0, -1.0]), (4, [1.0, 0.0, 0.0]), (5, [-1.0, 0.0, 0.0])] {
        spec.links[k].joint.as_mut().unwrap().axis = axis;
    }
    spec.links[6].joint.as_mut().unwrap().rpy = [0.1, 0.0, 0.0];
    let variant = Model::new(spec).unwrap();
    let eelume: Vec<JointKind> =
        (1..=8).map(|k| JointKind::Aligned(if k % 2 == 1 { 2 } else { 1 })).collect();
    let mut other = eelume.clone();
    other[2] = JointKind::Aligned(2);
    other[3] = JointKind::Aligned(0);
    other[4] = JointKind::Aligned(0);
    other[5] = JointKind::General;
    let mut rng = Rng::new(12);
    for (model, want) in [(eelume_nominal(), &eelume), (eelume_perturbed(), &eelume), (variant, &other)] {
        let kinds: Vec<JointKind> = model.links.iter().skip(1).map(|l| l.joint).collect();
        assert_eq!(&kinds, want, "joint kinds (the Eelume's: z for odd joints, y for even)");
        let mut general = model.clone();
        for l in &mut general.links {
            l.joint = JointKind::General;
        }
        let ee = model.frame_index("end_effector").unwrap();
        let (mut d, mut g) = (Data::new(&model), Data::new(&general));
        for _ in 0..4 {
            let (xi, zeta) = random_state(&mut rng, &model);
            let M = mass_matrix(&model, &mut d, &xi);
            let Mg = mass_matrix(&general, &mut g, &xi);
            let scale = max_abs(&M);
            assert!(max_abs(&(&M - &Mg)) <= 1e-14 * scale, "M: {:e}", max_abs(&(&M - &Mg)));
            assert_eq!(M, M.transpose(), "M is exactly symmetric");
            for i in 0..model.n_links() {
                let (a, b) = (&d.X_I[i], &g.X_I[i]);
                assert!((a.R - b.R).norm() < 1e-14 && (a.p - b.p).norm() < 1e-14, "X_I[{i}]");
            }
            let (mut n, mut ng) = (vec![0.0; model.nv], vec![0.0; model.nv]);
            rnea(&model, &mut d, &zeta, None, Terms::ALL, &mut n);
            rnea(&general, &mut g, &zeta, None, Terms::ALL, &mut ng);
            let err = max_abs_diff(&n, &ng);
            assert!(err <= 1e-13 * (1.0 + norm(&n)), "bias forces: {err:e}");
            let (mut J, mut Jg) = (DMatrix::zeros(6, model.nv), DMatrix::zeros(6, model.nv));
            frame_jacobian(&model, &d, ee, &mut J);
            frame_jacobian(&general, &g, ee, &mut Jg);
            assert!(max_abs(&(&J - &Jg)) <= 1e-14 * (1.0 + max_abs(&J)), "frame Jacobian");
        }
    }
}

#[test]
fn damping_dissipates() {
    for_each_state(5, |name, model, xi, zeta, _| {
        let mut d = Data::new(model);
        forward_kinematics(model, &mut d, xi);
        let mut Dz = vec![0.0; model.nv];
        rnea(model, &mut d, zeta, None, Terms::DAMPING, &mut Dz);
        let p: f64 = Dz.iter().zip(zeta).map(|(a, b)| a * b).sum();
        assert!(p > 0.0, "{name}: zeta^T D zeta = {p:e}");
    });
}

#[test]
fn still_water_is_a_zero_current() {
    // M_RB and M_A apart, on the relative velocity, against their sum (Kirchhoff form).
    for_each_state(8, |name, model, xi, zeta, _| {
        let mut d = Data::new(model);
        forward_kinematics(model, &mut d, xi);
        let (mut a, mut b) = (vec![0.0; model.nv], vec![0.0; model.nv]);
        rnea(model, &mut d, zeta, None, Terms::ALL, &mut a);
        rnea_in(model, &mut d, zeta, None, Terms::ALL, Some(&Flow::default()), &mut b);
        let scale = a.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for k in 0..model.nv {
            assert!((a[k] - b[k]).abs() <= 1e-12 * scale, "{name}: n[{k}] {} vs {}", a[k], b[k]);
        }
    });
}

#[test]
fn a_vehicle_drifting_with_a_constant_current_feels_only_its_weight() {
    // Every link translates with the water (no rotation, no joint motion): the relative
    // velocity is zero, so damping and added-mass forces vanish, and C_RB(V) V = [0; v x m v]
    // = 0 for a pure translation. What is left of n is g(xi).
    for_each_state(9, |name, model, xi, _, rng| {
        let mut d = Data::new(model);
        forward_kinematics(model, &mut d, xi);
        let v_c = V3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let v_b = d.X_I[0].R.transpose() * v_c;
        let mut zeta = vec![0.0; model.nv];
        zeta[..3].copy_from_slice(v_b.as_slice());
        let flow = Flow { v: v_c, a: V3::zeros() };
        let (mut n, mut g) = (vec![0.0; model.nv], vec![0.0; model.nv]);
        rnea_in(model, &mut d, &zeta, None, Terms::ALL, Some(&flow), &mut n);
        rnea(model, &mut d, &zeta, None, Terms::RESTORING, &mut g);
        let scale = g.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for k in 0..model.nv {
            assert!((n[k] - g[k]).abs() <= 1e-11 * scale, "{name}: n[{k}] {} vs g {}", n[k], g[k]);
        }
    });
}

/// Rotation vector `w` with `R_plus R_minus^T = exp(S(w))` (small rotations).
fn rotation_difference(R_plus: &uvms_osc_core::spatial::M3, R_minus: &uvms_osc_core::spatial::M3) -> V3 {
    let q = rot_to_quat(&(R_plus * R_minus.transpose()));
    let r = quat_log(&q);
    V3::new(r[0], r[1], r[2])
}

#[test]
fn frame_jacobian_matches_finite_differences_of_frame_pose() {
    let h = 1e-6;
    for_each_state(6, |name, model, xi, _, _| {
        let mut d = Data::new(model);
        let mut J = DMatrix::zeros(6, model.nv);
        for f in 0..model.frames.len() {
            forward_kinematics(model, &mut d, xi);
            frame_jacobian(model, &d, f, &mut J);
            for k in 0..model.nv {
                let mut e = vec![0.0; model.nv];
                e[k] = 1.0;
                forward_kinematics(model, &mut d, &along(model, xi, &e, h));
                let plus = frame_pose(model, &d, f);
                forward_kinematics(model, &mut d, &along(model, xi, &e, -h));
                let minus = frame_pose(model, &d, f);
                let v = (plus.p - minus.p) / (2.0 * h);
                let w = rotation_difference(&plus.R, &minus.R) / (2.0 * h);
                let col = J.column(k);
                let err =
                    (0..3).map(|r| (col[r] - v[r]).abs().max((col[3 + r] - w[r]).abs())).fold(0.0, f64::max);
                assert!(
                    err < 1e-7 * (1.0 + col.norm()),
                    "{name}: frame {f} column {k}: FD differs by {err:e}"
                );
            }
        }
    });
}

#[test]
fn frame_bias_acceleration_matches_finite_differences_of_J_zeta() {
    let h = 1e-6;
    for_each_state(7, |name, model, xi, zeta, _| {
        let mut d = Data::new(model);
        let mut J = DMatrix::zeros(6, model.nv);
        let z = nalgebra::DVector::from_column_slice(zeta);
        for f in 0..model.frames.len() {
            forward_kinematics(model, &mut d, xi);
            forward_velocity(model, &mut d, zeta);
            let a = frame_bias_acceleration(model, &mut d, f);
            // d/dt J(xi(t)) zeta at t = 0 along xi(t) = xi + t J_xi zeta (design.md).
            forward_kinematics(model, &mut d, &along(model, xi, zeta, h));
            frame_jacobian(model, &d, f, &mut J);
            let plus = &J * &z;
            forward_kinematics(model, &mut d, &along(model, xi, zeta, -h));
            frame_jacobian(model, &d, f, &mut J);
            let minus = &J * &z;
            let fd = (plus - minus) / (2.0 * h);
            let err = (fd - a).amax();
            assert!(
                err < 1e-6 * (1.0 + a.norm()),
                "{name}: frame {f}: J_dot zeta differs from FD by {err:e}"
            );
        }
    });
}

#[test]
fn thruster_matrix_is_virtual_work_of_a_point_force() {
    // Independent path: a frame at each thruster point; a force F^I applied at a point with
    // linear Jacobian J_p does virtual work F^I . (J_p zeta), so the generalized force is
    // J_p^T F^I with F^I = R_IL d.
    for_each_state(8, |name, model, xi, _, _| {
        let mut spec = model.spec.clone();
        for (j, t) in model.spec.thrusters.iter().enumerate() {
            spec.frames.push(FrameSpec {
                name: format!("thruster_point_{j}"),
                link: t.link.clone(),
                xyz: t.xyz,
                rpy: [0.0; 3],
            });
        }
        let m = Model::new(spec).unwrap();
        let mut d = Data::new(&m);
        forward_kinematics(&m, &mut d, xi);
        let mut B = DMatrix::zeros(m.nv, m.thrusters.len());
        thruster_matrix(&m, &d, &mut B);
        let mut J = DMatrix::zeros(6, m.nv);
        for (j, t) in m.spec.thrusters.iter().enumerate() {
            let f = m.frame_index(&format!("thruster_point_{j}")).unwrap();
            frame_jacobian(&m, &d, f, &mut J);
            let link = m.frames[f].link;
            let F = d.X_I[link].R * V3::new(t.direction[0], t.direction[1], t.direction[2]);
            let col = J.rows(0, 3).transpose() * F;
            let err = (B.column(j) - col).amax();
            assert!(
                err < 1e-12 * (1.0 + B.column(j).norm()),
                "{name}: thruster {j}: B column differs by {err:e}"
            );
        }
    });
}

// ------------------------------------------------------------------ validation errors

fn expect_model_error(spec: ModelSpec, path: &str, word: &str) {
    match Model::new(spec) {
        Err(Error::Model { path: p, msg }) => {
            assert_eq!(p, path, "wrong path (message: {msg})");
            assert!(msg.contains(word), "{path}: message '{msg}' lacks '{word}'");
        }
        Err(other) => panic!("{path}: expected Error::Model, got {other:?}"),
        Ok(_) => panic!("{path}: expected Error::Model, the model was accepted"),
    }
}

fn valid_spec() -> ModelSpec {
    let s = random_spec(&mut Rng::new(99), 5, true);
    Model::new(s.clone()).expect("the base spec of the error tests must be valid");
    s
}

#[test]
fn nonpositive_mass_is_rejected() {
    for m in [0.0, -1.0] {
        let mut s = valid_spec();
        s.links[2].mass = m;
        expect_model_error(s, "links[2].mass", "positive");
    }
}

#[test]
fn non_symmetric_inertia_is_rejected() {
    let mut s = valid_spec();
    s.links[2].inertia[0][1] += 0.1;
    expect_model_error(s, "links[2].inertia", "symmetric");
}

#[test]
fn inertia_violating_the_triangle_inequality_is_rejected() {
    let mut s = valid_spec();
    // Positive definite, but 0.01 + 0.01 < 0.03.
    s.links[2].inertia = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.03]];
    expect_model_error(s, "links[2].inertia", "triangle");
}

#[test]
fn non_psd_added_mass_is_rejected() {
    let mut s = valid_spec();
    let mut A = [[0.0; 6]; 6];
    for k in 0..6 {
        A[k][k] = 1.0;
    }
    A[4][4] = -0.5;
    s.links[2].added_mass = Some(A);
    expect_model_error(s, "links[2].added_mass", "positive semi-definite");
}

#[test]
fn non_unit_axis_is_rejected() {
    let mut s = valid_spec();
    s.links[2].joint.as_mut().unwrap().axis = [1.0, 1.0, 0.0];
    expect_model_error(s, "links[2].joint.axis", "unit");
}

#[test]
fn parent_after_child_is_rejected() {
    let mut s = valid_spec();
    s.links[1].parent = Some(s.links[3].name.clone());
    expect_model_error(s, "links[1].parent", "before");
}

#[test]
fn duplicate_link_name_is_rejected() {
    let mut s = valid_spec();
    s.links[3].name = s.links[1].name.clone();
    expect_model_error(s, "links[3].name", "duplicate");
}

#[test]
fn frame_on_unknown_link_is_rejected() {
    let mut s = valid_spec();
    s.frames[0].link = "no_such_link".into();
    expect_model_error(s, "frames[0].link", "unknown link");
}

// ------------------------------------------------------------------ Eelume facts by hand

fn straight(roll: f64) -> Vec<f64> {
    let mut xi = vec![0.0; 15];
    xi[3] = (0.5 * roll).cos();
    xi[4] = (0.5 * roll).sin();
    xi
}

#[test]
fn eelume_total_mass_is_81_3() {
    // eelume.md, "Links, tail to head": m = rho V, rho = 1000 kg/m^3, so
    // 14.3 + 6 + 12.7 + 6 + 9.8 + 6 + 12.7 + 6 + 7.8 = 81.3 kg; the total length is 3.30 m.
    for spec in [eelume_nominal_spec(), eelume_perturbed_spec()] {
        let m = Model::new(spec.clone()).unwrap();
        assert_eq!((m.n_links(), m.n_joints, m.nq, m.nv, m.thrusters.len()), (9, 8, 15, 14, 7));
        let masses: Vec<f64> = m.links.iter().map(|l| l.mass).collect();
        let expected = [14.3, 6.0, 12.7, 6.0, 9.8, 6.0, 12.7, 6.0, 7.8];
        assert!(max_abs_diff(&masses, &expected) < 1e-12);
        assert!((masses.iter().sum::<f64>() - 81.3).abs() < 1e-12);
        // Neutral buoyancy: m = rho V link by link.
        for l in &spec.links {
            assert!((l.mass - spec.fluid_density * l.volume).abs() < 1e-12, "{}", l.name);
        }
        // Every link is a cylinder of radius 0.085 m; the lengths add up to 3.30 m, and joint k
        // sits at the head end of link k-1.
        let lengths: Vec<f64> = spec
            .links
            .iter()
            .map(|l| match l.damping {
                Some(DampingSpec::SlenderCylinder { radius, length, .. }) => {
                    assert_eq!(radius, 0.085);
                    length
                }
                _ => panic!("{}: expected slender_cylinder damping", l.name),
            })
            .collect();
        assert!((lengths.iter().sum::<f64>() - 3.30).abs() < 1e-12);
        for k in 1..9 {
            assert_eq!(spec.links[k].joint.as_ref().unwrap().xyz, [lengths[k - 1], 0.0, 0.0]);
        }
    }
}

#[test]
fn eelume_data_files_hold_the_seed_initial_state_and_round_trip() {
    // eelume.md, "Joints": theta0 = [0, pi/3, 0, pi/3, 0, -pi/3, 0, -pi/3]; the seed starts
    // at rest with the base at the origin and the identity attitude.
    let third = std::f64::consts::PI / 3.0;
    let (xi0, zeta0) = eelume_initial_state();
    let mut want = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    want.extend([0.0, third, 0.0, third, 0.0, -third, 0.0, -third]);
    assert_eq!(xi0, want);
    assert_eq!(zeta0, vec![0.0; 14]);
    // The schema round trip (what Model.to_dict / from_dict do) loses nothing.
    for spec in [eelume_nominal_spec(), eelume_perturbed_spec()] {
        assert_eq!(ModelSpec::from_value(&spec.to_value()).unwrap(), spec);
    }
}

#[test]
fn eelume_surge_mass_in_the_straight_configuration() {
    // Straight, every link frame is parallel to the base, so a unit surge u of the base is
    // a unit surge of every link: M[0][0] = sum_i (m_i + M_A,i(1,1)) = sum m_i + k alpha sum l_i.
    //   k       = C_A rho pi r^2 = 1 * 1000 * pi * 0.085^2 = 1000 * pi * 0.007225 = 22.698006922
    //   k alpha = 22.698006922 * 0.2                                               =  4.539601384
    //   * 3.30 m total length                                                      = 14.980684569
    //   M[0][0] = 81.3 + 14.980684569                                              = 96.280684569
    let m = eelume_nominal();
    let mut d = Data::new(&m);
    let M = mass_matrix(&m, &mut d, &straight(0.0));
    let k = 1.0 * 1000.0 * std::f64::consts::PI * 0.085 * 0.085;
    assert!((M[(0, 0)] - (81.3 + k * 0.2 * 3.30)).abs() < 1e-11);
    assert!((M[(0, 0)] - 96.280684569).abs() < 1e-9);
    // With the perturbed C_A = 3, alpha = 0.5: 81.3 + 68.094020767 * 0.5 * 3.30 = 81.3 + 112.355134265
    //   = 193.655134265.
    let p = eelume_perturbed();
    let mut d = Data::new(&p);
    let M = mass_matrix(&p, &mut d, &straight(0.0));
    assert!((M[(0, 0)] - (81.3 + 3.0 * k * 0.5 * 3.30)).abs() < 1e-11);
    assert!((M[(0, 0)] - 193.655134265).abs() < 1e-8);
}

#[test]
fn eelume_restoring_roll_moment_for_a_small_roll() {
    // Neutral buoyancy: the forces cancel link by link, and each link's CoG is r/2 = 0.0425 m
    // below its CoB. Rolled by phi (straight vehicle), gravity in link axes is
    // g (0, sin phi, cos phi), so the external moment of link i is
    // (0, 0, r/2) x m_i g (0, sin phi, cos phi) = (-(r/2) m_i g sin phi, 0, 0), the same about
    // the base origin (zero net force). g(xi) on the left of (1b) is its negative:
    //   g[3] = (r/2) M_total g sin phi = 0.0425 * 81.3 * 9.81 sin phi = 33.8960025 sin phi N m,
    // a righting moment; everything else is zero.
    let m = eelume_nominal();
    let mut d = Data::new(&m);
    for phi in [1e-3, -2e-3, 0.01] {
        forward_kinematics(&m, &mut d, &straight(phi));
        let mut g = vec![0.0; m.nv];
        rnea(&m, &mut d, &vec![0.0; m.nv], None, Terms::RESTORING, &mut g);
        let mut expected = vec![0.0; m.nv];
        expected[3] = 33.8960025 * phi.sin();
        assert!(max_abs_diff(&g, &expected) < 1e-12, "phi = {phi}: g = {g:?}");
        // It rights the vehicle: the roll acceleration opposes the roll.
        let mut zd = vec![0.0; m.nv];
        forward_dynamics(&m, &mut d, &straight(phi), &vec![0.0; m.nv], &vec![0.0; m.nv], &mut zd).unwrap();
        assert!(zd[3] * phi < 0.0);
    }
}

#[test]
fn eelume_s_shape_reach() {
    // eelume.md: the head tip is 2.35 m from the base origin in the S-shape, 3.30 m straight.
    let m = eelume_nominal();
    let mut d = Data::new(&m);
    let f = m.frame_index("end_effector").unwrap();
    let (xi0, _) = eelume_initial_state();
    forward_kinematics(&m, &mut d, &xi0);
    let s_shape = frame_pose(&m, &d, f).p.norm();
    assert!((s_shape - 2.35).abs() < 0.01, "S-shape reach {s_shape}");
    forward_kinematics(&m, &mut d, &straight(0.0));
    let reach = frame_pose(&m, &d, f).p.norm();
    assert!((reach - 3.30).abs() < 1e-12, "straight reach {reach}");
    // The configuration rate of a pure base surge is the surge itself.
    let mut xd = vec![0.0; m.nq];
    let mut z = vec![0.0; m.nv];
    z[0] = 1.0;
    configuration_rate(&m, &xi0, &z, &mut xd);
    assert_eq!(xd[0], 1.0);
}
