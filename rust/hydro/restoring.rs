//! Restoring wrench of one link (eelume.md, "Restoring forces"): weight at the CoG and
//! buoyancy at the CoB, as the external wrench they exert at the link origin in link axes.
use crate::model::Link;
use crate::spatial::{join, M3, V3, V6};

/// External gravity-plus-buoyancy wrench on `link` whose orientation is `R_IL`.
/// `g(xi)` of eq. (1b) is minus its generalized projection.
#[inline(always)]
pub fn external_wrench(link: &Link, R_IL: &M3, gravity_I: &V3) -> V6 {
    let g_L = R_IL.transpose() * gravity_I;
    join(&(g_L * link.net_weight), &link.net_first_moment.cross(&g_L))
}
