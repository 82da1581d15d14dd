//! Recursive Newton–Euler for a floating base with body-frame base velocity (Featherstone,
//! RBDA 2008, sec. 5.3), extended with the hydrodynamic terms of eq. (1b):
//!
//! `tau = M zeta_dot + C(theta, zeta) zeta + D(theta, zeta) zeta + g(xi)`.
//!
//! Link forces are `f_i = M_i a_i + crf(V_i) M_i V_i + d_i(V_i) - w_i`, where `M_i` includes
//! the added mass (Kirchhoff form, so rigid-body and added-mass Coriolis come from one term),
//! `d_i` is the damping wrench and `w_i` the gravity-plus-buoyancy wrench. `Terms` selects the
//! parts, so that `C zeta`, `D zeta` and `g` are available separately (api.md). Cost O(n).
//!
//! In a sea current ([`rnea_in`] with a [`Flow`]) the added-mass and damping terms act on
//! the velocity relative to the water, `V_r = V - V_c`, and the current's own inertial
//! wrench is subtracted (`hydro::current`, Fossen 2011 Sec. 10.3):
//! `f_i = M_i a_i + crf(V_i) M_RB,i V_i + crf(V_r,i) M_A,i V_r,i - (M_A,i V_c_dot,i + f_FK,i)
//! + d_i(V_r,i) - w_i`; the first three of these are "coriolis", `d_i` is "damping".
use crate::data::Data;
use crate::hydro::current::{inertial_wrench, link_current, Flow};
use crate::hydro::damping::attached_wrench;
use crate::hydro::restoring::external_wrench;
use crate::model::Model;
use crate::spatial::{crf, crm_angular, V6};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terms {
    pub coriolis: bool,
    pub damping: bool,
    pub restoring: bool,
}

impl Terms {
    pub const ALL: Terms = Terms { coriolis: true, damping: true, restoring: true };
    pub const CORIOLIS: Terms = Terms { coriolis: true, damping: false, restoring: false };
    pub const DAMPING: Terms = Terms { coriolis: false, damping: true, restoring: false };
    pub const RESTORING: Terms = Terms { coriolis: false, damping: false, restoring: true };
    pub const NONE: Terms = Terms { coriolis: false, damping: false, restoring: false };
}

/// Writes `M zeta_dot + (selected terms)` into `out` (nv). `zeta_dot = None` means zero.
/// Needs `forward_kinematics` for this `xi`; computes the velocities itself.
pub fn rnea(
    model: &Model,
    data: &mut Data,
    zeta: &[f64],
    zeta_dot: Option<&[f64]>,
    terms: Terms,
    out: &mut [f64],
) {
    rnea_in(model, data, zeta, zeta_dot, terms, None, out)
}

/// [`rnea`] in a sea current `flow` (None: still water, the same operations as `rnea`).
pub fn rnea_in(
    model: &Model,
    data: &mut Data,
    zeta: &[f64],
    zeta_dot: Option<&[f64]>,
    terms: Terms,
    flow: Option<&Flow>,
    out: &mut [f64],
) {
    debug_assert!(zeta.len() == model.nv && out.len() == model.nv, "rnea: zeta and out must have nv entries");
    debug_assert!(zeta_dot.is_none_or(|a| a.len() == model.nv), "rnea: zeta_dot must have nv entries");
    debug_assert!(
        data.X_P.len() == model.n_links() && data.M.nrows() == model.nv,
        "rnea: data not made from this model"
    );
    let nb = model.n_links();
    let need_v = terms.coriolis || terms.damping || zeta_dot.is_some();
    if need_v {
        crate::algorithms::kinematics::forward_velocity(model, data, zeta);
    }
    // Forward pass: accelerations and link forces.
    for i in 0..nb {
        let link = &model.links[i];
        let V = data.V[i];
        let a = if i == 0 {
            match zeta_dot {
                Some(zd) => V6::from_column_slice(&zd[0..6]),
                None => V6::zeros(),
            }
        } else {
            let qd = zeta[Model::dof(i)];
            let qdd = zeta_dot.map(|zd| zd[Model::dof(i)]).unwrap_or(0.0);
            let mut a = data.X_P[i].motion_to_child_by(link.joint, &data.a[link.parent]);
            if terms.coriolis {
                a += crm_angular(&V, &(link.axis * qd));
            }
            if zeta_dot.is_some() {
                a += V6::new(0.0, 0.0, 0.0, link.axis[0], link.axis[1], link.axis[2]) * qdd;
            }
            a
        };
        data.a[i] = a;
        let mut f = if zeta_dot.is_some() || terms.coriolis { link.inertia * a } else { V6::zeros() };
        match flow {
            None => {
                if terms.coriolis {
                    f += crf(&V, &(link.inertia * V));
                }
                if terms.damping {
                    if let Some(d) = &link.damping {
                        f += d.wrench(&V);
                    }
                    if !link.attached.is_empty() {
                        f += attached_wrench(&link.attached, &V);
                    }
                }
            }
            Some(fl) => {
                let R = &data.X_I[i].R;
                let Vr = V - link_current(R, fl);
                if terms.coriolis {
                    f += crf(&V, &(link.rigid * V)) + crf(&Vr, &(link.added_mass * Vr));
                    f -= inertial_wrench(
                        &link.added_mass,
                        link.volume,
                        &link.cob,
                        R,
                        &V,
                        fl,
                        model.fluid_density,
                    );
                }
                if terms.damping {
                    if let Some(d) = &link.damping {
                        f += d.wrench(&Vr);
                    }
                    if !link.attached.is_empty() {
                        f += attached_wrench(&link.attached, &Vr);
                    }
                }
            }
        }
        if terms.restoring {
            f -= external_wrench(link.net_weight, &link.net_first_moment, &data.X_I[i].R, &model.gravity);
        }
        data.f[i] = f;
    }
    // Backward pass: project onto the joints and pass the rest to the parent.
    for i in (1..nb).rev() {
        let link = &model.links[i];
        let f = data.f[i];
        out[Model::dof(i)] = link.axis[0] * f[3] + link.axis[1] * f[4] + link.axis[2] * f[5];
        let fp = data.X_P[i].force_to_parent_by(link.joint, &f);
        data.f[link.parent] += fp;
    }
    out[..6].copy_from_slice(data.f[0].as_slice());
}
