//! Native mirrors of `uvms_osc.control.laws.PD` and `GSTA`, in the same operation order.
//!
//! A law is split as the controller is ([`crate::control::Controller`] and its
//! `ControllerData`): [`Law`] holds its parameters (the gains, fixed for a run) and
//! [`LawState`] what changes as the loop runs (GSTA's integrator `v` and the numbers of the
//! last command). `Law::state` makes the state a run starts from; `command` and `advance`
//! read the parameters and write the state.
use nalgebra::DMatrix;

/// The parameters of one task's law, each gain one value per task coordinate (d_i).
#[derive(Clone, Debug)]
pub enum Law {
    /// eq. (23): `a = x_ddot_d - kd e_dot - kp e`; `kp`, `kd`: d_i.
    Pd { kp: Vec<f64>, kd: Vec<f64> },
    /// eqs. (24)–(28), `sgn(s) = tanh(s / eps)`; `v` integrates in the controllable
    /// directions only (`v += dt U U^T v_dot`). `A_i`, `B_i` (eq. 28), `L` (eq. 25),
    /// `Omega_i` (eq. 26): d_i each; `eps`: the width of the smoothed sign; `v0`: d_i, the
    /// integrator's initial state `v_i(0)`.
    Gsta { A: Vec<f64>, B: Vec<f64>, L: Vec<f64>, Omega: Vec<f64>, eps: f64, v0: Vec<f64> },
}

/// The state of one task's law. Empty (every vector of length 0) for a stateless law (PD).
#[derive(Clone, Debug, Default)]
pub struct LawState {
    /// d_i: GSTA's integrator state `v_i` (eq. 28), advanced by [`Law::advance`].
    pub v: Vec<f64>,
    /// d_i: the sliding variable `sigma_i = e_dot + Omega_i e` (eq. 26) of the last command.
    pub sigma: Vec<f64>,
    /// d_i: `v_dot_i = -B_i phi_2(sigma_i)` (eq. 28) of the last command, which `advance`
    /// integrates.
    pub v_dot: Vec<f64>,
    /// d_i: scratch of `advance` (`U_k^T v_dot`, weighted).
    tmp: Vec<f64>,
}

impl Law {
    pub fn gsta(A: Vec<f64>, B: Vec<f64>, L: Vec<f64>, Omega: Vec<f64>, eps: f64, v0: Vec<f64>) -> Law {
        Law::Gsta { A, B, L, Omega, eps, v0 }
    }

    /// The number of task coordinates the law is sized for.
    pub fn dim(&self) -> usize {
        match self {
            Law::Pd { kp, kd } => kp.len().max(kd.len()),
            Law::Gsta { v0, .. } => v0.len(),
        }
    }

    /// Whether the law has a state (`sigma`, `v` are recorded).
    pub fn is_stateful(&self) -> bool {
        matches!(self, Law::Gsta { .. })
    }

    /// The state a run starts from (`v = v0`).
    pub fn state(&self) -> LawState {
        match self {
            Law::Pd { .. } => LawState::default(),
            Law::Gsta { v0, .. } => {
                let d = v0.len();
                LawState { v: v0.clone(), sigma: vec![0.0; d], v_dot: vec![0.0; d], tmp: vec![0.0; d] }
            }
        }
    }

    /// Back to the initial state: `v = v0`.
    pub fn reset(&self, st: &mut LawState) {
        if let Law::Gsta { v0, .. } = self {
            st.v.copy_from_slice(v0);
        }
    }

    /// `(e, e_dot, x_ddot_d, v) => a` (d_i each), and GSTA's `sigma`, `v_dot` into `st`.
    pub fn command(&self, st: &mut LawState, e: &[f64], e_dot: &[f64], xdd_d: &[f64], a: &mut [f64]) {
        match self {
            Law::Pd { kp, kd } => {
                for k in 0..e.len() {
                    a[k] = pd_acceleration(kp[k], kd[k], e[k], e_dot[k], xdd_d[k]);
                }
            }
            Law::Gsta { A, B, L, Omega, eps, .. } => {
                let LawState { v, sigma, v_dot, .. } = st;
                for k in 0..e.len() {
                    let g = GstaGains { A: A[k], B: B[k], L: L[k], Omega: Omega[k], eps: *eps };
                    (sigma[k], v_dot[k], a[k]) = gsta_coordinate(g, e[k], e_dot[k], xdd_d[k], v[k]);
                }
            }
        }
    }

    /// Integrate the state over `dt`; `U` holds the controllable basis in its first `rank`
    /// columns and `weights` their rank-transition weights (`v += dt U_k diag(w) U_k^T v_dot`,
    /// the frozen-integrator rule following the controller's weights).
    pub fn advance(&self, st: &mut LawState, dt: f64, U: &DMatrix<f64>, weights: &[f64], rank: usize) {
        if let Law::Gsta { .. } = self {
            let LawState { v, v_dot, tmp, .. } = st;
            integrate_controllable(v, v_dot, U, weights, rank, dt, tmp);
        }
    }
}
/// Eq. (23) for one coordinate: `a = x_ddot_d - kd e_dot - kp e`.
#[inline]
pub fn pd_acceleration(kp: f64, kd: f64, e: f64, e_dot: f64, xdd_d: f64) -> f64 {
    xdd_d - kd * e_dot - kp * e
}

/// One coordinate's GSTA gains (eqs. 24–28).
#[derive(Clone, Copy, Debug)]
pub struct GstaGains {
    pub A: f64,
    pub B: f64,
    pub L: f64,
    pub Omega: f64,
    pub eps: f64,
}

/// Eqs. (25), (26), (28) for one coordinate, `sgn(s) = tanh(s / eps)`: returns
/// `(sigma, v_dot, a)` from the error, its rate, the feedforward and the integrator state `v`.
/// The one place this arithmetic is written: the native simulator's laws and the Python
/// loop's stacked kernels (`rust/py/law_kernels.rs`) both call it.
#[inline]
pub fn gsta_coordinate(g: GstaGains, e: f64, e_dot: f64, xdd_d: f64, v: f64) -> (f64, f64, f64) {
    let s = e_dot + g.Omega * e;
    let sg = (s / g.eps).tanh();
    let sig = s.abs().sqrt() * sg;
    let phi1 = sig + g.L * s;
    let phi2 = 0.5 * sg + 1.5 * g.L * sig + g.L * g.L * s;
    let v_dot = -g.B * phi2;
    let xdd_r = xdd_d - g.Omega * e_dot;
    (s, v_dot, -g.A * phi1 + v + xdd_r)
}

/// `v += dt U_k diag(w) U_k^T v_dot`: the GSTA integrator moves only in the controllable
/// directions (the first `rank` columns of `U`), each weighted by its rank-transition weight.
/// `tmp` holds at least `rank` values.
pub fn integrate_controllable(
    v: &mut [f64],
    v_dot: &[f64],
    U: &DMatrix<f64>,
    weights: &[f64],
    rank: usize,
    dt: f64,
    tmp: &mut [f64],
) {
    let d = v.len();
    // c = U_k^T v_dot ; v += dt * U_k c
    for j in 0..rank {
        let mut c = 0.0;
        for r in 0..d {
            c += U[(r, j)] * v_dot[r];
        }
        tmp[j] = c * weights[j];
    }
    for r in 0..d {
        let mut p = 0.0;
        for j in 0..rank {
            p += U[(r, j)] * tmp[j];
        }
        v[r] += dt * p;
    }
}
