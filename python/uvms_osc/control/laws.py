"""Task-level control laws: the desired task acceleration ``a_i`` (eqs. 23-28).

A law implements :class:`TaskLaw`. Once per simulation step the simulator calls

1. :meth:`TaskLaw.command` with the task error, its rate and the feedforward
   ``x_ddot_d``, at the state at the *start* of the step, and feeds the returned ``a_i``
   to the controller;
2. :meth:`TaskLaw.advance` with the step and the task's controllable basis (the kept
   eigenvectors of ``Phi_i``, from the controller), so a stateful law can integrate; with a
   smooth rank transition also with the basis vectors' weights (``transition_weights``).

So an internal state (the GSTA's ``v``) is used at its start-of-step value and advanced
by explicit Euler, the same scheme as the plant integration of the paper (ODE1).

Gains are diagonal: give a scalar (the same for every coordinate) or a vector with one
entry per coordinate. A square 2-D array is accepted if it is diagonal.
"""

from __future__ import annotations

import numpy as np

from .. import _core
from .._native import mirrored

__all__ = ["TaskLaw", "PD", "GSTA", "sgn", "sig"]


def _diag_gain(g, name: str) -> np.ndarray:
    a = np.array(g, dtype=float)
    if a.ndim == 2:
        if a.shape[0] != a.shape[1] or np.any(a - np.diag(np.diag(a))):
            raise ValueError(f"{name}: a matrix gain must be square and diagonal")
        a = np.diag(a).copy()
    if a.ndim > 1 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected a finite scalar, vector or diagonal matrix")
    return a


def _check_size(g: np.ndarray, dim: int, name: str):
    if g.ndim == 1 and g.size != dim:
        raise ValueError(f"{name}: has {g.size} entries, the task has dimension {dim}")


def sgn(s: np.ndarray, eps: float) -> np.ndarray:
    """Smooth sign ``tanh(s / eps)`` (the paper's chattering attenuation, Sec. 5)."""
    return np.tanh(s / eps)


def sig(s: np.ndarray, eps: float) -> np.ndarray:
    """``[s]^(1/2) = sqrt(|s|) sgn(s)``, with the smooth ``sgn``."""
    return np.sqrt(np.abs(s)) * sgn(s, eps)


class TaskLaw:
    """Interface of a task law. Subclass it and override :meth:`command`.

    ``command(t, error, error_rate, x_ddot_d) -> a`` returns the desired task
    acceleration (dim,). ``advance(dt, controllable_basis)`` moves internal state one
    step; ``controllable_basis`` is ``(dim, m_i)`` with orthonormal columns (or ``None``
    for "all directions"). ``reset()`` returns to the initial state.
    """

    def reset(self) -> None:
        """Return to the initial state (the simulation calls it before a run)."""
        pass

    def command(self, t: float, error, error_rate, x_ddot_d) -> np.ndarray:
        """The desired task acceleration ``a_i``, (dim,).

        Parameters
        ----------
        t : float
            Time, s.
        error, error_rate : (dim,) arrays
            ``x_tilde_i`` and ``x_tilde_dot_i`` in the task's units (m, rad; m/s, rad/s).
        x_ddot_d : (dim,) array
            The reference's feedforward acceleration ``x_ddot_i^d``.
        """
        raise NotImplementedError

    def advance(self, dt: float, controllable_basis=None, weights=None) -> None:
        """Move the internal state one step of ``dt`` seconds (the default has none).

        ``controllable_basis``: (dim, m_i) orthonormal columns, the directions the controller can
        act on (None: all); ``weights``: (m_i,) in [0, 1], their smooth-transition weights.
        """
        pass

    def parameters(self) -> dict:
        """A JSON-friendly description (for result metadata)."""
        return {"law": type(self).__name__}

    def native_spec(self) -> dict | None:
        """The law as plain data for the native loop (:class:`uvms_osc.Simulator`), or ``None``.

        This is the one protocol between Python objects and the Rust core
        (``docs/design.md``, "The native protocol"): a dict with a ``"kind"`` and floats,
        lists and strings that fully describe the law at its :meth:`reset` state, which the
        core runs with its own mirror of that kind. ``None`` (the default) means "no native
        mirror": the law runs through :func:`uvms_osc.simulate`, which calls
        :meth:`command` and :meth:`advance`.

        Kinds: ``{"kind": "pd", "kp", "kd"}`` and ``{"kind": "gsta", "A", "B", "L",
        "Omega", "eps", "v0"}``; a gain is a float or a list (one entry per coordinate),
        ``v0`` a list or ``None``.

        Mirroring is by exact class: :class:`PD` and :class:`GSTA` return their spec, a
        subclass gets ``None``, because it may override :meth:`command`. A subclass whose
        behaviour is the parent's opts in by defining this method itself, e.g.
        ``def native_spec(self): return super().native_spec()`` (each subclass level opts in
        on its own).
        """
        return None


class PD(TaskLaw):
    """Eq. (23): ``a = x_ddot_d - K_D x_tilde_dot - K_P x_tilde`` (diagonal gains).

    The paper's damping-only joint task is ``PD(kp=0, kd=10)`` with a zero joint-rate
    reference: ``a_3 = -10 theta_dot``.
    """

    def __init__(self, kp, kd):
        self.kp = _diag_gain(kp, "kp")
        self.kd = _diag_gain(kd, "kd")

    def command(self, t, error, error_rate, x_ddot_d):
        """``a = x_ddot_d - kd x_tilde_dot - kp x_tilde`` (eq. 23), (dim,)."""
        _check_size(self.kp, len(error), "kp")
        _check_size(self.kd, len(error), "kd")
        return x_ddot_d - self.kd * error_rate - self.kp * error

    def parameters(self):
        """``{"law": "PD", "kp": [...], "kd": [...]}`` (gains per coordinate, 1/s^2 and 1/s)."""
        return {"law": "PD", "kp": np.atleast_1d(self.kp).tolist(), "kd": np.atleast_1d(self.kd).tolist()}

    def native_spec(self):
        """``{"kind": "pd", "kp", "kd"}`` (see :meth:`TaskLaw.native_spec`)."""
        if not mirrored(self, PD):
            return None
        return {"kind": "pd", "kp": self.kp.tolist(), "kd": self.kd.tolist()}


class GSTA(TaskLaw):
    """Generalized super-twisting algorithm per task coordinate (eqs. 24-28).

        sigma = x_tilde_dot + Omega x_tilde                                  (26)
        a     = -A phi1(sigma) + v + x_ddot_d - Omega x_tilde_dot            (28)
        v_dot = -B phi2(sigma)
        phi1(s) = [s]^(1/2) + L s,   phi2(s) = 1/2 sgn(s) + 3/2 L [s]^(1/2) + L^2 s   (25)

    with ``sgn(s) = tanh(s / eps)`` and ``[s]^(1/2) = sqrt|s| sgn(s)``. ``A``, ``B``,
    ``Omega`` are diagonal (scalar or vector), ``L`` a scalar or vector.

    **Windup (eelume.md pitfall).** When the task loses rank (``m_i < dim``), the
    directions outside its controllable basis ``U_k`` receive no force (``Lambda_i`` is
    zero there), so integrating ``v`` along them only winds it up. :meth:`advance`
    therefore integrates ``v += dt * P v_dot`` with ``P = U_k U_k^T``: ``v`` is frozen at
    its last value in the uncontrollable directions (kept, not reset, so tracking resumes
    from where it was if the direction becomes controllable again). The frozen directions
    of the last step are :attr:`frozen_directions`. With a smooth rank transition the
    controller weights each basis vector by ``h_k`` in ``Lambda_i``, and the same weights
    apply here: ``v += dt U_k diag(h_k) U_k^T v_dot``, so a direction fading out of the task
    is frozen as gradually as it loses force.

    Attributes after :meth:`command`: :attr:`sigma` (sliding variable), :attr:`v`
    (integrator state, before the step's advance), :attr:`v_dot`.
    """

    def __init__(self, A=1.0, B=1.0, L=1.0, Omega=1.0, eps=0.01, v0=None):
        self.A = _diag_gain(A, "A")
        self.B = _diag_gain(B, "B")
        self.L = _diag_gain(L, "L")
        self.Omega = _diag_gain(Omega, "Omega")
        if not eps > 0.0:
            raise ValueError("eps: must be positive")
        self.eps = float(eps)
        self._v0 = None if v0 is None else np.array(v0, dtype=float).reshape(-1)
        self.reset()

    def reset(self):
        """Back to ``v = v0`` (None: zeros on the first command); clears ``sigma``, ``v_dot``."""
        self.v = None if self._v0 is None else self._v0.copy()
        self.sigma = None
        self.v_dot = None
        self._frozen = None

    def _ensure_state(self, dim):
        self._check_dim(dim)
        if self.v is None:
            self.v = np.zeros(dim)

    def _check_dim(self, dim):
        """Raise ValueError if the state or a gain does not fit a task of dimension ``dim``."""
        if self.v is not None and self.v.size != dim:
            raise ValueError(f"GSTA: state has {self.v.size} entries, the task has dimension {dim}")
        for g, name in ((self.A, "A"), (self.B, "B"), (self.L, "L"), (self.Omega, "Omega")):
            _check_size(g, dim, name)

    def phi1(self, s):
        """``phi1(s) = [s]^(1/2) + L s`` (eq. 25), elementwise."""
        return sig(s, self.eps) + self.L * s

    def phi2(self, s):
        """``phi2(s) = 1/2 sgn(s) + 3/2 L [s]^(1/2) + L^2 s`` (eq. 25), elementwise."""
        return 0.5 * sgn(s, self.eps) + 1.5 * self.L * sig(s, self.eps) + self.L * self.L * s

    def command(self, t, error, error_rate, x_ddot_d):
        """``a = -A phi1(sigma) + v + x_ddot_d - Omega x_tilde_dot`` (eqs. 26, 28), (dim,).

        Also sets :attr:`sigma` and :attr:`v_dot` (``-B phi2(sigma)``); arguments as for
        :meth:`TaskLaw.command`.
        """
        error = np.asarray(error, dtype=float)
        error_rate = np.asarray(error_rate, dtype=float)
        self._ensure_state(error.size)
        s = error_rate + self.Omega * error  # (26)
        self.sigma = s
        # phi1, phi2 of (25) with the smooth sign evaluated once (same values as phi1()/phi2())
        sg = np.tanh(s / self.eps)
        sq = np.sqrt(np.abs(s)) * sg
        phi1 = sq + self.L * s
        phi2 = 0.5 * sg + 1.5 * self.L * sq + self.L * self.L * s
        self.v_dot = -self.B * phi2  # (28), integrator
        x_ddot_r = x_ddot_d - self.Omega * error_rate
        return -self.A * phi1 + self.v + x_ddot_r  # (28)

    def advance(self, dt, controllable_basis=None, weights=None):
        """``v += dt U diag(w) U^T v_dot`` over the controllable basis ``U`` (dim, m_i) and its
        weights ``w`` (m_i,); ``v`` is frozen in the other directions (the windup rule above).
        ``controllable_basis=None`` integrates every direction. Call after :meth:`command`.
        """
        if self.v_dot is None:
            raise RuntimeError("GSTA.advance called before command")
        assert self.v is not None  # command set it with v_dot
        if controllable_basis is None:
            self.v = self.v + dt * self.v_dot
            self._frozen = np.zeros((self.v.size, 0))
            return
        U = np.asarray(controllable_basis, dtype=float).reshape(self.v.size, -1)
        c = np.dot(self.v_dot, U)  # U^T v_dot
        if weights is not None:
            c = np.asarray(weights, dtype=float).reshape(U.shape[1]) * c
        self.v = self.v + dt * np.dot(U, c)  # v += dt P v_dot, P = U diag(w) U^T (w = 1: U U^T)
        self._frozen = U

    @property
    def frozen_directions(self) -> np.ndarray:
        """``(dim, dim - m_i)`` orthonormal basis of the directions frozen at the last step."""
        if self._frozen is None:
            dim = 0 if self.v is None else self.v.size
            return np.zeros((dim, 0))
        U = self._frozen
        dim = U.shape[0]
        if U.shape[1] == dim:
            return np.zeros((dim, 0))
        if U.shape[1] == 0:
            return np.eye(dim)
        w, V = np.linalg.eigh(np.eye(dim) - U @ U.T)
        return V[:, w > 0.5]

    def parameters(self):
        """The gains per coordinate, ``eps`` and the windup rule, JSON-friendly."""
        return {
            "law": "GSTA",
            "A": np.atleast_1d(self.A).tolist(),
            "B": np.atleast_1d(self.B).tolist(),
            "L": np.atleast_1d(self.L).tolist(),
            "Omega": np.atleast_1d(self.Omega).tolist(),
            "eps": self.eps,
            "windup": "v frozen outside the controllable basis (v += dt U U^T v_dot)",
        }

    def native_spec(self):
        """``{"kind": "gsta", "A", "B", "L", "Omega", "eps", "v0"}`` (see
        :meth:`TaskLaw.native_spec`); the native loop starts from ``v0`` (zeros if ``None``)."""
        if not mirrored(self, GSTA):
            return None
        return {
            "kind": "gsta",
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "L": self.L.tolist(),
            "Omega": self.Omega.tolist(),
            "eps": self.eps,
            "v0": None if self._v0 is None else self._v0.tolist(),
        }


# --------------------------------------------------------------------------------------
# stacked built-in laws (the per-step work of uvms_osc.simulate)
# --------------------------------------------------------------------------------------
def _stack(gains, dims) -> np.ndarray:
    """Per-coordinate values of diagonal gains (scalars broadcast), concatenated."""
    out = np.empty(sum(dims))
    start = 0
    for g, d in zip(gains, dims):
        out[start : start + d] = g
        start += d
    return out


_F64 = np.dtype(np.float64)


class _PDStack:
    """Built-in :class:`PD` laws of several tasks as one set of coordinates.

    :meth:`command` is :meth:`PD.command` of every law at once, run natively
    (:class:`uvms_osc._core.PDKernel`, the native ``Simulator``'s PD, the same operations in
    the same order as :meth:`PD.command`, so the same numbers). It reads the stacked error,
    error rate and feedforward from the caller's ``row`` and writes the acceleration there;
    ``offsets`` are the starts of those four blocks.
    """

    def __init__(self, laws, dims, row, offsets):
        for law, d in zip(laws, dims):
            _check_size(law.kp, d, "kp")
            _check_size(law.kd, d, "kd")
        kp = _stack([law.kp for law in laws], dims)
        kd = _stack([law.kd for law in laws], dims)
        self.kernel = _core.PDKernel(row, tuple(offsets), kp.tolist(), kd.tolist())
        self.command = self.kernel.command


class _GSTAStack:
    """Built-in :class:`GSTA` laws of several tasks as one set of coordinates.

    :meth:`command` and :meth:`advance_native` run :meth:`GSTA.command` and
    :meth:`GSTA.advance` of every law at once in one native call each
    (:class:`uvms_osc._core.GSTAKernel`, the loops of the native ``Simulator``'s GSTA). The
    numbers stay in Python arrays: the error, error rate, feedforward, acceleration, ``sigma``
    and the integrator state ``v`` are blocks of the caller's ``row`` (``offsets`` their
    starts; ``v`` before the step's advance is what the caller records), ``v_dot`` is this
    stack's array. :meth:`advance_native` reads the bases, weights and ranks from the Rust
    controller's ``ControlFactors``; :meth:`advance` takes them as arrays from any other
    controller and runs :meth:`GSTA.advance`'s NumPy operations. :meth:`finish` hands each law
    its own copies of ``v``, ``sigma`` and ``v_dot`` and its last controllable basis, as if it
    had run alone.
    """

    def __init__(self, laws, dims, tasks, row, offsets):
        self.laws, self.dims = list(laws), list(dims)
        for law, d in zip(self.laws, self.dims):
            law._check_dim(d)
        n = sum(self.dims)
        s0, v0 = offsets[4], offsets[5]
        self.sigma, self.v, self.v_dot = row[s0 : s0 + n], row[v0 : v0 + n], np.zeros(n)
        self._parts = []
        start = 0
        for i, law, d in zip(tasks, self.laws, self.dims):
            sl = slice(start, start + d)
            self.v[sl] = np.zeros(d) if law.v is None else law.v
            self._parts.append((i, d, self.v[sl], self.v_dot[sl]))
            start += d
        self._frozen: list[np.ndarray | None] = [None] * len(self.laws)
        A, B, L, Omega = (
            _stack([getattr(law, g) for law in self.laws], dims).tolist() for g in ("A", "B", "L", "Omega")
        )
        eps = _stack([law.eps for law in self.laws], dims).tolist()
        self.kernel = _core.GSTAKernel(
            row, tuple(offsets), self.v_dot, A, B, L, Omega, eps, [int(i) for i in tasks], self.dims
        )
        self.command = self.kernel.command
        self.advance_native = self.kernel.advance

    def advance(self, dt, bases, weights=None, held_ranks=None):
        """``v += dt U diag(w) U^T v_dot`` per law, ``U = bases[task]`` (``GSTA.advance``);
        ``weights`` per task (smooth transition) or None; ``held_ranks`` (per task) holds the
        integrators with zero weights (the anti-windup)."""
        for j, (i, d, v, v_dot) in enumerate(self._parts):
            U = bases[i]
            if U is None:
                np.add(v, dt * v_dot, v)
                self._frozen[j] = np.zeros((d, 0))
                continue
            if not (type(U) is np.ndarray and U.dtype is _F64 and U.ndim == 2 and U.shape[0] == d):
                U = np.asarray(U, dtype=float).reshape(d, -1)
            c = np.dot(v_dot, U)  # U^T v_dot, as GSTA.advance
            if held_ranks is not None:
                c = np.zeros(held_ranks[i]).reshape(U.shape[1]) * c
            elif weights is not None:
                c = np.asarray(weights[i], dtype=float).reshape(U.shape[1]) * c
            p = np.dot(U, c)
            np.multiply(dt, p, p)
            np.add(v, p, v)
            self._frozen[j] = U

    def finish(self, bases=None):
        """Give every law its state after the run: ``v``, ``sigma`` and ``v_dot`` of its last
        step (copies) and the controllable basis of its last advance (``bases``, the last
        step's per-task bases, after :meth:`advance_native`)."""
        if bases is not None:
            self._frozen = [bases[i] for i, *_ in self._parts]
        start = 0
        for law, d, frozen in zip(self.laws, self.dims, self._frozen):
            sl = slice(start, start + d)
            law.v, law.sigma, law.v_dot = self.v[sl].copy(), self.sigma[sl].copy(), self.v_dot[sl].copy()
            law._frozen = frozen
            start += d
