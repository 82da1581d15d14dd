//! Frame kinematics: pose, the Jacobian to `[p_dot^I; w^I]` (eq. 4), the bias acceleration
//! `J_dot zeta`, and the thruster configuration matrix `B(xi)` (eelume.md, "Thrusters").
//! All need `forward_kinematics` first.
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{ang, crm, join, lin, JointKind, Xform, V6};
use nalgebra::DMatrix;

/// Pose of frame `f` in the inertial frame.
#[inline]
pub fn frame_pose(model: &Model, data: &Data, f: usize) -> Xform {
    debug_assert!(
        f < model.frames.len() && data.X_I.len() == model.n_links(),
        "frame_pose: frame index out of range or foreign data"
    );
    let fr = &model.frames[f];
    data.X_I[fr.link].compose(&fr.X_LF)
}

/// Writes the 6 x nv Jacobian of frame `f` into `J` (rows `[p_dot^I; w^I]`).
/// Columns of joints off the frame's path are set to zero.
pub fn frame_jacobian(model: &Model, data: &Data, f: usize, J: &mut DMatrix<f64>) {
    debug_assert!(
        f < model.frames.len() && J.shape() == (6, model.nv),
        "frame_jacobian: frame index out of range or J not 6 x nv"
    );
    J.fill(0.0);
    let p_f = frame_pose(model, data, f).p;
    let base = &data.X_I[0];
    // Base linear velocity (base axes): p_dot = R_IB v.
    // Base angular velocity (base axes): w^I = R_IB w, p_dot = (R_IB w) x (p_f - p_B).
    let r = p_f - base.p;
    for c in 0..3 {
        let e = base.R.column(c).into_owned();
        let m = e.cross(&r);
        for k in 0..3 {
            J[(k, c)] = e[k];
            J[(k, 3 + c)] = m[k];
            J[(3 + k, 3 + c)] = e[k];
        }
    }
    let mut i = model.frames[f].link;
    while i != 0 {
        let link = &model.links[i];
        let X = &data.X_I[i];
        // R axis; for an aligned joint (axis = +-e_k) the one nonzero product per entry.
        let a = match link.joint {
            JointKind::Aligned(0) => X.R.column(0) * link.axis[0],
            JointKind::Aligned(1) => X.R.column(1) * link.axis[1],
            JointKind::Aligned(2) => X.R.column(2) * link.axis[2],
            _ => X.R * link.axis,
        };
        let m = a.cross(&(p_f - X.p));
        let d = Model::dof(i);
        for k in 0..3 {
            J[(k, d)] = m[k];
            J[(3 + k, d)] = a[k];
        }
        i = link.parent;
    }
}

/// `J_dot zeta` of frame `f`: its classical `[p_ddot^I; w_dot^I]` when `zeta_dot = 0`.
/// Needs `forward_velocity` too. Uses `data.a` as scratch.
pub fn frame_bias_acceleration(model: &Model, data: &mut Data, f: usize) -> V6 {
    debug_assert!(
        f < model.frames.len() && data.V.len() == model.n_links(),
        "frame_bias_acceleration: frame index out of range or foreign data"
    );
    let fr = &model.frames[f];
    // Bias spatial accelerations along the path, base to link (sec. 5.3 with zeta_dot = 0).
    data.a[0] = V6::zeros();
    for i in 1..=fr.link {
        let link = &model.links[i];
        // Links off the path are computed too; a tree sweep is as cheap as finding the path.
        // S_i theta_dot_i is the joint's share of V_i.
        let X = &data.X_P[i];
        let qd = data.V[i] - X.motion_to_child_by(link.joint, &data.V[link.parent]);
        data.a[i] = X.motion_to_child_by(link.joint, &data.a[link.parent]) + crm(&data.V[i], &qd);
    }
    let L = fr.link;
    let (a, V) = (data.a[L], data.V[L]);
    let p = fr.X_LF.p;
    // Move to the frame origin (motion vectors), then the classical acceleration.
    let w = ang(&V);
    let v_pt = lin(&V) + w.cross(&p);
    let a_pt = lin(&a) + ang(&a).cross(&p) + w.cross(&v_pt);
    let R = data.X_I[L].R;
    join(&(R * a_pt), &(R * ang(&a)))
}

/// `B(xi)`, nv x n_thrusters: column j is `J_L^T [d_j; p_j x d_j]`.
pub fn thruster_matrix(model: &Model, data: &Data, B: &mut DMatrix<f64>) {
    debug_assert!(
        B.shape() == (model.nv, model.thrusters.len()) && data.X_I.len() == model.n_links(),
        "thruster_matrix: B must be nv x n_thrusters"
    );
    B.fill(0.0);
    thruster_columns(model, data, B);
}

/// `A(xi) = [B(xi), S^T]`, nv x (n_thrusters + n_joints), so that `tau = A u` for the thrust
/// `u[..n_thrusters]` and the joint motor torques `u[n_thrusters..]` (eelume.md,
/// "Thrusters"; `S = [0 I_n]` selects the joint coordinates).
pub fn actuation_matrix(model: &Model, data: &Data, A: &mut DMatrix<f64>) {
    debug_assert!(
        A.shape() == (model.nv, model.thrusters.len() + model.n_joints) && data.X_I.len() == model.n_links(),
        "actuation_matrix: A must be nv x n_actuators"
    );
    A.fill(0.0);
    thruster_columns(model, data, A);
    let nt = model.thrusters.len();
    for j in 0..model.n_joints {
        A[(6 + j, nt + j)] = 1.0;
    }
}

/// Writes column j of `B(xi)` into column j of `B` (rows of the thrusters' links' supports
/// only; the rest must be zero already).
fn thruster_columns(model: &Model, data: &Data, B: &mut DMatrix<f64>) {
    for (c, t) in model.thrusters.iter().enumerate() {
        let mut w = t.wrench;
        let mut i = t.link;
        while i != 0 {
            let link = &model.links[i];
            B[(Model::dof(i), c)] = link.axis.dot(&ang(&w));
            w = data.X_P[i].force_to_parent_by(link.joint, &w);
            i = link.parent;
        }
        for r in 0..6 {
            B[(r, c)] = w[r];
        }
    }
}
