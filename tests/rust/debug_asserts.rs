//! The size checks at the algorithm entries are `debug_assert!`s: they fire in a debug build
//! (these tests, `cargo test --test debug_asserts` without `--release`) and cost nothing in
//! the release build that the Python extension is. That a release build is never reached
//! with bad sizes from Python is the bindings' job (every binding checks its arguments
//! first), tested by `tests/python/test_errors_sizes.py` and the fuzz targets.
//!
//! Each test gives one entry a wrong size and expects the debug_assert's own message, so a
//! panic from somewhere deeper (an index out of bounds) does not pass for it.
#![cfg(debug_assertions)]
#![allow(non_snake_case)]
mod common;

use common::*;
use nalgebra::DMatrix;
use uvms_osc_core::actuators::{ActuatorLag, Allocator};
use uvms_osc_core::algorithms::{
    actuation_matrix, configuration_rate, crba, forward_dynamics, forward_kinematics, forward_velocity,
    frame_jacobian, frame_pose, inverse_dynamics, kinetic_energy, rnea, step, thruster_matrix, Integrator,
    Terms,
};
use uvms_osc_core::control::{Controller, TaskKind};
use uvms_osc_core::Data;

fn setup() -> (uvms_osc_core::Model, Data, Vec<f64>, Vec<f64>) {
    let model = eelume_nominal();
    let data = Data::new(&model);
    let (xi, zeta) = eelume_initial_state();
    (model, data, xi, zeta)
}

#[test]
fn the_valid_sizes_pass() {
    let (model, mut d, xi, zeta) = setup();
    let mut out = vec![0.0; model.nv];
    forward_dynamics(&model, &mut d, &xi, &zeta, &vec![0.0; model.nv], &mut out).unwrap();
    let mut J = DMatrix::zeros(6, model.nv);
    frame_jacobian(&model, &d, 1, &mut J);
}

#[test]
#[should_panic(expected = "forward_kinematics: xi must have nq entries")]
fn forward_kinematics_short_xi() {
    let (model, mut d, xi, _) = setup();
    forward_kinematics(&model, &mut d, &xi[..model.nq - 1]);
}

#[test]
#[should_panic(expected = "forward_kinematics: xi must have nq entries")]
fn forward_kinematics_long_xi() {
    let (model, mut d, mut xi, _) = setup();
    xi.push(0.0);
    forward_kinematics(&model, &mut d, &xi);
}

#[test]
#[should_panic(expected = "data not made from this model")]
fn crba_with_the_data_of_another_model() {
    let (model, _, _, _) = setup();
    let other = test_models().remove(2).1; // 3 links, not the Eelume
    let mut d = Data::new(&other);
    crba(&model, &mut d);
}

#[test]
#[should_panic(expected = "forward_velocity: zeta must have nv entries")]
fn forward_velocity_short_zeta() {
    let (model, mut d, xi, zeta) = setup();
    forward_kinematics(&model, &mut d, &xi);
    forward_velocity(&model, &mut d, &zeta[..6]);
}

#[test]
#[should_panic(expected = "rnea: zeta and out must have nv entries")]
fn rnea_short_out() {
    let (model, mut d, xi, zeta) = setup();
    forward_kinematics(&model, &mut d, &xi);
    let mut out = vec![0.0; model.nv - 1];
    rnea(&model, &mut d, &zeta, None, Terms::ALL, &mut out);
}

#[test]
#[should_panic(expected = "rnea: zeta_dot must have nv entries")]
fn rnea_short_zeta_dot() {
    let (model, mut d, xi, zeta) = setup();
    forward_kinematics(&model, &mut d, &xi);
    let mut out = vec![0.0; model.nv];
    rnea(&model, &mut d, &zeta, Some(&zeta[..3]), Terms::ALL, &mut out);
}

#[test]
#[should_panic(expected = "forward_dynamics: xi must have nq entries, zeta, tau and out nv")]
fn forward_dynamics_short_tau() {
    let (model, mut d, xi, zeta) = setup();
    let mut out = vec![0.0; model.nv];
    let _ = forward_dynamics(&model, &mut d, &xi, &zeta, &[0.0; 2], &mut out);
}

#[test]
#[should_panic(expected = "inverse_dynamics: zeta, zeta_dot, out must have nv entries")]
fn inverse_dynamics_long_zeta_dot() {
    let (model, mut d, xi, zeta) = setup();
    let mut out = vec![0.0; model.nv];
    inverse_dynamics(&model, &mut d, &xi, &zeta, &vec![0.0; model.nv + 1], &mut out);
}

#[test]
#[should_panic(expected = "configuration_rate: xi, out must have nq entries, zeta nv")]
fn configuration_rate_out_of_size_nv() {
    let (model, _, xi, zeta) = setup();
    let mut out = vec![0.0; model.nv];
    configuration_rate(&model, &xi, &zeta, &mut out);
}

#[test]
#[should_panic(expected = "kinetic_energy: xi must have nq entries, zeta nv")]
fn kinetic_energy_xi_for_zeta() {
    let (model, mut d, xi, _) = setup();
    kinetic_energy(&model, &mut d, &xi, &xi);
}

#[test]
#[should_panic(expected = "step: xi must have nq entries, zeta and tau nv")]
fn step_short_tau() {
    let (model, mut d, mut xi, mut zeta) = setup();
    let _ = step(&model, &mut d, &mut xi, &mut zeta, &[0.0; 3], 0.01, Integrator::Euler);
}

#[test]
#[should_panic(expected = "frame_pose: frame index out of range")]
fn frame_pose_unknown_frame() {
    let (model, mut d, xi, _) = setup();
    forward_kinematics(&model, &mut d, &xi);
    frame_pose(&model, &d, model.frames.len());
}

#[test]
#[should_panic(expected = "frame_jacobian: frame index out of range or J not 6 x nv")]
fn frame_jacobian_wrong_shape() {
    let (model, mut d, xi, _) = setup();
    forward_kinematics(&model, &mut d, &xi);
    let mut J = DMatrix::zeros(6, model.nq);
    frame_jacobian(&model, &d, 0, &mut J);
}

#[test]
#[should_panic(expected = "thruster_matrix: B must be nv x n_thrusters")]
fn thruster_matrix_wrong_shape() {
    let (model, mut d, xi, _) = setup();
    forward_kinematics(&model, &mut d, &xi);
    let mut B = DMatrix::zeros(model.nv, model.thrusters.len() + 1);
    thruster_matrix(&model, &d, &mut B);
}

#[test]
#[should_panic(expected = "actuation_matrix: A must be nv x n_actuators")]
fn actuation_matrix_wrong_shape() {
    let (model, mut d, xi, _) = setup();
    forward_kinematics(&model, &mut d, &xi);
    let mut A = DMatrix::zeros(model.nv, model.thrusters.len());
    actuation_matrix(&model, &d, &mut A);
}

#[test]
#[should_panic(expected = "prepare: xi must have nq entries, zeta nv")]
fn controller_prepare_short_zeta() {
    let (model, mut d, xi, zeta) = setup();
    let c = Controller::new(&model, vec![TaskKind::Frame(0), TaskKind::Joint], vec![1e-3, 1e-3]).unwrap();
    let mut cd = c.data(&model);
    let _ = c.prepare(&model, &mut d, &mut cd, &xi, &zeta[..model.nv - 2]);
}

#[test]
#[should_panic(expected = "allocate: tau must have nv entries")]
fn allocator_short_tau() {
    let (model, mut d, xi, _) = setup();
    let alloc = Allocator::new(&model, None, 1e-6).unwrap();
    let mut ad = alloc.data(&model);
    forward_kinematics(&model, &mut d, &xi);
    alloc.allocate(&model, &d, &mut ad, &vec![0.0; model.nv - 1]);
}

#[test]
#[should_panic(expected = "ActuatorLag::update: one command per actuator")]
fn lag_short_command() {
    let (model, _, _, _) = setup();
    let mut lag = ActuatorLag::new(&model, 0.01);
    lag.update(&[0.0; 2]);
}
