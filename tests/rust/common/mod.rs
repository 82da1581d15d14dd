//! Helpers shared by the Rust integration tests (and the bench, through `#[path]`): the
//! Eelume from the package's data files, a small deterministic PRNG, random physically valid
//! models, random states, quaternion helpers, and the study-like closed-loop setup.
#![allow(dead_code, non_snake_case)]

use nalgebra::DMatrix;
use std::sync::Arc;
use uvms_osc_core::control::{Controller, TaskKind};
use uvms_osc_core::sim::{Law, Reference, SimState};
use uvms_osc_core::spatial::{quat_mul, quat_to_rot, M3, V3};
use uvms_osc_core::{
    algorithms, DampingSpec, Data, FrameSpec, JointSpec, LinkSpec, Model, ModelSpec, ThrusterSpec,
};

// ------------------------------------------------------------------ the Eelume

// The vehicle is written once, in python/uvms_osc/eelume.py; these are its committed output
// (`python -m uvms_osc.eelume --write python/uvms_osc/data`), read with the core's own TOML
// parser. A Python test keeps them equal to eelume.spec().
pub const EELUME_NOMINAL_TOML: &str = include_str!("../../../python/uvms_osc/data/eelume_nominal.toml");
pub const EELUME_PERTURBED_TOML: &str = include_str!("../../../python/uvms_osc/data/eelume_perturbed.toml");
pub const EELUME_INITIAL_STATE_TOML: &str =
    include_str!("../../../python/uvms_osc/data/eelume_initial_state.toml");

/// The Eelume with the seed's Table 1 nominal coefficients (the controller's model).
pub fn eelume_nominal_spec() -> ModelSpec {
    ModelSpec::from_toml_str(EELUME_NOMINAL_TOML).expect("eelume_nominal.toml")
}

/// The Eelume with the Table 1 perturbed coefficients (the simulated plant).
pub fn eelume_perturbed_spec() -> ModelSpec {
    ModelSpec::from_toml_str(EELUME_PERTURBED_TOML).expect("eelume_perturbed.toml")
}

pub fn eelume_nominal() -> Model {
    Model::new(eelume_nominal_spec()).expect("the nominal Eelume builds")
}

pub fn eelume_perturbed() -> Model {
    Model::new(eelume_perturbed_spec()).expect("the perturbed Eelume builds")
}

/// `(xi0, zeta0)`: the seed's initial state (base at the origin, identity attitude, the
/// S-shape, at rest).
pub fn eelume_initial_state() -> (Vec<f64>, Vec<f64>) {
    let doc: toml::Table = toml::from_str(EELUME_INITIAL_STATE_TOML).expect("eelume_initial_state.toml");
    let numbers = |key: &str| -> Vec<f64> {
        doc[key]
            .as_array()
            .unwrap_or_else(|| panic!("{key}: expected an array"))
            .iter()
            .map(|x| x.as_float().unwrap_or_else(|| panic!("{key}: expected floats")))
            .collect()
    };
    (numbers("xi0"), numbers("zeta0"))
}

/// The S-shape `theta0`: the joint part of `xi0`.
pub fn eelume_theta0() -> Vec<f64> {
    eelume_initial_state().0[7..].to_vec()
}

// ------------------------------------------------------------------ PRNG

/// SplitMix64: tiny, deterministic, good enough for test data.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    /// Uniform integer in `0..n`.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = 1.0 - self.f();
        let v = self.f();
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
    pub fn vec(&mut self, n: usize, a: f64, b: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(a, b)).collect()
    }
    pub fn unit3(&mut self) -> [f64; 3] {
        loop {
            let v = [self.normal(), self.normal(), self.normal()];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 1e-3 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }
    /// A uniformly random unit quaternion (scalar first).
    pub fn quat(&mut self) -> [f64; 4] {
        loop {
            let q = [self.normal(), self.normal(), self.normal(), self.normal()];
            let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
            if n > 1e-3 {
                return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
            }
        }
    }
    pub fn rotation(&mut self) -> M3 {
        quat_to_rot(&self.quat())
    }
    pub fn v3(&mut self, a: f64, b: f64) -> [f64; 3] {
        [self.uniform(a, b), self.uniform(a, b), self.uniform(a, b)]
    }
}

// ------------------------------------------------------------------ random models

/// Which damping a random link gets.
#[derive(Clone, Copy, Debug)]
pub enum DampingKind {
    None,
    Slender,
    Diagonal,
}

/// A rotational inertia about the CoG of some mass distribution: second moments
/// `s_i = m E[x_i^2] > 0` along random principal axes give principal moments
/// `(s2 + s3, s1 + s3, s1 + s2)`, positive and strictly triangle-valid.
pub fn random_inertia(rng: &mut Rng, mass: f64) -> [[f64; 3]; 3] {
    let s =
        [mass * rng.uniform(0.005, 0.08), mass * rng.uniform(0.005, 0.08), mass * rng.uniform(0.005, 0.08)];
    let d = M3::from_diagonal(&V3::new(s[1] + s[2], s[0] + s[2], s[0] + s[1]));
    let R = rng.rotation();
    let I = R * d * R.transpose();
    let I = (I + I.transpose()) * 0.5;
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = I[(r, c)];
        }
    }
    out
}

/// A random symmetric positive definite 6x6 added mass, comparable to the link mass.
pub fn random_added_mass(rng: &mut Rng, mass: f64) -> [[f64; 6]; 6] {
    let A = DMatrix::from_fn(6, 6, |_, _| rng.normal());
    let S = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 1.0, 1.0, 0.1, 0.1, 0.1]));
    let scale = mass * rng.uniform(0.2, 1.0);
    let M = &S * (&A * A.transpose() / 6.0 + DMatrix::identity(6, 6) * 0.1) * &S * scale;
    let mut out = [[0.0; 6]; 6];
    for r in 0..6 {
        for c in 0..6 {
            out[r][c] = 0.5 * (M[(r, c)] + M[(c, r)]);
        }
    }
    out
}

pub fn random_damping(rng: &mut Rng, kind: DampingKind) -> Option<DampingSpec> {
    match kind {
        DampingKind::None => None,
        DampingKind::Slender => Some(DampingSpec::SlenderCylinder {
            radius: rng.uniform(0.03, 0.15),
            length: rng.uniform(0.1, 1.0),
            c_d1: rng.uniform(0.05, 1.0),
            c_d4: rng.uniform(0.05, 1.0),
            c_dc: rng.uniform(0.05, 1.0),
            c_dl: rng.uniform(0.05, 1.0),
            beta: rng.uniform(0.05, 1.0),
            gamma: rng.uniform(0.05, 1.0),
            segments: 1 + rng.below(15),
        }),
        DampingKind::Diagonal => {
            let mut linear = [0.0; 6];
            let mut quadratic = [0.0; 6];
            for k in 0..6 {
                linear[k] = rng.uniform(0.1, 20.0);
                quadratic[k] = rng.uniform(0.0, 20.0);
            }
            Some(DampingSpec::Diagonal { linear, quadratic })
        }
    }
}

/// A random tree of `n_links` links (parents before children; a chain if `chain`), random
/// unit axes, random joint placements, valid inertias, SPD added mass, both damping forms
/// (the base is always damped), buoyancy, two extra frames and three thrusters.
pub fn random_spec(rng: &mut Rng, n_links: usize, chain: bool) -> ModelSpec {
    let mut links = Vec::with_capacity(n_links);
    for i in 0..n_links {
        let mass = rng.uniform(0.5, 8.0);
        let (parent, joint) = if i == 0 {
            (None, None)
        } else {
            let p = if chain { i - 1 } else { rng.below(i) };
            (
                Some(format!("link{p}")),
                Some(JointSpec {
                    axis: rng.unit3(),
                    xyz: rng.v3(-0.5, 0.5),
                    rpy: rng.v3(-3.0, 3.0),
                    effort: None,
                }),
            )
        };
        let kind = match (i, rng.below(3)) {
            (0, 0) | (_, 1) => DampingKind::Slender,
            (0, _) | (_, 2) => DampingKind::Diagonal,
            _ => DampingKind::None,
        };
        let damping = random_damping(rng, kind);
        links.push(LinkSpec {
            name: format!("link{i}"),
            parent,
            joint,
            mass,
            com: rng.v3(-0.2, 0.2),
            inertia: random_inertia(rng, mass),
            volume: mass / 1000.0 * rng.uniform(0.7, 1.3),
            cob: rng.v3(-0.2, 0.2),
            added_mass: if rng.below(5) == 0 { None } else { Some(random_added_mass(rng, mass)) },
            damping,
            attached: Vec::new(),
        });
    }
    let frames = (0..2)
        .map(|k| FrameSpec {
            name: format!("frame{k}"),
            link: format!("link{}", rng.below(n_links)),
            xyz: rng.v3(-0.5, 0.5),
            rpy: rng.v3(-3.0, 3.0),
        })
        .collect();
    let thrusters = (0..3)
        .map(|_| ThrusterSpec {
            link: format!("link{}", rng.below(n_links)),
            xyz: rng.v3(-0.5, 0.5),
            direction: rng.unit3(),
            f_min: None,
            f_max: None,
            time_constant: None,
        })
        .collect();
    ModelSpec { gravity: [0.0, 0.0, 9.81], fluid_density: 1000.0, links, frames, thrusters }
}

/// Random models of several sizes (chains and trees) plus the Eelume (nominal, perturbed).
pub fn test_models() -> Vec<(String, Model)> {
    let mut rng = Rng::new(20240611);
    let mut out = Vec::new();
    for (k, &(n, chain)) in
        [(1, true), (2, true), (3, false), (4, true), (5, false), (6, false), (8, true), (9, false)]
            .iter()
            .enumerate()
    {
        let spec = random_spec(&mut rng, n, chain);
        let m = Model::new(spec).unwrap_or_else(|e| panic!("random model {k}: {e}"));
        out.push((format!("random[{k}] ({n} links, {})", if chain { "chain" } else { "tree" }), m));
    }
    out.push(("eelume nominal".into(), eelume_nominal()));
    out.push(("eelume perturbed".into(), eelume_perturbed()));
    out
}

/// A random state: base anywhere, any attitude, joints in `[-pi, pi]`, moderate velocities.
pub fn random_state(rng: &mut Rng, model: &Model) -> (Vec<f64>, Vec<f64>) {
    let mut xi = Vec::with_capacity(model.nq);
    xi.extend_from_slice(&rng.v3(-2.0, 2.0));
    xi.extend_from_slice(&rng.quat());
    for _ in 0..model.n_joints {
        xi.push(rng.uniform(-std::f64::consts::PI, std::f64::consts::PI));
    }
    let zeta = rng.vec(model.nv, -1.0, 1.0);
    (xi, zeta)
}

pub fn normalize_quat(xi: &mut [f64]) {
    let n = (xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5] + xi[6] * xi[6]).sqrt();
    for x in xi.iter_mut().take(7).skip(3) {
        *x /= n;
    }
}

/// `xi + t J_xi(xi) zeta`, quaternion renormalised (a path with the right tangent).
pub fn along(model: &Model, xi: &[f64], zeta: &[f64], t: f64) -> Vec<f64> {
    let mut xd = vec![0.0; model.nq];
    algorithms::configuration_rate(model, xi, zeta, &mut xd);
    let mut out: Vec<f64> = xi.iter().zip(&xd).map(|(x, d)| x + t * d).collect();
    normalize_quat(&mut out);
    out
}

pub fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

pub fn norm(a: &[f64]) -> f64 {
    a.iter().map(|x| x * x).sum::<f64>().sqrt()
}

// ------------------------------------------------------------------ quaternions

pub fn quat_conj(q: &[f64; 4]) -> [f64; 4] {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Rotation vector `angle * axis` of `q`, the shorter rotation.
pub fn quat_log(q: &[f64; 4]) -> [f64; 3] {
    let q = if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { *q };
    let s = (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if s < 1e-12 {
        return [2.0 * q[1], 2.0 * q[2], 2.0 * q[3]];
    }
    let k = 2.0 * s.atan2(q[0]) / s;
    [k * q[1], k * q[2], k * q[3]]
}

/// Quaternion of `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn quat_from_rpy(r: f64, p: f64, y: f64) -> [f64; 4] {
    let qx = [(0.5 * r).cos(), (0.5 * r).sin(), 0.0, 0.0];
    let qy = [(0.5 * p).cos(), 0.0, (0.5 * p).sin(), 0.0];
    let qz = [(0.5 * y).cos(), 0.0, 0.0, (0.5 * y).sin()];
    quat_mul(&qz, &quat_mul(&qy, &qx))
}

pub fn min_jerk(times: Vec<f64>, positions: Vec<[f64; 3]>, quats: Vec<[f64; 4]>) -> Reference {
    let rotvecs = (0..times.len().saturating_sub(1))
        .map(|k| quat_log(&quat_mul(&quats[k + 1], &quat_conj(&quats[k]))))
        .collect();
    Reference::MinJerk { times, positions, quats, rotvecs }
}

// ------------------------------------------------------------------ the study-like setup

pub const STUDY_RANK_THRESHOLD: f64 = 1e-3;

/// Tasks base pose, end-effector pose, joints (in priority order).
pub fn study_tasks(model: &Model) -> Vec<TaskKind> {
    vec![
        TaskKind::Frame(model.frame_index("base").unwrap()),
        TaskKind::Frame(model.frame_index("end_effector").unwrap()),
        TaskKind::Joint,
    ]
}

pub fn study_controller(model: &Model) -> Controller {
    Controller::new(model, study_tasks(model), vec![STUDY_RANK_THRESHOLD; 3]).unwrap()
}

/// The study's references (scenarios/eelume_study.py): the base by minimum jerk to
/// `(1.5, 0.5, 0.5)`, yaw 0.3 at t = 20 s; the end-effector carried with it, then pulled
/// from t = 25 s to 45 s to 3.5 m ahead of the base (out of reach); joints at rest.
pub fn study_references(estimate: &Model) -> Vec<Reference> {
    let (xi0, _) = eelume_initial_state();
    let mut d = Data::new(estimate);
    algorithms::forward_kinematics(estimate, &mut d, &xi0);
    let ee = algorithms::frame_pose(estimate, &d, estimate.frame_index("end_effector").unwrap());
    let p_ee0 = ee.p;
    let q_ee0 = uvms_osc_core::spatial::rot_to_quat(&ee.R);
    let p_b = [1.5, 0.5, 0.5];
    let q_b = quat_from_rpy(0.0, 0.0, 0.3);
    let R_b = quat_to_rot(&q_b);
    let pb = V3::new(p_b[0], p_b[1], p_b[2]);
    let carried = pb + R_b * p_ee0;
    let far = pb + R_b * V3::new(3.5, 0.0, 0.0);
    let q_carried = quat_mul(&q_b, &q_ee0);
    let base = min_jerk(vec![0.0, 20.0], vec![[0.0; 3], p_b], vec![[1.0, 0.0, 0.0, 0.0], q_b]);
    let ee = min_jerk(
        vec![0.0, 20.0, 25.0, 45.0],
        vec![
            [p_ee0[0], p_ee0[1], p_ee0[2]],
            [carried[0], carried[1], carried[2]],
            [carried[0], carried[1], carried[2]],
            [far[0], far[1], far[2]],
        ],
        vec![q_ee0, q_carried, q_carried, q_b],
    );
    let joints =
        Reference::Joint { theta: eelume_theta0(), theta_dot: vec![0.0; 8], theta_ddot: vec![0.0; 8] };
    vec![base, ee, joints]
}

/// The study's laws: PD (23) or GSTA (28) on the pose tasks, damping only on the joints.
pub fn study_laws(gsta: bool) -> Vec<Law> {
    let pose = || {
        if gsta {
            Law::gsta(vec![1.0; 6], vec![1.0; 6], vec![1.0; 6], vec![1.0; 6], 0.01, vec![0.0; 6])
        } else {
            Law::Pd { kp: vec![0.5, 0.5, 0.5, 1.0, 1.0, 1.0], kd: vec![5.0, 5.0, 5.0, 3.0, 3.0, 3.0] }
        }
    };
    vec![pose(), pose(), Law::Pd { kp: vec![0.0; 8], kd: vec![10.0; 8] }]
}

/// The closed loop of the study: nominal estimate, the given plant, from the S-shape at rest.
pub fn study_sim(
    plant: Arc<Model>,
    estimate: Arc<Model>,
    gsta: bool,
    n_steps: usize,
    integrator: algorithms::Integrator,
) -> SimState {
    let (xi0, zeta0) = eelume_initial_state();
    let ctrl = study_controller(&estimate);
    let refs = study_references(&estimate);
    SimState::new(plant, estimate, ctrl, study_laws(gsta), refs, xi0, zeta0, 0.01, n_steps, integrator)
        .unwrap()
}
