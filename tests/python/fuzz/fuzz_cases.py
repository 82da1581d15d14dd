"""The fuzz cases, run in the worker process (``fuzz_worker``): each builds what it needs,
makes the risky calls and checks what a valid answer must look like (shapes, round trips).

A case returns a small, picklable summary. An exception it lets through is judged by the
parent (``fuzz_oracle.assert_clean``): a documented exception whose message names the path
or the argument is fine; a panic, a ``SystemError`` or anything else is a finding. Cases that
compare the Rust core with the NumPy reference return both outcomes instead of raising.
"""

from __future__ import annotations

import functools
import os
import tempfile

import numpy as np

import uvms_osc
from uvms_osc import _core, eelume
from uvms_osc import reference as ref

_TMP = tempfile.mkdtemp(prefix="uvms-fuzz-")


def _outcome(fn, *args, **kwargs):
    """``("ok", value)`` or ``("raised", [class names of the MRO], message)``."""
    try:
        return ("ok", fn(*args, **kwargs))
    except BaseException as e:  # noqa: BLE001 - a PanicException derives from BaseException
        return ("raised", [c.__name__ for c in type(e).__mro__], str(e))


def _tmpfile(name: str, data: bytes | str) -> str:
    path = os.path.join(_TMP, name)
    with open(path, "wb") as fh:
        fh.write(data.encode("utf-8", "surrogatepass") if isinstance(data, str) else data)
    return path


def _check_built(m, backend) -> str:
    """A built model answers at rest and survives its own dict form."""
    d = m.to_dict()
    again = backend.from_dict(d)
    assert again.to_dict() == d, "to_dict does not round-trip through from_dict"
    xi = np.zeros(m.nq)
    xi[3] = 1.0
    M = m.mass_matrix(xi)
    assert np.shape(M) == (m.nv, m.nv)
    return "built"


# --------------------------------------------------------------------------------------
# documents
# --------------------------------------------------------------------------------------
def model_dict(doc):
    """Both backends' ``from_dict`` on the same (mutated) dict."""
    core = _outcome(lambda: _check_built(uvms_osc.Model.from_dict(doc), uvms_osc.Model))
    reference = _outcome(lambda: _check_built(ref.Model.from_dict(doc), ref.Model))
    return core, reference


def model_toml(data: bytes):
    path = _tmpfile("model.toml", data)
    core = _outcome(lambda: _check_built(uvms_osc.Model.from_toml(path), uvms_osc.Model))
    reference = _outcome(lambda: _check_built(ref.Model.from_toml(path), ref.Model))
    return core, reference


def model_urdf(text: bytes, sidecar, sidecar_form: str):
    """``Model.from_urdf`` on URDF text and a sidecar given as a dict, a TOML file or None."""
    path = _tmpfile("robot.urdf", text)
    if sidecar_form == "file":
        hydro = _tmpfile("robot.hydro.toml", sidecar)
    else:
        hydro = sidecar
    core = _outcome(lambda: _check_built(uvms_osc.Model.from_urdf(path, hydro), uvms_osc.Model))
    reference = _outcome(lambda: _check_built(ref.Model.from_urdf(path, hydro), ref.Model))
    return core, reference


# --------------------------------------------------------------------------------------
# the public entries of the core
# --------------------------------------------------------------------------------------
@functools.cache
def model(name: str):
    if name == "eelume":
        return eelume.model()
    if name == "bluerov2_alpha":
        from uvms_osc.vehicles import bluerov2_alpha

        return bluerov2_alpha.model()
    if name == "three_link":
        here = os.path.dirname(os.path.abspath(__file__))
        return uvms_osc.Model.from_toml(
            os.path.join(here, "..", "..", "..", "examples", "three_link_vehicle.toml")
        )
    if name.startswith("random"):
        from random_models import random_model_dict

        _, seed, n = name.split(":")
        return uvms_osc.Model.from_dict(random_model_dict(np.random.default_rng(int(seed)), int(n)))
    raise KeyError(name)


def _shape(x):
    if isinstance(x, tuple):
        return tuple(_shape(v) for v in x)
    if isinstance(x, float):
        return "float"
    return tuple(np.shape(x))


#: method -> (expected output shape as a function of the model)
MODEL_OUTPUTS = {
    "mass_matrix": lambda m: (m.nv, m.nv),
    "coriolis_forces": lambda m: (m.nv,),
    "damping_forces": lambda m: (m.nv,),
    "restoring_forces": lambda m: (m.nv,),
    "bias_forces": lambda m: (m.nv,),
    "forward_dynamics": lambda m: (m.nv,),
    "inverse_dynamics": lambda m: (m.nv,),
    "configuration_rate": lambda m: (m.nq,),
    "kinetic_energy": lambda m: "float",
    "frame_pose": lambda m: ((3,), (4,)),
    "frame_jacobian": lambda m: (6, m.nv),
    "frame_bias_acceleration": lambda m: (6,),
    "thruster_matrix": lambda m: (m.nv, m.n_thrusters),
    "actuation_matrix": lambda m: (m.nv, m.n_actuators),
    "step": lambda m: ((m.nq,), (m.nv,)),
}


def model_method(name: str, method: str, args: list, kwargs: dict):
    m = model(name)
    out = getattr(m, method)(*args, **kwargs)
    got, want = _shape(out), MODEL_OUTPUTS[method](m)
    assert got == want, f"{method}: output shape {got}, expected {want}"
    return got


class DuckTask:
    """A task whose ``native_spec()`` is the fuzzed one; the kinematics are a real task's (so
    a spec of ``None``, a Python task, still runs)."""

    def __init__(self, real, spec):
        self.real, self.spec = real, spec
        self.dim = real.dim

    def native_spec(self):
        return self.spec

    def jacobian(self, model, xi):
        return self.real.jacobian(model, xi)

    def bias_acceleration(self, model, xi, zeta):
        return self.real.bias_acceleration(model, xi, zeta)


class Duck:
    """A law, a reference or a current described only by its ``native_spec()``."""

    def __init__(self, spec):
        self.spec = spec

    def native_spec(self):
        return self.spec


@functools.cache
def study():
    from uvms_osc.scenarios.eelume_study import eelume_study

    est = eelume.model(eelume.NOMINAL)
    plant = eelume.model(eelume.PERTURBED)
    return est, plant, eelume_study(est, t_final=0.3)


def controller(kwargs: dict, task_specs, xi, zeta, accelerations):
    """``TaskPriorityController(est, tasks, **kwargs).compute(xi, zeta, accelerations)``;
    ``task_specs``: None for the study's tasks, or one spec per study task."""
    est, _, sc = study()
    tasks = sc.tasks if task_specs is None else [DuckTask(t, s) for t, s in zip(sc.tasks, task_specs)]
    ctrl = _core.TaskPriorityController(est, tasks, **kwargs)
    out = ctrl.compute(xi, zeta, accelerations)
    assert np.shape(out.tau) == (est.nv,), np.shape(out.tau)
    assert len(out.ranks) == len(tasks)
    return np.shape(out.tau)


def allocator(model_name: str, kwargs: dict, xi, tau):
    m = model(model_name)
    alloc = _core.ThrusterAllocator(m, **kwargs)
    a = alloc.allocate(xi, tau)
    assert np.shape(a.u) == (m.n_actuators,), np.shape(a.u)
    lo, hi = alloc.limits
    u = np.asarray(a.u)
    assert np.all(u >= lo - 1e-9 * (1 + np.abs(lo))) and np.all(u <= hi + 1e-9 * (1 + np.abs(hi)))
    return np.shape(a.u)


def simulator(law_specs, reference_specs, task_specs, kwargs: dict, runs: list):
    """Build a native ``Simulator`` of the study with fuzzed specs and arguments, then drive
    it: ``runs`` is a list of ``("run", n)``, ``("step",)``, ``("reset",)``, ``("result",)``."""
    est, plant, sc = study()
    laws = sc.laws("gsta") if law_specs is None else [Duck(s) for s in law_specs]
    refs = sc.references if reference_specs is None else [Duck(s) for s in reference_specs]
    tasks = sc.tasks if task_specs is None else [DuckTask(t, s) for t, s in zip(sc.tasks, task_specs)]
    args = {"xi0": sc.xi0, "zeta0": sc.zeta0, "t_final": 0.05, "dt": sc.dt}
    args.update(kwargs)
    if isinstance(args.get("current"), dict) and args["current"].get("__duck__"):
        args["current"] = Duck(args["current"]["spec"])
    if args.get("allocator") == "study":
        args["allocator"] = _core.ThrusterAllocator(plant, regularization=1e-6)
    ctrl = _core.TaskPriorityController(est, tasks, sc.rank_threshold)
    sim = _core.Simulator(plant, ctrl, laws, refs, **args)
    steps = []
    for op in runs:
        if op[0] == "run":
            steps.append(sim.run(op[1]))
        elif op[0] == "step":
            steps.append(sim.step())
        elif op[0] == "reset":
            sim.reset()
            assert sim.k == 0
        elif op[0] == "result":
            r = sim.result()
            assert np.shape(r.xi)[1:] == (plant.nq,), np.shape(r.xi)
        assert 0 <= sim.k <= sim.n_steps
    return steps


def run_batch(plan, threads, container="list"):
    """``run_batch`` on simulators built by ``plan``: an int n (n fresh ones), or a list whose
    entries say what goes in each place: ``"fresh"``, ``"dup"`` (the previous entry again),
    ``"stepped"`` (a few steps in), ``"done"`` (run to its end), or a non-Simulator value;
    the sequence passed as a list, a tuple or an iterator (``container``)."""
    _, plant, sc = study()

    def fresh():
        ctrl = _core.TaskPriorityController(study()[0], sc.tasks, sc.rank_threshold)
        return _core.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 0.03, sc.dt)

    sims: list = []
    for entry in ["fresh"] * plan if isinstance(plan, int) else plan:
        if entry == "fresh":
            sims.append(fresh())
        elif entry == "dup":
            sims.append(sims[-1] if sims else fresh())
        elif entry in ("stepped", "done"):
            sim = fresh()
            sim.run(2) if entry == "stepped" else sim.run()
            sims.append(sim)
        else:
            sims.append(entry)
    seq = {"list": sims, "tuple": tuple(sims), "iter": iter(sims)}[container]
    out = _core.run_batch(seq, threads)
    assert len(out["status"]) == len(sims), (len(out["status"]), len(sims))
    assert all(s == "ok" for s in out["status"]), out["status"]
    return sorted(out)


def study_file(form: str, payload):
    """A study file (``uvms_osc.studies``): ``StudySpec.from_dict`` of a dict, or
    ``studies.load`` of a TOML file; a valid one survives its own dict form."""
    from uvms_osc import studies
    from uvms_osc.studies.spec import StudySpec

    if form == "dict":
        spec = StudySpec.from_dict(payload)
    else:
        spec = studies.load(_tmpfile("study.toml", payload))
    import json

    def plain(d):  # a valid study is plain data (summary.notes too): JSON holds all of it
        try:
            return json.dumps(d, sort_keys=True)
        except (TypeError, ValueError) as e:
            raise AssertionError(f"a study's to_dict is not plain data: {e}") from None

    again = StudySpec.from_dict(spec.to_dict(), check=False)
    assert plain(again.to_dict()) == plain(spec.to_dict()), "a study's to_dict does not round-trip"
    return spec.name
