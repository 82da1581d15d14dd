//! Spatial algebra, linear-first (`[v; w]` for motion, `[f; n]` for force), as in api.md.
//!
//! `Xform` is the pose of a frame C in a frame P: `R_PC` (C's axes in P) and `p_PoCo_P`.
//! Every operation below is written on 3x3 blocks so that it costs a handful of fixed-size
//! products and never allocates.
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

pub type V3 = Vector3<f64>;
pub type M3 = Matrix3<f64>;
pub type V6 = Vector6<f64>;
pub type M6 = Matrix6<f64>;

#[inline(always)]
pub fn lin(v: &V6) -> V3 {
    V3::new(v[0], v[1], v[2])
}
#[inline(always)]
pub fn ang(v: &V6) -> V3 {
    V3::new(v[3], v[4], v[5])
}
#[inline(always)]
pub fn join(a: &V3, b: &V3) -> V6 {
    V6::new(a[0], a[1], a[2], b[0], b[1], b[2])
}

/// Skew matrix: `skew(a) b = a x b`.
#[inline(always)]
pub fn skew(a: &V3) -> M3 {
    M3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

/// Motion cross product `crm(V) U = [w x u + v x u_w; w x u_w]`.
#[inline(always)]
pub fn crm(V: &V6, U: &V6) -> V6 {
    let (v, w) = (lin(V), ang(V));
    let (u, uw) = (lin(U), ang(U));
    join(&(w.cross(&u) + v.cross(&uw)), &w.cross(&uw))
}

/// Force cross product `crf(V) h = [w x h_f; v x h_f + w x h_n]` (= `-crm(V)^T h`).
#[inline(always)]
pub fn crf(V: &V6, h: &V6) -> V6 {
    let (v, w) = (lin(V), ang(V));
    let (hf, hn) = (lin(h), ang(h));
    join(&w.cross(&hf), &(v.cross(&hf) + w.cross(&hn)))
}

/// `crm(V) [0; u]` (a joint's velocity-product acceleration, `u = axis qd`): `[v x u; w x u]`,
/// the nonzero half of [`crm`].
#[inline(always)]
pub fn crm_angular(V: &V6, u: &V3) -> V6 {
    join(&lin(V).cross(u), &ang(V).cross(u))
}

/// Rotation about a unit axis by `angle` (Rodrigues): `R = I + s K + (1 - c) K^2` with
/// `K = skew(axis)`, written as `c I + s K + (1 - c) a a^T` (`K^2 = a a^T - I` for a unit
/// axis), which is 12 multiplications instead of a 3x3 product.
#[inline]
pub fn axis_angle(axis: &V3, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis[0], axis[1], axis[2]);
    let (tx, ty, tz) = (t * x, t * y, t * z);
    let (sx, sy, sz) = (s * x, s * y, s * z);
    let (txy, txz, tyz) = (tx * y, tx * z, ty * z);
    M3::new(c + tx * x, txy - sz, txz + sy, txy + sz, c + ty * y, tyz - sx, txz - sy, tyz + sx, c + tz * z)
}

/// URDF convention: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rpy(r: f64, p: f64, y: f64) -> M3 {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    M3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

/// `q / |q|` of a scalar-first quaternion slice.
#[inline(always)]
pub fn unit_quat(q: &[f64]) -> [f64; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// Rotation matrix of a unit quaternion `q = [eta, e1, e2, e3]` (scalar first).
pub fn quat_to_rot(q: &[f64]) -> M3 {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    M3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Unit quaternion (scalar first, nonnegative scalar part) of a rotation matrix (Shepperd).
pub fn rot_to_quat(R: &M3) -> [f64; 4] {
    let t = R[(0, 0)] + R[(1, 1)] + R[(2, 2)];
    let q = if t > 0.0 {
        let s = (t + 1.0).sqrt() * 2.0;
        [0.25 * s, (R[(2, 1)] - R[(1, 2)]) / s, (R[(0, 2)] - R[(2, 0)]) / s, (R[(1, 0)] - R[(0, 1)]) / s]
    } else if R[(0, 0)] > R[(1, 1)] && R[(0, 0)] > R[(2, 2)] {
        let s = (1.0 + R[(0, 0)] - R[(1, 1)] - R[(2, 2)]).sqrt() * 2.0;
        [(R[(2, 1)] - R[(1, 2)]) / s, 0.25 * s, (R[(0, 1)] + R[(1, 0)]) / s, (R[(0, 2)] + R[(2, 0)]) / s]
    } else if R[(1, 1)] > R[(2, 2)] {
        let s = (1.0 + R[(1, 1)] - R[(0, 0)] - R[(2, 2)]).sqrt() * 2.0;
        [(R[(0, 2)] - R[(2, 0)]) / s, (R[(0, 1)] + R[(1, 0)]) / s, 0.25 * s, (R[(1, 2)] + R[(2, 1)]) / s]
    } else {
        let s = (1.0 + R[(2, 2)] - R[(0, 0)] - R[(1, 1)]).sqrt() * 2.0;
        [(R[(1, 0)] - R[(0, 1)]) / s, (R[(0, 2)] + R[(2, 0)]) / s, (R[(1, 2)] + R[(2, 1)]) / s, 0.25 * s]
    };
    let q = nonnegative_scalar(&q);
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// The sign rule of every attitude quaternion the core hands out: `q` and `-q` are the same
/// rotation, so take the one with a nonnegative scalar part (the shorter rotation when `q`
/// is an error quaternion; eelume.md pitfall "Attitude error sign").
#[inline(always)]
pub fn nonnegative_scalar(q: &[f64; 4]) -> [f64; 4] {
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        *q
    }
}

/// Attitude error of a frame with attitude `q` against the desired `q_d` (both
/// frame-to-inertial, scalar first): the vector part of `q_e = q ⊗ q_d*`, with `q_e` taken
/// with a nonnegative scalar part ([`nonnegative_scalar`]). "Actual minus desired", in the
/// inertial frame (design.md, "Tasks"; eelume.md pitfall "Attitude error sign").
#[inline]
pub fn attitude_error(q: &[f64; 4], q_d: &[f64; 4]) -> [f64; 3] {
    let e = nonnegative_scalar(&quat_mul(q, &[q_d[0], -q_d[1], -q_d[2], -q_d[3]]));
    [e[1], e[2], e[3]]
}

/// The quaternion exponential: the unit quaternion `exp(r / 2)` of the rotation vector `r`,
/// the rotation by `|r|` about `r / |r|`: `[cos(|r|/2), sin(|r|/2) r / |r|]`. Below
/// `|r| = 1e-12` it is the normalised first-order `[1, r/2]`. Used by the minimum-jerk
/// references (`q(t) = exp(s r_k / 2) ⊗ q_k`) and the `euler_exp` integrator
/// (`q ⊗ exp(dt w / 2)`).
#[inline]
pub fn quat_exp(r: &[f64; 3]) -> [f64; 4] {
    let angle = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if angle < 1e-12 {
        return unit_quat(&[1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]]);
    }
    let half = 0.5 * angle;
    let s = half.sin() / angle;
    [half.cos(), s * r[0], s * r[1], s * r[2]]
}

/// Hamilton product of scalar-first quaternions.
#[inline]
pub fn quat_mul(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Pose of frame C in frame P.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Xform {
    pub R: M3,
    pub p: V3,
}

impl Default for Xform {
    fn default() -> Self {
        Xform { R: M3::identity(), p: V3::zeros() }
    }
}

impl Xform {
    pub fn new(R: M3, p: V3) -> Self {
        Xform { R, p }
    }
    /// `X_AC = X_AB * X_BC`.
    #[inline(always)]
    pub fn compose(&self, other: &Xform) -> Xform {
        Xform { R: self.R * other.R, p: self.p + self.R * other.p }
    }
    /// A motion vector at P's origin in P coordinates, re-expressed at C's origin in C.
    #[inline(always)]
    pub fn motion_to_child(&self, V: &V6) -> V6 {
        let w = ang(V);
        let v = lin(V) + w.cross(&self.p);
        let Rt = self.R.transpose();
        join(&(Rt * v), &(Rt * w))
    }
    /// A motion vector at C's origin in C, re-expressed at P's origin in P.
    #[inline(always)]
    pub fn motion_to_parent(&self, V: &V6) -> V6 {
        let w = self.R * ang(V);
        let v = self.R * lin(V) + self.p.cross(&w);
        join(&v, &w)
    }
    /// A wrench at C's origin in C, re-expressed at P's origin in P.
    #[inline(always)]
    pub fn force_to_parent(&self, f: &V6) -> V6 {
        let ff = self.R * lin(f);
        let n = self.R * ang(f) + self.p.cross(&ff);
        join(&ff, &n)
    }
    /// A 6x6 inertia about C's origin in C axes, re-expressed about P's origin in P axes:
    /// `I_P = A^T I_C A` with `A = [[R^T, -R^T S(p)], [0, R^T]]` the motion transform from P
    /// to C (Featherstone, RBDA 2008, eq. 2.66, linear-first). `I_C` may be any symmetric
    /// 6x6 (a rigid body plus added mass), and only its upper triangle is read; the result
    /// is exactly symmetric. With `Q_ab = R I_ab R^T`:
    /// `P11 = Q11`, `P12 = Q12 - Q11 S`, `P22 = Q22 + S Q12 + (S Q12)^T - S Q11 S`
    /// `= Q22 + S P12 + (S Q12)^T`. The symmetric blocks are formed on one triangle and every
    /// product with `S = S(p)` is a cross product, which is about 190 multiplications instead
    /// of the 270 of plain 3x3 products (the CRBA spends most of its time here).
    #[inline]
    pub fn inertia_to_parent(&self, I: &M6) -> M6 {
        let (Q11, Q12, Q22) = self.rotated_blocks(I);
        shifted(&Q11, &Q12, &Q22, &self.p)
    }

    /// The rotation stage of [`Xform::inertia_to_parent`], `Q_ab = R I_ab R^T`; `Q11`, `Q22`
    /// on their upper triangles.
    #[inline(always)]
    fn rotated_blocks(&self, I: &M6) -> Blocks {
        let R = &self.R;
        // T = R X for the three blocks (X11, X22 read on the upper triangle), then
        // Q = T R^T, (T R^T)_ij = T_i . R_j (rows).
        let mut T = [[[0.0; 3]; 3]; 3];
        for (b, &(r0, c0, sym)) in [(0, 0, true), (0, 3, false), (3, 3, true)].iter().enumerate() {
            for j in 0..3 {
                let x = |k: usize| if sym && k > j { I[(r0 + j, c0 + k)] } else { I[(r0 + k, c0 + j)] };
                let (x0, x1, x2) = (x(0), x(1), x(2));
                for i in 0..3 {
                    T[b][i][j] = R[(i, 0)] * x0 + R[(i, 1)] * x1 + R[(i, 2)] * x2;
                }
            }
        }
        let dotr = |t: &[[f64; 3]; 3], i: usize, j: usize| {
            t[i][0] * R[(j, 0)] + t[i][1] * R[(j, 1)] + t[i][2] * R[(j, 2)]
        };
        let mut Q11 = [[0.0; 3]; 3];
        let mut Q22 = [[0.0; 3]; 3];
        let mut Q12 = [[0.0; 3]; 3];
        for j in 0..3 {
            for i in 0..=j {
                Q11[i][j] = dotr(&T[0], i, j);
                Q11[j][i] = Q11[i][j];
                Q22[i][j] = dotr(&T[2], i, j);
            }
            for i in 0..3 {
                Q12[i][j] = dotr(&T[1], i, j);
            }
        }
        (Q11, Q12, Q22)
    }
}

/// How a revolute joint turns its link against the parent, cached per link by `Model` (the
/// distinction Pinocchio draws between `JointModelRevoluteX/Y/Z` and
/// `JointModelRevoluteUnaligned`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// The joint frame is parallel to the parent's (`X_PJ.R = I`) and the axis is `+-e_k`:
    /// `X_P.R` is then a rotation in the coordinate plane `(a, b) = ((k+1) % 3, (k+2) % 3)`,
    /// `R[a, a] = R[b, b] = c`, `R[b, a] = -R[a, b] = s`, `R[k, k] = 1`, zero elsewhere
    /// (`forward_kinematics` builds it so). A product with it costs 4 multiplications per
    /// 3-vector instead of 9. The `*_aligned::<K>` methods of [`Xform`] use it.
    Aligned(usize),
    /// Anything else (the base, a tilted joint frame, an oblique axis).
    General,
}

impl JointKind {
    /// The kind of a joint with placement rotation `R_PJ` and unit `axis`.
    pub fn of(R_PJ: &M3, axis: &V3) -> JointKind {
        if *R_PJ != M3::identity() {
            return JointKind::General;
        }
        for k in 0..3 {
            let (a, b) = plane(k);
            if axis[k].abs() == 1.0 && axis[a] == 0.0 && axis[b] == 0.0 {
                return JointKind::Aligned(k);
            }
        }
        JointKind::General
    }
}

/// `S^T f` for the motion subspace `S = [0; axis]` of a revolute joint of this kind: the
/// joint torque of a wrench `f`. For `Aligned(k)` it is the one nonzero product of the full
/// dot product, so the same number.
#[inline(always)]
pub fn subspace_dot(kind: JointKind, axis: &V3, f: &V6) -> f64 {
    match kind {
        JointKind::Aligned(0) => axis[0] * f[3],
        JointKind::Aligned(1) => axis[1] * f[4],
        JointKind::Aligned(2) => axis[2] * f[5],
        _ => axis[0] * f[3] + axis[1] * f[4] + axis[2] * f[5],
    }
}

/// `I S` for `S = [0; axis]` (a column of the CRBA), as [`subspace_dot`] is `S^T f`. Only
/// the upper triangle of the symmetric `I` is read.
#[inline(always)]
pub fn inertia_times_subspace(kind: JointKind, axis: &V3, I: &M6) -> V6 {
    let u = |r: usize, c: usize| if r <= c { I[(r, c)] } else { I[(c, r)] };
    match kind {
        JointKind::Aligned(0) => V6::from_fn(|r, _| u(r, 3) * axis[0]),
        JointKind::Aligned(1) => V6::from_fn(|r, _| u(r, 4) * axis[1]),
        JointKind::Aligned(2) => V6::from_fn(|r, _| u(r, 5) * axis[2]),
        _ => V6::from_fn(|r, _| u(r, 3) * axis[0] + u(r, 4) * axis[1] + u(r, 5) * axis[2]),
    }
}

/// The coordinate plane `(a, b)` of a rotation about `e_k`, in the cyclic order that makes
/// `R[b, a] = sin`.
#[inline(always)]
pub const fn plane(k: usize) -> (usize, usize) {
    ((k + 1) % 3, (k + 2) % 3)
}

/// The rotation by `(c, s) = (cos, sin)` about `e_k` ([`JointKind::Aligned`]), exactly.
#[inline(always)]
pub fn aligned_rotation(k: usize, c: f64, s: f64) -> M3 {
    let (a, b) = plane(k);
    let mut R = M3::identity();
    R[(a, a)] = c;
    R[(b, b)] = c;
    R[(b, a)] = s;
    R[(a, b)] = -s;
    R
}

/// `R x` for `R` of [`JointKind::Aligned`]`(K)`, `(c, s)` its cosine and sine. Each entry is
/// the sum of the same two nonzero products, in the same order, as the full product `R x`,
/// so the result is the same to the bit.
#[inline(always)]
fn rot_aligned<const K: usize>(c: f64, s: f64, x: &[f64; 3]) -> [f64; 3] {
    let (a, b) = plane(K);
    let mut y = *x;
    y[a] = c * x[a] - s * x[b];
    y[b] = s * x[a] + c * x[b];
    y
}

/// `R^T x` for `R` of [`JointKind::Aligned`]`(K)`.
#[inline(always)]
fn rot_t_aligned<const K: usize>(c: f64, s: f64, x: &[f64; 3]) -> [f64; 3] {
    let (a, b) = plane(K);
    let mut y = *x;
    y[a] = c * x[a] + s * x[b];
    y[b] = c * x[b] - s * x[a];
    y
}

#[inline(always)]
fn v3(x: &[f64; 3]) -> V3 {
    V3::new(x[0], x[1], x[2])
}

impl Xform {
    #[inline(always)]
    fn cos_sin<const K: usize>(&self) -> (f64, f64) {
        let (a, b) = plane(K);
        (self.R[(a, a)], self.R[(b, a)])
    }

    /// [`Xform::force_to_parent`] for `R` of [`JointKind::Aligned`]`(K)` (14 multiplications
    /// instead of 24).
    #[inline(always)]
    pub fn force_to_parent_aligned<const K: usize>(&self, f: &V6) -> V6 {
        let (c, s) = self.cos_sin::<K>();
        let ff = v3(&rot_aligned::<K>(c, s, &[f[0], f[1], f[2]]));
        let n = v3(&rot_aligned::<K>(c, s, &[f[3], f[4], f[5]])) + self.p.cross(&ff);
        join(&ff, &n)
    }

    /// [`Xform::motion_to_child`] for `R` of [`JointKind::Aligned`]`(K)`.
    #[inline(always)]
    pub fn motion_to_child_aligned<const K: usize>(&self, V: &V6) -> V6 {
        let (c, s) = self.cos_sin::<K>();
        let w = ang(V);
        let v = lin(V) + w.cross(&self.p);
        let v = rot_t_aligned::<K>(c, s, &[v[0], v[1], v[2]]);
        let w = rot_t_aligned::<K>(c, s, &[w[0], w[1], w[2]]);
        V6::new(v[0], v[1], v[2], w[0], w[1], w[2])
    }

    /// [`Xform::force_to_parent`] by the kind of the joint.
    #[inline(always)]
    pub fn force_to_parent_by(&self, kind: JointKind, f: &V6) -> V6 {
        match kind {
            JointKind::Aligned(0) => self.force_to_parent_aligned::<0>(f),
            JointKind::Aligned(1) => self.force_to_parent_aligned::<1>(f),
            JointKind::Aligned(2) => self.force_to_parent_aligned::<2>(f),
            _ => self.force_to_parent(f),
        }
    }

    /// [`Xform::motion_to_child`] by the kind of the joint.
    #[inline(always)]
    pub fn motion_to_child_by(&self, kind: JointKind, V: &V6) -> V6 {
        match kind {
            JointKind::Aligned(0) => self.motion_to_child_aligned::<0>(V),
            JointKind::Aligned(1) => self.motion_to_child_aligned::<1>(V),
            JointKind::Aligned(2) => self.motion_to_child_aligned::<2>(V),
            _ => self.motion_to_child(V),
        }
    }

    /// [`Xform::inertia_to_parent`] by the kind of the joint.
    #[inline(always)]
    pub fn inertia_to_parent_by(&self, kind: JointKind, I: &M6) -> M6 {
        match kind {
            JointKind::Aligned(0) => self.inertia_to_parent_aligned::<0>(I),
            JointKind::Aligned(1) => self.inertia_to_parent_aligned::<1>(I),
            JointKind::Aligned(2) => self.inertia_to_parent_aligned::<2>(I),
            _ => self.inertia_to_parent(I),
        }
    }

    /// [`Xform::inertia_to_parent`] for `R` of [`JointKind::Aligned`]`(K)`: the same two
    /// stages, `Q_ab = R I_ab R^T` and then the shift by `p`, but the rotation touches only
    /// the rows and columns `a, b` of each block (about 60 multiplications instead of 144 for
    /// the three blocks; 100 in all against 190). The rotated blocks are the full stage's
    /// sums without its zero products, so the result is the same to the bit.
    #[inline]
    pub fn inertia_to_parent_aligned<const K: usize>(&self, I: &M6) -> M6 {
        let (Q11, Q12, Q22) = self.rotated_blocks_aligned::<K>(I);
        shifted(&Q11, &Q12, &Q22, &self.p)
    }

    /// `acc += X^* I X^-1` (the transform of [`Xform::inertia_to_parent_by`]) on the upper
    /// triangle of `acc` only, its lower triangle left as it was: the composite-inertia
    /// update of the CRBA, 21 additions instead of forming the full 6x6 and adding 36.
    #[inline(always)]
    pub fn add_inertia_to_parent_upper(&self, kind: JointKind, I: &M6, acc: &mut M6) {
        let (Q11, Q12, Q22) = match kind {
            JointKind::Aligned(0) => self.rotated_blocks_aligned::<0>(I),
            JointKind::Aligned(1) => self.rotated_blocks_aligned::<1>(I),
            JointKind::Aligned(2) => self.rotated_blocks_aligned::<2>(I),
            _ => self.rotated_blocks(I),
        };
        shifted_upper(&Q11, &Q12, &Q22, &self.p, |r, c, v| acc[(r, c)] += v);
    }

    /// The rotation stage for [`JointKind::Aligned`]`(K)`.
    #[inline(always)]
    fn rotated_blocks_aligned<const K: usize>(&self, I: &M6) -> Blocks {
        let (c, s) = self.cos_sin::<K>();
        // The blocks, upper triangle of the symmetric ones read and mirrored.
        let blk = |r0: usize, c0: usize, sym: bool| {
            let mut X = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    X[i][j] = if sym && i > j { I[(r0 + j, c0 + i)] } else { I[(r0 + i, c0 + j)] };
                }
            }
            X
        };
        // Q = R X R^T: T = R X column by column, then Q = T R^T row by row
        // (row i of Q is R times row i of T).
        let rotate = |X: [[f64; 3]; 3], sym: bool| {
            let mut T = X;
            for j in 0..3 {
                let col = rot_aligned::<K>(c, s, &[X[0][j], X[1][j], X[2][j]]);
                for i in 0..3 {
                    T[i][j] = col[i];
                }
            }
            let mut Q = T;
            for i in 0..3 {
                if !(sym && i == K) {
                    Q[i] = rot_aligned::<K>(c, s, &T[i]);
                }
            }
            if sym {
                // Row K of T is row K of X, so `Q[K][j] = (R X_K)[j]`, which for a symmetric
                // X is the same sum as `Q[j][K] = (R X^K)[j]`: take it from there. Q[K][K]
                // = X[K][K] is already in place. (Only the upper triangle is read on.)
                for j in (K + 1)..3 {
                    Q[K][j] = Q[j][K];
                }
            }
            Q
        };
        (rotate(blk(0, 0, true), true), rotate(blk(0, 3, false), false), rotate(blk(3, 3, true), true))
    }
}

/// The rotated blocks `(Q11, Q12, Q22)` of a spatial inertia (`Q11`, `Q22` symmetric and
/// read on their upper triangles).
type Blocks = ([[f64; 3]; 3], [[f64; 3]; 3], [[f64; 3]; 3]);

/// The shift stage of [`Xform::inertia_to_parent`]: the inertia with rotated blocks `Q_ab`,
/// re-expressed about a point at `-p`: `P11 = Q11`, `P12 = Q12 - Q11 S`,
/// `P22 = Q22 + S P12 + (S Q12)^T` (`S = S(p)`, every product a cross product), as a full,
/// exactly symmetric 6x6.
#[inline(always)]
fn shifted(Q11: &[[f64; 3]; 3], Q12: &[[f64; 3]; 3], Q22: &[[f64; 3]; 3], p: &V3) -> M6 {
    let mut out = M6::zeros();
    shifted_upper(Q11, Q12, Q22, p, |r, c, v| {
        out[(r, c)] = v;
        out[(c, r)] = v;
    });
    out
}

/// [`shifted`], handing each of the 21 entries `(r, c)`, `r <= c`, of the upper triangle to
/// `put`.
#[inline(always)]
fn shifted_upper(
    Q11: &[[f64; 3]; 3],
    Q12: &[[f64; 3]; 3],
    Q22: &[[f64; 3]; 3],
    p: &V3,
    mut put: impl FnMut(usize, usize, f64),
) {
    // Row i of Q11 S is (row i of Q11) x p; column j of S X is p x (column j of X).
    let mut P12 = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let (a, b) = ((j + 1) % 3, (j + 2) % 3);
            let (qa, qb) = (Q11[i.min(a)][i.max(a)], Q11[i.min(b)][i.max(b)]);
            P12[i][j] = Q12[i][j] - (qa * p[b] - qb * p[a]);
        }
    }
    let s_col = |X: &[[f64; 3]; 3], i: usize, j: usize| {
        let (a, b) = ((i + 1) % 3, (i + 2) % 3);
        p[a] * X[b][j] - p[b] * X[a][j]
    };
    for j in 0..3 {
        for i in 0..=j {
            put(i, j, Q11[i][j]);
        }
        for i in 0..3 {
            put(i, 3 + j, P12[i][j]);
        }
        for i in 0..=j {
            // (S P12)_ij + (S Q12)_ji
            put(3 + i, 3 + j, Q22[i][j] + s_col(&P12, i, j) + s_col(Q12, j, i));
        }
    }
}

/// Rigid-body spatial inertia about the link origin, link axes:
/// `[[m I, -m S(c)], [m S(c), I_c - m S(c)^2]]`.
pub fn rigid_inertia(mass: f64, com: &V3, I_c: &M3) -> M6 {
    let S = skew(com);
    let mut out = M6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&(M3::identity() * mass));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-S * mass));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&(S * mass));
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(I_c - S * S * mass));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn some_xform() -> Xform {
        Xform::new(rpy(0.3, -0.7, 1.1), V3::new(0.2, -0.5, 0.9))
    }

    #[test]
    fn crf_is_minus_crm_transpose() {
        let V = V6::new(0.1, -0.2, 0.3, 0.7, -0.4, 0.5);
        let h = V6::new(1.0, 2.0, -3.0, 0.5, 0.25, -1.5);
        let U = V6::new(-0.3, 0.8, 0.1, 0.2, 0.9, -0.6);
        // <crf(V) h, U> = -<h, crm(V) U>
        assert!((crf(&V, &h).dot(&U) + h.dot(&crm(&V, &U))).abs() < 1e-14);
    }

    #[test]
    fn power_is_invariant_under_change_of_frame() {
        let X = some_xform();
        let V = V6::new(0.1, -0.2, 0.3, 0.7, -0.4, 0.5);
        let f = V6::new(1.0, 2.0, -3.0, 0.5, 0.25, -1.5);
        let Vc = X.motion_to_child(&V);
        let fp = X.force_to_parent(&f);
        assert!((f.dot(&Vc) - fp.dot(&V)).abs() < 1e-13);
        let back = X.motion_to_parent(&Vc);
        assert!((back - V).norm() < 1e-14);
    }

    #[test]
    fn inertia_transform_preserves_kinetic_energy() {
        let X = some_xform();
        let I = rigid_inertia(
            2.0,
            &V3::new(0.1, 0.2, -0.3),
            &M3::new(0.3, 0.01, 0.0, 0.01, 0.4, 0.02, 0.0, 0.02, 0.5),
        );
        let V = V6::new(0.1, -0.2, 0.3, 0.7, -0.4, 0.5);
        let Vc = X.motion_to_child(&V);
        let Ip = X.inertia_to_parent(&I);
        assert!((Vc.dot(&(I * Vc)) - V.dot(&(Ip * V))).abs() < 1e-13);
        assert!((Ip - Ip.transpose()).norm() < 1e-14);
    }

    #[test]
    fn inertia_transform_is_a_transpose_i_a_for_any_symmetric_inertia() {
        // Added mass makes I a general symmetric 6x6; compare with the plain product
        // A^T I A, A = [[R^T, -R^T S(p)], [0, R^T]] (the motion transform P -> C).
        let X = some_xform();
        let B = M6::from_fn(|i, j| ((i * 5 + j * 3) as f64 * 0.77).sin());
        let I = B * B.transpose() + M6::identity();
        let Rt = X.R.transpose();
        let mut A = M6::zeros();
        A.fixed_view_mut::<3, 3>(0, 0).copy_from(&Rt);
        A.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-Rt * skew(&X.p)));
        A.fixed_view_mut::<3, 3>(3, 3).copy_from(&Rt);
        let want = A.transpose() * I * A;
        let got = X.inertia_to_parent(&I);
        assert!((got - want).norm() < 1e-13 * want.norm(), "{}", (got - want).norm());
        assert_eq!(got, got.transpose());
        // Only the upper triangle of I is read.
        let mut upper = I;
        for j in 0..6 {
            for i in (j + 1)..6 {
                upper[(i, j)] = f64::NAN;
            }
        }
        assert_eq!(X.inertia_to_parent(&upper), got);
    }

    #[test]
    fn aligned_kernels_are_the_general_ones_to_the_bit() {
        // For a rotation about +-e_k (JointKind::Aligned), the cheap kernels drop only zero
        // products of the general ones, so they must agree exactly, for any symmetric I.
        let B = M6::from_fn(|i, j| ((i * 7 + j * 2) as f64 * 0.61).cos());
        let I = B * B.transpose() + M6::identity();
        let V = V6::new(0.1, -0.2, 0.3, 0.7, -0.4, 0.5);
        let p = V3::new(0.35, -0.12, 0.07);
        for k in 0..3 {
            for th in [0.4f64, -2.3, 3.1] {
                let X = Xform::new(aligned_rotation(k, th.cos(), th.sin()), p);
                let a = V3::from_fn(|i, _| if i == k { 1.0 } else { 0.0 });
                assert!((X.R - axis_angle(&a, th)).norm() < 1e-15);
                let kind = JointKind::Aligned(k);
                assert_eq!(X.inertia_to_parent_by(kind, &I), X.inertia_to_parent(&I));
                assert_eq!(X.force_to_parent_by(kind, &V), X.force_to_parent(&V));
                assert_eq!(X.motion_to_child_by(kind, &V), X.motion_to_child(&V));
                assert_eq!(subspace_dot(kind, &a, &V), a.dot(&ang(&V)));
                assert_eq!(inertia_times_subspace(kind, &a, &I), I * join(&V3::zeros(), &a));
            }
        }
    }

    #[test]
    fn composite_update_adds_the_transform_on_the_upper_triangle_only() {
        let B = M6::from_fn(|i, j| ((i * 3 + j * 5) as f64 * 0.43).sin());
        let I = B * B.transpose() + M6::identity();
        let acc0 = M6::from_fn(|i, j| (i + 10 * j) as f64);
        for (kind, R) in [
            (JointKind::Aligned(1), aligned_rotation(1, 0.6, 0.8)),
            (JointKind::General, rpy(0.3, -0.7, 1.1)),
        ] {
            let X = Xform::new(R, V3::new(0.2, -0.5, 0.9));
            let mut acc = acc0;
            X.add_inertia_to_parent_upper(kind, &I, &mut acc);
            let full = acc0 + X.inertia_to_parent(&I);
            for j in 0..6 {
                for i in 0..6 {
                    assert_eq!(acc[(i, j)], if i <= j { full[(i, j)] } else { acc0[(i, j)] }, "({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn crm_angular_is_the_full_product_to_the_bit() {
        for t in 0..5 {
            let a = V6::from_fn(|i, _| ((i + 2 * t) as f64 * 1.3).cos());
            let b = V6::from_fn(|i, _| ((3 * i + t) as f64 * 0.71).sin() * 3.0);
            let u = ang(&a);
            assert_eq!(crm_angular(&b, &u), crm(&b, &join(&V3::zeros(), &u)));
        }
    }

    #[test]
    fn joint_kind_is_aligned_only_for_a_parallel_frame_and_a_coordinate_axis() {
        let I3 = M3::identity();
        assert_eq!(JointKind::of(&I3, &V3::new(0.0, 0.0, 1.0)), JointKind::Aligned(2));
        assert_eq!(JointKind::of(&I3, &V3::new(0.0, -1.0, 0.0)), JointKind::Aligned(1));
        assert_eq!(JointKind::of(&I3, &V3::new(1.0, 0.0, 0.0)), JointKind::Aligned(0));
        assert_eq!(JointKind::of(&I3, &V3::new(0.6, 0.8, 0.0)), JointKind::General);
        assert_eq!(JointKind::of(&rpy(0.0, 0.0, 0.1), &V3::new(0.0, 0.0, 1.0)), JointKind::General);
    }

    #[test]
    fn axis_angle_is_the_exponential_of_the_skew() {
        // Against I + s K + (1 - c) K^2 and the quaternion of the same rotation.
        for (a, th) in [([0.0, 1.0, 0.0], 0.4f64), ([0.6, -0.48, 0.64], -2.3), ([0.0, 0.0, 1.0], 3.1)] {
            let axis = V3::new(a[0], a[1], a[2]);
            let K = skew(&axis);
            let want = M3::identity() + K * th.sin() + K * K * (1.0 - th.cos());
            let R = axis_angle(&axis, th);
            assert!((R - want).norm() < 1e-15);
            let h = 0.5 * th;
            let q = [h.cos(), h.sin() * a[0], h.sin() * a[1], h.sin() * a[2]];
            assert!((quat_to_rot(&q) - R).norm() < 1e-15);
            assert!((R.transpose() * R - M3::identity()).norm() < 1e-15);
        }
    }

    #[test]
    fn quat_exp_is_the_rotation_by_the_vector() {
        // Rotation by 0.7 rad about z: [cos 0.35, 0, 0, sin 0.35], and R(exp) = Rot(z, 0.7).
        let q = quat_exp(&[0.0, 0.0, 0.7]);
        let want = [0.35f64.cos(), 0.0, 0.0, 0.35f64.sin()];
        assert!(q.iter().zip(&want).all(|(a, b)| (a - b).abs() < 1e-15));
        let r = [0.3, -1.1, 0.4];
        let n = (0.09f64 + 1.21 + 0.16).sqrt();
        let R = axis_angle(&(V3::new(r[0], r[1], r[2]) / n), n);
        assert!((quat_to_rot(&quat_exp(&r)) - R).norm() < 1e-14);
        // Tiny vectors stay unit quaternions.
        let q = quat_exp(&[1e-13, 0.0, 0.0]);
        assert!(((q[0] * q[0] + q[1] * q[1]) - 1.0).abs() < 1e-15 && q[1] > 0.0);
    }

    #[test]
    fn attitude_error_takes_the_shorter_rotation() {
        // q_d = identity: the error of a rotation by a about x is sin(a/2) x, for a in (-pi, pi);
        // q and -q give the same error.
        for a in [0.3, -2.0, 3.0] {
            let q = [(0.5f64 * a).cos(), (0.5f64 * a).sin(), 0.0, 0.0];
            let e = attitude_error(&q, &[1.0, 0.0, 0.0, 0.0]);
            assert!((e[0] - (0.5 * a).sin()).abs() < 1e-15 && e[1] == 0.0 && e[2] == 0.0);
            let minus = attitude_error(&[-q[0], -q[1], -q[2], -q[3]], &[1.0, 0.0, 0.0, 0.0]);
            assert_eq!(e, minus);
        }
    }

    #[test]
    fn quaternion_round_trip() {
        let R = rpy(2.9, -1.2, 0.4);
        let q = rot_to_quat(&R);
        assert!((quat_to_rot(&q) - R).norm() < 1e-14);
        assert!(q[0] >= 0.0);
    }
}
