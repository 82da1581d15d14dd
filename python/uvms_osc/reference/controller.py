"""Task-priority operational space controller, pure NumPy, for reading beside the paper.

Eqs. (9)-(18), evaluated on the controller's *estimated* model (``M_hat``, ``n_hat``; the
hats are dropped in the code). For tasks ``i = 1..r`` in priority order:

    Phi_i     = J_i M^-1 N_i J_i^T  (symmetrized),  Phi_i = U diag(s) U^T
    keep s_k > eps_i                 -> m_i, U_k (controllable basis)
    Lambda_i  = U_k diag(1 / s_k) U_k^T                                   (11)
    tau_i     = J_i^T Lambda_i (a_i - J_dot_i zeta - J_i M^-1 sum_{j<i} N_j tau_j)  (17)
    N_{i+1}   = (I - N_i J_i^T Jbar_i^T) N_i,  Jbar_i = M^-1 J_i^T Lambda_i  (9), (10)
    tau       = sum_i N_i tau_i + n                                       (18)

with ``N_1 = I``. ``Phi_i`` is the inverse task inertia seen through the null space of the
higher tasks; the eigenvalues dropped are the directions the task can no longer move
(Remark 1: ``m_i`` is the number of controllable dimensions).

**Rank threshold.** ``eps_i`` is an absolute bound on the eigenvalues of ``Phi_i``. Their
unit is an inverse task inertia: 1/kg along translations, 1/(kg m^2) along rotations
(mixed along mixed eigenvectors; ``FrameTask`` coordinates are m and rad). An eigenvalue
``s`` means that a unit task acceleration along its eigenvector costs a force of ``1/s``
through the null space of the higher tasks; dropping ``s <= eps_i`` caps the task inertia
at ``1/eps_i``.

The default :data:`DEFAULT_RANK_THRESHOLD` = 1e-6 only removes directions that are
singular to numerical precision (task inertias above 1e6 kg), so it is safe for any
vehicle much lighter than that; but it lets ``Lambda_i`` grow without practical bound as
a task approaches a kinematic singularity. Choose a physical value for the vehicle at
hand. The Eelume study uses 5e-3 (``uvms_osc.scenarios.eelume_study.STUDY_RANK_THRESHOLD``,
task inertias capped at 200 kg / 200 kg m^2): the smallest eigenvalue of the base task of
the 81 kg vehicle stays within 8e-3 .. 1.7e-2 over random joint angles in [-1.5, 1.5] rad
(1.04e-2 straight), those of the end-effector task are at least 1.7e-2 in the S-shape,
and the end-effector task crosses 5e-3 as the vehicle is pulled nearly straight
(``docs/study.md``).

**Rank transition.** With ``rank_transition="hard"`` (the paper's, the default) a direction
is kept at full weight above ``eps_i`` and dropped at or below it, so ``Lambda_i`` and ``tau``
jump when an eigenvalue crosses ``eps_i`` (Remark 5). ``rank_transition="smooth"`` weights
each kept direction by a C^1 blend

    h_k = h((s_k - eps_i) / (eps_i width)),   h(x) = 3 x^2 - 2 x^3 on [0, 1] (0 below, 1 above),
    Lambda_i = U_k diag(h_k / s_k) U_k^T,

the activation-matrix idea of Mansard, Remazeilles and Chaumette (IEEE TAC 54(11), 2009)
applied to the eigen-directions of ``Phi_i``; it is a filtered inverse in the spirit of
Chiaverini's singularity-robust task priority (IEEE TRA 13(3), 1997). ``s -> h(s)/s`` is
continuous, so ``Lambda_i``, ``N_{i+1}`` and ``tau`` are continuous in the state. Where no
eigenvalue lies inside the band ``(eps_i, eps_i (1 + width))``, every weight is exactly 1 or
0 and the result equals the hard one (eqs. 14-16 hold there). Inside the band they hold
only approximately: a partly weighted direction is partly controlled. ``ranks`` still count
the eigenvalues above ``eps_i`` (the directions that receive any force) and
``controllable_bases`` are their eigenvectors; ``transition_weights`` says how much of each.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

# the core owns the defaults (eps_i = 1e-6, transition width 1), both implementations use them
from .._core import DEFAULT_RANK_THRESHOLD, DEFAULT_TRANSITION_WIDTH
from ..control.output import ControlOutput

__all__ = ["TaskPriorityController", "DEFAULT_RANK_THRESHOLD", "DEFAULT_TRANSITION_WIDTH", "blend_weight"]


def blend_weight(s: np.ndarray, eps: float, width: float) -> np.ndarray:
    """The smooth transition's weight of eigenvalues ``s > eps``: ``h(x) = 3x^2 - 2x^3``,
    ``x = (s - eps) / (eps width)`` clipped to [0, 1]."""
    s = np.asarray(s, dtype=float)
    band = eps * width
    if not band > 0.0:
        return np.ones_like(s)
    x = (s - eps) / band
    h = np.where(x <= 0.0, 0.0, x * x * (3.0 - 2.0 * x))
    return np.where(s >= eps + band, 1.0, h)


class TaskPriorityController:
    """Eqs. (9)-(18) on ``model_estimate`` for the prioritized ``tasks``.

    Parameters
    ----------
    model_estimate : Model
        The controller's model (``mass_matrix``, ``bias_forces`` and the kinematics the
        tasks call).
    tasks : sequence of uvms_osc.tasks.Task
        Highest priority first.
    rank_threshold : float or sequence of float
        ``eps_i``, one float for every task or one per task (see the module docstring for
        its meaning and units).
    rank_transition : str
        ``"hard"`` (the paper's threshold) or ``"smooth"`` (module docstring).
    transition_width : float or sequence of float
        The smooth blend runs from ``eps_i`` to ``eps_i (1 + width_i)``; one float for every
        task or one per task.
    """

    def __init__(
        self,
        model_estimate,
        tasks,
        rank_threshold: float | Sequence[float] = DEFAULT_RANK_THRESHOLD,
        rank_transition: str = "hard",
        transition_width: float | Sequence[float] = DEFAULT_TRANSITION_WIDTH,
    ):
        self.model = model_estimate
        self.tasks = [t.bind(model_estimate) for t in tasks]
        if not self.tasks:
            raise ValueError("tasks: expected at least one task")
        if np.ndim(rank_threshold) == 0:
            thresholds = [float(cast(float, rank_threshold))] * len(self.tasks)
        else:
            thresholds = [float(e) for e in cast(Sequence[float], rank_threshold)]
            if len(thresholds) != len(self.tasks):
                raise ValueError(f"rank_threshold: {len(thresholds)} values for {len(self.tasks)} tasks")
        if not all(np.isfinite(e) and e >= 0.0 for e in thresholds):
            raise ValueError("rank_threshold: expected finite nonnegative values")
        self.rank_thresholds = thresholds
        if rank_transition not in ("hard", "smooth"):
            raise ValueError(f"rank_transition: expected 'hard' or 'smooth', got {rank_transition!r}")
        if np.ndim(transition_width) == 0:
            widths = [float(cast(float, transition_width))] * len(self.tasks)
        else:
            widths = [float(w) for w in cast(Sequence[float], transition_width)]
            if len(widths) != len(self.tasks):
                raise ValueError(f"transition_width: {len(widths)} values for {len(self.tasks)} tasks")
        if not all(np.isfinite(w) and w > 0.0 for w in widths):
            raise ValueError("transition_width: expected finite positive values")
        self.rank_transition = rank_transition
        self.transition_widths = widths
        self.nv = int(model_estimate.nv)

    def compute(self, xi, zeta, accelerations) -> ControlOutput:
        """``tau`` (eq. 18) for the desired task accelerations ``a_i`` (one per task)."""
        xi = np.asarray(xi, dtype=float)
        zeta = np.asarray(zeta, dtype=float)
        if len(accelerations) != len(self.tasks):
            raise ValueError(f"accelerations: expected {len(self.tasks)} vectors, got {len(accelerations)}")
        model, nv = self.model, self.nv
        I = np.eye(nv)

        M = model.mass_matrix(xi)
        n = model.bias_forces(xi, zeta)  # eq. (6)
        M_inv = np.linalg.inv(M)
        M_inv = 0.5 * (M_inv + M_inv.T)

        N = I  # N_1 = I
        sum_N_tau = np.zeros(nv)  # sum_{j<i} N_j tau_j
        eigenvalues: list[np.ndarray] = []
        transition_weights: list[np.ndarray] = []
        out = ControlOutput(
            tau=np.zeros(nv),  # eq. (18) below
            task_torques=[],
            projectors=[],
            task_inertias=[],
            ranks=[],
            controllable_bases=[],
            eigenvalues=eigenvalues,
            transition_weights=transition_weights,
        )
        for task, a, eps, width in zip(
            self.tasks, accelerations, self.rank_thresholds, self.transition_widths
        ):
            J = task.jacobian(model, xi)
            J_dot_zeta = task.bias_acceleration(model, xi, zeta)
            a = np.asarray(a, dtype=float)
            if a.shape != (J.shape[0],):
                raise ValueError(f"accelerations: task {task!r} expects shape ({J.shape[0]},), got {a.shape}")
            J_M_inv = J @ M_inv

            Phi = J_M_inv @ N @ J.T  # (11): Lambda_i^-1 = J_i M^-1 N_i J_i^T
            Phi = 0.5 * (Phi + Phi.T)
            s, U = np.linalg.eigh(Phi)
            s, U = s[::-1], U[:, ::-1]  # decreasing
            keep = s > eps
            U_k = U[:, keep]
            if self.rank_transition == "hard":
                weights = np.ones(U_k.shape[1])
            else:
                weights = blend_weight(s[keep], eps, width)
            if np.all(weights == 1.0):
                Lambda = (U_k / s[keep]) @ U_k.T  # U_k diag(1/s_k) U_k^T
            else:
                Lambda = (U_k * (weights / s[keep])) @ U_k.T  # U_k diag(h_k/s_k) U_k^T

            tau_i = J.T @ (Lambda @ (a - J_dot_zeta - J_M_inv @ sum_N_tau))  # (17)

            out.task_torques.append(tau_i)
            out.projectors.append(N)
            out.task_inertias.append(Lambda)
            out.ranks.append(int(np.count_nonzero(keep)))
            out.controllable_bases.append(U_k)
            eigenvalues.append(s)
            transition_weights.append(weights)

            sum_N_tau = sum_N_tau + N @ tau_i
            J_bar_T = Lambda @ J_M_inv  # (10): Jbar_i^T = Lambda_i J_i M^-1
            N = (I - N @ J.T @ J_bar_T) @ N  # (9)

        out.tau = sum_N_tau + n  # (18)
        return out

    def __repr__(self):
        smooth = (
            f", rank_transition='smooth', transition_width={self.transition_widths}"
            if self.rank_transition == "smooth"
            else ""
        )
        return (
            f"TaskPriorityController({len(self.tasks)} tasks, rank_threshold={self.rank_thresholds}{smooth})"
        )
