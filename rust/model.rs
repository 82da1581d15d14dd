//! `Model`: the immutable description of a floating-base tree of links, built from the
//! api.md schema and validated on the way (errors name the field path).
use crate::error::{Error, Result};
use crate::hydro::damping::{Attached, Damping};
use crate::spatial::{rigid_inertia, rpy, JointKind, Xform, M3, M6, V3, V6};
use crate::spec::{LinkSpec, ModelSpec};
use nalgebra::{Matrix6, SymmetricEigen};

/// One link and the revolute joint that carries it (none for the base, link 0).
#[derive(Clone, Debug)]
pub struct Link {
    pub name: String,
    /// Index of the parent link; `usize::MAX` for the base.
    pub parent: usize,
    /// Joint frame in the parent link frame (`X_PJ`).
    pub X_PJ: Xform,
    /// Unit joint axis in the joint (= link) frame.
    pub axis: V3,
    /// Cached from `X_PJ` and `axis`: whether the link rotation is a coordinate-plane
    /// rotation the kernels can apply cheaply (`General` for the base).
    pub joint: JointKind,
    /// Rigid body plus added mass, about the link origin, link axes (design.md).
    pub inertia: M6,
    /// `M_RB` and `M_A` apart (their sum is `inertia`), for the relative-velocity terms of a
    /// sea current (`hydro::current`).
    pub rigid: M6,
    pub added_mass: M6,
    pub mass: f64,
    pub com: V3,
    pub volume: f64,
    pub cob: V3,
    /// Restoring wrench per unit gravity in link axes: force `(m - rho V) g_L` and moment
    /// `(m c - rho V r_b) x g_L` (weight at the CoG, buoyancy at the CoB).
    pub net_weight: f64,
    pub net_first_moment: V3,
    pub damping: Option<Damping>,
    /// Rigidly attached bodies with their own damping at their own frames (usually none).
    pub attached: Vec<Attached>,
}

/// A named frame rigidly attached to a link. Every link has one (identity placement).
#[derive(Clone, Debug)]
pub struct Frame {
    pub name: String,
    pub link: usize,
    pub X_LF: Xform,
}

#[derive(Clone, Debug)]
pub struct Thruster {
    pub link: usize,
    /// `[d; p x d]`, the unit-thrust wrench at the link origin in link axes.
    pub wrench: V6,
}

#[derive(Clone, Debug)]
pub struct Model {
    pub spec: ModelSpec,
    pub links: Vec<Link>,
    pub frames: Vec<Frame>,
    pub thrusters: Vec<Thruster>,
    pub gravity: V3,
    pub fluid_density: f64,
    pub n_joints: usize,
    pub nq: usize,
    pub nv: usize,
    /// Actuator limits and lags, thrusters first, then the joint motors (the columns of
    /// `A = [B(xi), S^T]`): `lower <= u <= upper` (+-inf where unlimited) and the first-order
    /// time constants (s; 0 is no lag, the joint motors have none).
    pub actuator_lower: Vec<f64>,
    pub actuator_upper: Vec<f64>,
    pub actuator_time_constant: Vec<f64>,
}

const SYM_TOL: f64 = 1e-9;

fn sym_check<const N: usize>(rows: &[[f64; N]; N], path: &str) -> Result<()> {
    let scale = rows.iter().flatten().fold(1.0f64, |a, b| a.max(b.abs()));
    for i in 0..N {
        for j in 0..i {
            if (rows[i][j] - rows[j][i]).abs() > SYM_TOL * scale {
                return Err(Error::model(
                    path,
                    format!("not symmetric: [{i}][{j}] = {} but [{j}][{i}] = {}", rows[i][j], rows[j][i]),
                ));
            }
        }
    }
    Ok(())
}

fn unit(a: &[f64; 3], path: &str) -> Result<V3> {
    let v = V3::new(a[0], a[1], a[2]);
    let n = v.norm();
    if (n - 1.0).abs() > 1e-6 {
        return Err(Error::model(path, format!("must be a unit vector, has norm {n}")));
    }
    Ok(v / n)
}

/// The actuator limits and lags of [`Model`], thrusters first, then the joint motors.
#[derive(Default)]
struct ActuatorTable {
    lower: Vec<f64>,
    upper: Vec<f64>,
    time_constant: Vec<f64>,
}

/// Link `i`'s parent index, joint placement `X_PJ` and unit axis, checked against the links
/// before it (`names`): the base has neither parent nor joint, every other link both.
fn joint_of(spec: &ModelSpec, i: usize, names: &[&str]) -> Result<(usize, Xform, V3)> {
    let (l, p) = (&spec.links[i], format!("links[{i}]"));
    if i == 0 {
        if l.parent.is_some() {
            return Err(Error::model(
                format!("{p}.parent"),
                "the first link is the floating base and has no parent",
            ));
        }
        if l.joint.is_some() {
            return Err(Error::model(format!("{p}.joint"), "the floating base has no joint"));
        }
        return Ok((usize::MAX, Xform::default(), V3::zeros()));
    }
    let pname = l
        .parent
        .as_ref()
        .ok_or_else(|| Error::model(format!("{p}.parent"), "only the first link may have no parent"))?;
    let parent = names.iter().position(|n| n == pname).ok_or_else(|| {
        if spec.links.iter().any(|o| &o.name == pname) {
            Error::model(format!("{p}.parent"), format!("parent '{pname}' must come before its child"))
        } else {
            Error::model(format!("{p}.parent"), format!("unknown link '{pname}'"))
        }
    })?;
    let j = l
        .joint
        .as_ref()
        .ok_or_else(|| Error::model(format!("{p}.joint"), "missing joint for a non-base link"))?;
    let axis = unit(&j.axis, &format!("{p}.joint.axis"))?;
    let X = Xform::new(rpy(j.rpy[0], j.rpy[1], j.rpy[2]), V3::new(j.xyz[0], j.xyz[1], j.xyz[2]));
    Ok((parent, X, axis))
}

/// Link `l`'s rigid-body inertia `M_RB` about its origin (from mass, CoG and a physical
/// rotational inertia at the CoG) and its added mass `M_A` (symmetric PSD; zero if none).
fn inertia_of(l: &LinkSpec, p: &str) -> Result<(M6, M6, V3)> {
    if !(l.mass > 0.0) {
        return Err(Error::model(format!("{p}.mass"), format!("must be positive, got {}", l.mass)));
    }
    sym_check(&l.inertia, &format!("{p}.inertia"))?;
    let I_c = M3::from_fn(|r, c| 0.5 * (l.inertia[r][c] + l.inertia[c][r]));
    let ev = SymmetricEigen::new(I_c).eigenvalues;
    let (a, b, c) = (ev[0], ev[1], ev[2]);
    let scale = a.abs().max(b.abs()).max(c.abs()).max(f64::MIN_POSITIVE);
    if a.min(b).min(c) <= 0.0 {
        return Err(Error::model(
            format!("{p}.inertia"),
            format!("not positive definite (principal moments {a:.6e}, {b:.6e}, {c:.6e})"),
        ));
    }
    let tri = 1e-9 * scale;
    if a + b < c - tri || a + c < b - tri || b + c < a - tri {
        return Err(Error::model(
            format!("{p}.inertia"),
            format!("principal moments {a:.6e}, {b:.6e}, {c:.6e} violate the triangle inequality"),
        ));
    }
    let com = V3::new(l.com[0], l.com[1], l.com[2]);
    let rigid = rigid_inertia(l.mass, &com, &I_c);
    let mut added_mass = M6::zeros();
    if let Some(am) = &l.added_mass {
        let ap = format!("{p}.added_mass");
        sym_check(am, &ap)?;
        let A: M6 = Matrix6::from_fn(|r, c| 0.5 * (am[r][c] + am[c][r]));
        let ev = SymmetricEigen::new(A).eigenvalues;
        let scale = ev.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
        let min = ev.iter().cloned().fold(f64::INFINITY, f64::min);
        if min < -1e-9 * scale {
            return Err(Error::model(
                ap,
                format!("not positive semi-definite (smallest eigenvalue {min:.6e})"),
            ));
        }
        added_mass = A;
    }
    Ok((rigid, added_mass, com))
}

/// Link `l`'s damping and its attached bodies' (each at its own frame), in a fluid of
/// density `rho`.
fn hydrodynamics_of(l: &LinkSpec, rho: f64, p: &str) -> Result<(Option<Damping>, Vec<Attached>)> {
    let damping = match &l.damping {
        None => None,
        Some(d) => Some(Damping::new(d, rho, &format!("{p}.damping"))?),
    };
    let mut attached = Vec::with_capacity(l.attached.len());
    for (k, a) in l.attached.iter().enumerate() {
        let ap = format!("{p}.attached[{k}]");
        attached.push(Attached {
            X_LF: Xform::new(rpy(a.rpy[0], a.rpy[1], a.rpy[2]), V3::new(a.xyz[0], a.xyz[1], a.xyz[2])),
            damping: Damping::new(&a.damping, rho, &format!("{ap}.damping"))?,
        });
    }
    Ok((damping, attached))
}

/// The links with their joints, inertias, hydrostatics and hydrodynamics, in spec order
/// (every parent before its children).
fn build_links(spec: &ModelSpec) -> Result<Vec<Link>> {
    let mut names: Vec<&str> = Vec::new();
    let mut links = Vec::with_capacity(spec.links.len());
    for (i, l) in spec.links.iter().enumerate() {
        let p = format!("links[{i}]");
        if l.name.is_empty() {
            return Err(Error::model(format!("{p}.name"), "must not be empty"));
        }
        if names.contains(&l.name.as_str()) {
            return Err(Error::model(format!("{p}.name"), format!("duplicate name '{}'", l.name)));
        }
        let (parent, X_PJ, axis) = joint_of(spec, i, &names)?;
        names.push(&l.name);
        let (rigid, added_mass, com) = inertia_of(l, &p)?;
        // `M_RB + M_A`, exactly `M_RB` without added mass (no signed zeros changed)
        let inertia = if l.added_mass.is_some() { rigid + added_mass } else { rigid };
        if l.volume < 0.0 {
            return Err(Error::model(format!("{p}.volume"), "must be nonnegative"));
        }
        let cob = V3::new(l.cob[0], l.cob[1], l.cob[2]);
        let rhoV = spec.fluid_density * l.volume;
        let (damping, attached) = hydrodynamics_of(l, spec.fluid_density, &p)?;
        links.push(Link {
            name: l.name.clone(),
            parent,
            X_PJ,
            axis,
            joint: if i == 0 { JointKind::General } else { JointKind::of(&X_PJ.R, &axis) },
            inertia,
            rigid,
            added_mass,
            mass: l.mass,
            com,
            volume: l.volume,
            cob,
            net_weight: l.mass - rhoV,
            net_first_moment: com * l.mass - cob * rhoV,
            damping,
            attached,
        });
    }
    Ok(links)
}

/// One frame per link (its name, identity placement), then the spec's named frames.
fn build_frames(spec: &ModelSpec, links: &[Link]) -> Result<Vec<Frame>> {
    let mut frames: Vec<Frame> = links
        .iter()
        .enumerate()
        .map(|(i, l)| Frame { name: l.name.clone(), link: i, X_LF: Xform::default() })
        .collect();
    for (i, f) in spec.frames.iter().enumerate() {
        let p = format!("frames[{i}]");
        if f.name.is_empty() {
            return Err(Error::model(format!("{p}.name"), "must not be empty"));
        }
        if frames.iter().any(|o| o.name == f.name) {
            return Err(Error::model(format!("{p}.name"), format!("duplicate name '{}'", f.name)));
        }
        let link = links
            .iter()
            .position(|l| l.name == f.link)
            .ok_or_else(|| Error::model(format!("{p}.link"), format!("unknown link '{}'", f.link)))?;
        frames.push(Frame {
            name: f.name.clone(),
            link,
            X_LF: Xform::new(rpy(f.rpy[0], f.rpy[1], f.rpy[2]), V3::new(f.xyz[0], f.xyz[1], f.xyz[2])),
        });
    }
    Ok(frames)
}

/// The thrusters (unit wrenches at their links' origins) and their limits and lags.
fn build_thrusters(spec: &ModelSpec, links: &[Link], table: &mut ActuatorTable) -> Result<Vec<Thruster>> {
    let mut thrusters = Vec::new();
    for (i, t) in spec.thrusters.iter().enumerate() {
        let p = format!("thrusters[{i}]");
        let link = links
            .iter()
            .position(|l| l.name == t.link)
            .ok_or_else(|| Error::model(format!("{p}.link"), format!("unknown link '{}'", t.link)))?;
        let d = unit(&t.direction, &format!("{p}.direction"))?;
        let r = V3::new(t.xyz[0], t.xyz[1], t.xyz[2]);
        thrusters.push(Thruster { link, wrench: crate::spatial::join(&d, &r.cross(&d)) });
        let (lo, hi) = (t.f_min.unwrap_or(f64::NEG_INFINITY), t.f_max.unwrap_or(f64::INFINITY));
        if !(lo <= hi) {
            return Err(Error::model(format!("{p}.f_min"), format!("must not exceed f_max ({lo} > {hi})")));
        }
        let tc = t.time_constant.unwrap_or(0.0);
        if !(tc >= 0.0) {
            return Err(Error::model(format!("{p}.time_constant"), format!("must be nonnegative, got {tc}")));
        }
        table.lower.push(lo);
        table.upper.push(hi);
        table.time_constant.push(tc);
    }
    Ok(thrusters)
}

/// The joint motors' limits (`+-effort`, unlimited if none) after the thrusters'; no lag.
fn build_joint_motors(spec: &ModelSpec, table: &mut ActuatorTable) -> Result<()> {
    for (i, l) in spec.links.iter().enumerate().skip(1) {
        let e = l.joint.as_ref().and_then(|j| j.effort).unwrap_or(f64::INFINITY);
        if !(e > 0.0) {
            return Err(Error::model(
                format!("links[{i}].joint.effort"),
                format!("must be positive, got {e}"),
            ));
        }
        table.lower.push(-e);
        table.upper.push(e);
        table.time_constant.push(0.0);
    }
    Ok(())
}

impl Model {
    /// Build and validate, section by section (links with their joints, inertias and
    /// hydrodynamics, frames, thrusters, joint motors). Fails with [`Error::Model`] naming
    /// the offending field.
    pub fn new(spec: ModelSpec) -> Result<Model> {
        if spec.links.is_empty() {
            return Err(Error::model("links", "at least one link (the floating base) is required"));
        }
        if spec.fluid_density < 0.0 {
            return Err(Error::model("fluid_density", "must be nonnegative"));
        }
        let links = build_links(&spec)?;
        let frames = build_frames(&spec, &links)?;
        let mut table = ActuatorTable::default();
        let thrusters = build_thrusters(&spec, &links, &mut table)?;
        build_joint_motors(&spec, &mut table)?;
        let n_joints = links.len() - 1;
        Ok(Model {
            gravity: V3::new(spec.gravity[0], spec.gravity[1], spec.gravity[2]),
            fluid_density: spec.fluid_density,
            links,
            frames,
            thrusters,
            n_joints,
            nq: Model::idx_q(n_joints),
            nv: Model::idx_v(n_joints),
            actuator_lower: table.lower,
            actuator_upper: table.upper,
            actuator_time_constant: table.time_constant,
            spec,
        })
    }

    /// Number of actuators: the thrusters, then one motor per joint.
    pub fn n_actuators(&self) -> usize {
        self.thrusters.len() + self.n_joints
    }

    pub fn n_links(&self) -> usize {
        self.links.len()
    }

    pub fn frame_index(&self, name: &str) -> Result<usize> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .ok_or_else(|| Error::UnknownName { kind: "frame", name: name.to_string() })
    }

    /// Index in `xi = [p (3); q (4); theta (n)]` of joint `j`'s angle `theta_j` (`j` from 0,
    /// the joint of link `j + 1`); `idx_q(n_joints)` is `nq`.
    #[inline(always)]
    pub const fn idx_q(j: usize) -> usize {
        7 + j
    }

    /// Index in `zeta = [v (3); w (3); theta_dot (n)]` of joint `j`'s rate (`j` from 0);
    /// `idx_v(n_joints)` is `nv`.
    #[inline(always)]
    pub const fn idx_v(j: usize) -> usize {
        6 + j
    }

    /// Velocity index of link `i`'s joint (`i >= 1`).
    #[inline(always)]
    pub fn dof(i: usize) -> usize {
        Model::idx_v(i - 1)
    }
}
