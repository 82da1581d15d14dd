"""Fixed-step integrators of eq. (1), the same math as ``docs/design.md``.

Used by :func:`uvms_osc.simulation.simulate` when the plant has no ``step`` method of its
own. ``zeta_dot`` comes from ``plant.forward_dynamics(xi, zeta, tau)``; ``tau`` is held
over the step.

- ``"euler"`` (ODE1, the paper): ``xi += dt xi_dot``, ``zeta += dt zeta_dot``, both from the
  state at the start of the step; then ``q /= |q|``.
- ``"rk4"``: classic RK4 on ``(xi, zeta)``; ``q /= |q|`` at the end only.
- ``"euler_exp"``: as euler, but ``p += dt R_IB v`` and ``q <- q ⊗ exp(dt w / 2)``.

``xi_dot = [R_IB v; T_q(q) w; theta_dot]`` with ``T_q = 1/2 [-e^T; eta I + S(e)]`` (eq. 2).
"""
from __future__ import annotations

import numpy as np

from . import quaternion as quat

__all__ = ["INTEGRATORS", "configuration_rate", "step"]

INTEGRATORS = ("euler", "rk4", "euler_exp")


def configuration_rate(xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """``xi_dot = J_xi(q) zeta`` (eqs. 1a, 2)."""
    q = xi[3:7]
    xi_dot = np.empty(xi.shape[0])
    xi_dot[0:3] = quat.to_matrix(q) @ zeta[0:3]
    xi_dot[3:7] = quat.rate_matrix(q) @ zeta[3:6]
    xi_dot[7:] = zeta[6:]
    return xi_dot


def _normalized(xi: np.ndarray) -> np.ndarray:
    xi[3:7] /= np.linalg.norm(xi[3:7])
    return xi


def step(plant, xi, zeta, tau, dt: float, integrator: str = "euler", zeta_dot=None):
    """One step of ``integrator``; returns the new ``(xi, zeta)``.

    ``zeta_dot`` at the start of the step may be passed in if already known.
    """
    xi = np.asarray(xi, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    if integrator == "euler":
        a = plant.forward_dynamics(xi, zeta, tau) if zeta_dot is None else zeta_dot
        return _normalized(xi + dt * configuration_rate(xi, zeta)), zeta + dt * a
    if integrator == "euler_exp":
        a = plant.forward_dynamics(xi, zeta, tau) if zeta_dot is None else zeta_dot
        q = xi[3:7]
        xi_new = np.empty_like(xi)
        xi_new[0:3] = xi[0:3] + dt * (quat.to_matrix(q) @ zeta[0:3])
        xi_new[3:7] = quat.multiply(q, quat.exp(dt * zeta[3:6]))
        xi_new[7:] = xi[7:] + dt * zeta[6:]
        return _normalized(xi_new), zeta + dt * a
    if integrator == "rk4":
        def f(x, z):
            return configuration_rate(x, z), plant.forward_dynamics(x, z, tau)

        k1x, k1z = configuration_rate(xi, zeta), (
            plant.forward_dynamics(xi, zeta, tau) if zeta_dot is None else zeta_dot
        )
        k2x, k2z = f(xi + 0.5 * dt * k1x, zeta + 0.5 * dt * k1z)
        k3x, k3z = f(xi + 0.5 * dt * k2x, zeta + 0.5 * dt * k2z)
        k4x, k4z = f(xi + dt * k3x, zeta + dt * k3z)
        xi_new = xi + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        zeta_new = zeta + dt / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
        return _normalized(xi_new), zeta_new
    raise ValueError(f"integrator: expected one of {INTEGRATORS}, got {integrator!r}")
