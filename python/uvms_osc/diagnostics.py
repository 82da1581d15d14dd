"""Closed-loop task dynamics under model error: eqs. (19)-(22).

With the true plant (``M``, ``n``) and the controller's estimate (``M_hat``, ``n_hat``, and
from the controller output ``N_hat_j``, ``Lambda_hat_i``, ``tau_j``) both known, the task
acceleration produced by ``tau`` of eq. (18) is exactly

    x_ddot_i = Lambda_tilde_i a_i + d_i                                         (22)
    Lambda_tilde_i = J_i M^-1 N_hat_i J_i^T Lambda_hat_i                        (21)
    d_i = (I - Lambda_tilde_i) J_dot_i zeta                      coriolis residual
        + J_i M^-1 (n_hat - n)                                   bias mismatch
        + (J_i M^-1 - Lambda_tilde_i J_i M_hat^-1) sum_{j<i} N_hat_j tau_j   top-down
        + J_i M^-1 sum_{j>i} N_hat_j tau_j                       bottom-up

(``M`` is the *true* inertia.) With a perfect model ``Lambda_tilde_i = I`` on the
controllable directions and every part of ``d_i`` vanishes there (eq. 16). The kinematics
(``J_i``, ``J_dot_i zeta``) are taken from the plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "TaskDisturbance",
    "PARTS",
    "decompose",
    "task_accelerations",
    "stack_decompositions",
    "record_diagnostics",
]

#: names of the four parts of ``d_i``, in the order of eq. (22)
PARTS = ("coriolis", "bias_mismatch", "top_down", "bottom_up")


@dataclass
class TaskDisturbance:
    """``Lambda_tilde_i`` and the four parts of ``d_i`` for one task at one state."""

    Lambda_tilde: np.ndarray
    coriolis: np.ndarray
    bias_mismatch: np.ndarray
    top_down: np.ndarray
    bottom_up: np.ndarray

    @property
    def d(self) -> np.ndarray:
        """``d_i``, the sum of the four parts."""
        return self.coriolis + self.bias_mismatch + self.top_down + self.bottom_up

    def predicted_acceleration(self, a: ArrayLike) -> np.ndarray:
        """``Lambda_tilde_i a_i + d_i`` (eq. 22)."""
        return self.Lambda_tilde @ np.asarray(a, dtype=float) + self.d


def decompose(
    plant: Any,
    controller: Any,
    xi: ArrayLike,
    zeta: ArrayLike,
    accelerations: Any,
    output: Any = None,
    tasks: Any = None,
    estimate: Any = None,
) -> list[TaskDisturbance]:
    """Eqs. (21)-(22) for every task at ``(xi, zeta)``; returns a list of :class:`TaskDisturbance`.

    ``output`` is the controller's :class:`~uvms_osc.control.ControlOutput` for these
    ``accelerations`` (computed here if omitted). ``estimate`` is the controller's model
    (default ``controller.model``); ``tasks`` default to ``controller.tasks``.
    """
    xi = np.asarray(xi, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    estimate = controller.model if estimate is None else estimate
    tasks = list(controller.tasks if tasks is None else tasks)
    if output is None:
        output = controller.compute(xi, zeta, accelerations)
    M_inv = np.linalg.inv(plant.mass_matrix(xi))
    n = plant.bias_forces(xi, zeta)
    M_hat_inv = np.linalg.inv(estimate.mass_matrix(xi))
    n_hat = estimate.bias_forces(xi, zeta)
    N_tau = [N @ t for N, t in zip(output.projectors, output.task_torques)]

    parts = []
    for i, task in enumerate(tasks):
        J = task.jacobian(plant, xi)
        J_dot_zeta = task.bias_acceleration(plant, xi, zeta)
        J_M_inv = J @ M_inv
        N_hat_i, Lambda_hat_i = output.projectors[i], output.task_inertias[i]
        Lambda_tilde = J_M_inv @ N_hat_i @ J.T @ Lambda_hat_i  # (21)
        above = np.sum(N_tau[:i], axis=0) if i > 0 else np.zeros_like(zeta)
        below = np.sum(N_tau[i + 1 :], axis=0) if i + 1 < len(N_tau) else np.zeros_like(zeta)
        parts.append(
            TaskDisturbance(
                Lambda_tilde=Lambda_tilde,
                coriolis=(np.eye(J.shape[0]) - Lambda_tilde) @ J_dot_zeta,
                bias_mismatch=J_M_inv @ (n_hat - n),
                top_down=(J_M_inv - Lambda_tilde @ J @ M_hat_inv) @ above,
                bottom_up=J_M_inv @ below,
            )
        )
    return parts


def task_accelerations(
    plant: Any, tasks: Any, xi: ArrayLike, zeta: ArrayLike, tau: ArrayLike
) -> list[np.ndarray]:
    """The plant's actual ``x_ddot_i = J_i zeta_dot + J_dot_i zeta`` under ``tau``."""
    xi = np.asarray(xi, dtype=float)
    zeta = np.asarray(zeta, dtype=float)
    zeta_dot = plant.forward_dynamics(xi, zeta, np.asarray(tau, dtype=float))
    return [task.jacobian(plant, xi) @ zeta_dot + task.bias_acceleration(plant, xi, zeta) for task in tasks]


def stack_decompositions(rows: list[TaskDisturbance], t: ArrayLike) -> dict[str, np.ndarray]:
    """Stack one task's :class:`TaskDisturbance` over time into arrays.

    Keys: ``t`` (K,), ``Lambda_tilde`` (K, dim, dim), each of :data:`PARTS` and ``d`` (K, dim).
    """
    out = {"t": np.asarray(t, dtype=float), "Lambda_tilde": np.array([r.Lambda_tilde for r in rows])}
    for name in PARTS:
        out[name] = np.array([getattr(r, name) for r in rows])
    out["d"] = np.array([r.d for r in rows])
    return out


def record_diagnostics(
    result: Any, plant: Any, controller: Any, every: int = 10, tasks: Any = None
) -> list[dict[str, np.ndarray]]:
    """Post-process a :class:`~uvms_osc.simulation.SimulationResult`: evaluate the
    decomposition every ``every`` steps at the recorded states and task accelerations,
    store it in ``result.tasks[i].diagnostics`` and return the list of dicts.

    The controller is deterministic in ``(xi, zeta, a)``, so re-evaluating it reproduces the
    force the run applied (stateful laws are not called again).
    """
    tasks = list(controller.tasks if tasks is None else tasks)
    steps = np.arange(0, result.t.size, max(1, int(every)))
    rows = []
    for k in steps:
        a = [rec.acceleration[k] for rec in result.tasks]
        rows.append(decompose(plant, controller, result.xi[k], result.zeta[k], a, tasks=tasks))
    stacked = [stack_decompositions([row[i] for row in rows], result.t[steps]) for i in range(len(tasks))]
    for rec, d in zip(result.tasks, stacked):
        rec.diagnostics = d
    return stacked
