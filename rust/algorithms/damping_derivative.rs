//! The generalized damping derivative `H = d(D(theta, zeta) zeta)/d zeta` (nv x nv), on the
//! velocity relative to the current: `-dQ/dzeta` for `Q` the velocity-dependent
//! hydrodynamic forces of the linearly implicit step (design.md, "Integration").
//!
//! Link by link through the kinematics of the damping itself: the damping wrench of link i
//! is `d_i(V_i - V_c,i)` with `V_i = J_i zeta` (`J_i` the link's body Jacobian, link axes) and
//! the link current `V_c,i` a function of `xi` only, so its generalized force `J_i^T d_i` has
//! the derivative `J_i^T K_i J_i`, `K_i = d d_i / d nu` ([`Damping::derivative`]). The sum
//! over links is the composite-rigid-body sum with `K_i` in place of the link inertias
//! ([`composite_matrix`]), O(n d) like `M`. Every `K_i` is symmetric positive semidefinite,
//! so `H` is too.
//!
//! [`Damping::derivative`]: crate::hydro::damping::Damping::derivative
use crate::algorithms::crba::composite_matrix;
use crate::data::Data;
use crate::hydro::current::{link_current, Flow};
use crate::hydro::damping::attached_derivative;
use crate::model::{Link, Model};
use crate::spatial::{M6, V6};

/// `K = d d_i / d nu` of link `i` at its relative body velocity `nu`: its damping's, plus its
/// attached bodies' (None when it has neither).
#[inline]
fn link_derivative(link: &Link, nu: &V6) -> Option<M6> {
    let own = link.damping.as_ref().map(|d| d.derivative(nu));
    if link.attached.is_empty() {
        return own;
    }
    Some(own.unwrap_or_else(M6::zeros) + attached_derivative(&link.attached, nu))
}

/// The link's body velocity relative to the water, `V_i - V_c,i` (`V_i` without a current).
#[inline]
fn relative_velocity(data: &Data, i: usize, flow: Option<&Flow>) -> V6 {
    match flow {
        None => data.V[i],
        Some(fl) => data.V[i] - link_current(&data.X_I[i].R, fl),
    }
}

/// Fills `data.H` with the damping derivative at the link velocities `data.V` (computed by
/// `forward_velocity` or `rnea` for this `zeta`, after `forward_kinematics`), in the current
/// `flow` (None: still water).
pub fn damping_derivative(model: &Model, data: &mut Data, flow: Option<&Flow>) {
    for (i, link) in model.links.iter().enumerate() {
        data.Kd[i] = link_derivative(link, &relative_velocity(data, i, flow)).unwrap_or_else(M6::zeros);
    }
    composite_matrix(model, &data.X_P, &mut data.Kd, &mut data.H);
}

/// `data.M = M + h H`, the iteration matrix of the linearly implicit step, in one
/// composite-rigid-body pass over `I_i + h K_i` (the link inertias plus `h` times the damping
/// derivatives), at the link velocities `data.V` as for [`damping_derivative`]. Cheaper than
/// `crba` and `damping_derivative` apart (one tree pass instead of two).
pub fn implicit_matrix(model: &Model, data: &mut Data, flow: Option<&Flow>, h: f64) {
    for (i, link) in model.links.iter().enumerate() {
        data.Ic[i] = match link_derivative(link, &relative_velocity(data, i, flow)) {
            None => link.inertia,
            Some(K) => link.inertia + K * h,
        };
    }
    composite_matrix(model, &data.X_P, &mut data.Ic, &mut data.M);
}
