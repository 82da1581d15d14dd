"""Real actuators: thruster allocation within limits and first-order thruster dynamics.

- :class:`ThrusterAllocator` (the Rust core, ``rust/actuators/``) maps the controller's
  generalized force ``tau`` to actuator commands ``u`` (thrusts in N, then joint motor
  torques in N m) by solving the box-constrained weighted least-squares problem

      min_u ||W^(1/2) (A(xi) u - tau)||^2 + regularization ||u||^2,  lower <= u <= upper,

  with ``A = model.actuation_matrix(xi) = [B(xi), S^T]``, ``W = diag(weights)`` over the nv
  rows of ``tau`` and the bounds ``model.actuator_limits``. The solver is the bounded-variable
  least-squares active-set method of Lawson and Hanson (1974, ch. 23) and Stark and Parker
  (1995). Where ``tau`` is reachable within the limits (and ``regularization = 0``), the
  residual is zero to round-off; where it is not, ``u`` is the least-squares compromise.
- :class:`ActuatorLag` is the first-order lag ``T u_dot = u_command - u`` of each actuator,
  discretized exactly for a command held over a step and clipped to the limits; it is the
  Python mirror of ``rust/actuators/lag.rs`` that the Python closed loop uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._core import ThrusterAllocator

__all__ = ["ThrusterAllocator", "Allocation", "ActuatorLag"]


@dataclass
class Allocation:
    """What :meth:`ThrusterAllocator.allocate` returns.

    Attributes
    ----------
    u : (n_actuators,) commands within the limits: thrusts (N), then joint torques (N m).
    tau : (nv,) the realized generalized force ``A u``.
    residual : (nv,) ``A u - tau_requested``.
    saturated : (n_actuators,) bool, the command is held at a finite limit.
    cost : the objective ``||W^(1/2) residual||^2 + regularization ||u||^2``.
    iterations : least-squares solves the active-set method took.
    converged : the optimality (KKT) conditions hold; False only if the iteration cap was
        hit, and ``u`` is then within the limits but possibly suboptimal.
    """

    u: np.ndarray
    tau: np.ndarray
    residual: np.ndarray
    saturated: np.ndarray
    cost: float
    iterations: int
    converged: bool


class ActuatorLag:
    """First-order actuator lag ``T u_dot = u_command - u``, one state per actuator.

    ``update(command)`` returns the force delivered over the step,
    ``u_k = u_{k-1} + (1 - exp(-dt/T)) (command_k - u_{k-1})`` (the exact response to a
    command held over the step; ``u_k = command_k`` where ``T = 0``), clipped to
    ``[lower, upper]``. The state starts at rest, ``u = 0`` clipped into the limits.
    The time constants and limits are the model's (``actuator_time_constants``,
    ``actuator_limits``).
    """

    def __init__(self, model: Any, dt: float) -> None:
        self.time_constants = np.asarray(model.actuator_time_constants, dtype=float)
        lower, upper = model.actuator_limits
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.gain = np.array([-math.expm1(-dt / T) if T > 0.0 else 1.0 for T in self.time_constants])
        self.reset()

    def reset(self) -> None:
        """Back to rest: ``u = 0`` clipped into the limits, (n_actuators,)."""
        self.u = np.minimum(np.maximum(np.zeros(self.gain.size), self.lower), self.upper)

    def update(self, command: ArrayLike) -> np.ndarray:
        """One step: the actuator outputs ``u`` (n_actuators,; N for thrusters, N m for joints)
        after a step under ``command`` (n_actuators,), clipped to the limits.
        """
        command = np.asarray(command, dtype=float)
        u = np.where(self.gain == 1.0, command, self.u + self.gain * (command - self.u))
        self.u = np.minimum(np.maximum(u, self.lower), self.upper)
        return self.u
