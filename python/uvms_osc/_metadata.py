"""The metadata of a run, built in one place.

:func:`uvms_osc.simulate` and the native :class:`uvms_osc.Simulator` (which calls
:func:`run_metadata` from Rust) both describe a run with :func:`run_metadata`; the study and
:meth:`uvms_osc.SimulationResult.save` stamp files with :func:`package_version` and
:func:`git_commit`. This module imports nothing from the rest of the package.
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
from typing import Any

__all__ = ["package_version", "git_commit", "run_metadata", "actuator_metadata"]


@functools.cache
def package_version() -> str:
    """The installed version of ``uvms-osc``, or ``"unknown"`` (e.g. run from a source tree)."""
    try:
        from importlib.metadata import version

        return version("uvms-osc")
    except Exception:
        return "unknown"


@functools.cache
def git_commit() -> str | None:
    """``git rev-parse HEAD`` of the tree that holds the package, best effort (``None`` if
    unavailable). Looked up once per process."""
    try:
        here = os.path.dirname(os.path.abspath(__file__))
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5
        )
        if out.returncode != 0:
            return None
        return out.stdout.strip() or None
    except Exception:
        return None


def _qualname(obj) -> str:
    return type(obj).__module__ + "." + type(obj).__name__


def run_metadata(
    *,
    dt: float,
    t_final: float,
    integrator: str,
    plant_integration: str,
    laws,
    tasks,
    controller,
    plant,
    simulator: str | None = None,
    current=None,
    allocator=None,
    control_dt: float | None = None,
    record: str = "control",
    faults=None,
    tell_allocator=True,
    command_stage="hold",
) -> dict:
    """The settings of one closed-loop run, as stored in ``SimulationResult.metadata``.

    Keys: ``dt``, ``t_final``, ``integrator``, ``plant_integration`` (how the plant was
    stepped), ``laws`` (each law's ``parameters()``, else ``{"law": class name}``),
    ``task_specs`` (``repr`` of each task), ``rank_thresholds`` (the controller's, if it has
    them), ``controller`` and ``plant`` (qualified class names), ``simulator`` (only when
    given), ``current`` (the sea current as plain data, ``None`` in still water),
    ``package_version`` and ``git_commit``; ``actuators`` (:func:`actuator_metadata`)
    with an ``allocator`` (with its ``command_stage``, and ``faults`` and ``tell_allocator``
    when there are faults), and ``rank_transition`` / ``transition_widths`` when the
    controller's transition is not the default ``"hard"``; ``control_dt`` when the control
    period is not ``dt`` and ``record`` when it is not ``"control"``.
    """
    meta = {
        "dt": dt,
        "t_final": t_final,
        "integrator": integrator,
        "plant_integration": plant_integration,
        "laws": [
            law.parameters() if hasattr(law, "parameters") else {"law": type(law).__name__} for law in laws
        ],
        "task_specs": [repr(t) for t in tasks],
        "rank_thresholds": getattr(controller, "rank_thresholds", None),
        "controller": _qualname(controller),
        "plant": _qualname(plant),
    }
    if simulator is not None:
        meta["simulator"] = simulator
    meta["current"] = current
    if allocator is not None:
        actuators: dict[str, Any] = actuator_metadata(allocator, plant)
        actuators["command_stage"] = command_stage
        if faults:
            actuators["faults"] = [f.native_spec() if hasattr(f, "native_spec") else repr(f) for f in faults]
            actuators["tell_allocator"] = bool(tell_allocator)
        meta["actuators"] = actuators
    if getattr(controller, "rank_transition", "hard") != "hard":
        meta["rank_transition"] = controller.rank_transition
        meta["transition_widths"] = list(controller.transition_widths)
    meta["package_version"] = package_version()
    meta["git_commit"] = git_commit()
    if control_dt is not None and control_dt != dt:
        meta["control_dt"] = control_dt
    if record != "control":
        meta["record"] = record
    return meta


def actuator_metadata(allocator, plant) -> dict:
    """What a run with actuators records about them (JSON-friendly; an absent limit is None):
    the allocator's ``repr``, ``weights`` and ``regularization``, and the plant's actuator
    limits and time constants (what the lag and the clipping used)."""
    lower, upper = plant.actuator_limits

    def finite(values):
        return [float(x) if math.isfinite(x) else None for x in values]

    return {
        "allocator": repr(allocator),
        "weights": [float(w) for w in allocator.weights],
        "regularization": float(allocator.regularization),
        "priority": getattr(allocator, "priority", "flat"),
        "plant_lower": finite(lower),
        "plant_upper": finite(upper),
        "plant_time_constants": [float(x) for x in plant.actuator_time_constants],
        "n_thrusters": int(plant.n_thrusters),
    }
