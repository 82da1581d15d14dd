"""Robustness campaigns: many perturbed plants, each law, summaries only.

:class:`Study` (and :func:`run`, its one-call form) runs the nominal-model controller of a
study (:mod:`uvms_osc.studies`: the Eelume's by default, any study file or shipped study)
on ``cases`` random plants per ``scale`` (:mod:`.sampling`), with each of its law sets, and
returns a :class:`pandas.DataFrame` with one row per ``(scale, case, law)``.

What a row holds (:attr:`Study.columns`, then the sampled factors of the families):

- ``scale``, ``case``, ``law``, ``seed`` (the case's seed, :func:`~.sampling.case_seed`:
  ``sample_plant(spec, families, scale, seed)`` rebuilds its plant, :meth:`Study.rerun` the
  row), ``status`` (``"ok"``, or where the run stopped: a diverging plant is a row, never an
  exception);
- the metric columns by task role (:func:`metric_columns`), over the samples where the
  study's rank task has full rank (``rank == dim``): ``<role>_position_rms`` and
  ``<role>_attitude_rms`` for a pose task (m, rad), ``<role>_position_rms`` for a position
  task. For the Eelume: ``base_position_rms``, ``base_attitude_rms``,
  ``end_effector_position_rms``, ``end_effector_attitude_rms`` over ``m_2 = 6``
  (:data:`METRICS`, the study's ``m2_full`` numbers);
- ``max_abs_tau`` (largest ``|tau_j|`` over the run), ``t_rank_drop`` (the first time the
  rank task's rank is below its dimension; NaN if never), ``steps`` (steps taken).

Only these summaries are kept, so memory is flat in the number of cases; ``keep_runs``
names the runs whose full :class:`~uvms_osc.SimulationResult` is kept (``Study.runs``).

Schedulers (``scheduler=``):

- ``"threads"``: chunks of runs go through the native batch runner
  (:func:`uvms_osc._core.run_batch`: rayon threads, GIL released) in this process;
  ``workers`` is the number of threads (default: all cores).
- ``"dask"``: a :class:`distributed.LocalCluster` of ``workers`` processes (one thread
  each), or ``"tcp://HOST:PORT"``: the scheduler of a running Dask cluster. Each task is a
  chunk of runs; the results come back through :func:`distributed.as_completed`. Only plain
  data cross: the study as data (``StudySpec.to_dict()``; its files are not read there), the
  nominal and the perturbed schema dicts, the current, numbers. Each worker loads the
  entry points of ``uvms_osc.studies`` (a user's kinds) and rebuilds its models and the
  scenario from the data. A run with a piece that is not native (a user's Python law) goes
  through :func:`uvms_osc.simulate` instead of the batch runner.

Every run is independent and its numbers do not depend on where it ran, so the same seed
gives a bitwise-identical table on any scheduler, worker count, thread count or chunk size.
Ctrl-C stops the campaign and returns the rows that finished (``Study.interrupted`` is
True).

Nothing is lost (``Study.run(out=DIR, resume=...)``, :mod:`.store`): the rows are journaled
as each chunk finishes and a resume runs only what is missing, to the same bytes. A run that
raises is a row with the error (the chunk's other runs are run alone, not lost). On Dask, a
chunk whose worker dies is re-run by Dask on another worker (its ``allowed-failures``); a
chunk that still fails is split, and only a run that fails alone is a row whose status
starts with ``"error: chunk failed: "`` (run again on resume).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import logging
import math
import os
import signal
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .sampling import _is_eelume, case_seed, sample_plant, study_family
from .store import CHUNK_FAILED, CampaignStore, write_table

__all__ = [
    "COLUMNS",
    "METRICS",
    "SCENARIOS",
    "Study",
    "run",
    "rerun",
    "run_chunk",
    "run_name",
    "table_columns",
    "metric_columns",
    "resolve_study",
    "default_families",
]

#: The metric columns (the RMS ones are what summary.json and the figure summarise).
METRICS = (
    "base_position_rms",
    "base_attitude_rms",
    "end_effector_position_rms",
    "end_effector_attitude_rms",
)
#: The columns every table has, in order; the sampled factors follow.
COLUMNS = ("scale", "case", "law", "seed", "status", *METRICS, "max_abs_tau", "t_rank_drop", "steps")

LAWS = ("pd", "gsta")

#: Old scenario names, kept as aliases of the shipped study they became.
SCENARIOS = {"eelume_study": "eelume"}


def metric_columns(tasks) -> list:
    """The metric columns of a study's tasks, named by role (``tasks``: ``(role, kind)``
    pairs, in priority order): a pose task (``frame``) has ``<role>_position_rms`` (m) and
    ``<role>_attitude_rms`` (rad), a position task ``<role>_position_rms``, any other task
    with a frame ``<role>_error_rms`` (the norm of its error). Joint-space tasks (``joint``,
    the posture) have none: they only resolve the redundancy. The Eelume's are
    :data:`METRICS`."""
    out = []
    for role, kind in tasks:
        if kind == "frame":
            out += [f"{role}_position_rms", f"{role}_attitude_rms"]
        elif kind == "position":
            out.append(f"{role}_position_rms")
        elif kind != "joint":
            out.append(f"{role}_error_rms")
    return out


def _spec_from_plain(data: dict):
    """The :class:`~uvms_osc.studies.StudySpec` of ``StudySpec.to_dict()``'s plain data,
    without reading any file: on a worker the study's files need not exist (its models
    come with the task as dicts). The client validated it."""
    from ..options import RunOptions
    from ..studies import StudySpec

    fields = dict(data)
    fields["tasks"] = tuple(dict(t) for t in fields["tasks"])
    fields["run"] = RunOptions.from_dict(fields["run"], path="run")
    return StudySpec(**fields)


@functools.lru_cache(maxsize=8)
def _worker_study(key: str):
    """A worker's study and plug-ins, once per process and study (``key``: its JSON)."""
    import json

    from ..studies import plugins

    plugins.load_all()  # the kinds of user plug-ins (entry points) in this process too
    return _spec_from_plain(json.loads(key))


def _setup(context: dict, model):
    """``(scenario, controller, options, metric tasks, rank task, study)`` of a chunk, on the
    controller's model."""
    import json

    from .._core import TaskPriorityController
    from ..studies import build

    spec = _worker_study(json.dumps(context["study"], sort_keys=True))
    options = spec.run.replace(t_final=context["t_final"], dt=context["dt"])
    spec = _replace_run(spec, options)
    sc = build.scenario(spec, model)
    kw = {"rank_threshold": _threshold(options.rank_threshold)}
    if (options.rank_transition or "hard") != "hard":
        kw["rank_transition"] = options.rank_transition
        if options.transition_width is not None:
            kw["transition_width"] = _threshold(options.transition_width)
    controller = TaskPriorityController(model, sc.tasks, **kw)
    info = [(t["role"], t["kind"], int(o.dim)) for t, o in zip(spec.tasks, sc.tasks)]
    return sc, controller, options, info, spec.rank_task, spec


def _law_variant(spec, name: str):
    """``(law, Variant)`` of a campaign's law name: a law set of the study, or one with an
    actuated variant's suffix (``"gsta_actuated"``: through the study's allocator, where the
    drawn thruster faults act). Raises ValueError for anything else."""
    from ..studies.engine import VARIANTS, parse_run

    try:
        law, suffix = parse_run(spec, name)
    except ValueError:
        law, suffix = name, None
    variant = VARIANTS.get(suffix) if suffix is not None else None
    if variant is None or not (suffix == "" or (variant.actuated and variant.plant == "plant")):
        raise ValueError(
            f"laws: unknown law {name!r}; study {spec.name!r} has {', '.join(spec.laws)} "
            "(or one of them with an actuated suffix such as '_actuated')"
        )
    return law, variant


def _actuation(spec, variant, estimate, options, run: dict) -> dict:
    """The loops' keywords for the actuators of an actuated run: a fresh allocator, the
    variant's command stage, and the study's thruster faults with the run's drawn ones
    (``run["faults"]``, family ``thruster_fault``). Empty for a run on ideal actuators
    (the drawn faults then have no thrusters to act on)."""
    if not variant.actuated:
        return {}
    from ..actuators import ThrusterFault
    from ..studies.engine import actuation_of

    allocator, kw = actuation_of(spec, variant, estimate)
    kw["allocator"] = allocator
    faults = [*options.faults, *(ThrusterFault(**f) for f in run.get("faults") or ())]
    if faults:
        kw.update(faults=faults, tell_allocator=options.tell_allocator)
    return kw


def _faults_plain(faults) -> list:
    """A sample's :class:`~uvms_osc.ThrusterFault` objects as plain data (for a worker)."""
    return [dataclasses.asdict(f) for f in faults]


def _replace_run(spec, options):
    import dataclasses

    return dataclasses.replace(spec, run=options)


def _threshold(x):
    return list(x) if isinstance(x, tuple) else x


def _metrics(t, errors, ranks, tau, info, rank_task) -> dict:
    """A row's numbers: per task of :func:`metric_columns`, the RMS of its errors over the
    samples where the rank task has full rank (``rank == dim``); the largest ``|tau_j|``;
    the first time the rank task's rank is below its dimension."""
    from ..studies.metrics import attitude_angle, rank_drop_time

    full = np.asarray(ranks[rank_task]) == info[rank_task][2]
    out: dict = {}

    def rms(x):
        x = x[full]
        return float(np.sqrt(np.mean(x**2))) if x.size else np.nan

    for (role, kind, _dim), e in zip(info, errors):
        if kind == "frame":
            out[f"{role}_position_rms"] = rms(np.linalg.norm(e[:, :3], axis=1))
            out[f"{role}_attitude_rms"] = rms(attitude_angle(e[:, 3:]))
        elif kind == "position":
            out[f"{role}_position_rms"] = rms(np.linalg.norm(e, axis=1))
        elif kind != "joint":
            out[f"{role}_error_rms"] = rms(np.linalg.norm(e, axis=1))
    out["max_abs_tau"] = float(np.max(np.abs(tau))) if tau.size else np.nan
    t_drop = rank_drop_time(t, ranks[rank_task], info[rank_task][2])
    out["t_rank_drop"] = np.nan if t_drop is None else t_drop
    return out


def _failed_row(run: dict, status: str, metrics) -> dict:
    row = {k: run[k] for k in ("scale", "case", "law", "seed")}
    row.update({"status": status, **{m: np.nan for m in metrics}})
    row.update({"max_abs_tau": np.nan, "t_rank_drop": np.nan, "steps": 0})
    row.update(run["factors"])
    return row


def _run_batch(sims, threads):
    """The native batch runner (a seam: tests put a failing run in through it)."""
    from .._core import run_batch

    return run_batch(sims, threads)


def _error_status(exc: BaseException) -> str:
    return f"error: {type(exc).__name__}: {exc}"


def _row_of(run: dict, out: dict, b: int, info, rank_task) -> dict:
    k = int(out.get("rows", out["steps"])[b])  # recorded rows: one per control update
    row = {key: run[key] for key in ("scale", "case", "law", "seed")}
    row["status"] = out["status"][b]
    errors = [e[b, :k] for e in out["errors"]]
    ranks = [r[b, :k] for r in out["ranks"]]
    row.update(_metrics(out["t"][:k], errors, ranks, out["tau"][b, :k], info, rank_task))
    row["steps"] = int(out["steps"][b])
    row.update(run["factors"])
    return row


def _keep_metadata(res, run: dict, context: dict) -> None:
    res.metadata.update(
        {
            "scale": run["scale"],
            "case": run["case"],
            "seed": run["seed"],
            "run": run_name(run["scale"], run["case"], run["law"]),
            "law": run["law"],
            "study": context["study"],
            "plant_model": run["plant"],
            "estimate_model": context["controller_spec"],
        }
    )


def _python_row(run, plant, controller, sc, law, act, options, current, context, info, rank_task, why):
    """A run whose pieces are not all native, through :func:`uvms_osc.simulate` (the
    Python loop, the same arithmetic, with the study's run options: its control period and
    recording) and the actuators ``act`` (:func:`_actuation`): ``(row, result)``, or
    ``(error row, None)``."""
    from ..studies.engine import _simulate

    try:
        res = _simulate(plant, controller, sc, sc.laws(law), options, current=current, **act)
        k = int(res.t.size)
        row = {key: run[key] for key in ("scale", "case", "law", "seed")}
        row["status"] = res.status
        errors = [np.asarray(rec.error) for rec in res.tasks]
        ranks = [np.asarray(rec.rank) for rec in res.tasks]
        row.update(_metrics(np.asarray(res.t), errors, ranks, np.asarray(res.tau), info, rank_task))
        # integration steps, as the native row counts them: every one of a finished run; of a
        # stopped one, its recorded control updates times the control period (in steps)
        every = 1
        if options.control_dt is not None and options.record != "step":
            every = int(round(options.control_dt / options.dt))
        row["steps"] = int(round(options.t_final / options.dt)) if res.status == "ok" else k * every
        row.update(run["factors"])
        if run.get("keep"):
            _keep_metadata(res, run, context)
        return row, res
    except Exception as exc:  # noqa: BLE001 - a row with the error (and why it was not native)
        return _failed_row(run, f"{_error_status(exc)} (not native: {why})", context["metrics"]), None


def run_chunk(context: dict, runs: list, threads: int | None = 1) -> tuple[list, dict]:
    """Run a chunk of runs natively and summarise each (what a scheduler's task does).

    ``context`` (:meth:`Study.context`): ``study`` (the study as plain data,
    ``StudySpec.to_dict()``), ``controller_spec`` (schema dict), ``t_final``, ``dt``,
    ``metrics`` (the metric columns). ``runs``: dicts with ``scale, case, law, seed, plant``
    (schema dict), ``current`` (None or a 3-vector), ``factors``, ``faults`` (the sample's
    drawn thruster faults as dicts, for an actuated ``law`` such as ``gsta_actuated``),
    ``keep``. Plain data in,
    plain data out: ``(rows, kept)`` with ``kept`` mapping ``(scale, case, law)`` to the
    full :class:`~uvms_osc.SimulationResult`, whose metadata carries its plant's and
    estimate's model dicts and the study.

    Never raises for a run: a run that raises (its plant or simulator cannot be built, or
    the native run itself fails) is a row whose status is ``"error: <Type>: <message>"``
    and the other runs of the chunk are unaffected; if what every run shares cannot be
    built (the controller's model, the scenario), every run of the chunk is such a row.
    """
    from .._core import Model
    from ..studies.engine import _simulator

    metrics = context["metrics"]
    kept: dict = {}
    try:
        estimate = Model.from_dict(context["controller_spec"])
        sc, controller, options, info, rank_task, spec = _setup(context, estimate)
    except Exception as exc:  # noqa: BLE001 - every run of the chunk reports it
        return [_failed_row(run, _error_status(exc), metrics) for run in runs], {}
    sims: list = []
    slots: list[int] = []
    rows: list[dict | None] = []
    for run in runs:
        try:
            plant = Model.from_dict(run["plant"])
            law, variant = _law_variant(spec, run["law"])
            act = _actuation(spec, variant, estimate, options, run)
            current = run.get("current")
            if current is None:
                current = options.current
            kw = {} if current is None else {"current": current}
            sim = _simulator(plant, controller, sc, sc.laws(law), options, **kw, **act)
        except TypeError as exc:
            # a piece without a native spec (a user's law, reference or task): the Python loop
            act = _actuation(spec, variant, estimate, options, run)  # a fresh allocator
            row, res = _python_row(
                run, plant, controller, sc, law, act, options, current, context, info, rank_task, exc
            )
            rows.append(row)
            if res is not None and run.get("keep"):
                kept[(run["scale"], run["case"], run["law"])] = res
            continue
        except Exception as exc:  # noqa: BLE001 - a plant that cannot even be built is a row
            rows.append(_failed_row(run, f"error: {exc}", metrics))
            continue
        slots.append(len(rows))
        rows.append(None)
        sims.append(sim)
    if not sims:
        return rows, kept
    try:
        batches = [(slots, sims, _run_batch(sims, threads))]
    except Exception:  # noqa: BLE001 - find the run that raised: each alone
        batches = []
        for i, sim in zip(slots, sims):
            try:
                batches.append(([i], [sim], _run_batch([sim], 1)))
            except Exception as exc:  # noqa: BLE001 - this run is a row with the error
                rows[i] = _failed_row(runs[i], _error_status(exc), metrics)
    for idx, batch_sims, out in batches:
        for b, (i, sim) in enumerate(zip(idx, batch_sims)):
            run = runs[i]
            try:
                rows[i] = _row_of(run, out, b, info, rank_task)
                if run.get("keep"):
                    res = sim.result()
                    _keep_metadata(res, run, context)
                    kept[(run["scale"], run["case"], run["law"])] = res
            except Exception as exc:  # noqa: BLE001 - its summary failed: a row with the error
                rows[i] = _failed_row(run, _error_status(exc), metrics)
    del batches
    return rows, kept


def _chunk_result(get, chunk, metrics):
    """``get()``'s ``(rows, kept)``; if the chunk itself failed (a worker died every time it
    ran it, a bug), its runs become rows whose status says why (:data:`~.store.CHUNK_FAILED`),
    so the rest of the campaign is kept, and a resume runs them again."""
    try:
        return get()
    except Exception as exc:  # noqa: BLE001 - reported in the rows, not lost
        return [_failed_row(run, f"{CHUNK_FAILED}{type(exc).__name__}: {exc}", metrics) for run in chunk], {}


@contextlib.contextmanager
def _sigint_ignored():
    """Ignore SIGINT while child processes start (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _as_key_test(keep_runs):
    if keep_runs is None:
        return lambda scale, case, law: False
    if callable(keep_runs):
        return keep_runs
    keys = {(float(s), int(c), str(law)) for s, c, law in keep_runs}
    return lambda scale, case, law: (float(scale), int(case), law) in keys


@dataclass
class Study:
    """A robustness campaign (see the module docstring); :meth:`run` returns the table.

    ``study``: the study whose controller, tasks, laws, references and run options every run
    uses (a :class:`~uvms_osc.studies.StudySpec`, a shipped name such as ``"eelume"`` or
    ``"bluerov2-alpha"``, a study file, a user study registered under the entry-point group
    ``uvms_osc.studies``, or a study as plain data); default the Eelume study, the seed's.
    ``overrides`` are layered over it (as :func:`uvms_osc.studies.load`'s).
    ``controller_spec``: the controller's (nominal) model as a schema dict, also the centre
    of the plant families (default: the study's vehicle). ``laws``: law sets of the study
    (default: all of them). ``t_final``, ``dt``: default the study's. ``families``: names
    in :data:`~.sampling.FAMILIES` or family objects, applied in order (default ``table1``
    where it applies, the Eelume, else ``generic``). ``keep_runs``: ``(scale, case, law)``
    keys, or a predicate ``f(scale, case, law)``. ``scenario="eelume_study"`` and
    ``scenario_kwargs={"rank_threshold": eps}`` are the older spelling of ``study="eelume"``
    and ``overrides={"run": {"rank_threshold": eps}}``.
    """

    # None: the study's (filled in by __post_init__, so afterwards each holds its value)
    controller_spec: Any = None
    scenario: str | None = None
    scenario_kwargs: dict = field(default_factory=dict)
    laws: Any = None
    scales: tuple = (0.0, 0.5, 1.0, 1.5, 2.0)
    cases: int = 20
    seed: int = 0
    t_final: Any = None
    dt: Any = None
    families: Any = None
    scheduler: str = "threads"
    workers: int | None = None
    chunk_size: int | None = None
    progress: bool = True
    keep_runs: object = None
    study: object = None
    overrides: object = None
    #: filled by run(): the kept runs, whether Ctrl-C stopped it, the wall time (s)
    runs: dict = field(default_factory=dict, init=False)
    interrupted: bool = field(default=False, init=False)
    #: the rows run by the last run() (without the ones a resume found done)
    n_ran: int = field(default=0, init=False)
    wall_time_s: float | None = field(default=None, init=False)

    def __post_init__(self):
        from ..studies import build

        self.spec = resolve_study(self.study, self.scenario, self.scenario_kwargs, self.overrides)
        spec = self.spec
        if self.scenario is None:
            self.scenario = spec.name
        if self.controller_spec is None:
            self.controller_spec = build.model_dict(spec.vehicle, "vehicle")
        self.scales = tuple(float(s) for s in self.scales)
        for s in self.scales:
            if not (math.isfinite(s) and s >= 0.0):
                raise ValueError(f"scales: expected finite numbers >= 0, got {s!r}")
        if self.laws is None:
            self.laws = tuple(spec.laws)
        if isinstance(self.laws, str):
            self.laws = (self.laws,)
        self.laws = tuple(self.laws)
        for law in self.laws:
            _law_variant(spec, law)
        if self.families is None:
            self.families = default_families(self.controller_spec, spec)
        if isinstance(self.families, str):
            self.families = (self.families,)
        self.families = tuple(study_family(f, spec, self.controller_spec) for f in self.families)
        if isinstance(self.cases, bool) or not isinstance(self.cases, (int, np.integer)) or self.cases < 1:
            raise ValueError(f"cases: expected a positive integer, got {self.cases!r}")
        self.t_final = spec.run.t_final if self.t_final is None else self.t_final
        self.dt = spec.run.dt if self.dt is None else self.dt
        for name in ("t_final", "dt"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: expected a positive finite number of seconds, got {v!r}")
            setattr(self, name, float(v))
        if not (self.scheduler in ("threads", "dask") or str(self.scheduler).startswith("tcp://")):
            raise ValueError(
                f"scheduler: expected 'threads', 'dask' or 'tcp://HOST:PORT', got {self.scheduler!r}"
            )
        if self.workers is not None and (not isinstance(self.workers, (int, np.integer)) or self.workers < 1):
            raise ValueError(f"workers: expected a positive integer, got {self.workers!r}")
        if self.chunk_size is not None and (
            not isinstance(self.chunk_size, (int, np.integer)) or self.chunk_size < 1
        ):
            raise ValueError(f"chunk_size: expected a positive integer, got {self.chunk_size!r}")
        self.metrics = tuple(metric_columns((t["role"], t["kind"]) for t in spec.tasks))
        self.columns = (
            "scale",
            "case",
            "law",
            "seed",
            "status",
            *self.metrics,
            "max_abs_tau",
            "t_rank_drop",
            "steps",
        )

    # ------------------------------------------------------------------------ the work
    @property
    def n_runs(self) -> int:
        """The rows of the table: ``len(scales) * cases * len(laws)``."""
        return len(self.scales) * self.cases * len(self.laws)

    @property
    def rank_label(self) -> str:
        """``m_i = d``: the rank task (1-based, the paper's notation) at full rank."""
        from .._core import Model
        from ..studies import build

        dim = int(build.tasks(self.spec, Model.from_dict(self.controller_spec))[self.spec.rank_task].dim)
        return f"m_{self.spec.rank_task + 1} = {dim}"

    @property
    def rank_role(self) -> str:
        """The role of the task whose rank the metrics follow (the study's ``rank_task``)."""
        return self.spec.roles[self.spec.rank_task]

    def context(self) -> dict:
        """What every task needs besides its runs: plain data (the study, not its files)."""
        return {
            "study": self.spec.to_dict(),
            "controller_spec": self.controller_spec,
            "t_final": float(self.t_final),
            "dt": float(self.dt),
            "metrics": list(self.metrics),
        }

    def iter_runs(self, skip=None):
        """Every run as a plain dict, in table order: scale, then case, then law. Lazy, so
        the plants of a big campaign are never all in memory. ``skip(scale, case, law)``:
        runs to leave out (a resume's finished rows); a case with nothing left is not
        sampled."""
        keep = _as_key_test(self.keep_runs)
        spec = self.controller_spec
        assert spec is not None  # __post_init__ sets it
        for scale in self.scales:
            for case in range(self.cases):
                laws = [law for law in self.laws if skip is None or not skip(scale, case, law)]
                if not laws:
                    continue
                seed = case_seed(self.seed, case)
                plant = sample_plant(self.controller_spec, self.families, scale, seed)
                for law in laws:
                    yield {
                        "scale": scale,
                        "case": case,
                        "law": law,
                        "seed": seed,
                        "plant": plant.spec,
                        "current": plant.current,
                        "factors": plant.factors,
                        "faults": _faults_plain(plant.faults),
                        "keep": bool(keep(scale, case, law)),
                    }

    def rerun(self, scale: float, case: int, law: str, seed: int | None = None):
        """One row of this campaign run alone, from its case's seed and the study: ``(row,
        result)``, the row as the campaign computes it (bitwise the same numbers) and the
        run in full (a :class:`~uvms_osc.SimulationResult` carrying its models and the
        study). ``seed`` is the row's ``seed`` column (default ``case_seed(self.seed,
        case)``)."""
        scale = float(scale)
        if law not in self.laws:
            raise ValueError(f"law: expected one of {list(self.laws)}, got {law!r}")
        seed = case_seed(self.seed, int(case)) if seed is None else int(seed)
        plant = sample_plant(self.controller_spec, self.families, scale, seed)
        run = {
            "scale": scale,
            "case": int(case),
            "law": law,
            "seed": seed,
            "plant": plant.spec,
            "current": plant.current,
            "factors": plant.factors,
            "faults": _faults_plain(plant.faults),
            "keep": True,
        }
        rows, kept = run_chunk(self.context(), [run], 1)
        return rows[0], kept.get((scale, int(case), law))

    @classmethod
    def from_directory(cls, out: str, **kwargs) -> Study:
        """The campaign whose directory is ``out``, from its ``campaign.json`` (the study,
        the controller's model, laws, scales, cases, seed, horizon, step, families);
        ``kwargs`` set the rest (scheduler, workers, ...). A family that is not built in
        must be passed again as ``families=``."""
        import json

        path = os.path.join(out, "campaign.json")
        try:
            with open(path) as f:
                settings = json.load(f)["settings"]
        except FileNotFoundError:
            raise ValueError(f"{path}: no campaign here (a campaign directory has campaign.json)") from None
        fams = kwargs.pop("families", None)
        if fams is None:
            fams = tuple(_family_from_settings(f, path) for f in settings["families"])
        return cls(
            settings["controller_spec"],
            study=settings["study"],
            laws=tuple(settings["laws"]),
            scales=tuple(settings["scales"]),
            cases=settings["cases"],
            seed=settings["seed"],
            t_final=settings["t_final"],
            dt=settings["dt"],
            families=fams,
            **kwargs,
        )

    def _chunks(self, size, skip=None):
        it = self.iter_runs(skip)
        while True:
            chunk = list(itertools.islice(it, size))
            if not chunk:
                return
            yield chunk

    def run(self, out: str | None = None, resume: bool = False):
        """Run the campaign; returns the table (:class:`pandas.DataFrame`).

        ``out``: a directory (:mod:`.store`): each chunk's rows are journaled to
        ``out/rows.jsonl`` as they finish (flushed), the kept runs saved under ``out/runs/``,
        and ``out/cases.csv`` written at the end, also when Ctrl-C stops the campaign. A
        directory that already holds a campaign is an error unless ``resume``: then only
        the runs missing from its journal are run (the settings must match its
        ``campaign.json``) and the table holds them all, byte for byte the table of an
        uninterrupted run.
        """
        import time

        from tqdm.auto import tqdm

        from .._metadata import git_commit, package_version

        self.runs, self.interrupted, self.n_ran = {}, False, 0
        rows: dict = {}
        store = None
        if out is not None:
            provenance = {"package_version": package_version(), "git_commit": git_commit()}
            store = CampaignStore(out, self.result_settings(), resume, provenance)
            rows.update(store.done)
        elif resume:
            raise ValueError("resume: needs out, the directory of the campaign to resume")
        keep = _as_key_test(self.keep_runs)

        def skip(scale, case, law):
            key = (float(scale), int(case), law)
            if key not in rows:
                return False
            # a kept run whose file a previous session did not write is run again
            return not (store is not None and keep(scale, case, law) and not _saved(store, key))

        t0 = time.perf_counter()
        bar = tqdm(
            total=self.n_runs,
            initial=sum(1 for k in rows if k in self._keys()),
            unit="run",
            disable=not self.progress,
            desc=f"robustness ({self.scheduler})",
        )

        def done(out_rows, kept):
            # the kept runs first, so a journaled row's run is always on disk
            for key, res in kept.items():
                self.runs[key] = res
                if store is not None:
                    res.save(store.path("runs", run_name(*key)))
            if store is not None:
                store.append(out_rows)
            for r in out_rows:
                rows[(float(r["scale"]), int(r["case"]), str(r["law"]))] = r
            self.n_ran += len(out_rows)
            bar.update(len(out_rows))

        try:
            if self.scheduler == "threads":
                self._run_threads(done, skip)
            else:
                self._run_dask(done, skip)
        except KeyboardInterrupt:
            self.interrupted = True
            logging.getLogger(__name__).warning(
                "interrupted: keeping the %d finished runs of %d", len(rows), self.n_runs
            )
        finally:
            bar.close()
            self.wall_time_s = time.perf_counter() - t0
            ordered = self.ordered_rows(rows)
            if store is not None:
                store.close()
                write_table(ordered, table_columns(ordered, self.columns), store.path("cases.csv"))
        return self._table(ordered)

    def _keys(self) -> set:
        return {(s, c, law) for s in self.scales for c in range(self.cases) for law in self.laws}

    def _run_threads(self, done, skip):
        threads = self.workers or os.cpu_count() or 1
        size = self.chunk_size or max(8, 2 * threads)
        ctx = self.context()
        for chunk in self._chunks(size, skip):
            out, kept = _chunk_result(
                functools.partial(run_chunk, ctx, chunk, threads), chunk, ctx["metrics"]
            )
            done(out, kept)

    def _run_dask(self, done, skip):
        from distributed import Client, LocalCluster, as_completed

        cluster = None
        if self.scheduler == "dask":
            # The worker processes start with SIGINT ignored (the disposition survives their
            # spawn), so Ctrl-C reaches this process only, which then shuts them down.
            with _sigint_ignored():
                cluster = LocalCluster(
                    n_workers=self.workers or os.cpu_count() or 1,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            client = Client(cluster)
        else:
            client = Client(self.scheduler)
        futures: dict = {}  # in flight: future -> its chunk
        try:
            size = self.chunk_size or 8
            # The context goes with every task (a few kB), not scattered once: a scattered
            # value lives only on the workers, and one that dies with them cannot be rebuilt.
            ctx = self.context()
            chunks = self._chunks(size, skip)
            retry: list = []  # runs of a failed chunk, to be run one at a time
            ac = as_completed()

            def submit(chunk):
                f = client.submit(run_chunk, ctx, chunk, 1, pure=False)
                futures[f] = chunk
                ac.add(f)

            def top_up():
                # About two chunks per worker thread in flight (re-read as workers join a
                # remote cluster): the campaign's plants are never all in memory.
                target = 2 * max(1, sum(client.nthreads().values()))
                while len(futures) < target:
                    chunk = [retry.pop(0)] if retry else next(chunks, None)
                    if chunk is None:
                        return
                    submit(chunk)

            top_up()
            for f in ac:
                chunk = futures.pop(f)
                if f.status == "error" and len(chunk) > 1:
                    # Dask re-runs the chunk of a worker that died on another one, up to its
                    # allowed-failures; a chunk that still failed (a run that kills its worker
                    # every time) is split, so that only that run is a failed row.
                    logging.getLogger(__name__).warning(
                        "a chunk of %d runs failed (%s); running them one at a time",
                        len(chunk),
                        f.exception(),
                    )
                    retry.extend(chunk)
                else:
                    out, kept = _chunk_result(f.result, chunk, ctx["metrics"])
                    done(out, kept)
                f.release()
                top_up()
        finally:
            for f in futures:
                f.cancel()
            client.close()
            if cluster is not None:
                cluster.close()

    def ordered_rows(self, rows: dict) -> list:
        """The rows of this campaign's keys in table order (scale as listed, then case, then
        law as listed): the canonical order of ``cases.csv``."""
        order = {law: i for i, law in enumerate(self.laws)}
        scale_index = {s: i for i, s in enumerate(self.scales)}
        keys = [k for k in rows if k[0] in scale_index and k[2] in order and 0 <= k[1] < self.cases]
        keys.sort(key=lambda k: (scale_index[k[0]], k[1], order[k[2]]))
        return [rows[k] for k in keys]

    def _table(self, rows):
        import pandas as pd

        df = pd.DataFrame(rows, columns=table_columns(rows, self.columns))
        df = df.astype({"case": "int64", "seed": "int64", "steps": "int64"}) if len(df) else df
        return df

    def result_settings(self) -> dict:
        """The settings that decide the rows, as plain data: a resumed campaign must have
        the same (``campaign.json``). The scheduler, workers, chunk size, progress and kept
        runs are not among them: they never change a row, and neither do the study's
        description, figures, animation, summary and outputs tables, which are left out."""
        study = {k: v for k, v in self.spec.to_dict().items() if k not in _PRESENTATION}
        return {
            "scenario": self.scenario,
            "study": study,
            "controller_spec": self.controller_spec,
            "laws": list(self.laws),
            "scales": list(self.scales),
            "cases": int(self.cases),
            "seed": int(self.seed),
            "t_final": float(self.t_final),
            "dt": float(self.dt),
            "families": [_family_settings(f) for f in self.families],
        }

    def settings(self) -> dict:
        """The campaign's settings (for summary.json): plain data."""
        out = self.result_settings()
        del out["controller_spec"], out["study"]
        out.update({"scheduler": self.scheduler, "workers": self.workers, "chunk_size": self.chunk_size})
        return out


def _family_from_settings(settings: dict, path: str):
    """A built-in family from its :func:`_family_settings` (its fields as plain data)."""
    import dataclasses

    from .sampling import FAMILIES

    name = settings.get("name")
    if settings.get("type") == "DofFactors":
        from .sampling import DofFactors

        return DofFactors(tuple((q, tuple(v)) for q, v in settings["factors"]))
    if name not in FAMILIES:
        raise ValueError(
            f"{path}: family {name!r} is not built in; pass it again"
            " (Study.from_directory(..., families=...))"
        )
    proto: Any = FAMILIES[name]
    kw = {}
    for f in dataclasses.fields(proto):
        if f.name in settings:
            v, default = settings[f.name], getattr(proto, f.name)
            cls: Any = type(default)
            kw[f.name] = cls(**v) if dataclasses.is_dataclass(default) and isinstance(v, dict) else v
    return type(proto)(**kw)


def rerun(out: str, scale: float, case: int, law: str, **kwargs):
    """Row ``(scale, case, law)`` of the campaign in directory ``out``, run alone:
    ``Study.from_directory(out, **kwargs).rerun(scale, case, law)``, i.e. ``(row,
    result)``."""
    return Study.from_directory(out, progress=False, **kwargs).rerun(scale, case, law)


#: The tables of a study that never change a campaign's rows.
_PRESENTATION = ("description", "figures", "animation", "summary", "outputs")


def run_name(scale: float, case: int, law: str) -> str:
    """The file stem of a kept run under ``DIR/runs/``: ``scale{scale:g}_case{case}_{law}``."""
    return f"scale{float(scale):g}_case{int(case)}_{law}"


def _saved(store, key) -> bool:
    return os.path.exists(store.path("runs", run_name(*key) + ".npz"))


def table_columns(rows, columns=COLUMNS) -> list:
    """``columns`` (a study's: :attr:`Study.columns`; the Eelume's are :data:`COLUMNS`), then
    the factor columns in the order they first appear in ``rows``."""
    factor_cols: list = []
    seen = set(columns)
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                factor_cols.append(k)
    return [*columns, *factor_cols]


def default_families(controller_spec: dict, spec=None) -> tuple:
    """The study's ``[robustness] families`` if it sets them; else ``("table1",)`` where
    the study names Table-1-style coefficients (``[robustness] table1``) or the vehicle is
    the Eelume, and ``("generic",)`` for any other vehicle."""
    rb = getattr(spec, "robustness", None) or {}
    if rb.get("families"):
        return tuple(rb["families"])
    return ("table1",) if rb.get("table1") is not None or _is_eelume(controller_spec) else ("generic",)


def resolve_study(study=None, scenario=None, scenario_kwargs=None, overrides=None):
    """The :class:`~uvms_osc.studies.StudySpec` of a campaign: ``study`` as
    :class:`Study` takes it, with the older ``scenario``/``scenario_kwargs`` mapped on it and
    ``overrides`` layered over it."""
    from ..studies import StudySpec, load, plugins

    plugins.load_all()  # user kinds, before the study's kinds are checked
    over = []
    if scenario is not None:
        if scenario not in SCENARIOS:
            raise ValueError(f"scenario: unknown {scenario!r}; expected one of {sorted(SCENARIOS)}")
        if study is None:
            study = SCENARIOS[scenario]
    for k, v in dict(scenario_kwargs or {}).items():
        if k != "rank_threshold":
            raise ValueError(
                f"scenario_kwargs: unknown {k!r} (use overrides, e.g. {{'run': {{'{k}': ...}}}})"
            )
        over.append({"run": {"rank_threshold": v}})
    if overrides is not None:
        over.append(overrides)
    if study is None:
        study = "eelume"
    if isinstance(study, dict):
        study = StudySpec.from_dict(study)
    return load(study, over or None)  # a name may be a plug-in's (entry points)


def _family_settings(f) -> dict:
    import dataclasses

    out = {"name": f.name, "type": type(f).__name__}
    if dataclasses.is_dataclass(f) and not isinstance(f, type):
        out.update(dataclasses.asdict(f))
    return out


def run(controller_spec=None, out=None, resume=False, **kwargs):
    """``Study(controller_spec, **kwargs).run(out, resume)``: the campaign's table in one call."""
    return Study(controller_spec, **kwargs).run(out=out, resume=resume)
