//! Native mirrors of `uvms_osc.trajectories`: minimum-jerk pose waypoints and constant
//! references.
use crate::control::TaskKind;
use crate::model::Model;
use crate::spatial::{quat_exp, quat_mul};

#[derive(Clone, Debug)]
pub enum Reference {
    /// Piecewise quintic rest-to-rest between waypoints; attitude by the constant inertial
    /// rotation vector `r_k` of each segment: `q(t) = exp(s r_k / 2) ⊗ q_k` ([`quat_exp`]).
    MinJerk { times: Vec<f64>, positions: Vec<[f64; 3]>, quats: Vec<[f64; 4]>, rotvecs: Vec<[f64; 3]> },
    /// A constant pose reference: `[p (3), q (4)]`, twist (6), twist rate (6).
    Pose { value: [f64; 7], twist: [f64; 6], twist_rate: [f64; 6] },
    /// Constant joint reference: `theta_d`, `theta_dot_d`, `theta_ddot_d`.
    Joint { theta: Vec<f64>, theta_dot: Vec<f64>, theta_ddot: Vec<f64> },
}

fn min_jerk(u: f64) -> (f64, f64, f64) {
    if u <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if u >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    let u2 = u * u;
    let u3 = u2 * u;
    (
        u3 * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (1.0 - 2.0 * u + u2),
        60.0 * u * (1.0 - 3.0 * u + 2.0 * u2),
    )
}

impl Reference {
    /// Writes the desired value (`[p; q]` or `theta`), rate and acceleration at `t`.
    pub fn evaluate(&self, t: f64, value: &mut [f64], rate: &mut [f64], accel: &mut [f64]) {
        match self {
            Reference::MinJerk { times, positions, quats, rotvecs } => {
                let n = times.len();
                let hold = |k: usize, value: &mut [f64], rate: &mut [f64], accel: &mut [f64]| {
                    value[..3].copy_from_slice(&positions[k]);
                    let q = quats[k];
                    let nq = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
                    for c in 0..4 {
                        value[3 + c] = q[c] / nq;
                    }
                    rate[..6].fill(0.0);
                    accel[..6].fill(0.0);
                };
                if t <= times[0] || n == 1 {
                    return hold(0, value, rate, accel);
                }
                if t >= times[n - 1] {
                    return hold(n - 1, value, rate, accel);
                }
                // searchsorted(times, t, side="right") - 1
                let k = times.partition_point(|&x| x <= t) - 1;
                let T = times[k + 1] - times[k];
                let (s, ds, dds) = min_jerk((t - times[k]) / T);
                let (s_dot, s_ddot) = (ds / T, dds / (T * T));
                let r = rotvecs[k];
                for c in 0..3 {
                    let dp = positions[k + 1][c] - positions[k][c];
                    value[c] = positions[k][c] + s * dp;
                    rate[c] = s_dot * dp;
                    accel[c] = s_ddot * dp;
                    rate[3 + c] = s_dot * r[c];
                    accel[3 + c] = s_ddot * r[c];
                }
                let q = quat_mul(&quat_exp(&[s * r[0], s * r[1], s * r[2]]), &quats[k]);
                let nq = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
                for c in 0..4 {
                    value[3 + c] = q[c] / nq;
                }
            }
            Reference::Pose { value: v, twist, twist_rate } => {
                value[..7].copy_from_slice(v);
                rate[..6].copy_from_slice(twist);
                accel[..6].copy_from_slice(twist_rate);
            }
            Reference::Joint { theta, theta_dot, theta_ddot } => {
                value[..theta.len()].copy_from_slice(theta);
                rate[..theta.len()].copy_from_slice(theta_dot);
                accel[..theta.len()].copy_from_slice(theta_ddot);
            }
        }
    }
}

impl TaskKind {
    /// Whether `reference` fits this task natively: a pose reference (minimum-jerk waypoints
    /// or a constant pose) for a frame or position task, a joint reference of the model's
    /// `n_joints` angles for the joint task; nothing for an external task. The one place this
    /// rule is written: the native `Simulator` and `LoopEvaluator` both ask it. (It lives
    /// beside [`Reference`] so that `control` does not depend on `sim`.)
    pub fn accepts(&self, model: &Model, reference: &Reference) -> bool {
        match (self, reference) {
            (
                TaskKind::Frame(_) | TaskKind::Position(_),
                Reference::MinJerk { .. } | Reference::Pose { .. },
            ) => true,
            (TaskKind::Joint, Reference::Joint { theta, .. }) => theta.len() == model.n_joints,
            _ => false,
        }
    }
}
