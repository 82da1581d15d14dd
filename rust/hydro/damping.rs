//! Damping wrenches `D(nu) nu` of one link, at its origin in link axes (eelume.md, "Damping,
//! per link"; api.md damping forms).
use crate::error::{Error, Result};
use crate::spatial::{Xform, M6, V6};
use crate::spec::DampingSpec;

/// A body rigidly attached to a link (api.md, `attached`): its damping at its own frame `F`,
/// placed by `X_LF` in the link. Its wrench on the link is `X^T d(X nu)`: the frame's own
/// velocity `X nu`, its damping there, and the wrench moved back to the link origin. This
/// is exact for any damping form, where one diagonal at the link origin is not
/// (docs/urdf.md, fixed joints).
#[derive(Clone, Debug)]
pub struct Attached {
    pub X_LF: Xform,
    pub damping: Damping,
}

/// `sum_k X_k^T d_k(X_k nu)`: the damping wrenches of a link's attached bodies, at the link
/// origin in link axes, for the link's body velocity `nu`. A separate function, so that the
/// damping sum of the algorithms adds it only for links that have attached bodies (and the
/// arithmetic of every other link stays as it was, bit for bit).
///
/// Its derivative in `nu`, for an implicit integrator, is `sum_k X_k^T (d d_k / d v)(X_k nu)
/// X_k`: the attached damping's own Jacobian, moved by the same congruence.
#[inline]
pub fn attached_wrench(attached: &[Attached], nu: &V6) -> V6 {
    let mut f = V6::zeros();
    for a in attached {
        let v = a.X_LF.motion_to_child(nu);
        f += a.X_LF.force_to_parent(&a.damping.wrench(&v));
    }
    f
}

/// `sum_k X_k^T K_k(X_k nu) X_k`: the derivative of [`attached_wrench`] in `nu`, with
/// `X_k` the 6 x 6 motion transform to the body's frame and `K_k` its damping's
/// [`Damping::derivative`] (symmetric positive semidefinite, so the sum is too).
pub fn attached_derivative(attached: &[Attached], nu: &V6) -> M6 {
    let mut K = M6::zeros();
    for a in attached {
        let X = M6::from_fn(|r, c| {
            a.X_LF.motion_to_child(&V6::from_fn(|i, _| if i == c { 1.0 } else { 0.0 }))[r]
        });
        K += X.transpose() * a.damping.derivative(&(X * nu)) * X;
    }
    K
}

#[derive(Clone, Debug)]
pub enum Damping {
    SlenderCylinder {
        /// `1/2 rho pi r^2 C_d1` (surge, quadratic).
        k_u: f64,
        /// `1/2 rho pi l r^4 C_d4` (roll, quadratic).
        k_p: f64,
        /// `rho r C_dC` (crossflow).
        k_c: f64,
        /// Intervals `N` of the composite trapezoidal rule over the physical length `[0, l]`
        /// (nodes `x_k = k h`, `h = l / N`, weights `h`, halved at both ends).
        segments: usize,
        /// `rho r l C_dL` (linear).
        k_l: f64,
        beta: f64,
        /// `gamma r^2`.
        gamma_r2: f64,
        length: f64,
    },
    Diagonal {
        linear: V6,
        quadratic: V6,
    },
}

fn nonneg(x: f64, path: &str, key: &str) -> Result<f64> {
    if x < 0.0 {
        return Err(Error::model(format!("{path}.{key}"), format!("must be nonnegative, got {x}")));
    }
    Ok(x)
}

impl Damping {
    pub fn new(d: &DampingSpec, rho: f64, path: &str) -> Result<Damping> {
        use std::f64::consts::PI;
        Ok(match d {
            DampingSpec::SlenderCylinder {
                radius,
                length,
                c_d1,
                c_d4,
                c_dc,
                c_dl,
                beta,
                gamma,
                segments,
            } => {
                let (r, l) = (*radius, *length);
                if !(r > 0.0) {
                    return Err(Error::model(format!("{path}.radius"), "must be positive"));
                }
                if !(l > 0.0) {
                    return Err(Error::model(format!("{path}.length"), "must be positive"));
                }
                Damping::SlenderCylinder {
                    k_u: 0.5 * rho * PI * r * r * nonneg(*c_d1, path, "C_d1")?,
                    k_p: 0.5 * rho * PI * l * r.powi(4) * nonneg(*c_d4, path, "C_d4")?,
                    k_c: rho * r * nonneg(*c_dc, path, "C_dC")?,
                    segments: *segments,
                    k_l: rho * r * l * nonneg(*c_dl, path, "C_dL")?,
                    beta: nonneg(*beta, path, "beta")?,
                    gamma_r2: nonneg(*gamma, path, "gamma")? * r * r,
                    length: l,
                }
            }
            DampingSpec::Diagonal { linear, quadratic } => {
                for k in 0..6 {
                    nonneg(linear[k], path, &format!("linear[{k}]"))?;
                    nonneg(quadratic[k], path, &format!("quadratic[{k}]"))?;
                }
                Damping::Diagonal {
                    linear: V6::from_column_slice(linear),
                    quadratic: V6::from_column_slice(quadratic),
                }
            }
        })
    }

    /// `D(nu) nu` for the link's body velocity `nu = [u v w p q r]` at its origin.
    #[inline]
    pub fn wrench(&self, nu: &V6) -> V6 {
        match self {
            Damping::SlenderCylinder { k_u, k_p, k_c, segments, k_l, beta, gamma_r2, length } => {
                let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
                let l = *length;
                // Crossflow, integrated along x in [0, l]: local sway v_x = v + x r, heave
                // w_x = w - x q, speed c(x) = |(v_x, w_x)|. The four integrals are linear in
                // (v_x, w_x) given c, so the trapezoid sums of c, c x and c x^2 are all it takes:
                //   int c v_x = v S0 + r S1,  int c w_x = w S0 - q S1,
                //   -int c x w_x = q S2 - w S1,  int c x v_x = v S1 + r S2,
                // the same composite trapezoidal rule (same nodes and weights) as the
                // reference's four sums, with 4 multiplications a node instead of 10.
                let n = *segments;
                let h = l / n as f64;
                let speed = |x: f64| {
                    let (vy, vz) = (v + x * r, w - x * q);
                    (vy * vy + vz * vz).sqrt()
                };
                // The end nodes x = 0 and x = l carry half the weight.
                let (c0, cl) = (0.5 * speed(0.0), 0.5 * speed(l));
                let (mut s0, mut s1, mut s2) = (c0 + cl, cl * l, cl * l * l);
                // Interior nodes two at a time: the two speeds are independent (one SIMD
                // square root), the sums still take the nodes in order k = 1, 2, ...
                let mut add = |c: f64, x: f64| {
                    let cx = c * x;
                    s0 += c;
                    s1 += cx;
                    s2 += cx * x;
                };
                let mut k = 1;
                while k + 1 < n {
                    let (xa, xb) = (k as f64 * h, (k + 1) as f64 * h);
                    let (ca, cb) = (speed(xa), speed(xb));
                    add(ca, xa);
                    add(cb, xb);
                    k += 2;
                }
                if k < n {
                    let x = k as f64 * h;
                    add(speed(x), x);
                }
                let (s0, s1, s2) = (s0 * h, s1 * h, s2 * h);
                let (fy, fz, mq, mr) = (v * s0 + r * s1, w * s0 - q * s1, q * s2 - w * s1, v * s1 + r * s2);
                V6::new(
                    k_u * u.abs() * u + k_l * beta * u,
                    k_c * fy + k_l * (v + 0.5 * l * r),
                    k_c * fz + k_l * (w - 0.5 * l * q),
                    k_p * p.abs() * p + k_l * gamma_r2 * p,
                    k_c * mq + k_l * (-0.5 * l * w + l * l * q / 3.0),
                    k_c * mr + k_l * (0.5 * l * v + l * l * r / 3.0),
                )
            }
            Damping::Diagonal { linear, quadratic } => {
                V6::from_fn(|i, _| linear[i] * nu[i] + quadratic[i] * nu[i].abs() * nu[i])
            }
        }
    }

    /// `K = d(D(nu) nu)/d nu` (6 x 6, link axes), the derivative of [`Damping::wrench`] with
    /// respect to the link body velocity, for the linearly implicit step (design.md,
    /// "Integration"). Every form here is the gradient of a dissipation potential, so `K` is
    /// symmetric positive semidefinite: `d(|x| x)/dx = 2 |x|`; the crossflow strip force
    /// `c(x) u(x)`, `u = (v + x r, w - x q)`, `c = |u|`, has `d(c u)/du = c I + u u^T / c`
    /// (taken as `c I = 0` where `c = 0`), carried by `B(x)^T (.) B(x)` on the same trapezoid
    /// nodes and weights as the wrench; the linear part is its constant symmetric matrix.
    pub fn derivative(&self, nu: &V6) -> M6 {
        match self {
            Damping::SlenderCylinder { k_u, k_p, k_c, segments, k_l, beta, gamma_r2, length } => {
                let (u, v, w, p, q, r) = (nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]);
                let l = *length;
                let n = *segments;
                let h = l / n as f64;
                // Weighted sums of G = c I + u u^T / c (g11, g12, g22) and of x G, x^2 G over
                // the nodes (a[p][.]: the sums weighted by x^p).
                let mut a = [[0.0f64; 3]; 3];
                for k in 0..=n {
                    let x = k as f64 * h;
                    let wt = if k == 0 || k == n { 0.5 * h } else { h };
                    let (vy, vz) = (v + x * r, w - x * q);
                    let c2 = vy * vy + vz * vz;
                    if !(c2 > 0.0) {
                        continue;
                    }
                    let c = c2.sqrt();
                    let wc = wt / c; // weight / c
                    let g = [wc * (c2 + vy * vy), wc * (vy * vz), wc * (c2 + vz * vz)];
                    let (wx, wxx) = (x, x * x);
                    for j in 0..3 {
                        a[0][j] += g[j];
                        a[1][j] += wx * g[j];
                        a[2][j] += wxx * g[j];
                    }
                }
                let [a0, a1, a2] = a.map(|t| t.map(|x| k_c * x));
                let mut K = M6::zeros();
                // Indices (1, 2, 4, 5) = (v, w, q, r); B = [[1, 0, 0, x], [0, 1, -x, 0]].
                let put = |K: &mut M6, i: usize, j: usize, x: f64| {
                    K[(i, j)] += x;
                    if i != j {
                        K[(j, i)] += x;
                    }
                };
                put(&mut K, 1, 1, a0[0]);
                put(&mut K, 1, 2, a0[1]);
                put(&mut K, 2, 2, a0[2]);
                put(&mut K, 1, 4, -a1[1]);
                put(&mut K, 1, 5, a1[0]);
                put(&mut K, 2, 4, -a1[2]);
                put(&mut K, 2, 5, a1[1]);
                put(&mut K, 4, 4, a2[2]);
                put(&mut K, 4, 5, -a2[1]);
                put(&mut K, 5, 5, a2[0]);
                // Surge and roll (quadratic plus linear), then the linear sway/heave block.
                K[(0, 0)] += 2.0 * k_u * u.abs() + k_l * beta;
                K[(3, 3)] += 2.0 * k_p * p.abs() + k_l * gamma_r2;
                put(&mut K, 1, 1, *k_l);
                put(&mut K, 2, 2, *k_l);
                put(&mut K, 1, 5, 0.5 * k_l * l);
                put(&mut K, 2, 4, -0.5 * k_l * l);
                put(&mut K, 4, 4, k_l * l * l / 3.0);
                put(&mut K, 5, 5, k_l * l * l / 3.0);
                K
            }
            Damping::Diagonal { linear, quadratic } => {
                M6::from_diagonal(&V6::from_fn(|i, _| linear[i] + 2.0 * quadratic[i] * nu[i].abs()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The four crossflow sums written out node by node, as the reference does.
    fn direct(k_c: f64, l: f64, n: usize, nu: &V6) -> [f64; 4] {
        let (v, w, q, r) = (nu[1], nu[2], nu[4], nu[5]);
        let h = l / n as f64;
        let mut out = [0.0; 4];
        for k in 0..=n {
            let x = k as f64 * h;
            let wt = if k == 0 || k == n { 0.5 * h } else { h };
            let (vy, vz) = (v + x * r, w - x * q);
            let s = (vy * vy + vz * vz).sqrt() * wt;
            out[0] += s * vy;
            out[1] += s * vz;
            out[2] -= s * x * vz;
            out[3] += s * x * vy;
        }
        out.map(|x| k_c * x)
    }

    /// `derivative` against central differences of `wrench`, both forms, at velocities
    /// where every strip speed is nonzero (the wrench is smooth there).
    #[test]
    fn derivative_is_the_jacobian_of_the_wrench() {
        let forms = [
            DampingSpec::SlenderCylinder {
                radius: 0.1,
                length: 0.7,
                c_d1: 0.2,
                c_d4: 0.3,
                c_dc: 1.1,
                c_dl: 0.05,
                beta: 0.4,
                gamma: 0.6,
                segments: 10,
            },
            DampingSpec::Diagonal {
                linear: [1.0, 2.0, 3.0, 0.1, 0.2, 0.3],
                quadratic: [4.0, 5.0, 6.0, 0.4, 0.5, 0.6],
            },
        ];
        for spec in &forms {
            let d = Damping::new(spec, 1025.0, "links[1].damping").unwrap();
            for nu in [V6::new(0.3, -0.2, 0.4, 0.1, 0.5, -0.6), V6::new(-1.0, 0.35, 0.1, -0.2, 0.05, -1.0)] {
                let K = d.derivative(&nu);
                let h = 1e-6;
                for j in 0..6 {
                    let mut p = nu;
                    let mut m = nu;
                    p[j] += h;
                    m[j] -= h;
                    let col = (d.wrench(&p) - d.wrench(&m)) / (2.0 * h);
                    for i in 0..6 {
                        let scale = K.amax().max(1.0);
                        assert!(
                            (K[(i, j)] - col[i]).abs() <= 1e-6 * scale,
                            "K[{i},{j}] = {} vs {}",
                            K[(i, j)],
                            col[i]
                        );
                    }
                }
                assert!((K - K.transpose()).amax() <= 1e-15 * K.amax());
            }
        }
    }

    #[test]
    fn crossflow_moments_are_the_trapezoid_sums() {
        let spec = DampingSpec::SlenderCylinder {
            radius: 0.1,
            length: 0.7,
            c_d1: 0.0,
            c_d4: 0.0,
            c_dc: 1.1,
            c_dl: 0.0,
            beta: 0.0,
            gamma: 0.0,
            segments: 10,
        };
        let d = Damping::new(&spec, 1025.0, "links[1].damping").unwrap();
        let k_c = 1025.0 * 0.1 * 1.1;
        // Includes velocities whose strip speed changes sign along the link (cancellation).
        for (i, nu) in [
            V6::new(0.3, -0.2, 0.4, 0.1, 0.5, -0.6),
            V6::new(0.0, 0.35, 0.0, 0.0, 0.0, -1.0),
            V6::new(0.0, 0.0, -0.2, 0.0, -0.57, 0.0),
            V6::new(1.0, 1e-3, -2e-3, 0.0, 1e-2, 3e-2),
        ]
        .iter()
        .enumerate()
        {
            let got = d.wrench(nu);
            let want = direct(k_c, 0.7, 10, nu);
            let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for (g, x) in [got[1], got[2], got[4], got[5]].iter().zip(want) {
                assert!((g - x).abs() <= 1e-14 * scale, "case {i}: {g} vs {x}");
            }
        }
    }

    /// `attached_wrench` against the 6x6 motion transform written out, `X^T d(X nu)`.
    #[test]
    fn attached_wrench_is_the_congruence_of_the_frame_damping() {
        use crate::spatial::{rpy, V3};
        use nalgebra::Matrix6;
        let spec = DampingSpec::Diagonal {
            linear: [1.0, 2.0, 3.0, 0.4, 0.5, 0.6],
            quadratic: [10.0, 20.0, 30.0, 4.0, 5.0, 6.0],
        };
        let d = Damping::new(&spec, 1000.0, "d").unwrap();
        let (R, p) = (rpy(0.3, -0.5, 1.1), V3::new(0.9, -0.2, 0.4));
        let a = Attached { X_LF: Xform::new(R, p), damping: d.clone() };
        let S = p.cross_matrix();
        let mut X = Matrix6::<f64>::zeros();
        X.fixed_view_mut::<3, 3>(0, 0).copy_from(&R.transpose());
        X.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-R.transpose() * S));
        X.fixed_view_mut::<3, 3>(3, 3).copy_from(&R.transpose());
        for nu in [V6::new(0.3, -0.2, 0.4, 0.1, 0.5, -0.6), V6::new(-1.0, 0.0, 0.2, 0.0, -0.3, 0.0)] {
            let want = X.transpose() * d.wrench(&(X * nu));
            let got = attached_wrench(std::slice::from_ref(&a), &nu);
            assert!((got - want).amax() <= 1e-13 * want.amax().max(1.0), "{got} vs {want}");
        }
        // At the origin with the same axes it is the damping itself.
        let at_origin = Attached { X_LF: Xform::default(), damping: d.clone() };
        let nu = V6::new(0.3, -0.2, 0.4, 0.1, 0.5, -0.6);
        assert_eq!(attached_wrench(&[at_origin], &nu), d.wrench(&nu));
    }
}
