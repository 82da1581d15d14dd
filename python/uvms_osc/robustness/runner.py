"""Robustness campaigns: many perturbed plants, each law, summaries only.

:class:`Study` (and :func:`run`, its one-call form) runs the nominal-model controller of a
scenario on ``cases`` random plants per ``scale`` (:mod:`.sampling`), with each law, and
returns a :class:`pandas.DataFrame` with one row per ``(scale, case, law)``.

What a row holds (:data:`COLUMNS`, then the sampled factors of the families):

- ``scale``, ``case``, ``law``, ``seed`` (the case's seed, :func:`~.sampling.case_seed`:
  ``sample_plant(spec, families, scale, seed)`` rebuilds its plant), ``status`` (``"ok"``,
  or where the run stopped: a diverging plant is a row, never an exception);
- ``base_position_rms``, ``base_attitude_rms``, ``end_effector_position_rms``,
  ``end_effector_attitude_rms``: the study's errors over the samples where ``m_2 = 6``
  (:func:`uvms_osc.study.tracking_rms`; m and rad);
- ``max_abs_tau`` (largest ``|tau_j|`` over the run), ``t_rank_drop`` (the first time
  ``m_2 < 6``, the study's ``t_m2_below_6``; NaN if never), ``steps`` (steps taken).

Only these summaries are kept, so memory is flat in the number of cases; ``keep_runs``
names the runs whose full :class:`~uvms_osc.SimulationResult` is kept (``Study.runs``).

Schedulers (``scheduler=``):

- ``"threads"``: chunks of runs go through the native batch runner
  (:func:`uvms_osc._core.run_batch`: rayon threads, GIL released) in this process;
  ``workers`` is the number of threads (default: all cores).
- ``"dask"``: a :class:`distributed.LocalCluster` of ``workers`` processes (one thread
  each), or ``"tcp://HOST:PORT"``: the scheduler of a running Dask cluster. Each task is a
  chunk of runs; the results come back through :func:`distributed.as_completed`. Only plain
  data cross: the nominal and the perturbed schema dicts, the current, the names of the
  scenario and the laws, numbers. Each worker rebuilds its models from the dicts.

Every run is independent and its numbers do not depend on where it ran, so the same seed
gives a bitwise-identical table on any scheduler, worker count, thread count or chunk size.
Ctrl-C stops the campaign and returns the rows that finished (``Study.interrupted`` is
True).
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import math
import os
import signal
import threading
from dataclasses import dataclass, field

import numpy as np

from .. import eelume
from .sampling import case_seed, resolve_family, sample_plant

__all__ = ["COLUMNS", "METRICS", "SCENARIOS", "Study", "run", "run_chunk"]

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


def _eelume_study(model, t_final, dt, **kwargs):
    from ..scenarios.eelume_study import eelume_study

    return eelume_study(model, t_final=t_final, dt=dt, **kwargs)


#: Scenarios by name: ``f(controller_model, t_final, dt, **kwargs) -> Scenario``. Task 0
#: must be the base pose task and task 1 the end-effector pose task (the metrics' tasks).
SCENARIOS = {"eelume_study": _eelume_study}


def _scenario(context, model):
    try:
        make = SCENARIOS[context["scenario"]]
    except KeyError:
        raise ValueError(
            f"scenario: unknown {context['scenario']!r}; expected one of {sorted(SCENARIOS)}"
        ) from None
    return make(model, context["t_final"], context["dt"], **context["scenario_kwargs"])


def _metrics(t, e_base, e_ee, rank2, tau) -> dict:
    from ..study import rank_drop_time, tracking_rms

    out = {m: (np.nan if v is None else v) for m, v in tracking_rms(e_base, e_ee, rank2).items()}
    out["max_abs_tau"] = float(np.max(np.abs(tau))) if tau.size else np.nan
    t_drop = rank_drop_time(t, rank2)
    out["t_rank_drop"] = np.nan if t_drop is None else t_drop
    return out


def _failed_row(run: dict, status: str) -> dict:
    row = {k: run[k] for k in ("scale", "case", "law", "seed")}
    row.update({"status": status, **{m: np.nan for m in METRICS}})
    row.update({"max_abs_tau": np.nan, "t_rank_drop": np.nan, "steps": 0})
    row.update(run["factors"])
    return row


def run_chunk(context: dict, runs: list, threads: int | None = 1) -> tuple[list, dict]:
    """Run a chunk of runs natively and summarise each (what a scheduler's task does).

    ``context``: ``controller_spec`` (schema dict), ``scenario`` (a name in
    :data:`SCENARIOS`), ``scenario_kwargs``, ``t_final``, ``dt``, and optionally ``options``
    (:meth:`uvms_osc.RunOptions.to_dict`: the integrator, control period and recording of
    every run; ``t_final`` and ``dt`` above override it). ``runs``: dicts with
    ``scale, case, law, seed, plant`` (schema dict), ``current`` (None or a 3-vector),
    ``factors``, ``keep``. Plain data in, plain data out: ``(rows, kept)`` with ``kept``
    mapping ``(scale, case, law)`` to the full :class:`~uvms_osc.SimulationResult`.
    """
    from .._core import Model, Simulator, TaskPriorityController, run_batch
    from ..options import RunOptions

    estimate = Model.from_dict(context["controller_spec"])
    sc = _scenario(context, estimate)
    controller = TaskPriorityController(estimate, sc.tasks, rank_threshold=sc.rank_threshold)
    sims, slots, rows = [], [], []
    for run in runs:
        try:
            plant = Model.from_dict(run["plant"])
            kw = {} if run.get("current") is None else {"current": run["current"]}
            if context.get("options") is not None:
                kw["options"] = RunOptions.from_dict(context["options"], "context.options")
            sim = Simulator(
                plant,
                controller,
                sc.laws(run["law"]),
                sc.references,
                sc.xi0,
                sc.zeta0,
                sc.t_final,
                sc.dt,
                **kw,
            )
        except (ValueError, TypeError, RuntimeError) as exc:  # a plant that cannot even be built
            rows.append(_failed_row(run, f"error: {exc}"))
            continue
        slots.append(len(rows))
        rows.append(None)
        sims.append(sim)
    kept = {}
    if sims:
        out = run_batch(sims, threads)
        t = out["t"]
        for b, (i, sim) in enumerate(zip(slots, sims)):
            run = runs[i]
            k = int(out["rows"][b])
            row = {key: run[key] for key in ("scale", "case", "law", "seed")}
            row["status"] = out["status"][b]
            row.update(
                _metrics(
                    t[:k],
                    out["errors"][0][b, :k],
                    out["errors"][1][b, :k],
                    out["ranks"][1][b, :k],
                    out["tau"][b, :k],
                )
            )
            row["steps"] = k
            row.update(run["factors"])
            rows[i] = row
            if run.get("keep"):
                res = sim.result()
                res.metadata.update({"scale": run["scale"], "case": run["case"], "seed": run["seed"]})
                kept[(run["scale"], run["case"], run["law"])] = res
        del out
    return rows, kept


def _chunk_result(get, chunk):
    """``get()``'s ``(rows, kept)``; if the chunk itself failed (a worker died, a bug), its
    runs become rows whose status says why, so the rest of the campaign is kept."""
    try:
        return get()
    except Exception as exc:  # noqa: BLE001 - reported in the rows, not lost
        return [_failed_row(run, f"error: chunk failed: {type(exc).__name__}: {exc}") for run in chunk], {}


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

    ``controller_spec``: the controller's (nominal) model as a schema dict, also the centre
    of the plant families (default: the Eelume at Table 1's nominal values). ``families``:
    names in :data:`~.sampling.FAMILIES` or family objects, applied in order.
    ``keep_runs``: ``(scale, case, law)`` keys, or a predicate ``f(scale, case, law)``.
    """

    controller_spec: dict | None = None
    scenario: str = "eelume_study"
    scenario_kwargs: dict = field(default_factory=dict)
    laws: tuple = LAWS
    scales: tuple = (0.0, 0.5, 1.0, 1.5, 2.0)
    cases: int = 20
    seed: int = 0
    t_final: float = 60.0
    dt: float = 0.01
    families: tuple = ("table1",)
    scheduler: str = "threads"
    workers: int | None = None
    chunk_size: int | None = None
    progress: bool = True
    keep_runs: object = None
    #: filled by run(): the kept runs, whether Ctrl-C stopped it, the wall time (s)
    runs: dict = field(default_factory=dict, init=False)
    interrupted: bool = field(default=False, init=False)
    wall_time_s: float | None = field(default=None, init=False)

    def __post_init__(self):
        if self.controller_spec is None:
            self.controller_spec = eelume.spec(eelume.NOMINAL)
        self.scales = tuple(float(s) for s in self.scales)
        for s in self.scales:
            if not (math.isfinite(s) and s >= 0.0):
                raise ValueError(f"scales: expected finite numbers >= 0, got {s!r}")
        if isinstance(self.laws, str):
            self.laws = (self.laws,)
        self.laws = tuple(self.laws)
        for law in self.laws:
            if law not in LAWS:
                raise ValueError(f"laws: unknown law {law!r}; expected some of {list(LAWS)}")
        if isinstance(self.families, str):
            self.families = (self.families,)
        self.families = tuple(resolve_family(f) for f in self.families)
        if isinstance(self.cases, bool) or not isinstance(self.cases, (int, np.integer)) or self.cases < 1:
            raise ValueError(f"cases: expected a positive integer, got {self.cases!r}")
        if not (
            math.isfinite(self.t_final) and self.t_final > 0.0 and math.isfinite(self.dt) and self.dt > 0.0
        ):
            raise ValueError("t_final and dt: expected positive finite numbers")
        if self.scenario not in SCENARIOS:
            raise ValueError(f"scenario: unknown {self.scenario!r}; expected one of {sorted(SCENARIOS)}")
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

    # ------------------------------------------------------------------------ the work
    @property
    def n_runs(self) -> int:
        return len(self.scales) * self.cases * len(self.laws)

    def context(self) -> dict:
        """What every task needs besides its runs: plain data."""
        return {
            "controller_spec": self.controller_spec,
            "scenario": self.scenario,
            "scenario_kwargs": dict(self.scenario_kwargs),
            "t_final": float(self.t_final),
            "dt": float(self.dt),
        }

    def iter_runs(self):
        """Every run as a plain dict, in table order: scale, then case, then law. Lazy, so
        the plants of a big campaign are never all in memory."""
        keep = _as_key_test(self.keep_runs)
        for scale in self.scales:
            for case in range(self.cases):
                seed = case_seed(self.seed, case)
                plant = sample_plant(self.controller_spec, self.families, scale, seed)
                for law in self.laws:
                    yield {
                        "scale": scale,
                        "case": case,
                        "law": law,
                        "seed": seed,
                        "plant": plant.spec,
                        "current": plant.current,
                        "factors": plant.factors,
                        "keep": bool(keep(scale, case, law)),
                    }

    def _chunks(self, size):
        it = self.iter_runs()
        while True:
            chunk = list(itertools.islice(it, size))
            if not chunk:
                return
            yield chunk

    def run(self):
        """Run the campaign; returns the table (:class:`pandas.DataFrame`)."""
        import time

        import pandas as pd
        from tqdm.auto import tqdm

        self.runs, self.interrupted = {}, False
        rows: list = []
        t0 = time.perf_counter()
        bar = tqdm(
            total=self.n_runs, unit="run", disable=not self.progress, desc=f"robustness ({self.scheduler})"
        )
        try:
            if self.scheduler == "threads":
                self._run_threads(rows, bar)
            else:
                self._run_dask(rows, bar)
        except KeyboardInterrupt:
            self.interrupted = True
            logging.getLogger(__name__).warning(
                "interrupted: keeping the %d finished runs of %d", len(rows), self.n_runs
            )
        finally:
            bar.close()
            self.wall_time_s = time.perf_counter() - t0
        return self._table(rows, pd)

    def _run_threads(self, rows, bar):
        threads = self.workers or os.cpu_count() or 1
        size = self.chunk_size or max(8, 2 * threads)
        ctx = self.context()
        for chunk in self._chunks(size):
            out, kept = _chunk_result(functools.partial(run_chunk, ctx, chunk, threads), chunk)
            rows.extend(out)
            self.runs.update(kept)
            bar.update(len(out))

    def _run_dask(self, rows, bar):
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
        futures = {}  # in flight: future -> its chunk
        try:
            size = self.chunk_size or 8
            ctx = client.scatter([self.context()], broadcast=True)[0]
            chunks = self._chunks(size)
            ac = as_completed()

            def top_up():
                # About two chunks per worker thread in flight (re-read as workers join a
                # remote cluster): the campaign's plants are never all in memory.
                target = 2 * max(1, sum(client.nthreads().values()))
                while len(futures) < target:
                    chunk = next(chunks, None)
                    if chunk is None:
                        return
                    f = client.submit(run_chunk, ctx, chunk, 1, pure=False)
                    futures[f] = chunk
                    ac.add(f)

            top_up()
            for f in ac:
                chunk = futures.pop(f)
                out, kept = _chunk_result(f.result, chunk)
                rows.extend(out)
                self.runs.update(kept)
                bar.update(len(out))
                f.release()
                top_up()
        finally:
            for f in futures:
                f.cancel()
            client.close()
            if cluster is not None:
                cluster.close()

    def _table(self, rows, pd):
        order = {law: i for i, law in enumerate(self.laws)}
        scale_index = {s: i for i, s in enumerate(self.scales)}
        rows = sorted(rows, key=lambda r: (scale_index[r["scale"]], r["case"], order[r["law"]]))
        factor_cols = []
        for r in rows:
            for k in r:
                if k not in COLUMNS and k not in factor_cols:
                    factor_cols.append(k)
        df = pd.DataFrame(rows, columns=[*COLUMNS, *factor_cols])
        df = df.astype({"case": "int64", "seed": "int64", "steps": "int64"}) if len(df) else df
        return df

    def settings(self) -> dict:
        """The campaign's settings (for summary.json): plain data."""
        return {
            "scenario": self.scenario,
            "scenario_kwargs": dict(self.scenario_kwargs),
            "laws": list(self.laws),
            "scales": list(self.scales),
            "cases": int(self.cases),
            "seed": int(self.seed),
            "t_final": float(self.t_final),
            "dt": float(self.dt),
            "families": [_family_settings(f) for f in self.families],
            "scheduler": self.scheduler,
            "workers": self.workers,
            "chunk_size": self.chunk_size,
        }


def _family_settings(f) -> dict:
    import dataclasses

    out = {"name": f.name}
    if dataclasses.is_dataclass(f):
        out.update(dataclasses.asdict(f))
    return out


def run(controller_spec=None, **kwargs):
    """``Study(controller_spec, **kwargs).run()``: the campaign's table in one call."""
    return Study(controller_spec, **kwargs).run()
