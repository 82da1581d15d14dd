"""The seed's simulation study (Sec. 5, Figs. 3-6): deprecated entry points over the engine.

The study is the shipped study file ``uvms_osc/studies/data/eelume.toml`` and runs on the one
study engine, :func:`uvms_osc.studies.run` (``uvms-osc reproduce``); ``docs/study.md`` has
the design and the results, ``docs/study-file.md`` the file. What stays here forwards to it
with the old signatures: :func:`reproduce`, :func:`run_study_case`, :func:`summarize`, the
metric helpers (:mod:`uvms_osc.studies.metrics`) and :func:`resolve_backend`.
"""

from __future__ import annotations

from typing import Any

from .quaternion import attitude_angle
from .simulation import SimulationResult
from .studies.engine import format_summary as _format_summary
from .studies.metrics import (
    actuator_summary,
    max_tau_jump,
    oscillation,
    pose_error_norms,
    rank_drop_time,
    tau_jumps,
    tracking_rms,
)
from .studies.metrics import summarize as _summarize
from .studies.metrics import transition_comparison as _transition_comparison

__all__ = [
    "RUNS",
    "resolve_backend",
    "run_study_case",
    "summarize",
    "oscillation",
    "attitude_angle",
    "pose_error_norms",
    "rank_drop_time",
    "tracking_rms",
    "tau_jumps",
    "max_tau_jump",
    "actuator_summary",
    "transition_comparison",
    "reproduce",
    "format_summary",
]

#: run name -> (law, plant) of the default runs (any study: ``uvms_osc.studies.run_names``)
RUNS = {
    "pd": ("pd", "PERTURBED"),
    "gsta": ("gsta", "PERTURBED"),
    "pd_perfect": ("pd", "NOMINAL"),
    "gsta_perfect": ("gsta", "NOMINAL"),
}

_STUDY = "eelume"


def resolve_backend(backend: str = "auto"):
    """``(name, model_factory, controller_factory)`` for ``"rust"``, ``"reference"`` or
    ``"auto"`` (= ``"rust"``): factories of the Eelume model from Table 1 parameters and of a
    controller. The NumPy reference loads only for ``"reference"``."""
    from . import eelume

    if backend in ("auto", "rust"):
        from ._core import TaskPriorityController

        return "rust", eelume.model, TaskPriorityController
    if backend == "reference":

        def controller(model, tasks, rank_threshold, **transition):
            from .reference.controller import TaskPriorityController as ReferenceController

            return ReferenceController(model, tasks, rank_threshold=rank_threshold, **transition)

        return "reference", eelume.reference_model, controller
    raise ValueError(f"backend: expected 'rust', 'reference' or 'auto', got {backend!r}")


def _overrides(t_final, dt, integrator, rank_threshold, transition_width, scenario_kwargs=None) -> list:
    run: dict[str, Any] = {"t_final": t_final, "dt": dt, "integrator": integrator}
    if rank_threshold is not None:
        run["rank_threshold"] = rank_threshold
    if transition_width is not None:
        run["transition_width"] = transition_width
    out: list = [{"run": run}]
    if scenario_kwargs:
        from .scenarios.eelume_study import _scenario_overrides

        out.append(_scenario_overrides(**scenario_kwargs))
    return out


def run_study_case(
    law: str,
    plant_params,
    t_final=60.0,
    dt=0.01,
    integrator="euler",
    backend="auto",
    rank_threshold=None,
    diagnostics_every=10,
    model_factory=None,
    controller_factory=None,
    scenario_kwargs=None,
    native=None,
    actuators: bool = False,
    rank_transition: str = "hard",
    transition_width=None,
) -> SimulationResult:
    """One run of the Eelume study: the nominal-model controller with ``law`` on the plant
    with Table 1 parameters ``plant_params`` (``"PERTURBED"``, ``"NOMINAL"`` or an
    ``eelume.Parameters``); ``actuators``: through the thrusters; ``rank_transition``:
    ``"hard"`` or ``"smooth"``. Forwards to :func:`uvms_osc.studies.run_case`."""
    from . import eelume, studies

    spec = studies.load(
        _STUDY, _overrides(t_final, dt, integrator, rank_threshold, transition_width, scenario_kwargs)
    )
    if isinstance(plant_params, str):
        plant_params = getattr(eelume, plant_params)
    name, mf, cf = resolve_backend(backend)
    perfect = plant_params == eelume.NOMINAL
    estimate = plant = None
    if (
        model_factory is not None
        or actuators
        and perfect
        or not (perfect or plant_params == eelume.PERTURBED)
    ):
        mf = model_factory or mf
        estimate = mf(eelume.NOMINAL)
        plant = estimate if perfect else mf(plant_params)
    run = f"{law}_actuated" if actuators else f"{law}_perfect" if perfect else law
    res = studies.run_case(
        spec,
        run,
        backend=name,
        native=native,
        diagnostics_every=diagnostics_every,
        rank_transition=rank_transition,
        estimate=estimate,
        plant=plant,
        controller_factory=controller_factory,
    )
    res.metadata["plant_parameters"] = dict(plant_params.__dict__)
    res.metadata["estimate_parameters"] = dict(eelume.NOMINAL.__dict__)
    return res


def summarize(res: SimulationResult, t_settle: float = 5.0, t_before_drop: float = 2.0) -> dict:
    """The summary.json entry of one run (:func:`uvms_osc.studies.metrics.summarize`)."""
    metrics = dict((res.metadata.get("study") or {}).get("metrics") or {})
    metrics.update(t_settle=t_settle, before_drop=t_before_drop)
    return _summarize(res, metrics=metrics)


def transition_comparison(smooth: SimulationResult, hard: SimulationResult, window_s: float = 2.0) -> dict:
    """Smooth against hard rank transitions (:func:`uvms_osc.studies.metrics.transition_comparison`)."""
    return _transition_comparison(smooth, hard, window_s=window_s)


def reproduce(
    out_dir,
    t_final: float = 60.0,
    dt: float = 0.01,
    backend: str = "auto",
    integrator: str = "euler",
    runs=("pd", "gsta", "pd_perfect", "gsta_perfect"),
    rank_threshold=None,
    diagnostics_every: int = 10,
    figures: bool = True,
    jobs: int = 1,
    model_factory=None,
    controller_factory=None,
    verbose: bool = True,
    actuators: bool = False,
    rank_transition: str = "hard",
    transition_width=None,
) -> dict:
    """Run the Eelume study and write ``summary.json``, the run files and the figures to
    ``out_dir`` (:func:`uvms_osc.studies.run` on the shipped ``eelume`` study)."""
    from . import eelume, studies

    spec = studies.load(_STUDY, _overrides(t_final, dt, integrator, rank_threshold, transition_width))
    estimate = plant = None
    if model_factory is not None:
        estimate, plant = model_factory(eelume.NOMINAL), model_factory(eelume.PERTURBED)
    return studies.run(
        spec,
        runs=runs,
        out=out_dir,
        backend=backend,
        jobs=jobs,
        figures=figures,
        actuators=actuators,
        rank_transition=rank_transition,
        diagnostics_every=diagnostics_every,
        verbose=verbose,
        estimate=estimate,
        plant=plant,
        controller_factory=controller_factory,
    )


def format_summary(summary: dict) -> str:
    """A short human-readable table of the headline numbers."""
    return _format_summary(summary)
