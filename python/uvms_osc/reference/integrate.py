"""Fixed-step integrators for eq. (1), per design.md, "Integration".

The math lives once, in :mod:`uvms_osc.integrators` (a neutral module that the runtime uses
too); the reference's ``Model.step`` goes through this name map. Each method takes a model
(anything with ``configuration_rate`` and ``forward_dynamics``), the state ``(xi, zeta)``,
the generalized force ``tau`` (held over the step) and ``dt``, and returns the new
``(xi, zeta)`` with the quaternion renormalized. An optional ``current`` (``v_c`` or
``(v_c, a_c)``) is held over the step and passed to ``forward_dynamics``.

:func:`rosenbrock2_step` is a prototype that only the reference has (no integrator name):
a second-order linearly implicit step, weighed against ``implicit`` in design.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..integrators import (
    METHODS,
    _forward_dynamics,
    euler_exp_step,
    euler_step,
    implicit_step,
    normalize_quaternion,
    rk4_step,
)

__all__ = [
    "euler_step",
    "rk4_step",
    "euler_exp_step",
    "implicit_step",
    "rosenbrock2_step",
    "normalize_quaternion",
    "INTEGRATORS",
]

#: integrator name -> step function (the reference's historical name for the map).
INTEGRATORS = METHODS

#: ``gamma`` of ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999), ``1 + 1/sqrt(2)``: L-stable.
ROS2_GAMMA = 1.0 + 1.0 / np.sqrt(2.0)


def rosenbrock2_step(
    model: Any, xi: np.ndarray, zeta: np.ndarray, tau: ArrayLike, dt: float, current: Any = None
) -> tuple[np.ndarray, np.ndarray]:
    """ROS2, a two-stage Rosenbrock (W-) method of order 2, on ``y = (xi, zeta)``.

    ``W k_1 = F(y)``, ``W k_2 = F(y + h k_1) - 2 k_1``, ``y+ = y + h (3/2 k_1 + 1/2 k_2)``, where
    ``F = (xi_dot, M^-1 (tau - n))`` and ``W = I - gamma h J`` with the ``implicit``
    integrator's Jacobian ``J = [[0, S(xi)], [0, -M^-1 H]]`` at the start of the step
    (``S`` the configuration rate, ``H`` the damping derivative; the Coriolis derivative
    dropped as there). ROS2 is second-order for any ``J``, so the dropped terms cost
    stability, not order. One Cholesky of ``M + gamma h H`` serves both stages; per step:
    ``M``, ``n`` and ``H`` at ``y``, one forward dynamics at ``y + h k_1`` and two solves.
    The quaternion is renormalized at the stage and at the end.
    """
    xi = normalize_quaternion(xi)
    tau = np.asarray(tau, dtype=float)
    kw = {} if current is None else {"current": current}
    M = model.mass_matrix(xi)
    n = model.bias_forces(xi, zeta, **kw)
    H = model.damping_derivative(xi, zeta, **kw)
    L = np.linalg.cholesky(M + ROS2_GAMMA * dt * H)

    def solve(b: np.ndarray) -> np.ndarray:
        return np.linalg.solve(L.T, np.linalg.solve(L, b))

    # Stage 1: the zeta rows of W k = F give (M + gamma h H) k_z = M F_z; the xi rows give
    # k_x = F_x + gamma h S k_z = S (zeta + gamma h k_z), S being linear in zeta.
    k1z = solve(tau - n)
    k1x = model.configuration_rate(xi, zeta + ROS2_GAMMA * dt * k1z)
    xi2, zeta2 = normalize_quaternion(xi + dt * k1x), zeta + dt * k1z
    f2z = _forward_dynamics(model, xi2, zeta2, tau, current)
    k2z = solve(M @ (f2z - 2.0 * k1z))
    k2x = (
        model.configuration_rate(xi2, zeta2) - 2.0 * k1x + model.configuration_rate(xi, ROS2_GAMMA * dt * k2z)
    )
    xi_new = xi + dt * (1.5 * k1x + 0.5 * k2x)
    return normalize_quaternion(xi_new), zeta + dt * (1.5 * k1z + 0.5 * k2z)
