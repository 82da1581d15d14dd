//! Composite-rigid-body algorithm for a floating base (Featherstone, RBDA 2008, sec. 6.2,
//! with the floating-base block of sec. 9.3), on link inertias that include the added mass.
//! Computes `M(theta)` of eq. (1b). Cost O(n d) with d the tree depth; needs
//! `forward_kinematics` first.
use crate::data::Data;
use crate::model::Model;
use crate::spatial::V6;

pub fn crba(model: &Model, data: &mut Data) {
    let nb = model.n_links();
    for i in 0..nb {
        data.Ic[i] = model.links[i].inertia;
    }
    for i in (1..nb).rev() {
        let p = model.links[i].parent;
        let Ip = data.X_P[i].inertia_to_parent(&data.Ic[i]);
        data.Ic[p] += Ip;
    }
    let M = &mut data.M;
    for r in 0..6 {
        for c in 0..6 {
            M[(r, c)] = data.Ic[0][(r, c)];
        }
    }
    for i in 1..nb {
        let axis = &model.links[i].axis;
        let di = Model::dof(i);
        // F = Ic_i S_i, S_i = [0; axis].
        let Ic = &data.Ic[i];
        let mut F = V6::from_fn(|r, _| Ic[(r, 3)] * axis[0] + Ic[(r, 4)] * axis[1] + Ic[(r, 5)] * axis[2]);
        M[(di, di)] = axis[0] * F[3] + axis[1] * F[4] + axis[2] * F[5];
        let mut j = i;
        loop {
            F = data.X_P[j].force_to_parent(&F);
            j = model.links[j].parent;
            if j == 0 {
                for r in 0..6 {
                    M[(r, di)] = F[r];
                    M[(di, r)] = F[r];
                }
                break;
            }
            let aj = &model.links[j].axis;
            let dj = Model::dof(j);
            let m = aj[0] * F[3] + aj[1] * F[4] + aj[2] * F[5];
            M[(dj, di)] = m;
            M[(di, dj)] = m;
        }
    }
}
