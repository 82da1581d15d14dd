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

Nothing is lost (``Study.run(out=DIR, resume=...)``, :mod:`.store`): the rows are journaled
as each chunk finishes and a resume runs only what is missing, to the same bytes. A run that
raises is a row with the error (the chunk's other runs are run alone, not lost). On Dask, a
chunk whose worker dies is re-run by Dask on another worker (its ``allowed-failures``); a
chunk that still fails is split, and only a run that fails alone is a row whose status
starts with ``"error: chunk failed: "`` (run again on resume).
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
from .store import CHUNK_FAILED, CampaignStore, write_table

__all__ = ["COLUMNS", "METRICS", "SCENARIOS", "Study", "run", "run_chunk", "run_name", "table_columns"]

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


def _run_batch(sims, threads):
    """The native batch runner (a seam: tests put a failing run in through it)."""
    from .._core import run_batch

    return run_batch(sims, threads)


def _error_status(exc: BaseException) -> str:
    return f"error: {type(exc).__name__}: {exc}"


def _row_of(run: dict, out: dict, b: int) -> dict:
    k = int(out["steps"][b])
    row = {key: run[key] for key in ("scale", "case", "law", "seed")}
    row["status"] = out["status"][b]
    row.update(
        _metrics(
            out["t"][:k],
            out["errors"][0][b, :k],
            out["errors"][1][b, :k],
            out["ranks"][1][b, :k],
            out["tau"][b, :k],
        )
    )
    row["steps"] = k
    row.update(run["factors"])
    return row


def run_chunk(context: dict, runs: list, threads: int | None = 1) -> tuple[list, dict]:
    """Run a chunk of runs natively and summarise each (what a scheduler's task does).

    ``context``: ``controller_spec`` (schema dict), ``scenario`` (a name in
    :data:`SCENARIOS`), ``scenario_kwargs``, ``t_final``, ``dt``. ``runs``: dicts with
    ``scale, case, law, seed, plant`` (schema dict), ``current`` (None or a 3-vector),
    ``factors``, ``keep``. Plain data in, plain data out: ``(rows, kept)`` with ``kept``
    mapping ``(scale, case, law)`` to the full :class:`~uvms_osc.SimulationResult`.

    Never raises for a run: a run that raises (its plant or simulator cannot be built, or
    the native run itself fails) is a row whose status is ``"error: <Type>: <message>"``
    and the other runs of the chunk are unaffected; if what every run shares cannot be
    built (the controller's model, the scenario), every run of the chunk is such a row.
    """
    from .._core import Model, Simulator, TaskPriorityController

    try:
        estimate = Model.from_dict(context["controller_spec"])
        sc = _scenario(context, estimate)
        controller = TaskPriorityController(estimate, sc.tasks, rank_threshold=sc.rank_threshold)
    except Exception as exc:  # noqa: BLE001 - every run of the chunk reports it
        return [_failed_row(run, _error_status(exc)) for run in runs], {}
    sims, slots, rows = [], [], []
    for run in runs:
        try:
            plant = Model.from_dict(run["plant"])
            kw = {} if run.get("current") is None else {"current": run["current"]}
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
        except Exception as exc:  # noqa: BLE001 - a plant that cannot even be built is a row
            rows.append(_failed_row(run, f"error: {exc}"))
            continue
        slots.append(len(rows))
        rows.append(None)
        sims.append(sim)
    kept = {}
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
                rows[i] = _failed_row(runs[i], _error_status(exc))
    for idx, batch_sims, out in batches:
        for b, (i, sim) in enumerate(zip(idx, batch_sims)):
            run = runs[i]
            try:
                rows[i] = _row_of(run, out, b)
                if run.get("keep"):
                    res = sim.result()
                    res.metadata.update({"scale": run["scale"], "case": run["case"], "seed": run["seed"]})
                    kept[(run["scale"], run["case"], run["law"])] = res
            except Exception as exc:  # noqa: BLE001 - its summary failed: a row with the error
                rows[i] = _failed_row(run, _error_status(exc))
    del batches
    return rows, kept


def _chunk_result(get, chunk):
    """``get()``'s ``(rows, kept)``; if the chunk itself failed (a worker died every time it
    ran it, a bug), its runs become rows whose status says why (:data:`~.store.CHUNK_FAILED`),
    so the rest of the campaign is kept, and a resume runs them again."""
    try:
        return get()
    except Exception as exc:  # noqa: BLE001 - reported in the rows, not lost
        return [_failed_row(run, f"{CHUNK_FAILED}{type(exc).__name__}: {exc}") for run in chunk], {}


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
    #: the rows run by the last run() (without the ones a resume found done)
    n_ran: int = field(default=0, init=False)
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

    def iter_runs(self, skip=None):
        """Every run as a plain dict, in table order: scale, then case, then law. Lazy, so
        the plants of a big campaign are never all in memory. ``skip(scale, case, law)``:
        runs to leave out (a resume's finished rows); a case with nothing left is not
        sampled."""
        keep = _as_key_test(self.keep_runs)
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
                        "keep": bool(keep(scale, case, law)),
                    }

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
                write_table(ordered, table_columns(ordered), store.path("cases.csv"))
        return self._table(ordered)

    def _keys(self) -> set:
        return {(s, c, law) for s in self.scales for c in range(self.cases) for law in self.laws}

    def _run_threads(self, done, skip):
        threads = self.workers or os.cpu_count() or 1
        size = self.chunk_size or max(8, 2 * threads)
        ctx = self.context()
        for chunk in self._chunks(size, skip):
            out, kept = _chunk_result(functools.partial(run_chunk, ctx, chunk, threads), chunk)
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
        futures = {}  # in flight: future -> its chunk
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
                    out, kept = _chunk_result(f.result, chunk)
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

        df = pd.DataFrame(rows, columns=table_columns(rows))
        df = df.astype({"case": "int64", "seed": "int64", "steps": "int64"}) if len(df) else df
        return df

    def result_settings(self) -> dict:
        """The settings that decide the rows, as plain data: a resumed campaign must have
        the same (``campaign.json``). The scheduler, workers, chunk size, progress and kept
        runs are not among them: they never change a row."""
        return {
            "scenario": self.scenario,
            "scenario_kwargs": dict(self.scenario_kwargs),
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
        del out["controller_spec"]
        out.update({"scheduler": self.scheduler, "workers": self.workers, "chunk_size": self.chunk_size})
        return out


def run_name(scale: float, case: int, law: str) -> str:
    """The file stem of a kept run under ``DIR/runs/``: ``scale{scale:g}_case{case}_{law}``."""
    return f"scale{float(scale):g}_case{int(case)}_{law}"


def _saved(store, key) -> bool:
    return os.path.exists(store.path("runs", run_name(*key) + ".npz"))


def table_columns(rows) -> list:
    """:data:`COLUMNS`, then the factor columns in the order they first appear in ``rows``."""
    factor_cols: list = []
    seen = set(COLUMNS)
    for r in rows:
        for k in r:
            if k not in seen:
                seen.add(k)
                factor_cols.append(k)
    return [*COLUMNS, *factor_cols]


def _family_settings(f) -> dict:
    import dataclasses

    out = {"name": f.name}
    if dataclasses.is_dataclass(f):
        out.update(dataclasses.asdict(f))
    return out


def run(controller_spec=None, out=None, resume=False, **kwargs):
    """``Study(controller_spec, **kwargs).run(out, resume)``: the campaign's table in one call."""
    return Study(controller_spec, **kwargs).run(out=out, resume=resume)
