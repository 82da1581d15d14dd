//! Native mirrors of `uvms_osc.control.laws.PD` and `GSTA`, in the same operation order.
use nalgebra::DMatrix;

#[derive(Clone, Debug)]
pub enum Law {
    /// eq. (23): `a = x_ddot_d - kd e_dot - kp e`.
    Pd { kp: Vec<f64>, kd: Vec<f64> },
    /// eqs. (24)–(28), `sgn(s) = tanh(s / eps)`; `v` integrates in the controllable
    /// directions only (`v += dt U U^T v_dot`).
    Gsta {
        A: Vec<f64>,
        B: Vec<f64>,
        L: Vec<f64>,
        Omega: Vec<f64>,
        eps: f64,
        v0: Vec<f64>,
        v: Vec<f64>,
        sigma: Vec<f64>,
        v_dot: Vec<f64>,
        tmp: Vec<f64>,
    },
}

impl Law {
    pub fn gsta(A: Vec<f64>, B: Vec<f64>, L: Vec<f64>, Omega: Vec<f64>, eps: f64, v0: Vec<f64>) -> Law {
        let d = v0.len();
        Law::Gsta {
            A,
            B,
            L,
            Omega,
            eps,
            v: v0.clone(),
            v0,
            sigma: vec![0.0; d],
            v_dot: vec![0.0; d],
            tmp: vec![0.0; d],
        }
    }

    pub fn reset(&mut self) {
        if let Law::Gsta { v, v0, .. } = self {
            v.copy_from_slice(v0);
        }
    }

    pub fn command(&mut self, e: &[f64], e_dot: &[f64], xdd_d: &[f64], a: &mut [f64]) {
        match self {
            Law::Pd { kp, kd } => {
                for k in 0..e.len() {
                    a[k] = pd_acceleration(kp[k], kd[k], e[k], e_dot[k], xdd_d[k]);
                }
            }
            Law::Gsta { A, B, L, Omega, eps, v, sigma, v_dot, .. } => {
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
    pub fn advance(&mut self, dt: f64, U: &DMatrix<f64>, weights: &[f64], rank: usize) {
        if let Law::Gsta { v, v_dot, tmp, .. } = self {
            integrate_controllable(v, v_dot, U, weights, rank, dt, tmp);
        }
    }

    pub fn state(&self) -> Option<(&[f64], &[f64])> {
        match self {
            Law::Gsta { sigma, v, .. } => Some((sigma, v)),
            _ => None,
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
