"""Timing of the Rust core, the controller and the closed loop, called from Python.

    python benches/bench.py            # the table
    python benches/bench.py --json     # one JSON object: medians (microseconds) and ratios
    python benches/bench.py --quick    # fewer repetitions (a smoke run, noisier)

Every number is a **median**: a call is repeated ``reps`` times in a batch (timed with
``time.perf_counter_ns``; ``reps`` is calibrated so a batch lasts a few milliseconds), the
batch time divided by ``reps`` is one sample, and the median over the batches is reported.

What is timed (the nominal Eelume at THETA0 with a nonzero zeta, unless said otherwise):

- ``_core.Model``: mass_matrix, bias_forces, forward_dynamics, frame_jacobian,
  frame_bias_acceleration;
- ``TaskPriorityController.compute``: the Rust one and the NumPy reference one (on the
  reference model), the study's three tasks;
- one closed-loop step: ``_core.Simulator.step()`` (native, called from Python); one step
  of ``uvms_osc.simulate`` with the Rust controller and plant and the study's GSTA laws (a
  200-step run divided by 200, setup included), once with the built-in tasks and laws (the
  fast path: ``_core.LoopEvaluator`` and the stacked laws on ``_core.GSTAKernel`` and
  ``PDKernel``) and once with user-defined subclasses of them (every task and law through
  its Python methods); the native loop over those same steps (``Simulator.run()`` of the
  same scenario and horizon, divided by its steps); these four are sampled interleaved (one
  sample of each in turn, so a change of machine load hits them alike), and the per-round
  ratios are medians of the same rounds' ratios to that like-for-like native loop; one step
  of ``simulate`` with the NumPy reference model and controller (a shorter run);
- the whole native study, PD and GSTA, 60 s at 100 Hz each (``Simulator.run()``), seconds;
- ``_core.run_batch`` throughput (simulated seconds per wall second) on 4 simulators of
  10 s with threads=1 and threads=2, and the 2-vs-1 scaling;
- if Pinocchio imports: its crba, rnea (a = 0 and a != 0) and aba on the 14-DoF rigid
  Eelume chain (added mass, damping and buoyancy removed), next to our Model's
  mass_matrix, bias_forces, inverse_dynamics and forward_dynamics on the same rigid model.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from uvms_osc import _core, eelume
from uvms_osc.control.laws import GSTA, PD
from uvms_osc.reference.controller import TaskPriorityController as RefController
from uvms_osc.scenarios.eelume_study import GSTA_GAINS, KD_JOINTS, eelume_study
from uvms_osc.simulation import simulate
from uvms_osc.tasks import FrameTask, JointTask

TESTS = Path(__file__).resolve().parent.parent / "tests" / "python"


# --------------------------------------------------------------------------------------
# timing
# --------------------------------------------------------------------------------------
def median_us(fn, *, batches: int, batch_ms: float, max_reps: int = 1_000_000) -> float:
    """Median over ``batches`` of the per-call time (microseconds) of ``fn()``."""
    fn()  # warm up
    # calibrate: reps so that one batch takes about batch_ms
    reps = 1
    while True:
        t0 = time.perf_counter_ns()
        for _ in range(reps):
            fn()
        elapsed = time.perf_counter_ns() - t0
        if elapsed >= batch_ms * 1e6 / 4 or reps >= max_reps:
            break
        reps *= 4
    reps = max(1, min(max_reps, int(reps * batch_ms * 1e6 / max(elapsed, 1))))
    samples = []
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        for _ in range(reps):
            fn()
        samples.append((time.perf_counter_ns() - t0) / reps / 1e3)
    return statistics.median(samples)


def median_run_us(run, n_calls: int, *, repeats: int, setup=None) -> float:
    """Median over ``repeats`` of (time of ``run()``) / ``n_calls``, microseconds."""
    samples = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        t0 = time.perf_counter_ns()
        run()
        samples.append((time.perf_counter_ns() - t0) / n_calls / 1e3)
    return statistics.median(samples)


def interleaved_medians(runs: dict, *, repeats: int, base: str) -> tuple[dict, dict]:
    """``runs[name] = (run, n_calls, setup)``: one sample of each in turn, ``repeats`` rounds.
    Returns the median per-call time of each (microseconds) and, for every other name, the
    median over the rounds of its sample divided by ``base``'s sample of the same round."""
    for run, _, setup in runs.values():  # warm up
        if setup is not None:
            setup()
        run()
    samples = {name: [] for name in runs}
    for _ in range(repeats):
        for name, (run, n_calls, setup) in runs.items():
            if setup is not None:
                setup()
            t0 = time.perf_counter_ns()
            run()
            samples[name].append((time.perf_counter_ns() - t0) / n_calls / 1e3)
    med = {name: statistics.median(v) for name, v in samples.items()}
    ratios = {
        name: statistics.median(x / y for x, y in zip(v, samples[base]))
        for name, v in samples.items()
        if name != base
    }
    return med, ratios


# --------------------------------------------------------------------------------------
# the benchmarks
# --------------------------------------------------------------------------------------
def _state():
    xi, zeta = eelume.initial_state()
    rng = np.random.default_rng(0)
    zeta = 0.2 * rng.normal(size=14)
    tau = 5.0 * rng.normal(size=14)
    return xi, zeta, tau


def bench_model(q: dict) -> dict:
    m = eelume.model()
    xi, zeta, tau = _state()
    calls = {
        "model.mass_matrix": lambda: m.mass_matrix(xi),
        "model.bias_forces": lambda: m.bias_forces(xi, zeta),
        "model.forward_dynamics": lambda: m.forward_dynamics(xi, zeta, tau),
        "model.frame_jacobian": lambda: m.frame_jacobian(xi, "end_effector"),
        "model.frame_bias_acceleration": lambda: m.frame_bias_acceleration(xi, zeta, "end_effector"),
    }
    return {k: median_us(f, **q["call"]) for k, f in calls.items()}


def bench_controller(q: dict) -> dict:
    xi, zeta, _ = _state()
    rng = np.random.default_rng(1)
    a = [rng.normal(size=6), rng.normal(size=6), rng.normal(size=8)]
    est = eelume.model()
    sc = eelume_study(est, t_final=1.0)
    rust = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    ref_est = eelume.reference_model()
    ref_sc = eelume_study(ref_est, t_final=1.0)
    numpy_ctrl = RefController(ref_est, ref_sc.tasks, ref_sc.rank_threshold)
    zeta_b = zeta.copy()

    def numpy_compute():
        # perturb zeta so that no task-side cache can short-cut the evaluation
        zeta_b[0] += 1e-12
        numpy_ctrl.compute(xi, zeta_b, a)

    return {
        "controller.compute (Rust)": median_us(lambda: rust.compute(xi, zeta, a), **q["call"]),
        "controller.compute (NumPy reference)": median_us(numpy_compute, **q["slow"]),
    }


def bench_closed_loop(q: dict) -> dict:
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    out = {}

    # native step, called from Python
    sc = eelume_study(est, t_final=60.0)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    sim = _core.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt)
    n = min(q["sim_steps"], sim.n_steps)

    def native_steps():
        for _ in range(n):
            sim.step()

    # the Python loop, Rust controller and plant, the built-in (stacked, native) laws
    steps = q["py_steps"]
    sc2 = eelume_study(est, t_final=steps * 0.01)
    ctrl2 = _core.TaskPriorityController(est, sc2.tasks, sc2.rank_threshold)

    def python_loop():
        simulate(plant, ctrl2, sc2.laws("gsta"), sc2.references, sc2.xi0, sc2.zeta0, sc2.t_final, sc2.dt)

    # the same loop with user-defined tasks and laws (pass-through subclasses, which the
    # exact-class rule keeps off the fast path): every task and law through its methods
    tasks = [type("UserFrameTask", (FrameTask,), {})(f) for f in ("base", "end_effector")]
    tasks.append(type("UserJointTask", (JointTask,), {})())
    user_gsta, user_pd = type("UserGSTA", (GSTA,), {}), type("UserPD", (PD,), {})

    def user_loop():
        laws = [user_gsta(**GSTA_GAINS), user_gsta(**GSTA_GAINS), user_pd(0.0, KD_JOINTS)]
        simulate(plant, ctrl2, laws, sc2.references, sc2.xi0, sc2.zeta0, sc2.t_final, sc2.dt, tasks=tasks)

    # the native loop over the very steps the Python loops run (same scenario and horizon),
    # the like-for-like base of the per-round ratios
    sim2 = _core.Simulator(
        plant, ctrl2, sc2.laws("gsta"), sc2.references, sc2.xi0, sc2.zeta0, sc2.t_final, sc2.dt
    )

    def native_same_steps():
        sim2.run()

    native_key = "Simulator.step (native, from Python)"
    same_key = "Simulator.run per step (native, the Python loops' steps)"
    fast_key = "simulate step (Python loop, Rust ctrl+plant)"
    user_key = "simulate step (Python loop, user-defined tasks and laws)"
    med, ratios = interleaved_medians(
        {
            same_key: (native_same_steps, sim2.n_steps, sim2.reset),
            native_key: (native_steps, n, sim.reset),
            fast_key: (python_loop, steps, None),
            user_key: (user_loop, steps, None),
        },
        repeats=q["loop_repeats"],
        base=same_key,
    )
    out.update(med)
    out["per-round ratio: Python loop with Rust / native loop, same steps"] = ratios[fast_key]
    out["per-round ratio: Python loop with user-defined tasks and laws / native loop, same steps"] = ratios[
        user_key
    ]

    # the NumPy reference loop
    ref_est, ref_plant = eelume.reference_model(eelume.NOMINAL), eelume.reference_model(eelume.PERTURBED)
    ref_steps = q["ref_steps"]
    sc3 = eelume_study(ref_est, t_final=ref_steps * 0.01)
    ctrl3 = RefController(ref_est, sc3.tasks, sc3.rank_threshold)

    def reference_loop():
        simulate(ref_plant, ctrl3, sc3.laws("gsta"), sc3.references, sc3.xi0, sc3.zeta0, sc3.t_final, sc3.dt)

    out["simulate step (NumPy reference)"] = median_run_us(
        reference_loop, ref_steps, repeats=q["ref_repeats"]
    )
    return out


def bench_study(q: dict) -> dict:
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    out = {}
    for kind in ("pd", "gsta"):
        sc = eelume_study(est, t_final=60.0)
        ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
        sim = _core.Simulator(plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt)
        us = median_run_us(sim.run, 1, repeats=q["study_repeats"], setup=sim.reset)
        assert sim.status == "ok" and sim.k == 6000
        out[f"native study {kind.upper()} (60 s, 6000 steps) [s]"] = us / 1e6
    return out


def bench_batch(q: dict) -> dict:
    import dataclasses

    est = eelume.model(eelume.NOMINAL)
    t_final = q["batch_t_final"]
    sc = eelume_study(est, t_final=t_final)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    variants = [
        eelume.PERTURBED,
        dataclasses.replace(eelume.PERTURBED, C_A=2.0),
        dataclasses.replace(eelume.NOMINAL, C_d1=0.4),
        eelume.NOMINAL,
    ]
    sims = [
        _core.Simulator(
            eelume.model(p),
            ctrl,
            sc.laws("gsta" if i % 2 else "pd"),
            sc.references,
            sc.xi0,
            sc.zeta0,
            t_final,
            sc.dt,
        )
        for i, p in enumerate(variants)
    ]
    simulated = len(sims) * t_final
    out = {}
    for threads in (1, 2):
        wall_us = median_run_us(
            lambda threads=threads: _core.run_batch(sims, threads=threads), 1, repeats=q["batch_repeats"]
        )
        out[f"run_batch threads={threads} [sim s / wall s]"] = simulated / (wall_us / 1e6)
    out["run_batch scaling 2 vs 1 threads"] = (
        out["run_batch threads=2 [sim s / wall s]"] / out["run_batch threads=1 [sim s / wall s]"]
    )
    return out


def bench_pinocchio(q: dict) -> dict | None:
    try:
        import pinocchio as pin
    except ImportError:
        return None
    sys.path.insert(0, str(TESTS))
    from pin_bridge import pinocchio_model

    d = eelume.spec()
    for link in d["links"]:  # the rigid chain: no added mass, damping or buoyancy
        link.pop("added_mass", None)
        link.pop("damping", None)
        link["volume"] = 0.0
    ours = _core.Model.from_dict(d)
    pm = pinocchio_model(d)
    model, data = pm.model, pm.data
    xi, zeta, tau = _state()
    zd = np.linspace(-1.0, 1.0, 14)
    qp, vp, taup, ap = pm.q(xi), pm.v(zeta), pm.v(tau), pm.v(zd)
    a0 = np.zeros(model.nv)
    # the two agree (else the comparison is meaningless)
    assert np.allclose(ours.forward_dynamics(xi, zeta, tau), pm.forward_dynamics(xi, zeta, tau), atol=1e-9)
    pairs = {
        "M (crba)": (lambda: ours.mass_matrix(xi), lambda: pin.crba(model, data, qp)),
        "C zeta + g (rnea, a=0)": (
            lambda: ours.bias_forces(xi, zeta),
            lambda: pin.rnea(model, data, qp, vp, a0),
        ),
        "inverse dynamics (rnea)": (
            lambda: ours.inverse_dynamics(xi, zeta, zd),
            lambda: pin.rnea(model, data, qp, vp, ap),
        ),
        "forward dynamics (aba)": (
            lambda: ours.forward_dynamics(xi, zeta, tau),
            lambda: pin.aba(model, data, qp, vp, taup),
        ),
    }
    out = {}
    for name, (f_ours, f_pin) in pairs.items():
        out[f"rigid {name}: ours"] = median_us(f_ours, **q["call"])
        out[f"rigid {name}: pinocchio"] = median_us(f_pin, **q["call"])
    out["pinocchio version"] = pin.__version__
    return out


# --------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------
QUALITY = {
    "full": dict(
        call=dict(batches=15, batch_ms=20.0),
        slow=dict(batches=7, batch_ms=50.0),
        sim_steps=2000,
        py_steps=200,
        ref_steps=20,
        loop_repeats=15,
        ref_repeats=3,
        study_repeats=3,
        batch_t_final=10.0,
        batch_repeats=3,
    ),
    "quick": dict(
        call=dict(batches=5, batch_ms=4.0),
        slow=dict(batches=3, batch_ms=10.0),
        sim_steps=300,
        py_steps=50,
        ref_steps=5,
        loop_repeats=3,
        ref_repeats=1,
        study_repeats=1,
        batch_t_final=2.0,
        batch_repeats=1,
    ),
}


def run(quick: bool) -> dict:
    q = QUALITY["quick" if quick else "full"]
    results = {}
    results.update(bench_model(q))
    results.update(bench_controller(q))
    results.update(bench_closed_loop(q))
    results.update(bench_study(q))
    results.update(bench_batch(q))
    pin = bench_pinocchio(q)
    derived = {k: results.pop(k) for k in [k for k in results if k.startswith("per-round ratio")]}
    ref_step = results["simulate step (NumPy reference)"]
    derived["speedup per closed-loop step: NumPy reference / native Simulator.step"] = (
        ref_step / results["Simulator.step (native, from Python)"]
    )
    derived["speedup per closed-loop step: NumPy reference / Python loop with Rust"] = (
        ref_step / results["simulate step (Python loop, Rust ctrl+plant)"]
    )
    derived["speedup per closed-loop step: Python loop with Rust / native Simulator.step"] = (
        results["simulate step (Python loop, Rust ctrl+plant)"]
        / results["Simulator.step (native, from Python)"]
    )
    derived["Python loop with user-defined tasks and laws / native Simulator.step"] = (
        results["simulate step (Python loop, user-defined tasks and laws)"]
        / results["Simulator.step (native, from Python)"]
    )
    derived["speedup controller.compute: NumPy reference / Rust"] = (
        results["controller.compute (NumPy reference)"] / results["controller.compute (Rust)"]
    )
    if pin is not None:
        version = pin.pop("pinocchio version")
        results.update(pin)
        for key in [k for k in pin if k.endswith(": ours")]:
            name = key[len("rigid ") : -len(": ours")]
            derived[f"ours / pinocchio: {name}"] = pin[key] / pin[key.replace(": ours", ": pinocchio")]
    else:
        version = None
    meta = {
        "quick": quick,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "numpy": np.__version__,
        "uvms_osc_core": getattr(_core, "__version__", "unknown"),
        "pinocchio": version,
        "unit": "microseconds per call (median of batches) unless the name says otherwise",
    }
    return {"medians": results, "derived": derived, "meta": meta}


def _fmt(value: float, key: str) -> str:
    if "[s]" in key:
        return f"{value:10.3f} s"
    if "[sim s / wall s]" in key:
        return f"{value:10.1f} x"
    if "scaling" in key:
        return f"{value:10.2f} x"
    return f"{value:10.2f} us"


def print_table(report: dict) -> None:
    med, der, meta = report["medians"], report["derived"], report["meta"]
    width = max(len(k) for k in med if not k.startswith("rigid ")) + 2
    dwidth = max(len(k) for k in der) + 2
    print(
        f"uvms-osc bench ({'quick' if meta['quick'] else 'full'}): Python {meta['python']}, "
        f"numpy {meta['numpy']}, {meta['cpus']} CPUs, core {meta['uvms_osc_core']}"
        + (f", pinocchio {meta['pinocchio']}" if meta["pinocchio"] else ", no pinocchio")
    )
    print("medians; Eelume (nominal) at THETA0 with a nonzero zeta\n")

    def section(title, keys):
        keys = [k for k in keys if k in med]
        if not keys:
            return
        print(title)
        for k in keys:
            print(f"  {k:<{width}}{_fmt(med[k], k)}")
        print()

    section("Rust Model (through Python)", [k for k in med if k.startswith("model.")])
    section("Controller (3 study tasks)", [k for k in med if k.startswith("controller.")])
    section("Closed loop, per step", [k for k in med if "step" in k and not k.startswith("native study")])
    section("Native study (Simulator.run)", [k for k in med if k.startswith("native study")])
    section("run_batch (4 simulators x batch horizon)", [k for k in med if k.startswith("run_batch")])

    pin_keys = [k for k in med if k.startswith("rigid ") and k.endswith(": ours")]
    if pin_keys:
        print("Rigid 14-DoF Eelume chain, from Python: ours vs Pinocchio")
        print(f"  {'':<32}{'ours':>12}{'pinocchio':>14}{'ours/pin':>10}")
        for k in pin_keys:
            name = k[len("rigid ") : -len(": ours")]
            p = med[k.replace(": ours", ": pinocchio")]
            print(f"  {name:<32}{med[k]:10.2f} us{p:11.2f} us{med[k] / p:9.2f}x")
        print()
    print("Ratios")
    for k, v in der.items():
        if not k.startswith("ours / pinocchio"):
            print(f"  {k:<{dwidth}}{v:8.2f} x")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (noisier)")
    args = parser.parse_args(argv)
    report = run(args.quick)
    if args.json:
        print(json.dumps(report, indent=2, sort_keys=False))
    else:
        print_table(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
