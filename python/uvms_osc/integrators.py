"""Fixed-step integrators of eq. (1), per ``docs/design.md``, "Integration".

The one implementation of the integrator math in Python: :func:`uvms_osc.simulation.simulate`
uses it when the plant has no ``step`` method of its own, and the NumPy reference
(``uvms_osc.reference.Model.step``) uses it too. Each method takes a model (anything with
``configuration_rate`` and ``forward_dynamics``), the state ``(xi, zeta)``, the generalized
force ``tau`` (held over the step) and ``dt``, and returns the new ``(xi, zeta)`` with the
quaternion renormalized. The models evaluate every function of ``xi`` at ``q / |q|``, so
RK4's stages (slightly off the unit sphere) are well defined.

- ``"euler"`` (ODE1, the paper): ``xi += dt xi_dot``, ``zeta += dt zeta_dot``, both from the
  state at the start of the step; then ``q /= |q|``.
- ``"rk4"``: classic RK4 on ``(xi, zeta)``; ``q /= |q|`` at the end only.
- ``"euler_exp"``: as euler, but ``p += dt R_IB v`` and ``q <- q ⊗ exp(dt w / 2)``.
- ``"implicit"``: linearly implicit in the damping (MuJoCo's ``implicitfast``):
  ``zeta+ = zeta + dt (M + dt H)^-1 (tau - n)`` with ``H = d(D zeta)/d zeta`` the damping
  derivative (on the velocity relative to the current), then the exponential-map update of
  ``euler_exp`` with the new velocity ``zeta+``. Needs ``mass_matrix``, ``bias_forces`` and
  ``damping_derivative`` of the model.
- ``"rosenbrock2"``: ROS2 (Verwer et al. 1999), the second-order two-stage linearly implicit
  (Rosenbrock-W) step, on the equations of motion in the exponential coordinates of the
  step's start, with ``implicit``'s matrix ``M + gamma dt H`` (one factorization, two
  solves); the configuration moves by ``implicit``'s exponential map. See
  :func:`rosenbrock2_step` and design.md.

``xi_dot = [R_IB v; T_q(q) w; theta_dot]`` with ``T_q = 1/2 [-e^T; eta I + S(e)]`` (eq. 2).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import quaternion as quat

__all__ = [
    "INTEGRATORS",
    "METHODS",
    "configuration_rate",
    "normalize_quaternion",
    "euler_step",
    "rk4_step",
    "euler_exp_step",
    "implicit_step",
    "rosenbrock2_step",
    "ROS2_GAMMA",
    "step",
]


def configuration_rate(xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``xi_dot = J_xi(q) zeta`` (eqs. 1a, 2)."""
    q = xi[3:7]
    xi_dot = np.empty(xi.shape[0])
    xi_dot[0:3] = quat.to_matrix(q) @ zeta[0:3]
    xi_dot[3:7] = quat.rate_matrix(q) @ zeta[3:6]
    xi_dot[7:] = zeta[6:]
    return xi_dot


def normalize_quaternion(xi: np.ndarray) -> np.ndarray:
    """``q /= |q|`` on ``xi[3:7]`` (returns a new array)."""
    xi = np.array(xi, dtype=float)
    xi[3:7] /= np.linalg.norm(xi[3:7])
    return xi


def _forward_dynamics(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, current: Any
) -> np.ndarray:
    if current is None:
        return model.forward_dynamics(xi, zeta, tau)
    return model.forward_dynamics(xi, zeta, tau, current=current)


def euler_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Explicit Euler (ODE1, the seed's Sec. 5): both derivatives at the start of the step."""
    xi_dot = model.configuration_rate(xi, zeta)  # eq. (1a)
    zeta_dot = _forward_dynamics(model, xi, zeta, tau, current)  # eq. (1b)
    return normalize_quaternion(xi + dt * xi_dot), zeta + dt * zeta_dot


def rk4_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Classic fourth-order Runge-Kutta on ``(xi, zeta)``; ``q /= |q|`` at the end only."""

    def f(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return model.configuration_rate(x, z), _forward_dynamics(model, x, z, tau, current)

    k1x, k1z = f(xi, zeta)
    k2x, k2z = f(xi + 0.5 * dt * k1x, zeta + 0.5 * dt * k1z)
    k3x, k3z = f(xi + 0.5 * dt * k2x, zeta + 0.5 * dt * k2z)
    k4x, k4z = f(xi + dt * k3x, zeta + dt * k3z)
    xi_new = xi + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
    zeta_new = zeta + dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    return normalize_quaternion(xi_new), zeta_new


def _exp_map(xi: np.ndarray, zeta: np.ndarray, dt: float) -> np.ndarray:
    q = xi[3:7] / np.linalg.norm(xi[3:7])
    v, w = zeta[0:3], zeta[3:6]
    xi_new = np.array(xi, dtype=float)
    xi_new[0:3] = xi[0:3] + dt * (quat.to_matrix(q) @ v)
    xi_new[3:7] = quat.multiply_vector_form(q, quat.exp(dt * w))  # quat.exp(r) is exp(r / 2)
    xi_new[7:] = xi[7:] + dt * zeta[6:]
    return normalize_quaternion(xi_new)


def implicit_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Linearly implicit Euler in the damping: ``(M + dt H) (zeta+ - zeta) = dt (tau - n)``.

    ``n`` is the bias of eq. (1b) and ``H = d(D zeta)/d zeta`` the damping derivative, both
    at the start of the step (``q / |q|``); the configuration then follows by the
    exponential map with ``zeta+``. The Coriolis derivative is dropped (design.md).
    """
    xi = normalize_quaternion(xi)
    kw = {} if current is None else {"current": current}
    M = model.mass_matrix(xi)
    n = model.bias_forces(xi, zeta, **kw)
    H = model.damping_derivative(xi, zeta, **kw)
    zeta_new = zeta + dt * np.linalg.solve(M + dt * H, np.asarray(tau, dtype=float) - n)
    return _exp_map(xi, zeta_new, dt), zeta_new


def euler_exp_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """Euler with the exact attitude update for a constant body rate.

    ``p += dt R_IB v``, ``q <- q ⊗ exp(dt w / 2)``, ``theta += dt theta_dot``,
    ``zeta += dt zeta_dot``; all from the state at the start of the step, then ``q /= |q|``.
    """
    zeta_dot = _forward_dynamics(model, xi, zeta, tau, current)
    q = xi[3:7] / np.linalg.norm(xi[3:7])
    v, w = zeta[0:3], zeta[3:6]
    xi_new = np.array(xi, dtype=float)
    xi_new[0:3] = xi[0:3] + dt * (quat.to_matrix(q) @ v)
    xi_new[3:7] = quat.multiply_vector_form(q, quat.exp(dt * w))  # quat.exp(r) is exp(r / 2)
    xi_new[7:] = xi[7:] + dt * zeta[6:]
    return normalize_quaternion(xi_new), zeta + dt * zeta_dot


#: ``gamma`` of ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999), ``1 + 1/sqrt(2)``: L-stable.
ROS2_GAMMA = 1.0 + 1.0 / np.sqrt(2.0)


def _chart_rate(u_w: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``u_dot`` of the exponential coordinates ``u`` of :func:`_exp_map` (with ``dt = 1``).

    ``xi(u) = (p0 + R0 u_p, q0 ⊗ exp(u_w / 2), theta0 + u_theta)`` moves with the body
    velocity ``zeta`` when ``u_p' = Exp(u_w) v``, ``u_w' = J_r(u_w)^-1 w`` (``J_r`` the right
    Jacobian of SO(3)) and ``u_theta' = theta_dot``; at ``u = 0`` this is ``zeta`` itself.
    """
    v, w = zeta[0:3], zeta[3:6]
    th = float(np.linalg.norm(u_w))
    if th < 1e-3:  # 1/th^2 - (1 + cos th) / (2 th sin th), by its series (error < 1e-17)
        c = 1.0 / 12.0 + th * th / 720.0
    else:
        c = 1.0 / (th * th) - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th))
    uxw = np.cross(u_w, w)
    out = np.array(zeta, dtype=float)
    out[0:3] = quat.to_matrix(quat.exp(u_w)) @ v
    out[3:6] = w + 0.5 * uxw + c * np.cross(u_w, uxw)
    return out


def rosenbrock2_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """ROS2, the two-stage Rosenbrock-W method of order 2, with ``implicit``'s matrix.

    The state is ``(u, zeta)``, ``u`` the exponential coordinates of the configuration at
    the step's start (``xi = _exp_map(xi0, u, 1)``, ``u_dot`` from :func:`_chart_rate`), and
    ``F = (u_dot, M^-1 (tau - n))``. With ``W = I - gamma h J``, ``J = [[0, I], [0, -M0^-1 H0]]``
    (``M``, ``H`` at the start of the step, every other derivative dropped):
    ``W k_1 = F(y0)``, ``W k_2 = F(y0 + h k_1) - 2 k_1``, ``y+ = y0 + h (3/2 k_1 + 1/2 k_2)``.
    The ``zeta`` rows solve ``(M0 + gamma h H0) k = M0 b`` (one Cholesky, two solves), the
    ``u`` rows are ``k_u = b_u + gamma h k_zeta``. Second order for any ``J``.
    """
    xi = normalize_quaternion(xi)
    tau = np.asarray(tau, dtype=float)
    kw = {} if current is None else {"current": current}
    g = ROS2_GAMMA * dt
    M = model.mass_matrix(xi)
    n = model.bias_forces(xi, zeta, **kw)
    H = model.damping_derivative(xi, zeta, **kw)
    L = np.linalg.cholesky(M + g * H)

    def solve(b: np.ndarray) -> np.ndarray:
        return np.linalg.solve(L.T, np.linalg.solve(L, b))

    k1z = solve(tau - n)
    k1u = zeta + g * k1z
    xi2, zeta2 = _exp_map(xi, k1u, dt), zeta + dt * k1z
    f2z = _forward_dynamics(model, xi2, zeta2, tau, current)
    k2z = solve(M @ (f2z - 2.0 * k1z))
    k2u = _chart_rate(dt * k1u[3:6], zeta2) - 2.0 * k1u + g * k2z
    return _exp_map(xi, 1.5 * k1u + 0.5 * k2u, dt), zeta + dt * (1.5 * k1z + 0.5 * k2z)


#: integrator name -> step function ``(model, xi, zeta, tau, dt) -> (xi, zeta)``.
METHODS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "euler": euler_step,
    "rk4": rk4_step,
    "euler_exp": euler_exp_step,
    "implicit": implicit_step,
    "rosenbrock2": rosenbrock2_step,
}
#: The integrator names, as the ``integrator=`` arguments accept them.
INTEGRATORS = tuple(METHODS)


def step(
    plant: Any,
    xi: ArrayLike,
    zeta: ArrayLike,
    tau: ArrayLike,
    dt: float,
    integrator: str = "euler",
    current: Any = None,
) -> tuple[np.ndarray, np.ndarray]:
    """One step of ``integrator``; returns the new ``(xi, zeta)``.

    Works with any model that has ``configuration_rate`` and ``forward_dynamics``.
    ``current`` (``v_c`` or ``(v_c, a_c)``, held over the step) goes to
    ``plant.forward_dynamics``.
    """
    try:
        method = METHODS[integrator]
    except KeyError:
        raise ValueError(f"integrator: expected one of {INTEGRATORS}, got {integrator!r}") from None
    x, z = np.asarray(xi, dtype=float), np.asarray(zeta, dtype=float)
    if current is None:
        return method(plant, x, z, tau, dt)
    return method(plant, x, z, tau, dt, current=current)
