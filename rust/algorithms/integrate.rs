//! One integration step of `(xi, zeta)` under a constant `tau` (design.md, "Integration").
//! `Euler` is the seed's ODE1; `Implicit` the linearly implicit step for stiff damping,
//! `Rosenbrock2` its second-order two-stage form (ROS2).
//! The quaternion is renormalised after every step.
use crate::algorithms::dynamics::cholesky_in_place;
use crate::algorithms::{
    configuration_rate, crba, forward_dynamics_in, forward_kinematics, implicit_matrix, rnea_in,
    solve_mass_matrix, Terms,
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
    /// ROS2 (Verwer et al. 1999), the two-stage Rosenbrock-W method of order 2 with
    /// `implicit`'s matrix `M + gamma h H` (`gamma = 1 + 1/sqrt 2`, one Cholesky, two solves),
    /// on the equations of motion in the exponential coordinates of the step's start
    /// (design.md, "Integration"). Leaves the stage point's `M` and its factor in `data.M`
    /// and `data.L`, and the factor of `M + gamma h H` in `data.H`.
    Rosenbrock2,
}

/// `gamma` of ROS2, `1 + 1/sqrt(2)` (L-stable).
pub const ROS2_GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

impl std::str::FromStr for Integrator {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "euler" => Ok(Integrator::Euler),
            "euler_exp" => Ok(Integrator::EulerExp),
            "rk4" => Ok(Integrator::Rk4),
            "implicit" => Ok(Integrator::Implicit),
            "rosenbrock2" => Ok(Integrator::Rosenbrock2),
            other => Err(Error::Input(format!(
                "integrator: unknown '{other}' (expected 'euler', 'euler_exp', 'rk4', 'implicit' or 'rosenbrock2')"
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

/// `u_dot` of the exponential coordinates `u` of [`exp_map_update`] (with `dt = 1`) at the
/// velocity `zeta`, into `out` (nv): `u_p' = Exp(u_w) v`, `u_w' = J_r(u_w)^-1 w` (`J_r` the
/// right Jacobian of SO(3)), `u_theta' = theta_dot`.
fn chart_rate(u_w: &V3, zeta: &[f64], out: &mut [f64]) {
    let th = u_w.norm();
    // 1/th^2 - (1 + cos th) / (2 th sin th), by its series near 0 (error < 1e-17).
    let c = if th < 1e-3 {
        1.0 / 12.0 + th * th / 720.0
    } else {
        1.0 / (th * th) - (1.0 + th.cos()) / (2.0 * th * th.sin())
    };
    let w = V3::new(zeta[3], zeta[4], zeta[5]);
    let uxw = u_w.cross(&w);
    let v = quat_to_rot(&quat_exp(&[u_w[0], u_w[1], u_w[2]])) * V3::new(zeta[0], zeta[1], zeta[2]);
    let w = w + 0.5 * uxw + c * u_w.cross(&uxw);
    out[..3].copy_from_slice(v.as_slice());
    out[3..6].copy_from_slice(w.as_slice());
    out[Model::idx_v(0)..].copy_from_slice(&zeta[Model::idx_v(0)..]);
}

/// One ROS2 step (see [`Integrator::Rosenbrock2`] and the reference's `rosenbrock2_step`).
/// Scratch: `s` holds `M0` (nv x nv, column-major), then six vectors.
#[allow(clippy::too_many_arguments)]
fn rosenbrock2(
    model: &Model,
    data: &mut Data,
    xi: &mut [f64],
    zeta: &mut [f64],
    tau: &[f64],
    h: f64,
    flow: Option<&Flow>,
    s: &mut [f64],
    nq: usize,
    nv: usize,
) -> Result<()> {
    let g = ROS2_GAMMA * h;
    let (m0, rest) = s.split_at_mut(nv * nv);
    let (k1z, rest) = rest.split_at_mut(nv);
    let (k1u, rest) = rest.split_at_mut(nv);
    let (k2z, rest) = rest.split_at_mut(nv);
    let (k2u, rest) = rest.split_at_mut(nv);
    let (z2, rest) = rest.split_at_mut(nv);
    let xi2 = &mut rest[..nq];
    // Stage 1: (M0 + g H0) k1z = tau - n0, k1u = zeta + g k1z.
    forward_kinematics(model, data, xi);
    rnea_in(model, data, zeta, None, Terms::ALL, flow, k1z); // n0; data.V for H0
    for i in 0..nv {
        k1z[i] = tau[i] - k1z[i];
    }
    crba(model, data);
    m0.copy_from_slice(data.M.as_slice());
    implicit_matrix(model, data, flow, g);
    cholesky_in_place(&data.M, &mut data.L)?;
    solve_mass_matrix(&data.L, k1z);
    for i in 0..nv {
        k1u[i] = zeta[i] + g * k1z[i];
        z2[i] = zeta[i] + h * k1z[i];
    }
    // Stage 2 at y0 + h k1: (M0 + g H0) k2z = M0 (F_z(y2) - 2 k1z), k2u = u_dot(y2) - 2 k1u + g k2z.
    xi2.copy_from_slice(xi);
    exp_map_update(model, xi2, k1u, h);
    normalize_quat(xi2);
    std::mem::swap(&mut data.L, &mut data.H); // keep the factor of M0 + g H0 from the stage's
    forward_dynamics_in(model, data, xi2, z2, tau, flow, k2u)?;
    for i in 0..nv {
        k2u[i] -= 2.0 * k1z[i];
    }
    for i in 0..nv {
        let mut acc = 0.0;
        for j in 0..nv {
            acc += m0[i + nv * j] * k2u[j];
        }
        k2z[i] = acc;
    }
    solve_mass_matrix(&data.H, k2z);
    let u_w = V3::new(h * k1u[3], h * k1u[4], h * k1u[5]);
    chart_rate(&u_w, z2, k2u);
    for i in 0..nv {
        k2u[i] += g * k2z[i] - 2.0 * k1u[i];
        // y+ = y0 + h (3/2 k1 + 1/2 k2); the u increment goes to the exponential map.
        k1u[i] = 1.5 * k1u[i] + 0.5 * k2u[i];
        zeta[i] += h * (1.5 * k1z[i] + 0.5 * k2z[i]);
    }
    exp_map_update(model, xi, k1u, h);
    Ok(())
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
        Integrator::Rosenbrock2 => rosenbrock2(model, data, xi, zeta, tau, dt, flow, s, nq, nv)?,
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
