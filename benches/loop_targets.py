"""The loop targets of the control-period / implicit-integrator work, measured.

Runs the shipped BlueROV2-Alpha study through the study engine (:func:`uvms_osc.studies.run`,
its four runs natively) with the run options overridden (a control period, an integrator and
a step: the study file's ``[run]`` table, i.e. :class:`uvms_osc.RunOptions`), then compares
each tracking RMS of the summaries.

    PYTHONPATH=python python benches/loop_targets.py targets      # the 2 % targets
    PYTHONPATH=python python benches/loop_targets.py stability    # largest stable dt each
    PYTHONPATH=python python benches/loop_targets.py throughput   # sim s per wall s
    PYTHONPATH=python python benches/loop_targets.py rosenbrock2  # ROS2 natively and in Python

``--jaw-threshold 0.4`` runs them with the jaw-tip rank threshold for a 100 Hz loop
(docs/bluerov2_alpha.md, "At 100 Hz"); the default is the study file's (0.1, tuned at 500 Hz).

Nothing here is a test: it prints numbers (wall times are the host's, shared or not).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from uvms_osc import studies

CONTROL_DT = 0.01
RUNS = ("pd", "gsta", "pd_perfect", "gsta_perfect")
#: run-option overrides every run gets (``--jaw-threshold`` sets ``rank_threshold``)
EXTRA: dict = {}


def run_study(run: dict, runs=RUNS) -> tuple[dict, dict]:
    """Every run of the study under the run options ``run`` (dt, t_final, integrator,
    control_dt): ``({run: summary entry}, {run: wall s})``."""
    summary = studies.run(
        "bluerov2-alpha",
        runs=list(runs),
        figures=False,
        verbose=False,
        overrides={"run": run},
        diagnostics_every=0,
    )
    entries = {r: summary["runs"][r] for r in runs}
    return entries, {r: e.get("wall_time_s") for r, e in entries.items()}


def _opts(dt, integrator, t_final):
    return {"dt": dt, "t_final": t_final, "integrator": integrator, "control_dt": CONTROL_DT, **EXTRA}


def rms_leaves(d, path=""):
    """Every tracking RMS of a summary entry: ``{path: value}``."""
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            if k == "base_force_oscillation":
                continue
            if k == "rms" and isinstance(v, float):
                out[path] = v
            elif k == "rms_per_coordinate_reachable_part":
                for i, x in enumerate(v):
                    out[f"{path}/{k}[{i}]"] = x
            else:
                out.update(rms_leaves(v, f"{path}/{k}" if path else k))
    return out


def compare(a: dict, b: dict) -> float:
    """The largest relative difference of the tracking RMS of two summaries (every run)."""
    worst = 0.0
    for run in a:
        x, y = rms_leaves(a[run]), rms_leaves(b[run])
        for key in x:
            if x[key] is None or y.get(key) is None:
                continue
            worst = max(worst, abs(x[key] - y[key]) / max(abs(y[key]), 1e-300))
    return worst


def worst_leaves(a: dict, b: dict, n: int = 5) -> dict:
    """The ``n`` tracking RMS of each run that differ most (relative), with both values."""
    out = {}
    for run in a:
        x, y = rms_leaves(a[run]), rms_leaves(b[run])
        rel = {
            k: (abs(x[k] - y[k]) / max(abs(y[k]), 1e-300), x[k], y[k])
            for k in x
            if x[k] is not None and y.get(k) is not None
        }
        out[run] = dict(sorted(rel.items(), key=lambda kv: -kv[1][0])[:n])
    return out


def targets(t_final: float) -> dict:
    ref, _ = run_study(_opts(0.0005, "rk4", t_final))
    report = {"reference": "rk4 at dt = 0.5 ms, control_dt = 10 ms", "summaries": {"rk4 0.5 ms": ref}}
    for integrator, dt, runs in (
        ("implicit", 0.01, tuple(RUNS)),
        ("rosenbrock2", 0.01, tuple(RUNS)),
        ("euler", 0.002, ("pd", "gsta")),
        ("euler", 0.001, ("pd", "gsta")),
        ("implicit", 0.005, tuple(RUNS)),
    ):
        got, _ = run_study(_opts(dt, integrator, t_final), runs)
        key = f"{integrator} at dt = {dt * 1e3:g} ms"
        report[key] = {
            "status": {r: s["status"] for r, s in got.items()},
            "max_relative_rms_difference": compare(got, {r: ref[r] for r in got}),
            "per_run": {r: compare({r: got[r]}, {r: ref[r]}) for r in got},
            "worst": worst_leaves(got, {r: ref[r] for r in got}),
        }
        report["summaries"][key] = got
    return report


def stability(t_final: float) -> dict:
    """For each integrator, every dt (a divisor of the 10 ms control period) whose four runs
    all finish ok; the largest is the answer."""
    report = {}
    for integrator in ("euler", "euler_exp", "rk4", "implicit", "rosenbrock2"):
        ok = []
        for dt in (0.01, 0.005, 0.0025, 0.002, 0.001, 0.0005):
            got, _ = run_study(_opts(dt, integrator, t_final))
            status = {r: s["status"] for r, s in got.items()}
            if all(s == "ok" for s in status.values()):
                ok.append(dt)
                break  # the largest stable one
            report.setdefault(integrator + " failures", {})[f"{dt * 1e3:g} ms"] = status
        report[integrator] = ok[0] if ok else None
    return report


def throughput(t_final: float) -> dict:
    """Simulated seconds per wall second of the whole study (4 runs), side by side."""
    report = {}
    for _ in range(2):  # alternate twice, keep the best of each
        for integrator, dt in (("implicit", 0.01), ("rosenbrock2", 0.01), ("euler", 0.002)):
            _, wall = run_study(_opts(dt, integrator, t_final))
            key = f"{integrator} at dt = {dt * 1e3:g} ms"
            rate = len(wall) * t_final / sum(wall.values())
            report[key] = max(report.get(key, 0.0), rate)
    a, b = report["implicit at dt = 10 ms"], report["euler at dt = 2 ms"]
    report["ratio implicit / euler"] = a / b
    report["ratio rosenbrock2 / euler"] = report["rosenbrock2 at dt = 10 ms"] / b
    return report


class _SteppedBy:
    """A plant whose ``step`` is ``method(model, xi, zeta, tau, dt, current)`` whatever the
    integrator name (the Python loop calls it; everything else is the model's)."""

    def __init__(self, model, method):
        self._model, self._method = model, method

    def __getattr__(self, name):
        return getattr(self._model, name)

    def step(self, xi, zeta, tau, dt, integrator="euler", current=None):
        return self._method(self._model, xi, zeta, tau, dt, current)


def rosenbrock2(t_final: float) -> dict:
    """The perturbed runs with ``rosenbrock2``: natively, and with the NumPy reference's step
    (:func:`uvms_osc.integrators.rosenbrock2_step`) on the Rust plant through the Python
    loop (a check of the native integrator in the loop), against RK4 at 0.5 ms."""
    from uvms_osc.integrators import rosenbrock2_step
    from uvms_osc.studies import engine

    runs = ("pd", "gsta")
    ref, _ = run_study(_opts(0.0005, "rk4", t_final), runs)
    spec = studies.load("bluerov2-alpha")
    est, plant, _ = engine._models(spec, "rust")
    report: dict = {"reference": "rk4 at dt = 0.5 ms, control_dt = 10 ms"}
    for name, dt in (("native", 0.01), ("Python step", 0.01), ("native", 0.005)):
        extra = {} if name == "native" else {"plant": _SteppedBy(plant, rosenbrock2_step), "estimate": est}
        summary = studies.run(
            "bluerov2-alpha",
            runs=list(runs),
            figures=False,
            verbose=False,
            overrides={"run": _opts(dt, "rosenbrock2", t_final)},
            diagnostics_every=0,
            **extra,
        )
        got = {r: summary["runs"][r] for r in runs}
        report[f"rosenbrock2 ({name}) at dt = {dt * 1e3:g} ms"] = {
            "status": {r: s["status"] for r, s in got.items()},
            "per_run": {r: compare({r: got[r]}, {r: ref[r]}) for r in runs},
            "worst": worst_leaves(got, {r: ref[r] for r in runs}, 3),
        }
    return report


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("targets", "stability", "throughput", "rosenbrock2"))
    p.add_argument("--t-final", type=float, default=50.0)
    p.add_argument("--jaw-threshold", type=float, default=None, help="the jaw-tip task's rank threshold")
    a = p.parse_args(argv)
    if a.jaw_threshold is not None:
        EXTRA["rank_threshold"] = [5e-3, a.jaw_threshold, 5e-3]
    what = {"targets": targets, "stability": stability, "throughput": throughput, "rosenbrock2": rosenbrock2}
    out = what[a.what](a.t_final)
    print(json.dumps(out, indent=2, default=lambda x: float(x) if isinstance(x, np.floating) else str(x)))


if __name__ == "__main__":
    main()
