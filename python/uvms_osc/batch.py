"""Many independent closed loops at once, natively, on all cores.

Each case is a native :class:`uvms_osc.Simulator`; the Rust core runs them on rayon threads
with the GIL released. Cases never share state, so the stacked output is bitwise the same
for any thread count.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ._core import Simulator, TaskPriorityController, run_batch

__all__ = ["simulate_batch"]


def simulate_batch(cases: Sequence[Any], threads: int | None = None) -> dict[str, Any]:
    """Run every case to its horizon and stack the results.

    ``cases`` holds :class:`~uvms_osc.Simulator` objects, or dicts of its keyword arguments
    (``plant, controller, task_laws, references, xi0, zeta0, t_final, dt`` and optionally
    ``integrator``, ``current`` and ``allocator``). A dict may give ``model_estimate, tasks,
    rank_threshold`` (and optionally ``rank_transition``, ``transition_width``) instead of
    ``controller``. All cases need the same model size and number of steps.

    Returns a dict: ``t`` (K,), ``xi`` (B, K, nq), ``zeta`` (B, K, nv), ``tau`` (B, K, nv),
    ``errors`` (one (B, K, dim_i) array per task), ``ranks`` (one (B, K) array per task),
    ``steps`` (steps taken per case) and ``status`` (per case, ``"ok"`` or why it stopped),
    plus ``simulators``, from which ``sim.result()`` gives each full
    :class:`~uvms_osc.SimulationResult`.
    """
    sims = []
    for i, case in enumerate(cases):
        if isinstance(case, Simulator):
            sims.append(case)
            continue
        if not isinstance(case, dict):
            raise TypeError(f"cases[{i}]: expected a Simulator or a dict of its arguments")
        kw = dict(case)
        if "controller" not in kw:
            kw["controller"] = TaskPriorityController(
                kw.pop("model_estimate"),
                kw.pop("tasks"),
                kw.pop("rank_threshold", None),
                kw.pop("rank_transition", "hard"),
                kw.pop("transition_width", None),
            )
        sims.append(Simulator(**kw))
    out = run_batch(sims, threads)
    out["simulators"] = sims
    return out
