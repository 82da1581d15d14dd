"""Fuzz targets: every public entry of ``Model``, ``TaskPriorityController``,
``ThrusterAllocator``, ``Simulator`` and ``run_batch``, and the ``native_spec()`` dicts the
core parses (docs/design.md, "The native protocol").

Each argument is drawn as its valid value, the same numbers in another layout or dtype
(non-contiguous, Fortran order, float32, a list; the call must then succeed), or something
wrong (a wrong shape, 0-d, empty, int, complex, object, str, NaN, inf, a wrong type). The
property: a valid result of the documented shape, or ``ValueError``/``TypeError``/``KeyError``
whose message names one of the arguments that were changed; with none changed, success.
"""

from __future__ import annotations

import numpy as np
from fuzz_oracle import assert_clean, names_any
from hypothesis import given
from hypothesis import strategies as st
from strategies import SPECIAL_NUMBERS, SPECIAL_STRINGS, argument, mutated, scalars

#: The models the entries are fuzzed on (names of ``fuzz_cases.model``).
MODELS = ["eelume", "bluerov2_alpha", "three_link", "random:7:4", "random:8:1"]


def _dims(name):
    import fuzz_cases

    m = fuzz_cases.model(name)
    return m.nq, m.nv, m.frame_names, m.n_actuators


METHODS = {
    "mass_matrix": ("xi",),
    "coriolis_forces": ("xi", "zeta"),
    "damping_forces": ("xi", "zeta"),
    "restoring_forces": ("xi",),
    "bias_forces": ("xi", "zeta", "current"),
    "forward_dynamics": ("xi", "zeta", "tau", "current"),
    "inverse_dynamics": ("xi", "zeta", "zeta_dot"),
    "configuration_rate": ("xi", "zeta"),
    "kinetic_energy": ("xi", "zeta"),
    "frame_pose": ("xi", "frame"),
    "frame_jacobian": ("xi", "frame"),
    "frame_bias_acceleration": ("xi", "zeta", "frame"),
    "thruster_matrix": ("xi",),
    "actuation_matrix": ("xi",),
    "step": ("xi", "zeta", "tau", "dt", "integrator", "current"),
}


def _good_state(rng, nq, nv):
    q = rng.normal(size=4)
    xi = np.concatenate([rng.uniform(-1, 1, 3), q / np.linalg.norm(q), rng.uniform(-3, 3, nq - 7)])
    return xi, rng.normal(size=nv)


@st.composite
def scalar_arg(draw, good, valid_others=()):
    """``(value, changed)`` for a float argument such as ``dt``."""
    if draw(st.booleans()):
        return draw(st.sampled_from([good, *valid_others])), False
    return draw(st.one_of(st.sampled_from(SPECIAL_NUMBERS), scalars)), True


@st.composite
def current_arg(draw, accelerating=True):
    """``current``: None, ``v_c`` (3,), ``(v_c, a_c)`` (2, 3) (valid only where
    ``accelerating``: the model's methods, not the Simulator) or something wrong."""
    how = draw(st.sampled_from(["none", "v", "va", "bad"]))
    if how == "none":
        return None, False
    if how == "v":
        return draw(argument([0.1, -0.2, 0.05]))
    if how == "va":
        value, changed = draw(argument(np.array([[0.1, 0.0, 0.0], [0.0, 0.01, 0.0]])))
        return value, changed or not accelerating
    return draw(scalars), True


@st.composite
def method_call(draw):
    name = draw(st.sampled_from(sorted(MODELS)))
    nq, nv, frames, _ = _dims(name)
    method = draw(st.sampled_from(sorted(METHODS)))
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    xi, zeta = _good_state(rng, nq, nv)
    goods = {"xi": xi, "zeta": zeta, "tau": rng.normal(size=nv), "zeta_dot": rng.normal(size=nv)}
    args, changed = [], []
    for a in METHODS[method]:
        if a in goods:
            v, c = draw(argument(goods[a]))
        elif a == "frame":
            if draw(st.booleans()):
                v, c = draw(st.sampled_from(frames)), False
            else:
                v, c = draw(st.one_of(st.sampled_from(SPECIAL_STRINGS), scalars)), True
        elif a == "dt":
            v, c = draw(scalar_arg(0.01, [1e-6, 0.5, 1]))
        elif a == "integrator":
            if draw(st.booleans()):
                v, c = draw(st.sampled_from(["euler", "euler_exp", "rk4"])), False
            else:
                v, c = draw(st.one_of(st.sampled_from(["EULER", "", "rk5", "ü"]), scalars)), True
        else:  # current
            v, c = draw(current_arg())
        args.append(v)
        if c:
            changed.append(a)
    return name, method, args, changed


@given(call=method_call())
def test_fuzz_model_methods(worker, call):
    name, method, args, changed = call
    out = worker.call("model_method", name, method, args, {})
    kind = assert_clean(out, where=names_any(*changed), what=f"{name}.{method}")
    assert kind == "ok" or changed, f"{name}.{method} failed on valid arguments: {out}"


# --------------------------------------------------------------------------------------
# TaskPriorityController
# --------------------------------------------------------------------------------------
STUDY_TASK_SPECS = [
    {"kind": "frame", "frame": "base"},
    {"kind": "frame", "frame": "end_effector"},
    {"kind": "joint"},
]
DIMS = [6, 6, 8]


@st.composite
def controller_call(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    xi, zeta = _good_state(rng, 15, 14)
    changed = []
    kwargs = {}
    if draw(st.booleans()):
        v, c = draw(st.one_of(scalar_arg(5e-3, [None, 1e-6]), argument([5e-3, 1e-3, 1e-4])))
        kwargs["rank_threshold"] = v
        changed += ["rank_threshold"] * c
    if draw(st.booleans()):
        if draw(st.booleans()):
            kwargs["rank_transition"] = draw(st.sampled_from(["hard", "smooth"]))
        else:
            kwargs["rank_transition"] = draw(st.one_of(st.sampled_from(["Smooth", "", "soft"]), scalars))
            changed.append("rank_transition")
    if draw(st.booleans()):
        v, c = draw(st.one_of(scalar_arg(1.0, [None, 25.0]), argument([1.0, 1.5, 25.0])))
        kwargs["transition_width"] = v
        changed += ["transition_width"] * c
    specs = None
    if draw(st.integers(0, 3)) == 0:
        specs = _field(draw(mutated({"tasks": STUDY_TASK_SPECS}, max_edits=2)), "tasks")
        changed.append("tasks")
        if not isinstance(specs, list) or len(specs) != 3:
            specs = [specs] * 3 if not isinstance(specs, list) else (specs + [None] * 3)[:3]
    xv, xc = draw(argument(xi))
    zv, zc = draw(argument(zeta))
    changed += ["xi"] * xc + ["zeta"] * zc
    accs = [rng.normal(size=d) for d in DIMS]
    how = draw(st.sampled_from(["good", "good", "arrays", "count", "type"]))
    if how == "arrays":
        i = draw(st.integers(0, 2))
        accs[i], c = draw(argument(accs[i]))
        changed += ["accelerations"] * c
    elif how == "count":
        accs = accs[: draw(st.integers(0, 2))] if draw(st.booleans()) else accs + [np.zeros(6)]
        changed.append("accelerations")
    elif how == "type":
        accs = draw(scalars)
        changed.append("accelerations")
    return kwargs, specs, xv, zv, accs, changed


@given(call=controller_call())
def test_fuzz_controller(worker, call):
    kwargs, specs, xi, zeta, accs, changed = call
    out = worker.call("controller", kwargs, specs, xi, zeta, accs)
    # tasks whose spec changed may change their dimension: then the accelerations no longer fit
    extra = ("accelerations",) if "tasks" in changed else ()
    where = names_any(*changed, *extra, "native_spec()", "tasks[0]", "tasks[1]", "tasks[2]")
    kind = assert_clean(out, where=where, what="TaskPriorityController")
    assert kind == "ok" or changed, f"failed on valid arguments: {out}"


# --------------------------------------------------------------------------------------
# ThrusterAllocator
# --------------------------------------------------------------------------------------
@st.composite
def allocator_call(draw):
    name = draw(st.sampled_from(["eelume", "bluerov2_alpha", "three_link", "random:7:4"]))
    nq, nv, _, na = _dims(name)
    rng = np.random.default_rng(draw(st.integers(0, 2**16)))
    xi, _ = _good_state(rng, nq, nv)
    changed, kwargs = [], {}
    if draw(st.booleans()):
        v, c = draw(st.one_of(scalar_arg(1.0, [None, 2]), argument(rng.uniform(0.1, 2.0, nv))))
        kwargs["weights"] = v
        changed += ["weights"] * c
    if draw(st.booleans()):
        v, c = draw(scalar_arg(1e-6, [0.0, 1.0]))
        kwargs["regularization"] = v
        changed += ["regularization"] * c
    xv, xc = draw(argument(xi))
    tv, tc = draw(argument(rng.normal(scale=50.0, size=nv)))
    changed += ["xi"] * xc + ["tau"] * tc
    return name, kwargs, xv, tv, changed


@given(call=allocator_call())
def test_fuzz_allocator(worker, call):
    name, kwargs, xi, tau, changed = call
    out = worker.call("allocator", name, kwargs, xi, tau)
    kind = assert_clean(out, where=names_any(*changed), what=f"ThrusterAllocator({name})")
    assert kind == "ok" or changed, f"failed on valid arguments: {out}"


# --------------------------------------------------------------------------------------
# Simulator, run_batch and the native specs
# --------------------------------------------------------------------------------------
LAW_SPECS = [
    {"kind": "gsta", "A": 1.0, "B": 1.0, "L": 1.0, "Omega": 1.0, "eps": 0.01, "v0": None},
    {"kind": "pd", "kp": [0.5, 0.5, 0.5, 1.0, 1.0, 1.0], "kd": [5.0, 5.0, 5.0, 3.0, 3.0, 3.0]},
    {"kind": "pd", "kp": 0.0, "kd": 10.0},
]


def _field(doc, key):
    """``doc[key]`` of a mutated one-key document (the edit may have replaced the root)."""
    return doc.get(key) if isinstance(doc, dict) else doc


def _three(x):
    if not isinstance(x, list):
        return [x] * 3
    return (x + [None] * 3)[:3]


@st.composite
def simulator_call(draw):
    import fuzz_cases

    sc = fuzz_cases.study()[2]
    changed = []
    laws = refs = tasks = None
    which = draw(st.sampled_from(["none", "laws", "references", "tasks", "args", "args", "current"]))
    if which == "laws":
        laws = _three(_field(draw(mutated({"task_laws": LAW_SPECS}, max_edits=2)), "task_laws"))
        changed.append("task_laws")
    elif which == "references":
        base = [r.native_spec() for r in sc.references]
        refs = _three(_field(draw(mutated({"references": base}, max_edits=2)), "references"))
        changed.append("references")
    elif which == "tasks":
        tasks = _three(_field(draw(mutated({"tasks": STUDY_TASK_SPECS}, max_edits=2)), "tasks"))
        changed.append("tasks")
    kwargs = {}
    if which == "args":
        for name, good in (("xi0", sc.xi0), ("zeta0", sc.zeta0)):
            if draw(st.booleans()):
                kwargs[name], c = draw(argument(good))
                changed += [name] * c
        if draw(st.booleans()):
            kwargs["t_final"], c = draw(scalar_arg(0.05, [0.0, 0.011, 0.2]))
            changed += ["t_final"] * c
            kwargs["t_final"] = (
                kwargs["t_final"]
                if not (isinstance(kwargs["t_final"], float) and 0.2 < kwargs["t_final"] < 1e6)
                else 1e7
            )
        if draw(st.booleans()):
            kwargs["dt"], c = draw(scalar_arg(0.01, [0.005, 0.02]))
            changed += ["dt"] * c
            if isinstance(kwargs["dt"], float) and 0 < kwargs["dt"] < 1e-4:
                kwargs["dt"] = 1e-12  # a horizon of many steps: refused before allocating
        if draw(st.booleans()):
            if draw(st.booleans()):
                kwargs["integrator"] = draw(st.sampled_from(["euler", "rk4", "euler_exp"]))
            else:
                kwargs["integrator"] = draw(st.one_of(st.sampled_from(["RK4", "", "ode45"]), scalars))
                changed.append("integrator")
        if draw(st.booleans()):
            kwargs["allocator"] = "study" if draw(st.booleans()) else draw(scalars)
            changed += ["allocator"] * (kwargs["allocator"] != "study")
    if which == "current":
        base = {
            "kind": "sinusoid",
            "mean": [0.1, 0.0, 0.0],
            "amplitude": [0.1, 0.0, 0.0],
            "period": 3.0,
            "phase": 0.0,
        }
        form = draw(st.sampled_from(["dict", "duck", "array"]))
        if form == "array":
            kwargs["current"], c = draw(current_arg(accelerating=False))
            changed += ["current"] * c
        else:
            spec = _field(draw(mutated({"current": base}, max_edits=2)), "current")
            kwargs["current"] = spec if form == "dict" else {"__duck__": True, "spec": spec}
            changed.append("current")
    ops = draw(
        st.lists(
            st.one_of(
                st.tuples(
                    st.just("run"),
                    st.one_of(st.integers(-3, 8), st.sampled_from([None, 2**70, True, 1.5, "3"])),
                ),
                st.tuples(st.sampled_from(["step", "reset", "result"])),
            ),
            max_size=4,
        )
    )
    if any(
        op[0] == "run"
        and not (op[1] is None or (isinstance(op[1], int) and not isinstance(op[1], bool) and op[1] >= 0))
        for op in ops
    ):
        changed.append("n_steps")
    return laws, refs, tasks, kwargs, ops, changed


@given(call=simulator_call())
def test_fuzz_simulator(worker, call):
    laws, refs, tasks, kwargs, ops, changed = call
    out = worker.call("simulator", laws, refs, tasks, kwargs, ops)
    # a task whose spec changed may change its dimension: then its law or reference no longer fits
    extra = ("task_laws", "references") if "tasks" in changed else ()
    where = names_any(*changed, *extra, "native_spec()")
    kind = assert_clean(out, where=where, what="Simulator")
    assert kind == "ok" or changed, f"failed on valid arguments: {out}"


#: What a place of run_batch's sequence may hold (fuzz_cases.run_batch): simulators in any
#: state, the previous one again, and values that are not simulators at all.
BATCH_ENTRIES = ["fresh", "fresh", "dup", "stepped", "done", None, 3, 1.5, "sim", [], {}]


@given(
    plan=st.one_of(st.integers(0, 3), st.lists(st.sampled_from(BATCH_ENTRIES), max_size=4)),
    threads=st.one_of(st.none(), st.integers(-2, 4), st.sampled_from([2**70, True, 1.5, "2"])),
    container=st.sampled_from(["list", "list", "tuple", "iter"]),
)
def test_fuzz_run_batch(worker, plan, threads, container):
    out = worker.call("run_batch", plan, threads, container)
    entries = ["fresh"] * plan if isinstance(plan, int) else plan
    sims_ok = (
        container != "iter"
        and len(entries) > 0
        and all(e in ("fresh", "stepped", "done") or (e == "dup" and k == 0) for k, e in enumerate(entries))
    )
    bad = not sims_ok or not (threads is None or (type(threads) is int and threads >= 1))
    kind = assert_clean(out, where=names_any("threads", "simulators"), what="run_batch")
    assert kind == "ok" or bad, out
