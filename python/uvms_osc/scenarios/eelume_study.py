"""Deprecated: the Eelume study's scenario, now the shipped study file
``uvms_osc/studies/data/eelume.toml`` built by :func:`uvms_osc.studies.scenario`.

What replaces what: :func:`eelume_study` -> ``uvms_osc.studies.scenario(
uvms_osc.studies.load("eelume", overrides), model)``; the constants below are read from that
file (it is their one source); the paper's end-effector reference is the study reference
builder ``carry_then_reach`` (:mod:`uvms_osc.studies.references`). The robustness campaigns
and the tests still import this module; it stays until they port to the study engine.
"""

from __future__ import annotations

from ..studies import load as _load
from ..studies import scenario as _scenario
from ..studies.build import Scenario
from ..tasks import FrameTask, JointTask
from ..trajectories import MinJerkWaypoints

__all__ = [
    "KP",
    "KD",
    "KD_JOINTS",
    "GSTA_GAINS",
    "STUDY_TRANSITION_WIDTHS",
    "STUDY_ALLOCATION_REGULARIZATION",
    "BASE_WAYPOINTS",
    "EE_PULL_START",
    "EE_PULL_END",
    "EE_FAR_DISTANCE",
    "STUDY_RANK_THRESHOLD",
    "Scenario",
    "study_tasks",
    "base_trajectory",
    "pd_laws",
    "gsta_laws",
    "eelume_study",
]

_SPEC = _load("eelume", check=False)
_PD, _GSTA = _SPEC.laws["pd"], _SPEC.laws["gsta"]
_EE = _SPEC.references["end_effector"]
_BASE = _SPEC.references["base"]

KP = tuple(_PD["base"]["kp"])
KD = tuple(_PD["base"]["kd"])
KD_JOINTS = float(_PD["posture"]["kd"])
GSTA_GAINS = {k: v for k, v in _GSTA["base"].items() if k != "kind"}
BASE_WAYPOINTS = tuple(
    (t, tuple(p), tuple(r)) for t, p, r in zip(_BASE["times"], _BASE["positions"], _BASE["rpy"])
)
EE_PULL_START = float(_EE["pull_start"])
EE_PULL_END = float(_EE["pull_end"])
EE_FAR_DISTANCE = float(_EE["far_distance"])
STUDY_RANK_THRESHOLD = _SPEC.run.rank_threshold
STUDY_TRANSITION_WIDTHS = tuple(_SPEC.run.transition_width)
STUDY_ALLOCATION_REGULARIZATION = _SPEC.allocation["regularization"]


def study_tasks() -> list:
    """Base pose, end-effector pose, joint damping (in priority order)."""
    return [FrameTask("base"), FrameTask("end_effector"), JointTask()]


def pd_laws() -> list:
    return Scenario([], [], None, None, 0.0, 0.0, None, law_sets=_SPEC.laws, roles=_SPEC.roles).laws("pd")


def gsta_laws() -> list:
    return Scenario([], [], None, None, 0.0, 0.0, None, law_sets=_SPEC.laws, roles=_SPEC.roles).laws("gsta")


def base_trajectory(waypoints=BASE_WAYPOINTS) -> MinJerkWaypoints:
    return MinJerkWaypoints([w[0] for w in waypoints], [w[1] for w in waypoints], [w[2] for w in waypoints])


def _scenario_overrides(
    rank_threshold=None, base_waypoints=None, pull_start=None, pull_end=None, far_distance=None
) -> dict:
    over: dict = {}
    if rank_threshold is not None:
        over["run"] = {"rank_threshold": rank_threshold}
    if base_waypoints is not None:
        over["references"] = {
            "base": {
                "times": [float(w[0]) for w in base_waypoints],
                "positions": [list(map(float, w[1])) for w in base_waypoints],
                "rpy": [list(map(float, w[2])) for w in base_waypoints],
            }
        }
    ee = {
        k: float(v)
        for k, v in (("pull_start", pull_start), ("pull_end", pull_end), ("far_distance", far_distance))
        if v is not None
    }
    if ee:
        over.setdefault("references", {})["end_effector"] = ee
    return over


def eelume_study(
    model,
    t_final: float = 60.0,
    dt: float = 0.01,
    rank_threshold=None,
    base_waypoints=None,
    pull_start=None,
    pull_end=None,
    far_distance=None,
) -> Scenario:
    """The study scenario; ``model`` (either backend) supplies the initial end-effector pose."""
    over = _scenario_overrides(rank_threshold, base_waypoints, pull_start, pull_end, far_distance)
    over.setdefault("run", {}).update(t_final=t_final, dt=dt)
    return _scenario(_load("eelume", over, check=False), model)
