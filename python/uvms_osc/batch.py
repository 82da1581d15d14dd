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
    (``plant, controller, task_laws, references, xi0, zeta0``, then ``t_final, dt`` and
    optionally ``integrator``, ``current``, ``allocator``, ``control_dt``, ``record``, or an
    ``options`` :class:`~uvms_osc.RunOptions` under them). A dict may give ``model_estimate,
    tasks`` (and ``rank_threshold``, ``rank_transition``, ``transition_width``, else those of
    its ``options``) instead of ``controller``. All cases need the same model size, number of
    recorded rows, ``dt``, control period and recording.

    Returns a dict: ``t`` (K,), ``xi`` (B, K, nq), ``zeta`` (B, K, nv), ``tau`` (B, K, nv),
    ``errors`` (one (B, K, dim_i) array per task), ``ranks`` (one (B, K) array per task),
    ``steps`` (integration steps taken per case), ``rows`` (rows recorded per case: one per
    control update, or per step with ``record="step"``) and ``status`` (per case, ``"ok"`` or why it stopped),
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
            opts = kw.get("options")
            rank = opts.controller_settings() if opts is not None else {}
            kw["controller"] = TaskPriorityController(
                kw.pop("model_estimate"),
                kw.pop("tasks"),
                kw.pop("rank_threshold", rank.get("rank_threshold")),
                kw.pop("rank_transition", rank.get("rank_transition", "hard")),
                kw.pop("transition_width", rank.get("transition_width")),
            )
        sims.append(Simulator(**kw))
    out = run_batch(sims, threads)
    out["simulators"] = sims
    return out
