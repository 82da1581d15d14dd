//! Restoring wrench of one link (eelume.md, "Restoring forces"): weight at the CoG and
//! buoyancy at the CoB, as the external wrench they exert at the link origin in link axes.
use crate::spatial::{join, M3, V3, V6};

/// External gravity-plus-buoyancy wrench on a link whose orientation is `R_IL`, from its
/// net weight `m - rho V` and net first moment `m c - rho V r_b` per unit gravity
/// (`Link::net_weight`, `Link::net_first_moment`). `g(xi)` of eq. (1b) is minus its
/// generalized projection. Takes the numbers, not the link, so that `hydro` does not depend
/// on `model` (which depends on `hydro` for its damping).
#[inline(always)]
pub fn external_wrench(net_weight: f64, net_first_moment: &V3, R_IL: &M3, gravity_I: &V3) -> V6 {
    let g_L = R_IL.transpose() * gravity_I;
    join(&(g_L * net_weight), &net_first_moment.cross(&g_L))
}
