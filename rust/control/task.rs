//! The built-in tasks (eqs. 3–4) that the core evaluates natively. User-defined tasks are
//! evaluated in Python and handed to the controller as `(J, J_dot zeta)`.
use crate::algorithms::{frame_bias_acceleration, frame_jacobian, frame_pose};
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{attitude_error, rot_to_quat};
use nalgebra::DMatrix;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskKind {
    /// 6-D pose of a frame: `[p^I; attitude]`, velocities `[p_dot^I; w^I]`.
    Frame(usize),
    /// 3-D position of a frame.
    Position(usize),
    /// Joint angles, `J = [0 I_n]`.
    Joint,
    /// Evaluated outside the core (a Python task); only its dimension is known here.
    External(usize),
}

/// The structure of a task Jacobian `J_i` (d_i x nv), known when the controller is built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskColumns {
    /// `J_i` is zero outside these columns.
    Range(std::ops::Range<usize>),
    /// `J_i = [0 I]` with the identity starting at this column: row k is `e_{offset + k}`.
    Select(usize),
}

impl TaskKind {
    pub fn dim(&self, model: &Model) -> usize {
        match self {
            TaskKind::Frame(_) => 6,
            TaskKind::Position(_) => 3,
            TaskKind::Joint => model.n_joints,
            TaskKind::External(d) => *d,
        }
    }

    /// The width of the task's value `x` and of its reference's desired value: `[p (3); q (4)]`
    /// for a frame task, `p (3)` for a position task, `theta (n)` for the joint task, and an
    /// external task's dimension. The one place this width is written: the simulator's
    /// recording and `LoopEvaluator` take it from here.
    pub fn value_dim(&self, model: &Model) -> usize {
        match self {
            TaskKind::Frame(_) => 7,
            TaskKind::Position(_) => 3,
            TaskKind::Joint => model.n_joints,
            TaskKind::External(d) => *d,
        }
    }

    /// Where `J` can be nonzero: the Jacobian of a frame task is zero outside the columns of
    /// the base and the joints between its link and the base ([`frame_jacobian`] writes only
    /// those), the joint task is the selection `[0 I_n]`, an external task may fill any column.
    pub fn columns(&self, model: &Model) -> TaskColumns {
        match *self {
            TaskKind::Frame(f) | TaskKind::Position(f) => {
                let mut end = 6;
                let mut i = model.frames[f].link;
                while i != 0 {
                    end = end.max(Model::dof(i) + 1);
                    i = model.links[i].parent;
                }
                TaskColumns::Range(0..end)
            }
            TaskKind::Joint => TaskColumns::Select(Model::idx_v(0)),
            TaskKind::External(_) => TaskColumns::Range(0..model.nv),
        }
    }

    /// `J^T` (nv x dim, column-major: column k is row k of `J`) and `J_dot zeta` (dim) at the
    /// state whose kinematics and velocities are in `data`. `J6` is a 6 x nv scratch. Does
    /// nothing for `External`.
    pub fn evaluate(
        &self,
        model: &Model,
        data: &mut Data,
        J6: &mut DMatrix<f64>,
        Jt: &mut [f64],
        Jdz: &mut [f64],
    ) {
        let nv = model.nv;
        match *self {
            TaskKind::Frame(f) | TaskKind::Position(f) => {
                frame_jacobian(model, data, f, J6);
                let d = Jdz.len();
                for (k, col) in Jt.chunks_exact_mut(nv).take(d).enumerate() {
                    for (c, x) in col.iter_mut().enumerate() {
                        *x = J6[(k, c)];
                    }
                }
                let a = frame_bias_acceleration(model, data, f);
                Jdz.copy_from_slice(&a.as_slice()[..d]);
            }
            TaskKind::Joint => {
                Jt.fill(0.0);
                for k in 0..model.n_joints {
                    Jt[Model::idx_v(k) + nv * k] = 1.0;
                }
                Jdz.fill(0.0);
            }
            TaskKind::External(_) => {}
        }
    }

    /// Task error `x - x_d` (design.md, "Tasks"). `reference` holds the desired value:
    /// frame `[p_d (3), q_d (4)]`, position `p_d (3)`, joint `theta_d (n)`.
    /// Needs `forward_kinematics`.
    pub fn error(&self, model: &Model, data: &Data, xi: &[f64], reference: &[f64], out: &mut [f64]) {
        match *self {
            TaskKind::Frame(f) | TaskKind::Position(f) => {
                let X = frame_pose(model, data, f);
                for k in 0..3 {
                    out[k] = X.p[k] - reference[k];
                }
                if let TaskKind::Frame(_) = self {
                    let q_d = [reference[3], reference[4], reference[5], reference[6]];
                    out[3..6].copy_from_slice(&attitude_error(&rot_to_quat(&X.R), &q_d));
                }
            }
            TaskKind::Joint => {
                for k in 0..model.n_joints {
                    out[k] = xi[Model::idx_q(k)] - reference[k];
                }
            }
            TaskKind::External(_) => {}
        }
    }

    /// The logged task value `x`: frame `[p (3), q (4)]`, position `p (3)`, joint angles
    /// `theta (n)`; `out` has the value's width. Needs `forward_kinematics`. Does nothing for
    /// `External`.
    pub fn value(&self, model: &Model, data: &Data, xi: &[f64], out: &mut [f64]) {
        match *self {
            TaskKind::Frame(f) | TaskKind::Position(f) => {
                let X = frame_pose(model, data, f);
                out[..3].copy_from_slice(X.p.as_slice());
                if let TaskKind::Frame(_) = self {
                    out[3..7].copy_from_slice(&rot_to_quat(&X.R));
                }
            }
            TaskKind::Joint => {
                out[..model.n_joints].copy_from_slice(&xi[Model::idx_q(0)..Model::idx_q(model.n_joints)])
            }
            TaskKind::External(_) => {}
        }
    }
}
