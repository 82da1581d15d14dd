//! One integration step of `(xi, zeta)` under a constant `tau` (design.md, "Integration").
//! `Euler` is the seed's ODE1; `Implicit` the linearly implicit step for stiff damping.
//! The quaternion is renormalised after every step.
use crate::algorithms::dynamics::cholesky_in_place;
use crate::algorithms::{
    configuration_rate, forward_dynamics_in, forward_kinematics, implicit_matrix, rnea_in, solve_mass_matrix,
    Terms,
};
use crate::data::Data;
use crate::error::{Error, Result};
use crate::hydro::current::Flow;
use crate::model::Model;
use crate::spatial::{quat_exp, quat_mul, quat_to_rot, unit_quat, V3};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Explicit Euler on `(xi, zeta)` (the paper's ODE1).
    Euler,
    /// Explicit Euler with the exponential-map update of the base pose.
    EulerExp,
    /// Classic fourth-order Runge–Kutta.
    Rk4,
    /// Linearly implicit Euler in the damping (MuJoCo's `implicitfast`):
    /// `zeta+ = zeta + h (M + h H)^-1 (tau - n)`, `H = dD(zeta) zeta / dzeta`
    /// (`damping_derivative`); the configuration follows by the exponential map with `zeta+`.
    /// Leaves `M + h H` (not `M`) in `data.M`.
    Implicit,
}

impl std::str::FromStr for Integrator {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "euler" => Ok(Integrator::Euler),
            "euler_exp" => Ok(Integrator::EulerExp),
            "rk4" => Ok(Integrator::Rk4),
            "implicit" => Ok(Integrator::Implicit),
            other => Err(Error::Input(format!(
                "integrator: unknown '{other}' (expected 'euler', 'euler_exp', 'rk4' or 'implicit')"
            ))),
        }
    }
}

fn normalize_quat(xi: &mut [f64]) {
    let n = (xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5] + xi[6] * xi[6]).sqrt();
    for k in 3..7 {
        xi[k] /= n;
    }
}

/// `p += dt R_IB v ; q <- q ⊗ exp(dt w / 2) ; theta += dt theta_dot` for the velocity `zeta`.
fn exp_map_update(model: &Model, xi: &mut [f64], zeta: &[f64], dt: f64) {
    let q0 = unit_quat(&xi[3..7]);
    let R = quat_to_rot(&q0);
    let v = R * V3::new(zeta[0], zeta[1], zeta[2]);
    for k in 0..3 {
        xi[k] += dt * v[k];
    }
    let dq = quat_exp(&[dt * zeta[3], dt * zeta[4], dt * zeta[5]]);
    let q = quat_mul(&q0, &dq);
    xi[3..7].copy_from_slice(&q);
    for k in 0..model.n_joints {
        xi[Model::idx_q(k)] += dt * zeta[Model::idx_v(k)];
    }
}

/// Advances `xi`, `zeta` in place by `dt`.
pub fn step(
    model: &Model,
    data: &mut Data,
    xi: &mut [f64],
    zeta: &mut [f64],
    tau: &[f64],
    dt: f64,
    method: Integrator,
) -> Result<()> {
    step_in(model, data, xi, zeta, tau, dt, method, None)
}

/// [`step`] in a sea current: `flow` (sampled at the start of the step) is held over the
/// step, as `tau` is.
#[allow(clippy::too_many_arguments)]
pub fn step_in(
    model: &Model,
    data: &mut Data,
    xi: &mut [f64],
    zeta: &mut [f64],
    tau: &[f64],
    dt: f64,
    method: Integrator,
    flow: Option<&Flow>,
) -> Result<()> {
    debug_assert!(
        xi.len() == model.nq && zeta.len() == model.nv && tau.len() == model.nv,
        "step: xi must have nq entries, zeta and tau nv"
    );
    let (nq, nv) = (model.nq, model.nv);
    // Integrate from the normalised quaternion, the one every method evaluates at.
    normalize_quat(xi);
    let mut s = std::mem::take(&mut data.integ);
    let r = step_with(model, data, xi, zeta, tau, dt, method, flow, &mut s, nq, nv);
    data.integ = s;
    r
}

#[allow(clippy::too_many_arguments)]
fn step_with(
    model: &Model,
    data: &mut Data,
    xi: &mut [f64],
    zeta: &mut [f64],
    tau: &[f64],
    dt: f64,
    method: Integrator,
    flow: Option<&Flow>,
    s: &mut [f64],
    nq: usize,
    nv: usize,
) -> Result<()> {
    match method {
        Integrator::Implicit => {
            // (M + h H) (zeta+ - zeta) = h (tau - n(xi, zeta)): one Cholesky solve.
            let rhs = &mut s[..nv];
            forward_kinematics(model, data, xi);
            rnea_in(model, data, zeta, None, Terms::ALL, flow, rhs); // n
            for i in 0..nv {
                rhs[i] = tau[i] - rhs[i];
            }
            implicit_matrix(model, data, flow, dt); // M + dt H into data.M; data.V from rnea_in
            cholesky_in_place(&data.M, &mut data.L)?;
            solve_mass_matrix(&data.L, rhs);
            for k in 0..nv {
                zeta[k] += dt * rhs[k];
            }
            exp_map_update(model, xi, zeta, dt);
        }
        Integrator::Euler | Integrator::EulerExp => {
            let (xd, rest) = s.split_at_mut(nq);
            let zd = &mut rest[..nv];
            forward_dynamics_in(model, data, xi, zeta, tau, flow, zd)?;
            if method == Integrator::Euler {
                configuration_rate(model, xi, zeta, xd);
                for k in 0..nq {
                    xi[k] += dt * xd[k];
                }
            } else {
                exp_map_update(model, xi, zeta, dt);
            }
            for k in 0..nv {
                zeta[k] += dt * zd[k];
            }
        }
        Integrator::Rk4 => {
            // Layout: 4 stages of (xi_dot, zeta_dot), then a trial (xi, zeta).
            let w = nq + nv;
            let (stages, trial) = s.split_at_mut(4 * w);
            let (txi, tz) = trial.split_at_mut(nq);
            let tz = &mut tz[..nv];
            let c = [0.0, 0.5, 0.5, 1.0];
            for st in 0..4 {
                if st == 0 {
                    txi.copy_from_slice(xi);
                    tz.copy_from_slice(zeta);
                } else {
                    let (prev, _) = stages.split_at(st * w);
                    let prev = &prev[(st - 1) * w..];
                    for k in 0..nq {
                        txi[k] = xi[k] + c[st] * dt * prev[k];
                    }
                    for k in 0..nv {
                        tz[k] = zeta[k] + c[st] * dt * prev[nq + k];
                    }
                }
                let stage = &mut stages[st * w..(st + 1) * w];
                let (sx, sz) = stage.split_at_mut(nq);
                configuration_rate(model, txi, tz, sx);
                forward_dynamics_in(model, data, txi, tz, tau, flow, sz)?;
            }
            for k in 0..w {
                let inc = dt / 6.0
                    * (stages[k] + 2.0 * stages[w + k] + 2.0 * stages[2 * w + k] + stages[3 * w + k]);
                if k < nq {
                    xi[k] += inc;
                } else {
                    zeta[k - nq] += inc;
                }
            }
        }
    }
    normalize_quat(xi);
    Ok(())
}
