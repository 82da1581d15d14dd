"""The study engine: the runs of any study, their summary.json, run files and figures.

:func:`run` ``(spec, runs=..., out=...)`` runs, for every law set ``L`` of the study
(``pd``, ``gsta``, user-registered ones):

- ``L``: the controller on the study's estimate, the plant of ``[plant]``;
- ``L_perfect``: the plant is the estimate (the baseline where ``x_ddot_i = a_i``);
- ``L_actuated`` (``actuators=True``, a vehicle with thrusters): ``tau`` through the
  :class:`~uvms_osc.ThrusterAllocator` (``[allocation]``) and the plant's actuator lag and
  limits;
- with ``rank_transition="smooth"`` (a vehicle with joints) every run uses the smooth rank
  transition with the study's ``run.transition_width``, and ``L_hard`` runs with the hard
  threshold for comparison (``transition_comparison`` in the summary).

Every run's metadata carries its model: ``plant_model`` and ``estimate_model``
(``Model.to_dict()``), ``study`` (the study as plain data) and ``run`` (its name), so a saved
run can be rebuilt without guessing. :mod:`uvms_osc.studies.metrics` has the numbers.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._metadata import git_commit, package_version
from ..simulation import _jsonable
from . import build
from .metrics import TaskInfo, summarize, transition_comparison
from .spec import StudySpec, load

__all__ = [
    "run",
    "run_case",
    "run_names",
    "default_runs",
    "parse_run",
    "format_summary",
    "Variant",
    "VARIANTS",
    "register_variant",
    "actuation_of",
]


@dataclass(frozen=True)
class Variant:
    """What a run-name suffix changes in a run of a law set.

    ``plant``: ``"plant"`` (the study's plant) or ``"estimate"`` (the perfect model);
    ``actuated``: through a :class:`~uvms_osc.ThrusterAllocator` (``allocator``: its further
    keyword arguments) and the plant's actuators (``loop``: further keyword arguments of the
    loops for them); ``rank_transition``: forced (``"hard"`` for the comparison runs);
    ``added_by``: ``"actuators"`` or ``"smooth"``, the mode that adds the variant to a run
    selection for every law selected plainly (or as its perfect-model run, for
    ``"actuators"``).
    """

    plant: str = "plant"
    actuated: bool = False
    rank_transition: str | None = None
    allocator: dict = field(default_factory=dict)
    loop: dict = field(default_factory=dict)
    added_by: str | None = None


#: run-name suffix -> :class:`Variant` (:func:`register_variant` adds one)
VARIANTS: dict[str, Variant] = {
    "": Variant(),
    "_perfect": Variant(plant="estimate"),
    "_actuated": Variant(actuated=True, added_by="actuators"),
    "_hard": Variant(rank_transition="hard", added_by="smooth"),
}


def register_variant(suffix: str, variant: Variant, *, replace: bool = False) -> None:
    """Add a run variant: ``L{suffix}`` then runs for every law set ``L`` of any study (e.g.
    an actuated run with another allocator priority or command stage)."""
    if not isinstance(suffix, str) or not suffix.startswith("_"):
        raise ValueError(f"suffix: expected a string starting with '_', got {suffix!r}")
    if not isinstance(variant, Variant):
        raise TypeError(f"variant: expected a uvms_osc.studies.engine.Variant, got {variant!r}")
    if suffix in VARIANTS and not replace:
        raise ValueError(f"variant {suffix!r} is already registered (pass replace=True)")
    VARIANTS[suffix] = variant


def parse_run(spec: StudySpec, name: str) -> tuple[str, str]:
    """``(law, variant)`` of a run name (``"gsta_actuated"`` -> ``("gsta", "_actuated")``)."""
    for variant in sorted(VARIANTS, key=len, reverse=True):
        if variant and name.endswith(variant) and name[: -len(variant)] in spec.laws:
            return name[: -len(variant)], variant
    if name in spec.laws:
        return name, ""
    raise ValueError(f"runs: unknown run {name!r}; expected some of {run_names(spec)}")


def run_names(spec: StudySpec) -> list[str]:
    """Every run name of the study."""
    return [f"{law}{v}" for v in VARIANTS for law in spec.laws]


def default_runs(spec: StudySpec) -> tuple[str, ...]:
    """Every law on the plant, then every law on the perfect model."""
    return tuple(spec.laws) + tuple(f"{law}_perfect" for law in spec.laws)


def _backend(backend: str) -> str:
    if backend in ("auto", "rust"):
        return "rust"
    if backend == "reference":
        return "reference"
    raise ValueError(f"backend: expected 'rust', 'reference' or 'auto', got {backend!r}")


def _controller(backend: str, estimate, tasks, options):
    Controller: Any
    if backend == "reference":
        from ..reference.controller import TaskPriorityController as NumPyController

        Controller = NumPyController
    else:
        from .._core import TaskPriorityController as CoreController

        Controller = CoreController
    if (options.rank_transition or "hard") == "hard":
        return Controller(estimate, tasks, rank_threshold=_threshold(options))
    extra = (
        {} if options.transition_width is None else {"transition_width": _listify(options.transition_width)}
    )
    return Controller(
        estimate, tasks, rank_threshold=_threshold(options), rank_transition=options.rank_transition, **extra
    )


def _threshold(options):
    from ..options import _listify

    t = _listify(options.rank_threshold)
    if t is None:
        raise ValueError("run.rank_threshold: the study must set it")
    return t


def _listify(x):
    return list(x) if isinstance(x, tuple) else x


def _loop(
    plant, controller, sc, law: str, options, native, diagnostics_every: int, allocator=None, actuation=None
):
    """One closed loop: natively (``uvms_osc.Simulator``) when the plant and the controller
    are Rust objects and ``native`` is not False, else through ``uvms_osc.simulate``.
    ``metadata["loop"]`` says which ran."""
    from .._core import Model, TaskPriorityController

    laws = sc.laws(law)
    rust = isinstance(plant, Model) and isinstance(controller, TaskPriorityController)
    if native and not rust:
        raise RuntimeError("native=True needs a Rust plant and a Rust controller")
    if native is None and not _mirrored(laws, sc.references):
        rust = False  # a user's law or reference: the Python loop calls it back
    extra: dict[str, Any] = {}
    if allocator is not None:
        extra["allocator"] = allocator
        if options.faults:  # thruster faults (RunOptions.faults), the allocator told or not
            extra.update(faults=list(options.faults), tell_allocator=options.tell_allocator)
        if options.command_stage != "hold":
            extra["command_stage"] = options.command_stage
        extra.update(actuation or {})
    if options.current is not None:
        extra["current"] = options.current
    if rust and native is not False:
        sim = _simulator(plant, controller, sc, laws, options, **extra)
        sim.run()
        res = sim.result()
        if diagnostics_every:
            from ..diagnostics import record_diagnostics

            record_diagnostics(res, plant, controller, every=diagnostics_every, tasks=sc.tasks)
        res.metadata["loop"] = "uvms_osc.Simulator (native)"
    else:
        res = _simulate(plant, controller, sc, laws, options, diagnostics=diagnostics_every, **extra)
        res.metadata["loop"] = "uvms_osc.simulate (Python)"
    return res


def actuation_of(spec: StudySpec, variant: Variant, estimate) -> tuple[Any, dict]:
    """``(allocator, loop keywords)`` of an actuated run of ``variant``: a fresh
    :class:`~uvms_osc.ThrusterAllocator` on the controller's model ``estimate`` with the
    study's ``[allocation]`` settings and the variant's, and the variant's further loop
    keywords (its command stage). Raises ValueError for a vehicle without thrusters."""
    if int(getattr(estimate, "n_thrusters", 0)) == 0:
        raise ValueError(f"study {spec.name!r}: the vehicle has no thrusters, so no actuated runs")
    from .._core import ThrusterAllocator

    kwargs: dict[str, Any] = {"regularization": spec.allocation["regularization"]}
    if spec.allocation["weights"] is not None:
        kwargs["weights"] = spec.allocation["weights"]
    kwargs.update(variant.allocator)
    return ThrusterAllocator(estimate, **kwargs), dict(variant.loop)


def _period(options) -> dict:
    """The loops' control-period keywords of the run options (none at their defaults)."""
    if options.control_dt is None and options.record == "control":
        return {}
    return {"control_dt": options.control_dt, "record": options.record}


def _simulator(plant, controller, sc, laws, options, **extra):
    """The native loop of the scenario ``sc`` with ``laws``, not yet run: the run options'
    horizon, step, integrator, control period and recording; ``extra``: the loop's other
    keywords (current, allocator, faults, command stage)."""
    from .._core import Simulator

    return Simulator(
        plant,
        controller,
        laws,
        sc.references,
        sc.xi0,
        sc.zeta0,
        options.t_final,
        options.dt,
        options.integrator,
        **_period(options),
        **extra,
    )


def _simulate(plant, controller, sc, laws, options, **extra):
    """The same run through the Python loop (``uvms_osc.simulate``), run."""
    from ..simulation import simulate

    return simulate(
        plant,
        controller,
        laws,
        sc.references,
        sc.xi0,
        sc.zeta0,
        options.t_final,
        options.dt,
        integrator=options.integrator,
        tasks=sc.tasks,
        **_period(options),
        **extra,
    )


def _mirrored(laws, references) -> bool:
    """True if the native loop can run every law and reference itself (``native_spec()``)."""
    for piece in (*laws, *references):
        spec = getattr(piece, "native_spec", None)
        if not callable(spec) or spec() is None:
            return False
    return True


def _models(spec: StudySpec, backend: str):
    est_dict = build.model_dict(spec.vehicle, "vehicle")
    estimate = build._model(est_dict, backend, "vehicle")
    plant, current = build.plant_model(spec, est_dict, backend)
    return estimate, plant, current


def run_case(
    spec: StudySpec,
    name: str,
    backend: str = "auto",
    native: bool | None = None,
    diagnostics_every: int | None = None,
    rank_transition: str | None = None,
    estimate=None,
    plant=None,
    controller_factory=None,
    models=None,
):
    """One run of the study by name (:func:`parse_run`). ``estimate``/``plant`` replace the
    study's models (objects of either backend), ``controller_factory(model, tasks,
    rank_threshold=..., [rank_transition=..., transition_width=...])`` its controller;
    ``models`` is a ``(estimate, plant, current)`` already built."""
    spec = load(spec)
    law, suffix = parse_run(spec, name)
    variant = VARIANTS[suffix]
    backend = _backend(backend)
    if models is None:
        models = _models(spec, backend) if (estimate is None or plant is None) else (None, None, None)
    est = estimate if estimate is not None else models[0]
    pl = plant if plant is not None else models[1]
    current = models[2]
    if variant.plant == "estimate":
        pl = est
    options = spec.run
    if rank_transition is not None:
        options = options.replace(rank_transition=rank_transition)
    if variant.rank_transition is not None:
        options = options.replace(rank_transition=variant.rank_transition)
    if current is not None and options.current is None and variant.plant != "estimate":
        options = options.replace(current=current)
    sc = build.scenario(spec, est)
    if controller_factory is not None:
        kw: dict[str, Any] = {"rank_threshold": _threshold(options)}
        if (options.rank_transition or "hard") != "hard":
            kw["rank_transition"] = options.rank_transition
            if options.transition_width is not None:
                kw["transition_width"] = _listify(options.transition_width)
        controller = controller_factory(est, sc.tasks, **kw)
    else:
        controller = _controller(backend, est, sc.tasks, options)
    d_every = spec.outputs["diagnostics_every"] if diagnostics_every is None else int(diagnostics_every)
    allocator = None
    actuation: dict[str, Any] = {}
    if variant.actuated:
        allocator, actuation = actuation_of(spec, variant, est)
        d_every = 0  # the disturbance decomposition assumes the plant gets tau
    t0 = time.perf_counter()
    res = _loop(pl, controller, sc, law, options, native, d_every, allocator, actuation)
    res.metadata["wall_time_s"] = time.perf_counter() - t0
    res.metadata.update(
        {
            "run": name,
            "law": law,
            "vehicle": spec.name,
            "backend": backend,
            "rank_threshold": _listify(options.rank_threshold),
            "rank_task_index": spec.rank_task,
            "waypoints": sc.waypoints,
            "study": spec.to_dict(),
            "run_options": _plain_options(options),
            "estimate_model": _to_dict(est),
            "plant_model": _to_dict(pl),
        }
    )
    return res


def _plain_options(options) -> dict:
    try:
        return options.to_dict()
    except TypeError:
        return options.replace(current=None).to_dict() | {"current": repr(options.current)}


def _to_dict(model):
    to_dict = getattr(model, "to_dict", None)
    return to_dict() if callable(to_dict) else None


def _run_named(args):
    data, source, name, kwargs = args
    spec = StudySpec.from_dict(data, source=source, check=False)
    return name, run_case(spec, name, **kwargs)


def _check_variants(spec: StudySpec, runs, estimate) -> None:
    for r in runs:
        _, suffix = parse_run(spec, r)
        if VARIANTS[suffix].actuated and int(estimate.n_thrusters) == 0:
            raise ValueError(
                f"--actuators: study {spec.name!r} has no thrusters on its vehicle "
                "(add [[thrusters]] to the model or hydrodynamics file)"
            )


def run(
    spec: StudySpec | str | os.PathLike,
    runs=None,
    out: str | os.PathLike | None = None,
    backend: str = "auto",
    jobs: int = 1,
    figures: bool | None = None,
    animate: bool = False,
    actuators: bool | None = None,
    rank_transition: str | None = None,
    diagnostics_every: int | None = None,
    overrides: Any = None,
    verbose: bool = True,
    native: bool | None = None,
    estimate=None,
    plant=None,
    controller_factory=None,
) -> dict:
    """Run the study and write ``summary.json``, ``runs/<run>.npz|json|csv`` and the figures
    to ``out`` (nothing is written without ``out``). Returns the summary dict, with the
    :class:`~uvms_osc.SimulationResult` objects under the key ``"results"`` removed before
    writing.

    ``runs``: names (:func:`run_names`; default :func:`default_runs`). ``actuators`` (default
    the study's ``allocation.enabled``) adds ``L_actuated`` for every law ``L`` among the
    runs; ``rank_transition="smooth"`` runs everything smoothly and adds ``L_hard``. ``jobs >
    1``: the runs in that many processes (not with ``estimate``/``plant``/
    ``controller_factory`` objects, which may not pickle: then a ValueError).
    """
    spec = load(spec, overrides)
    backend_name = _backend(backend)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: expected an integer >= 1, got {jobs!r}")
    custom = estimate is not None or plant is not None or controller_factory is not None
    if jobs > 1 and custom:
        raise ValueError(
            "jobs > 1: the runs would need the custom model/controller objects in other processes"
        )
    if rank_transition is None:
        rank_transition = spec.run.rank_transition or "hard"
    if rank_transition not in ("hard", "smooth"):
        raise ValueError(f"rank_transition: expected 'hard' or 'smooth', got {rank_transition!r}")
    actuators = spec.allocation["enabled"] if actuators is None else bool(actuators)
    runs = tuple(default_runs(spec) if runs is None else runs)
    if not runs:
        raise ValueError("runs: expected at least one run")
    for r in runs:
        parse_run(spec, r)
    models = None if custom else _models(spec, backend_name)
    est_check = estimate if estimate is not None else models[0]  # type: ignore[index]
    if actuators and int(est_check.n_thrusters) == 0:
        raise ValueError(
            f"--actuators: study {spec.name!r} has no thrusters on its vehicle "
            "(add thrusters to its model or hydrodynamics file)"
        )
    if rank_transition == "smooth" and int(est_check.n_joints) == 0:
        raise ValueError(
            f"--rank-transition smooth: study {spec.name!r} has no joints, so no task can lose rank to an arm"
        )
    laws = [parse_run(spec, r)[0] for r in runs if parse_run(spec, r)[1] in ("", "_perfect")]
    for mode, on, selected in (("actuators", actuators, laws), ("smooth", rank_transition == "smooth", None)):
        if not on:
            continue
        for suffix, variant in VARIANTS.items():
            if variant.added_by == mode:
                chosen = selected if selected is not None else [r for r in runs if r in spec.laws]
                runs += tuple(
                    f"{law}{suffix}" for law in spec.laws if law in chosen and f"{law}{suffix}" not in runs
                )
    _check_variants(spec, runs, est_check)
    smooth = rank_transition if rank_transition != "hard" else None

    kwargs: dict[str, Any] = {
        "backend": backend_name,
        "native": native,
        "diagnostics_every": diagnostics_every,
    }
    if smooth:
        kwargs["rank_transition"] = smooth
    results = {}
    if jobs > 1:
        data = spec.to_dict()
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for name, res in ex.map(_run_named, [(data, spec.source, r, kwargs) for r in runs]):
                results[name] = res
                if verbose:
                    print(f"  {name}: {res.status}, {res.metadata['wall_time_s']:.1f} s", flush=True)
    else:
        for r in runs:
            res = run_case(
                spec,
                r,
                estimate=estimate,
                plant=plant,
                controller_factory=controller_factory,
                models=models,
                **kwargs,
            )
            results[r] = res
            if verbose:
                print(f"  {r}: {res.status}, {res.metadata['wall_time_s']:.1f} s", flush=True)

    est_model = estimate if estimate is not None else models[0]  # type: ignore[index]
    summary = _summary(spec, results, est_model, backend_name if not custom else "custom", actuators, smooth)
    if out is not None:
        out = os.fspath(out)
        os.makedirs(os.path.join(out, "runs"), exist_ok=True)
        for name, res in results.items():
            res.save(os.path.join(out, "runs", name))
        with open(os.path.join(out, "summary.json"), "w") as f:
            json.dump(_jsonable(summary), f, indent=2)
        if spec.figures["enabled"] if figures is None else figures:
            summary["figures"] = study_figures(spec, results, out, est_model)
        if animate:
            summary["animations"] = animations(spec, results, out, est_model)
    if verbose:
        print(format_summary(summary), flush=True)
        if summary.get("actuated_comparison"):
            from ..actuated_variants import format_table

            lag = (summary.get("actuators") or {}).get("thruster_time_constant_s")
            print(format_table(summary["actuated_comparison"], lag), flush=True)
    return summary


def _infos(spec: StudySpec, results: dict) -> list[TaskInfo]:
    first = next(iter(results.values()))
    return [TaskInfo(t["role"], t["kind"], rec.dim) for t, rec in zip(spec.tasks, first.tasks)]


def _summary(spec: StudySpec, results: dict, estimate, backend: str, actuators: bool, smooth) -> dict:
    infos = _infos(spec, results)
    k = spec.rank_task
    label, dk = f"m{k + 1}", infos[k].dim
    opts = spec.run
    summary: dict[str, Any] = {
        "description": spec.description,
        "study": spec.name,
        "study_file": spec.source,
        "t_final": opts.t_final,
        "dt": opts.dt,
        "integrator": opts.integrator,
        "control_dt": opts.control_dt,
        "backend": backend,
        "rank_threshold": _listify(opts.rank_threshold),
        "attitude_error_definition": "2*asin(|vec(q ⊗ q_d*)|), rad",
        f"{label}_full_definition": f"samples where the {infos[k].role} task has m_{k + 1} = {dk}",
        "tasks": [{"role": i.role, "kind": i.kind, "dim": i.dim} for i in infos],
        "rank_task": infos[k].role,
        "windows": {w: list(v) for w, v in spec.metrics["windows"].items()},
        "package_version": package_version(),
        "git_commit": git_commit(),
        "runs": {},
    }
    summary.update(spec.summary["notes"])
    if actuators:
        summary["actuators"] = _actuator_settings(spec, results)
        if spec.run.faults:
            summary["actuators"]["faults"] = [f.native_spec() for f in spec.run.faults]
            summary["actuators"]["tell_allocator"] = bool(spec.run.tell_allocator)
    if smooth:
        summary["rank_transition"] = smooth
        summary["transition_widths"] = list(
            np.broadcast_to(np.asarray(opts.transition_width, float), (len(spec.tasks),))
        )
    for name, res in results.items():
        entry = summarize(res, infos, k, spec.metrics, estimate)
        entry["wall_time_s"] = res.metadata.get("wall_time_s")
        summary["runs"][name] = entry
    if smooth:
        summary["transition_comparison"] = {
            law: transition_comparison(
                results[law], results[f"{law}_hard"], infos, k, spec.metrics["transition_window"]
            )
            for law in spec.laws
            if law in results and f"{law}_hard" in results
        }
    if actuators:
        from ..actuated_variants import comparison_table

        summary["actuated_comparison"] = comparison_table(summary["runs"])
    for law in spec.laws:  # the headline controllers, by their law names
        if law in summary["runs"]:
            summary[law] = summary["runs"][law]
    return summary


def _actuator_settings(spec: StudySpec, results: dict) -> dict:
    res = next((r for n, r in results.items() if n.endswith("_actuated")), None)
    out: dict[str, Any] = {
        "allocation": "min |A u - tau|^2 + regularization |u|^2 within the limits (BVLS)",
        "regularization": spec.allocation["regularization"],
    }
    if spec.allocation["weights"] is not None:
        out["weights"] = spec.allocation["weights"]
    if res is not None:
        d = res.metadata.get("plant_model") or {}
        thr = d.get("thrusters") or []

        def one(values):
            values = [v for v in values if v is not None]
            if not values:
                return None
            return values[0] if all(v == values[0] for v in values) else values

        out["thrust_limit_N"] = one([t.get("f_max") for t in thr])
        out["thruster_time_constant_s"] = one([t.get("time_constant") for t in thr])
        meta = res.metadata.get("actuators", {})
        nt = int(meta.get("n_thrusters", len(thr)))
        out["joint_effort_Nm"] = one(list(meta.get("plant_upper", []))[nt:])
    out.update(spec.summary["actuator_notes"])
    return out


# ---------------------------------------------------------------------------- figures
def study_figures(spec: StudySpec, results: dict, out_dir: str, estimate=None) -> list:
    """The study's figures: labels, reach and rank task from the study."""
    from .. import plotting

    k = spec.rank_task
    fig = spec.figures
    reach_distances = None
    if fig["reach_from"] is not None and estimate is not None:
        frame = spec.tasks[k].get("frame")
        if frame is not None:
            reach_distances = {
                run: np.array(
                    [
                        np.linalg.norm(
                            estimate.frame_pose(x, frame)[0] - estimate.frame_pose(x, fig["reach_from"])[0]
                        )
                        for x in res.xi
                    ]
                )
                for run, res in results.items()
            }
    base = next((i for i, t in enumerate(spec.tasks) if t["kind"] in ("frame", "position") and i != k), 0)
    from ..actuated_variants import figures as actuated_figures

    return actuated_figures(results, out_dir, base) + plotting.study_figures(
        results,
        out_dir,
        reach=fig["reach"],
        reach_distances=reach_distances,
        reach_label=fig["reach_label"] or (fig["reach_from"] or spec.roles[base]),
        tasks=(base, k),
        labels=(spec.roles[base].replace("_", "-"), spec.roles[k].replace("_", "-")),
    )


def animations(spec: StudySpec, results: dict, out_dir: str, estimate) -> list:
    """GIFs of the study's ``animation.runs`` (the first run if none of them ran)."""
    from ..animation import animate as write_animation

    a = spec.animation
    names = [r for r in a["runs"] if r in results] or list(results)[:1]
    paths = []
    for name in names:
        res = results[name]
        dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else spec.run.dt
        path = os.path.join(out_dir, f"{name}.gif")
        extra: dict[str, Any] = {} if a["box"] is None else {"base_box": tuple(a["box"])}
        write_animation(
            res,
            estimate,
            path,
            fps=a["fps"],
            every=max(1, int(round(a["every_s"] / dt))),
            title=f"{a['title'] or spec.vehicle['label']}, {name}",
            **extra,
        )
        paths.append(path)
    return paths


def format_summary(summary: dict) -> str:
    """A short table of the headline numbers: per run and task role, the RMS/max errors."""

    def f(x):
        return "   -    " if x is None else f"{x:8.4f}"

    tasks = summary.get("tasks") or []
    k = [t["role"] for t in tasks].index(summary["rank_task"]) if tasks else 1
    label = f"m{k + 1}"
    dk = tasks[k]["dim"] if tasks else 6
    lines = [f"run            task          error RMS/max            RMS {label}={dk}   t({label}<{dk})"]
    for run_name, s in summary["runs"].items():
        t_drop = s.get(f"t_{label}_below_{dk}")
        for t in tasks:
            entry = s.get(t["role"], {})
            for part in ("position_m", "attitude_rad", "error_norm"):
                if part not in entry:
                    continue
                st = entry[part]
                lines.append(
                    f"{run_name:14s} {t['role'][:13]:13s} {part[:3]} "
                    f"{f(st['all']['rms'])} / {f(st['all']['max'])}"
                    f"  {f(st[f'{label}_full']['rms'])}   "
                    + (f"{t_drop:6.2f}" if t_drop is not None else "  none")
                )
    return "\n".join(lines)


# The actuated study's variants (prioritized allocation, lag-aware command stage).
from ..actuated_variants import register_variants as _register_actuated_variants  # noqa: E402

_register_actuated_variants()
