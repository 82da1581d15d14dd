"""Per-link inertia, damping and restoring wrenches: pure functions of one link.

Every wrench here is at the link-frame origin, in link coordinates, linear first, and is a
term of the *left-hand side* of the seed's eq. (1b). The generalized forces follow by the
link's body-Jacobian transpose (``model.py``).
"""

from __future__ import annotations

import numpy as np

from .spatial import skew

__all__ = [
    "rigid_body_inertia",
    "kirchhoff_coriolis",
    "froude_krylov_wrench",
    "gravity_wrench",
    "buoyancy_wrench",
    "slender_cylinder_damping",
    "diagonal_damping",
    "slender_cylinder_damping_derivative",
    "diagonal_damping_derivative",
    "trapezoid_weights",
]


def rigid_body_inertia(mass: float, com: np.ndarray, I_c: np.ndarray) -> np.ndarray:
    """``M_RB = [[m I, -m S(c)], [m S(c), I_c - m S(c)^2]]`` (design.md, "Inertia").

    About the link origin, link axes, with ``c`` the CoG and ``I_c`` the rotational
    inertia about the CoG; ``I_c - m S(c)^2`` is the parallel-axis theorem
    (Fossen 2011, Ch. 3).
    """
    Sc = skew(com)
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[:3, 3:] = -mass * Sc
    M[3:, :3] = mass * Sc
    M[3:, 3:] = I_c - mass * (Sc @ Sc)
    return M


def kirchhoff_coriolis(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """``C(nu)`` of a symmetric 6x6 inertia ``M`` in Kirchhoff's skew-symmetric form:
    ``C = [[0, -S(M11 v + M12 w)], [-S(M11 v + M12 w), -S(M21 v + M22 w)]]``, ``nu = [v; w]``.

    It is ``C_RB`` for ``M = M_RB`` (Fossen 2011, Thm. 3.2) and ``C_A`` for ``M = M_A``
    (Ch. 6); with a current, ``C_A(nu_r) nu_r`` on the relative velocity (Sec. 10.3).
    """
    v, w = nu[:3], nu[3:]
    a = M[:3, :3] @ v + M[:3, 3:] @ w
    b = M[3:, :3] @ v + M[3:, 3:] @ w
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a)
    C[3:, :3] = -skew(a)
    C[3:, 3:] = -skew(b)
    return C


def froude_krylov_wrench(
    volume: float, cob: np.ndarray, R_IL: np.ndarray, a_c: np.ndarray, rho: float
) -> np.ndarray:
    """The pressure gradient ``-rho a_c`` of a uniform accelerating current on the displaced
    volume, ``F = rho V R_IL^T a_c`` at the CoB, as the link-origin wrench ``[F; r_b x F]``."""
    F = rho * volume * (R_IL.T @ a_c)
    return np.concatenate([F, np.cross(cob, F)])


# --------------------------------------------------------------------------------------
# Restoring forces (design.md "Restoring"; eelume.md "Restoring forces")
# --------------------------------------------------------------------------------------
def gravity_wrench(mass: float, com: np.ndarray, R_IL: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """The weight ``W = m R_IL^T g`` acting at the CoG, as the link-origin wrench ``[W; c x W]``."""
    W = mass * (R_IL.T @ gravity)
    return np.concatenate([W, np.cross(com, W)])


def buoyancy_wrench(
    volume: float, cob: np.ndarray, R_IL: np.ndarray, gravity: np.ndarray, rho: float
) -> np.ndarray:
    """Buoyancy ``B = -rho V R_IL^T g`` acting at the CoB, as the wrench ``[B; r_b x B]``."""
    B = -rho * volume * (R_IL.T @ gravity)
    return np.concatenate([B, np.cross(cob, B)])


# --------------------------------------------------------------------------------------
# Damping (api.md's two forms)
# --------------------------------------------------------------------------------------
def trapezoid_weights(length: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``x_j = j l / N`` (j = 0..N) and weights of the composite trapezoidal rule on [0, l]."""
    x = np.linspace(0.0, length, segments + 1)
    h = length / segments
    w = np.full(segments + 1, h)
    w[0] = w[-1] = 0.5 * h
    return x, w


def slender_cylinder_damping(
    nu: np.ndarray,
    *,
    rho: float,
    radius: float,
    length: float,
    C_d1: float,
    C_d4: float,
    C_dC: float,
    C_dL: float,
    beta: float,
    gamma: float,
    segments: int = 10,
) -> np.ndarray:
    """The Eelume link damping wrench ``D(nu) nu`` of eelume.md, "Damping, per link".

    ``nu = [u v w p q r]`` is the link body velocity at its frame origin (the tail end),
    link coordinates. ``radius`` is the cylinder radius; ``r`` is the yaw rate.
    """
    u, v, w, p, q, r = nu
    l = length

    # Nonlinear part.
    d_N = np.zeros(6)
    d_N[0] = 0.5 * rho * np.pi * radius**2 * C_d1 * abs(u) * u  # surge
    d_N[3] = 0.5 * rho * np.pi * l * radius**4 * C_d4 * abs(p) * p  # roll
    # Crossflow, integrated over the physical length x in [0, l] by the composite
    # trapezoidal rule with `segments` intervals.
    x, weight = trapezoid_weights(l, segments)
    v_x = v + x * r  # local sway velocity of the strip at x
    w_x = w - x * q  # local heave velocity of the strip at x
    s = np.sqrt(v_x**2 + w_x**2)
    k_C = rho * radius * C_dC
    d_N[1] = k_C * np.sum(weight * s * v_x)
    d_N[2] = k_C * np.sum(weight * s * w_x)
    d_N[4] = k_C * np.sum(weight * s * (-x) * w_x)
    d_N[5] = k_C * np.sum(weight * s * x * v_x)

    # Linear part, k_L = rho r l C_dL (a reference speed of 1 m/s is folded in).
    k_L = rho * radius * l * C_dL
    d_L = k_L * np.array(
        [
            beta * u,
            v + l * r / 2.0,
            w - l * q / 2.0,
            gamma * radius**2 * p,
            -l * w / 2.0 + l**2 * q / 3.0,
            l * v / 2.0 + l**2 * r / 3.0,
        ]
    )
    return d_N + d_L


def diagonal_damping(nu: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """Fossen-style ``D(nu) nu = diag(linear) nu + diag(quadratic) |nu| nu``, at the link origin."""
    return linear * nu + quadratic * np.abs(nu) * nu


# --------------------------------------------------------------------------------------
# Damping derivatives d(D(nu) nu)/d nu (the implicit integrator; design.md "Integration")
# --------------------------------------------------------------------------------------
def slender_cylinder_damping_derivative(
    nu: np.ndarray,
    *,
    rho: float,
    radius: float,
    length: float,
    C_d1: float,
    C_d4: float,
    C_dC: float,
    C_dL: float,
    beta: float,
    gamma: float,
    segments: int = 10,
) -> np.ndarray:
    """``K = d d(nu) / d nu`` (6 x 6) of :func:`slender_cylinder_damping`.

    ``d(|x| x)/dx = 2 |x|`` for surge and roll; the crossflow strip at ``x`` carries
    ``c u`` with ``u = B(x) nu = (v + x r, w - x q)``, ``c = |u|``, whose derivative is
    ``B^T (c I + u u^T / c) B`` (a strip at rest contributes nothing), summed with the
    trapezoid weights of the wrench; the linear part is its constant matrix.
    """
    u, v, w, p, q, r = nu
    l = length
    K = np.zeros((6, 6))
    K[0, 0] = 0.5 * rho * np.pi * radius**2 * C_d1 * 2.0 * abs(u)
    K[3, 3] = 0.5 * rho * np.pi * l * radius**4 * C_d4 * 2.0 * abs(p)
    x, weight = trapezoid_weights(l, segments)
    k_C = rho * radius * C_dC
    for xk, wk in zip(x, weight):
        B = np.zeros((2, 6))
        B[0, 1], B[0, 5] = 1.0, xk
        B[1, 2], B[1, 4] = 1.0, -xk
        uk = B @ nu
        c = float(np.linalg.norm(uk))
        if c > 0.0:
            K += k_C * wk * B.T @ (c * np.eye(2) + np.outer(uk, uk) / c) @ B
    k_L = rho * radius * l * C_dL
    L = np.zeros((6, 6))
    L[0, 0] = beta
    L[1, 1] = L[2, 2] = 1.0
    L[1, 5] = L[5, 1] = l / 2.0
    L[2, 4] = L[4, 2] = -l / 2.0
    L[3, 3] = gamma * radius**2
    L[4, 4] = L[5, 5] = l**2 / 3.0
    return K + k_L * L


def diagonal_damping_derivative(nu: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """``K = diag(linear + 2 quadratic |nu|)``, the derivative of :func:`diagonal_damping`."""
    return np.diag(linear + 2.0 * quadratic * np.abs(nu))
