//! Small dense kernels on column-major slices, for the task-space products of the controller
//! (sizes 3..14). Every kernel takes its shapes once, checks them once, and then runs through
//! exact chunks (no index is checked inside the loops). They skip exact zeros of the right
//! operand, which makes the structurally sparse task Jacobians (a base task touches 6 columns,
//! the joint task one per row) cheap, and they never allocate. Skipping an exact zero term
//! leaves every finite sum bitwise the same (adding `±0` to a nonzero partial sum is exact, and
//! a sum that starts at `+0` cannot become `-0`).
use std::ops::Range;

/// `out = alpha a[:, ks] b[ks, :] + beta out`: `a` is `m x _` (leading dimension m), `b` has
/// leading dimension `ldb` and `n` columns, `out` is `m x n`; only the rows `ks` of `b` (and
/// the columns `ks` of `a`) take part, the others being known zeros of `b`.
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn gemm(
    out: &mut [f64],
    m: usize,
    n: usize,
    alpha: f64,
    a: &[f64],
    b: &[f64],
    ldb: usize,
    ks: Range<usize>,
    beta: f64,
) {
    assert!(
        out.len() == m * n && ks.end <= ldb && b.len() >= ldb * n && a.len() >= m * ks.end,
        "gemm: shapes"
    );
    if m == 0 || n == 0 {
        return;
    }
    for (oc, bc) in out.chunks_exact_mut(m).zip(b.chunks_exact(ldb)) {
        scale(oc, beta);
        let bk = &bc[ks.clone()];
        axpy_cols(oc, a, m, 0, ks.start, bk.len(), |t| alpha * bk[t]);
    }
}

/// `out = beta out`, with `beta = 0` writing exact zeros.
#[inline]
fn scale(out: &mut [f64], beta: f64) {
    if beta == 0.0 {
        out.fill(0.0);
    } else if beta != 1.0 {
        out.iter_mut().for_each(|x| *x *= beta);
    }
}

/// `y += s x` over the common length.
#[inline]
pub fn axpy(y: &mut [f64], s: f64, x: &[f64]) {
    for (o, &v) in y.iter_mut().zip(x) {
        *o += s * v;
    }
}

/// `o += sum_t s(t) a[r0.., p0 + t]` for `t = 0..count` in order: `a` is column-major with
/// leading dimension `lda`, `o` covers its rows `r0..r0 + o.len()`. Four columns go through `o`
/// in one pass (`o[r] = ((o[r] + s_0 x_0[r]) + s_1 x_1[r]) + ...`), which is the arithmetic of
/// one [`axpy`] per column, in order, with a quarter of the loads and stores of `o` and of the
/// loop control; a group of four zero coefficients is skipped (a single zero term adds `±0`,
/// which changes no sum).
#[inline(always)]
pub fn axpy_cols(
    o: &mut [f64],
    a: &[f64],
    lda: usize,
    r0: usize,
    p0: usize,
    count: usize,
    s: impl Fn(usize) -> f64,
) {
    let n = o.len();
    if count == 0 || n == 0 {
        return;
    }
    assert!(lda * (p0 + count - 1) + r0 + n <= a.len(), "axpy_cols: shapes");
    let mut t = 0;
    while t + 4 <= count {
        let c = [s(t), s(t + 1), s(t + 2), s(t + 3)];
        if c != [0.0; 4] {
            // SAFETY: the columns p0 + t .. p0 + t + 4 are within the bound asserted above.
            unsafe { fused::<4>(o, a, lda, lda * (p0 + t) + r0, &c) };
        }
        t += 4;
    }
    let rest = count - t;
    if rest == 0 {
        return;
    }
    let c = [s(t), if rest > 1 { s(t + 1) } else { 0.0 }, if rest > 2 { s(t + 2) } else { 0.0 }, 0.0];
    // SAFETY: as above, for the rest < 4 remaining columns.
    unsafe {
        match rest {
            1 => fused::<1>(o, a, lda, lda * (p0 + t) + r0, &c),
            2 => fused::<2>(o, a, lda, lda * (p0 + t) + r0, &c),
            _ => fused::<3>(o, a, lda, lda * (p0 + t) + r0, &c),
        }
    }
}

/// `o[r] += c_0 a[base + r]; o[r] += c_1 a[base + lda + r]; ...` for the first `K` columns.
///
/// # Safety
/// `base + lda (K - 1) + o.len() <= a.len()`.
#[inline(always)]
unsafe fn fused<const K: usize>(o: &mut [f64], a: &[f64], lda: usize, base: usize, c: &[f64; 4]) {
    for r in 0..o.len() {
        let mut v = *o.get_unchecked(r);
        for t in 0..K {
            v += c[t] * *a.get_unchecked(base + lda * t + r);
        }
        *o.get_unchecked_mut(r) = v;
    }
}

/// `sum_k x[k] y[k]`, in order, starting from `+0`.
#[inline]
pub fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut s = 0.0;
    for (&a, &b) in x.iter().zip(y) {
        s += a * b;
    }
    s
}

/// `out += alpha a b^T` where the result is known to be symmetric, `a` and `b` both `m x k`
/// (`b` with leading dimension `ldb`): only the upper triangle is computed (row by row of
/// `b`, gathered), then mirrored (half the multiply-adds of [`gemm`]).
#[inline]
pub fn gemm_sym_update(out: &mut [f64], m: usize, k: usize, alpha: f64, a: &[f64], b: &[f64], ldb: usize) {
    assert!(
        out.len() == m * m && a.len() >= m * k && ldb >= m && b.len() >= ldb * k.saturating_sub(1) + m,
        "gemm_sym_update: shapes"
    );
    if m == 0 || k == 0 {
        return;
    }
    for (j, oc) in out.chunks_exact_mut(m).enumerate() {
        // b^T[p, j] = b[j, p]
        let bj = &b[j..];
        axpy_cols(&mut oc[..=j], a, m, 0, 0, k, |p| alpha * bj[ldb * p]);
    }
    mirror_upper(out, m);
}

/// Copies the upper triangle of the `m x m` column-major `out` onto its lower triangle.
#[inline]
pub fn mirror_upper(out: &mut [f64], m: usize) {
    assert!(out.len() == m * m, "mirror_upper: shape");
    for j in 0..m {
        for i in (j + 1)..m {
            // SAFETY: i, j < m and out.len() = m * m.
            unsafe { *out.get_unchecked_mut(i + j * m) = *out.get_unchecked(j + i * m) };
        }
    }
}

/// The upper triangle (with the diagonal) of `out = a[ks, :]^T b[ks, :]` (`m x m`), by column
/// dots over the rows `ks` (the others being known zeros of `a`); the strict lower triangle is
/// left as it is (for a result known to be symmetric whose reader takes the upper triangle,
/// as [`super::eigen::symmetric_eigen`] does). `a` and `b` are `_ x m` with leading dimension
/// `ld`.
#[inline]
pub fn gemm_tn_upper(out: &mut [f64], m: usize, a: &[f64], b: &[f64], ld: usize, ks: Range<usize>) {
    assert!(
        out.len() == m * m && ks.end <= ld && a.len() >= ld * m && b.len() >= ld * m,
        "gemm_tn_upper: shapes"
    );
    for ((j, bc), oc) in b.chunks_exact(ld).take(m).enumerate().zip(out.chunks_exact_mut(m)) {
        let bc = &bc[ks.clone()];
        for (o, ac) in oc[..=j].iter_mut().zip(a.chunks_exact(ld)) {
            *o = dot(&ac[ks.clone()], bc);
        }
    }
}

/// `y = alpha a x + beta y`, `a` is `m x k` (`m = y.len()`), `x` has at least `k` entries.
#[inline]
pub fn gemv(y: &mut [f64], alpha: f64, a: &[f64], x: &[f64], beta: f64) {
    let m = y.len();
    scale(y, beta);
    if m == 0 {
        return;
    }
    assert!(a.len() % m == 0 && x.len() >= a.len() / m, "gemv: shapes");
    let x = &x[..a.len() / m];
    axpy_cols(y, a, m, 0, 0, x.len(), |c| alpha * x[c]);
}

/// `y += alpha a[ks, :]^T x[ks]`, `a` is `_ x y.len()` with leading dimension `ld`: each
/// `y[k]` accumulates its terms `(alpha x[p]) a[p, k]` in order of `p` (the arithmetic of
/// [`gemv`] on the transpose, term by term).
#[inline]
pub fn gemv_t_acc(y: &mut [f64], alpha: f64, a: &[f64], ld: usize, x: &[f64], ks: Range<usize>) {
    assert!(ks.end <= ld && x.len() >= ks.end && a.len() >= ld * y.len(), "gemv_t_acc: shapes");
    let x = &x[ks.clone()];
    for (o, ac) in y.iter_mut().zip(a.chunks_exact(ld)) {
        let mut s = *o;
        for (&v, &xv) in ac[ks.clone()].iter().zip(x) {
            s += (alpha * xv) * v;
        }
        *o = s;
    }
}
