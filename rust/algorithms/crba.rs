//! Composite-rigid-body algorithm for a floating base (Featherstone, RBDA 2008, sec. 6.2,
//! with the floating-base block of sec. 9.3), on link inertias that include the added mass.
//! Computes `M(theta)` of eq. (1b). Cost O(n d) with d the tree depth; needs
//! `forward_kinematics` first.
//!
//! The composite inertias `Ic_i = I_i + sum_children X^T Ic_c X` are accumulated leaf to
//! root with [`Xform::inertia_to_parent`](crate::spatial::Xform::inertia_to_parent), which
//! exploits the symmetry of the blocks and the skew `S(p)`; the column of joint i is
//! `F = Ic_i S_i` carried to the root wrench by wrench (`M[j, i] = S_j^T F` on the way).
use crate::data::Data;
use crate::model::Model;
use crate::spatial::{inertia_times_subspace, subspace_dot};

pub fn crba(model: &Model, data: &mut Data) {
    debug_assert!(
        data.X_P.len() == model.n_links() && data.M.nrows() == model.nv,
        "crba: data not made from this model"
    );
    for i in 0..model.n_links() {
        data.Ic[i] = model.links[i].inertia;
    }
    composite_matrix(model, &data.X_P, &mut data.Ic, &mut data.M);
}

/// `M = sum_i J_i^T Ic_i J_i` (nv x nv, `J_i` the body Jacobian of link i) for symmetric
/// per-link 6 x 6 matrices given in `Ic` (link axes; only their upper triangles are read, and
/// `Ic` is overwritten by the composites). [`crba`] calls it with the link inertias; the
/// linearly implicit step with the damping derivatives (`damping_derivative`).
pub fn composite_matrix(
    model: &Model,
    X_P: &[crate::spatial::Xform],
    Ic: &mut [crate::spatial::M6],
    M: &mut nalgebra::DMatrix<f64>,
) {
    let nb = model.n_links();
    let nv = model.nv;
    // Only the upper triangles of the composite inertias are kept up to date (every read
    // below goes through `upper`).
    for i in (1..nb).rev() {
        let p = model.links[i].parent;
        let (head, tail) = Ic.split_at_mut(i);
        X_P[i].add_inertia_to_parent_upper(model.links[i].joint, &tail[0], &mut head[p]);
    }
    // Column-major nv x nv; every index below is `r + nv c` with r, c < nv (the base block,
    // and `Model::dof(i) = 5 + i < nv` for i < nb), so the one check here covers them all.
    let M = M.as_mut_slice();
    assert!(M.len() == nv * nv && nv == 5 + nb, "crba: M is not nv x nv");
    assert!(X_P.len() == nb && Ic.len() == nb, "crba: Data of another model");
    let at = |r: usize, c: usize| r + nv * c;
    let Ic0 = &Ic[0];
    for c in 0..6 {
        for r in 0..6 {
            // SAFETY: r, c < 6 <= nv.
            unsafe { *M.get_unchecked_mut(at(r, c)) = Ic0[(r.min(c), r.max(c))] };
        }
    }
    for i in 1..nb {
        let (axis, kind) = (&model.links[i].axis, model.links[i].joint);
        let di = Model::dof(i);
        // F = Ic_i S_i, S_i = [0; axis].
        let mut F = inertia_times_subspace(kind, axis, &Ic[i]);
        // SAFETY (all writes below): di, dj = 5 + link index < nv, r < 6.
        unsafe { *M.get_unchecked_mut(at(di, di)) = subspace_dot(kind, axis, &F) };
        let mut j = i;
        loop {
            // SAFETY: j < nb = X_P.len() = links.len(): it starts at i < nb and moves to
            // parents, which `Model::new` put before their children.
            let (X, link) = unsafe { (X_P.get_unchecked(j), model.links.get_unchecked(j)) };
            F = X.force_to_parent_by(link.joint, &F);
            j = link.parent;
            if j == 0 {
                for r in 0..6 {
                    unsafe {
                        *M.get_unchecked_mut(at(r, di)) = F[r];
                        *M.get_unchecked_mut(at(di, r)) = F[r];
                    }
                }
                break;
            }
            let dj = Model::dof(j);
            // SAFETY: 0 < j < nb, as above.
            let lj = unsafe { model.links.get_unchecked(j) };
            let m = subspace_dot(lj.joint, &lj.axis, &F);
            unsafe {
                *M.get_unchecked_mut(at(dj, di)) = m;
                *M.get_unchecked_mut(at(di, dj)) = m;
            }
        }
    }
}
