"""Deprecated: the BlueROV2-Alpha scenario, now the shipped study file
``uvms_osc/studies/data/bluerov2_alpha.toml`` built by :func:`uvms_osc.studies.scenario`
(docs/bluerov2_alpha.md has the design). The constants below are read from that file.
"""

from __future__ import annotations

from ..studies import load as _load
from ..studies import scenario as _scenario
from ..studies.build import Scenario

__all__ = [
    "BASE",
    "END_EFFECTOR",
    "REACH_OFFSET",
    "FAR_OFFSET",
    "EE_TIMES",
    "T_FINAL",
    "DT",
    "RANK_THRESHOLD",
    "EE_KP",
    "EE_KD",
    "EE_GSTA_GAINS",
    "BlueROV2AlphaScenario",
    "bluerov2_alpha_scenario",
]

_SPEC = _load("bluerov2-alpha", check=False)
_EE = _SPEC.references["end_effector"]
BASE = _SPEC.tasks[0]["frame"]
END_EFFECTOR = _SPEC.tasks[1]["frame"]
REACH_OFFSET = tuple(_EE["offsets"][1])
FAR_OFFSET = tuple(_EE["offsets"][-1])
EE_TIMES = tuple(_EE["times"])
T_FINAL = _SPEC.run.t_final
DT = _SPEC.run.dt
RANK_THRESHOLD = _SPEC.run.rank_threshold
EE_KP = float(_SPEC.laws["pd"]["end_effector"]["kp"])
EE_KD = float(_SPEC.laws["pd"]["end_effector"]["kd"])
EE_GSTA_GAINS = {k: v for k, v in _SPEC.laws["gsta"]["end_effector"].items() if k != "kind"}
BlueROV2AlphaScenario = Scenario


def bluerov2_alpha_scenario(
    model, t_final: float = T_FINAL, dt: float = DT, rank_threshold=RANK_THRESHOLD
) -> Scenario:
    """The scenario; ``model`` (either backend) gives the stowed jaw-tip position."""
    over = {"run": {"t_final": t_final, "dt": dt, "rank_threshold": rank_threshold}}
    return _scenario(_load("bluerov2-alpha", over, check=False), model)
