"""The result of one controller evaluation, shared by the NumPy and the Rust controllers."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

__all__ = ["ControlOutput", "CoreControlOutput"]


@dataclass
class ControlOutput:
    """What ``TaskPriorityController.compute`` returns (eqs. 9-18, estimated model).

    Attributes
    ----------
    tau : numpy.ndarray, shape (nv,)
        The generalized force ``tau = sum_i N_i tau_i + n`` (eq. 18).
    task_torques : list of numpy.ndarray, shapes (nv,)
        ``tau_i`` (eq. 17), before projection by ``N_i``.
    projectors : list of numpy.ndarray, shapes (nv, nv)
        ``N_i`` (eq. 9); ``N_1 = I``.
    task_inertias : list of numpy.ndarray, shapes (dim_i, dim_i)
        ``Lambda_i`` (eq. 11), inverted on the kept eigen-directions only.
    ranks : list of int
        ``m_i``, the number of kept eigenvalues of ``Phi_i``.
    controllable_bases : list of numpy.ndarray, shapes (dim_i, m_i)
        Orthonormal kept eigenvectors of ``Phi_i = J_i M^-1 N_i J_i^T``, ordered by
        decreasing eigenvalue. Eigenvectors are defined up to sign (and rotation within
        repeated eigenvalues); compare ``U U^T`` across implementations, not ``U``.
    eigenvalues : list of numpy.ndarray or None
        Shapes (dim_i,): all eigenvalues of ``Phi_i``, decreasing (``None`` if an implementation does not
        report them).
    transition_weights : list of numpy.ndarray or None
        Shapes (m_i,): the weight of each controllable basis vector in ``Lambda_i``: all 1 with the hard
        rank transition; with the smooth one, the blend weight in ``(0, 1]`` (1 once the
        eigenvalue is above ``eps_i (1 + width)``). ``None`` if an implementation does not
        report them.
    """

    tau: np.ndarray
    task_torques: list[np.ndarray]
    projectors: list[np.ndarray]
    task_inertias: list[np.ndarray]
    ranks: list[int]
    controllable_bases: list[np.ndarray]
    eigenvalues: list[np.ndarray] | None = field(default=None)
    transition_weights: list[np.ndarray] | None = field(default=None)

    @property
    def n_tasks(self) -> int:
        """The number of tasks."""
        return len(self.task_torques)

    def projected_torques(self) -> list[np.ndarray]:
        """``N_i tau_i`` for every task (the summands of eq. 18 without ``n``)."""
        return [N @ t for N, t in zip(self.projectors, self.task_torques)]


class CoreControlOutput(ControlOutput):
    """The :class:`ControlOutput` of the Rust ``TaskPriorityController``.

    ``tau`` and ``ranks`` are set when it is built; every other field is converted from a
    copy of the solve's factors (``_core.ControlFactors``) when it is first read, and kept.
    ``projectors`` forms ``N_i`` (eq. 9) then, from the stacked ``J^T``, ``M^-1 N_i J_i^T`` and
    ``Lambda_i``, bitwise as the core's ``Projectors::Form`` does; a closed loop that reads
    only ``tau``, ``ranks`` and ``controllable_bases`` never pays for them. It pickles and
    copies as a plain :class:`ControlOutput` with every field converted.
    """

    #: the copied factors of the solve (``uvms_osc._core.ControlFactors``), set by the core
    _factors: Any

    @cached_property
    def task_torques(self) -> list[np.ndarray]:  # type: ignore[override]
        """``tau_i`` (eq. 17), one (nv,) array per task, converted on first read."""
        return self._factors.task_torques()

    @cached_property
    def projectors(self) -> list[np.ndarray]:  # type: ignore[override]
        """``N_i`` (eq. 9), one (nv, nv) array per task, formed on first read."""
        return self._factors.projectors()

    @cached_property
    def task_inertias(self) -> list[np.ndarray]:  # type: ignore[override]
        """``Lambda_i`` (eq. 11), one (dim_i, dim_i) array per task."""
        return self._factors.task_inertias()

    @cached_property
    def controllable_bases(self) -> list[np.ndarray]:  # type: ignore[override]
        """The kept eigenvectors of ``Phi_i``, one (dim_i, m_i) array per task."""
        return self._factors.controllable_bases()

    @cached_property
    def eigenvalues(self) -> list[np.ndarray]:  # type: ignore[override]
        """All eigenvalues of ``Phi_i``, decreasing, one (dim_i,) array per task."""
        return self._factors.eigenvalues()

    @cached_property
    def transition_weights(self) -> list[np.ndarray]:  # type: ignore[override]
        """The weight in (0, 1] of each kept direction, one (m_i,) array per task."""
        return self._factors.transition_weights()

    @property
    def n_tasks(self) -> int:
        """The number of tasks (from ``ranks``, so no factor is converted)."""
        return len(self.ranks)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return ControlOutput, (
            self.tau,
            self.task_torques,
            self.projectors,
            self.task_inertias,
            self.ranks,
            self.controllable_bases,
            self.eigenvalues,
            self.transition_weights,
        )


def _core_output(tau: np.ndarray, ranks: list[int], factors: Any) -> CoreControlOutput:
    """What the Rust ``compute`` returns (called from rust/py/control.rs)."""
    out = object.__new__(CoreControlOutput)
    d = out.__dict__
    d["tau"] = tau
    d["ranks"] = ranks
    d["_factors"] = factors
    return out
