//! The sea current: a uniform, irrotational flow of inertial velocity `v_c(t)` and
//! acceleration `a_c(t) = dv_c/dt`, and the extra link wrenches it causes.
//!
//! Formulation: the relative-velocity form of Fossen, *Handbook of Marine Craft
//! Hydrodynamics and Motion Control* (Wiley 2011), Sec. 10.3 ("Ocean current forces and
//! moments"): `M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r +
//! g = tau` with `nu_r = nu - nu_c`, plus, for an accelerating current, the Froude–Krylov
//! force of the undisturbed flow. Applied per link `L` with body velocity `V = [v; w]` at
//! its origin, link axes, and `R = R_IL`:
//!
//! - current at the link: `V_c = [R^T v_c; 0]` (uniform, so the same at every point, and
//!   irrotational, so no angular part); relative velocity `V_r = V - V_c`;
//! - its body-frame rate: `V_c_dot = [R^T a_c - w x R^T v_c; 0]` (`d/dt R^T = -S(w) R^T`);
//! - the link force of eq. (1b)'s left-hand side becomes
//!   `f = M_RB a + crf(V) M_RB V + M_A (a - V_c_dot) + crf(V_r) M_A V_r + d(V_r) - w_g - f_FK`
//!   where `crf(V_r) M_A V_r = C_A(nu_r) nu_r` (Kirchhoff, as without a current) and the
//!   Froude–Krylov wrench `f_FK = [rho V_L R^T a_c; r_b x rho V_L R^T a_c]` is the pressure
//!   gradient `-rho a_c` of the undisturbed accelerating flow on the displaced volume `V_L`,
//!   acting at the centre of buoyancy. For a translating body this is the classic force of
//!   an accelerating stream, `(rho V_L + m_a) a_c` (Newman, *Marine Hydrodynamics*, MIT
//!   Press 1977, Ch. 4).
//!
//! The current-only part, `M_A V_c_dot + f_FK`, is what [`inertial_wrench`] returns; the
//! relative-velocity Coriolis and damping terms are evaluated by the RNEA with `V_r`.
//! Checks: a neutrally buoyant body with `a_c != 0` and no damping follows the flow
//! (`a = a_c`), a massless sphere accelerates at `3 a_c` (the classic bubble), and in a
//! constant current a body at rest drifts up to `v_c` and never past it (tests).
use crate::spatial::{join, M3, M6, V3, V6};

/// The current at one instant, inertial frame: velocity (m/s) and acceleration (m/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Flow {
    pub v: V3,
    pub a: V3,
}

/// A current as plain data, evaluated natively at any time.
#[derive(Clone, Debug, PartialEq)]
pub enum Current {
    /// `v_c = velocity`, `a_c = 0`.
    Constant { velocity: V3 },
    /// `v_c(t) = mean + amplitude sin(2 pi t / period + phase)`,
    /// `a_c(t) = amplitude (2 pi / period) cos(2 pi t / period + phase)` (a tidal or swell
    /// component on a mean current).
    Sinusoid { mean: V3, amplitude: V3, period: f64, phase: f64 },
}

impl Current {
    #[inline]
    pub fn at(&self, t: f64) -> Flow {
        match self {
            Current::Constant { velocity } => Flow { v: *velocity, a: V3::zeros() },
            Current::Sinusoid { mean, amplitude, period, phase } => {
                let w = 2.0 * std::f64::consts::PI / period;
                let (s, c) = (w * t + phase).sin_cos();
                Flow { v: mean + amplitude * s, a: amplitude * (w * c) }
            }
        }
    }
}

/// The current at the link origin in link axes, `V_c = [R_IL^T v_c; 0]`.
#[inline(always)]
pub fn link_current(R_IL: &M3, flow: &Flow) -> V6 {
    join(&(R_IL.transpose() * flow.v), &V3::zeros())
}

/// `M_A V_c_dot + f_FK`: the wrench (link origin, link axes) that an accelerating or, seen
/// from the rotating link, turning current exerts on the link's left-hand side with a minus
/// sign (it drives the link). `added_mass` is the link's `M_A`, `volume` its displaced
/// volume `V_L` and `cob` its centre of buoyancy `r_b` (link axes); `V` is the link's body
/// velocity, `rho` the fluid density.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn inertial_wrench(
    added_mass: &M6,
    volume: f64,
    cob: &V3,
    R_IL: &M3,
    V: &V6,
    flow: &Flow,
    rho: f64,
) -> V6 {
    let RT = R_IL.transpose();
    let vc = RT * flow.v;
    let ac = RT * flow.a;
    let w = V3::new(V[3], V[4], V[5]);
    let vc_dot = join(&(ac - w.cross(&vc)), &V3::zeros());
    let fk = ac * (rho * volume);
    added_mass * vc_dot + join(&fk, &cob.cross(&fk))
}
