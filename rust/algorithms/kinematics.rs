//! Forward kinematics: link poses from `xi`, link body velocities from `zeta`.
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{aligned_rotation, axis_angle, plane, quat_to_rot, unit_quat, JointKind, Xform, V3, V6};

/// Fills `X_P` and `X_I`. Cost: one Rodrigues rotation and one compose per joint.
pub fn forward_kinematics(model: &Model, data: &mut Data, xi: &[f64]) {
    debug_assert_eq!(xi.len(), model.nq, "forward_kinematics: xi must have nq entries");
    debug_assert!(
        data.X_P.len() == model.n_links() && data.M.nrows() == model.nv,
        "forward_kinematics: data not made from this model"
    );
    // The quaternion is normalised on entry, so R is a rotation even off the unit sphere
    // (e.g. inside an RK4 stage).
    let base = Xform::new(quat_to_rot(&unit_quat(&xi[3..7])), V3::new(xi[0], xi[1], xi[2]));
    data.X_P[0] = base;
    data.X_I[0] = base;
    for i in 1..model.n_links() {
        let link = &model.links[i];
        let theta = xi[Model::idx_q(i - 1)];
        // Link frame = joint frame rotated by theta about the axis (api.md).
        let Xp = &data.X_I[link.parent];
        let (X, XI) = match link.joint {
            JointKind::Aligned(0) => aligned_link::<0>(Xp, &link.X_PJ.p, link.axis[0], theta),
            JointKind::Aligned(1) => aligned_link::<1>(Xp, &link.X_PJ.p, link.axis[1], theta),
            JointKind::Aligned(2) => aligned_link::<2>(Xp, &link.X_PJ.p, link.axis[2], theta),
            _ => {
                let X = Xform::new(link.X_PJ.R * axis_angle(&link.axis, theta), link.X_PJ.p);
                (X, Xp.compose(&X))
            }
        };
        data.X_P[i] = X;
        data.X_I[i] = XI;
    }
}

/// `(X_P, X_I)` of a link whose joint is [`JointKind::Aligned`]`(K)` (`R_PJ = I`, axis
/// `sign e_K`, placement `p`), under the parent pose `Xp`: the rotation in the plane (a, b)
/// by `sign theta`, built exactly, and `R_I = R_I,parent R` with only the columns a, b mixed
/// (12 multiplications instead of 27 for the product and 12 for the Rodrigues formula).
#[inline(always)]
fn aligned_link<const K: usize>(Xp: &Xform, p: &V3, sign: f64, theta: f64) -> (Xform, Xform) {
    let (s, c) = theta.sin_cos();
    let s = s * sign;
    let (a, b) = plane(K);
    let X = Xform::new(aligned_rotation(K, c, s), *p);
    let mut R = Xp.R;
    for r in 0..3 {
        let (xa, xb) = (Xp.R[(r, a)], Xp.R[(r, b)]);
        R[(r, a)] = xa * c + xb * s;
        R[(r, b)] = xb * c - xa * s;
    }
    (X, Xform::new(R, Xp.p + Xp.R * X.p))
}

/// Fills `V` (needs `X_P`): `V_i = X_i V_parent + S_i theta_dot_i`, `S_i = [0; axis]`.
pub fn forward_velocity(model: &Model, data: &mut Data, zeta: &[f64]) {
    debug_assert_eq!(zeta.len(), model.nv, "forward_velocity: zeta must have nv entries");
    debug_assert!(
        data.X_P.len() == model.n_links() && data.M.nrows() == model.nv,
        "forward_velocity: data not made from this model"
    );
    data.V[0] = V6::from_column_slice(&zeta[0..6]);
    for i in 1..model.n_links() {
        let link = &model.links[i];
        let qd = zeta[Model::dof(i)];
        let mut V = data.X_P[i].motion_to_child_by(link.joint, &data.V[link.parent]);
        V[3] += link.axis[0] * qd;
        V[4] += link.axis[1] * qd;
        V[5] += link.axis[2] * qd;
        data.V[i] = V;
    }
}
