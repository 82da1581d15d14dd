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
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._core import ThrusterAllocator

__all__ = ["ThrusterAllocator", "Allocation", "ActuatorLag", "ThrusterFault", "COMMAND_STAGES", "FAULT_KINDS"]

#: What a loop sends to the lagged actuators given the allocation ``u``: ``"hold"`` the
#: allocation itself; ``"lag_inverse"`` the command that makes the lag's exact discrete model
#: deliver ``u`` in one step, ``c = u_est + (u - u_est) / (1 - exp(-dt/T))`` clipped to the
#: limits (``u_est``: the controller's copy of the lag state); ``"lag_allocate"`` the same
#: inversion, with the allocation solved within the thrust the lag can deliver this step,
#: ``[u_est + g (lower - u_est), u_est + g (upper - u_est)]``.
COMMAND_STAGES = ("hold", "lag_inverse", "lag_allocate")
#: ``ThrusterFault.kind``.
FAULT_KINDS = ("dead", "stuck", "weak")


@dataclass
class Allocation:
    """What :meth:`ThrusterAllocator.allocate` returns.

    Attributes
    ----------
    u : numpy.ndarray, shape (n_actuators,)
        Commands within the limits: thrusts (N), then joint torques (N m).
    tau : numpy.ndarray, shape (nv,)
        The realized generalized force ``A u``.
    residual : numpy.ndarray, shape (nv,)
        ``A u - tau_requested``.
    saturated : numpy.ndarray of bool, shape (n_actuators,)
        The command is held at a finite limit.
    cost : float
        The objective ``||W^(1/2) residual||^2 + regularization ||u||^2``.
    iterations : int
        Least-squares solves the active-set method took.
    converged : bool
        The optimality (KKT) conditions hold; False only if the iteration cap was hit, and
        ``u`` is then within the limits but possibly suboptimal.
    level_costs : numpy.ndarray or None
        With ``jacobians`` given to ``allocate``: per level of the prioritized problem,
        ``||G_k u - g_k||^2`` at ``u``: the squared acceleration miss of each task,
        ``||J_i M^-1 (A u - tau)||^2``, then the flat cost (``cost``). ``None`` otherwise.
    """

    u: np.ndarray
    tau: np.ndarray
    residual: np.ndarray
    saturated: np.ndarray
    cost: float
    iterations: int
    converged: bool
    level_costs: np.ndarray | None = None


@dataclass(frozen=True)
class ThrusterFault:
    """A thruster fault from time ``t`` (s) on, for the ``faults=`` of the loops.

    ``thruster`` is the index among the model's thrusters; ``kind`` is ``"dead"`` (its limits
    become 0), ``"stuck"`` (it delivers ``value`` N whatever it is commanded; ``value`` within
    its limits) or ``"weak"`` (its limits are scaled by ``value`` in [0, 1]). Whether the
    allocator knows of it is the loop's ``tell_allocator`` option.
    """

    thruster: int
    t: float
    kind: str = "dead"
    value: float = 0.0

    def __post_init__(self) -> None:
        if (
            isinstance(self.thruster, bool)
            or not isinstance(self.thruster, int | np.integer)
            or self.thruster < 0
        ):
            raise ValueError(f"ThrusterFault.thruster: expected a thruster index >= 0, got {self.thruster!r}")
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"ThrusterFault.kind: expected one of {FAULT_KINDS}, got {self.kind!r}")
        t, v = float(self.t), float(self.value)
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"ThrusterFault.t: expected a finite time >= 0 s, got {self.t!r}")
        if self.kind == "weak" and not 0.0 <= v <= 1.0:
            raise ValueError(
                f"ThrusterFault.value: a weak thruster's scale must lie in [0, 1], got {self.value!r}"
            )
        if not math.isfinite(v):
            raise ValueError(f"ThrusterFault.value: expected a finite number, got {self.value!r}")
        object.__setattr__(self, "thruster", int(self.thruster))
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "value", v)

    def native_spec(self) -> dict[str, Any]:
        """The fault as the native loop reads it: ``{"thruster", "t" (s), "kind", "value"}``."""
        return {"thruster": self.thruster, "t": self.t, "kind": self.kind, "value": self.value}

    @classmethod
    def parse(cls, text: str) -> ThrusterFault:
        """``"3@20"`` (thruster 3 dead from t = 20 s), ``"3@20:stuck=10"``, ``"3@20:weak=0.5"``."""
        try:
            head, _, tail = text.partition(":")
            j, t = head.split("@")
            kind, value = "dead", 0.0
            if tail:
                kind, _, v = tail.partition("=")
                value = float(v) if v else 0.0
            return cls(int(j), float(t), kind, value)
        except ValueError as e:
            raise ValueError(f"fault {text!r}: expected THRUSTER@T[:dead|stuck=N|weak=S] ({e})") from e

    def limits(self, lower: float, upper: float) -> tuple[float, float]:
        """The thruster's limits under this fault, from its nominal ``(lower, upper)``."""
        if self.kind == "dead":
            z = min(max(0.0, lower), upper)
            return z, z
        if self.kind == "stuck":
            return self.value, self.value
        return lower * self.value, upper * self.value


def faulted_limits(
    faults: Sequence[ThrusterFault], t: float, dt: float, lower: ArrayLike, upper: ArrayLike
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The limits at time ``t`` under every fault whose time has come (later faults of one
    thruster override earlier ones), and whether any fault acts. As rust/actuators/faults.rs."""
    lower0, upper0 = np.array(lower, dtype=float), np.array(upper, dtype=float)
    lo, hi = lower0.copy(), upper0.copy()
    any_active = False
    for f in faults:
        if t >= f.t - 1e-9 * dt:
            any_active = True
            lo[f.thruster], hi[f.thruster] = f.limits(float(lower0[f.thruster]), float(upper0[f.thruster]))
    return lo, hi, any_active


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
