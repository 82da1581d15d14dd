"""Wrong sizes never reach the core's algorithms from Python (issue 19).

The algorithms check sizes only with ``debug_assert!`` (``tests/rust/debug_asserts.rs``),
which a release build, the extension this runs against, compiles out. So every binding must
check sizes first: every public entry of ``Model``, ``TaskPriorityController``,
``ThrusterAllocator``, ``Simulator`` (and ``run_batch``) with an array argument is called
here with that argument too short, too long, empty, 0-d and 2-d, and must raise a
``ValueError`` naming the argument. ``test_every_public_entry_is_listed`` fails when a new
public entry is added without a line in the table below.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from helpers import expect
from uvms_osc import _core, eelume
from uvms_osc.scenarios.eelume_study import eelume_study


@pytest.fixture(scope="module")
def study():
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=0.05)
    return est, plant, sc


def _state(m):
    xi = np.zeros(m.nq)
    xi[3] = 1.0
    return xi, np.full(m.nv, 0.1)


def _model_call(method, *names):
    """A call of ``Model.<method>`` whose arguments are ``names``, at a valid state."""

    def call(study, **override):
        m = study[0]
        xi, zeta = _state(m)
        values = {
            "xi": xi,
            "zeta": zeta,
            "tau": np.ones(m.nv),
            "zeta_dot": np.ones(m.nv),
            "frame": "end_effector",
        }
        values.update(override)
        return getattr(m, method)(*[values[n] for n in names])

    return call


def _controller_compute(study, **override):
    est, _, sc = study
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    xi, zeta = _state(est)
    values = {"xi": xi, "zeta": zeta, "accelerations": [np.zeros(d) for d in ctrl.dims]}
    if "accelerations[1]" in override:
        values["accelerations"][1] = override.pop("accelerations[1]")
    values.update(override)
    return ctrl.compute(values["xi"], values["zeta"], values["accelerations"])


def _controller_new(study, **override):
    est, _, sc = study
    kw = {"rank_threshold": [1e-3] * 3, "transition_width": [1.0] * 3}
    kw.update(override)
    return _core.TaskPriorityController(est, sc.tasks, **kw)


def _allocate(study, **override):
    """A prioritized allocation (``priority="tasks"``), so the levels' arrays are checked too:
    the base task's Jacobian and the plant's ``M^-1``."""
    _, plant, _ = study
    alloc = _core.ThrusterAllocator(plant, priority="tasks")
    xi, _ = _state(plant)
    values = {
        "xi": xi,
        "tau": np.zeros(plant.nv),
        "mass_inverse": np.linalg.inv(plant.mass_matrix(xi)),
        "jacobians[0]": plant.frame_jacobian(xi, "base"),
    }
    values.update(override)
    return alloc.allocate(
        values["xi"], values["tau"], jacobians=[values["jacobians[0]"]], mass_inverse=values["mass_inverse"]
    )


def _allocator_new(study, **override):
    _, plant, _ = study
    return _core.ThrusterAllocator(plant, weights=override.get("weights", np.ones(plant.nv)))


def _simulator(study, **override):
    est, plant, sc = study
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    kw = {"xi0": sc.xi0, "zeta0": sc.zeta0, "current": np.zeros(3)}
    kw.update(override)
    return _core.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, t_final=0.05, dt=sc.dt, **kw)


#: (entry, argument, the valid length of the argument as a function of the Eelume plant)
NV, NQ = (lambda m: m.nv), (lambda m: m.nq)
TABLE = {
    "Model.mass_matrix": (_model_call("mass_matrix", "xi"), {"xi": NQ}),
    "Model.coriolis_forces": (_model_call("coriolis_forces", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.damping_forces": (_model_call("damping_forces", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.damping_derivative": (_model_call("damping_derivative", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.restoring_forces": (_model_call("restoring_forces", "xi"), {"xi": NQ}),
    "Model.bias_forces": (_model_call("bias_forces", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.forward_dynamics": (
        _model_call("forward_dynamics", "xi", "zeta", "tau"),
        {"xi": NQ, "zeta": NV, "tau": NV},
    ),
    "Model.inverse_dynamics": (
        _model_call("inverse_dynamics", "xi", "zeta", "zeta_dot"),
        {"xi": NQ, "zeta": NV, "zeta_dot": NV},
    ),
    "Model.configuration_rate": (_model_call("configuration_rate", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.kinetic_energy": (_model_call("kinetic_energy", "xi", "zeta"), {"xi": NQ, "zeta": NV}),
    "Model.frame_pose": (_model_call("frame_pose", "xi", "frame"), {"xi": NQ}),
    "Model.frame_jacobian": (_model_call("frame_jacobian", "xi", "frame"), {"xi": NQ}),
    "Model.frame_bias_acceleration": (
        _model_call("frame_bias_acceleration", "xi", "zeta", "frame"),
        {"xi": NQ, "zeta": NV},
    ),
    "Model.thruster_matrix": (_model_call("thruster_matrix", "xi"), {"xi": NQ}),
    "Model.actuation_matrix": (_model_call("actuation_matrix", "xi"), {"xi": NQ}),
    "Model.step": (
        lambda s, **o: _model_call("step", "xi", "zeta", "tau", "dt")(s, dt=0.01, **o),
        {"xi": NQ, "zeta": NV, "tau": NV},
    ),
    "TaskPriorityController.__new__": (
        _controller_new,
        {"rank_threshold": lambda m: 3, "transition_width": lambda m: 3},
    ),
    "TaskPriorityController.compute": (
        _controller_compute,
        {"xi": NQ, "zeta": NV, "accelerations[1]": lambda m: 6},
    ),
    "ThrusterAllocator.__new__": (_allocator_new, {"weights": NV}),
    "ThrusterAllocator.allocate": (
        _allocate,
        {"xi": NQ, "tau": NV, "mass_inverse": lambda m: m.nv**2, "jacobians[0]": lambda m: 6 * m.nv},
    ),
    "Simulator.__new__": (_simulator, {"xi0": NQ, "zeta0": NV, "current": lambda m: 3}),
}
#: Public entries with no array argument (properties, documents, counts).
NO_ARRAYS = {
    "Model": {
        "actuator_limits", "actuator_time_constants", "frame_names", "from_dict", "from_toml",
        "from_urdf", "link_names", "n_actuators", "n_joints", "n_links", "n_thrusters", "nq",
        "nv", "to_dict", "to_urdf",
    },
    "TaskPriorityController": {
        "dims", "model", "model_estimate", "rank_thresholds", "rank_transition", "tasks",
        "transition_widths",
    },
    "ThrusterAllocator": {"limits", "model", "n_actuators", "priority", "regularization", "weights"},
    "Simulator": {"k", "n_steps", "reset", "result", "run", "status", "step", "t", "xi", "zeta"},
}  # fmt: skip

#: Arguments that take one value for all (a float or a 1-element list) as well as one per entry.
BROADCAST = {"rank_threshold", "transition_width", "weights"}

CASES = [(entry, arg) for entry, (_, args) in TABLE.items() for arg in args]


def test_every_public_entry_is_listed():
    for cls in (_core.Model, _core.TaskPriorityController, _core.ThrusterAllocator, _core.Simulator):
        public = {n for n in dir(cls) if not n.startswith("_")}
        listed = {e.split(".", 1)[1] for e in TABLE if e.startswith(cls.__name__ + ".")}
        assert public == (listed - {"__new__"}) | NO_ARRAYS[cls.__name__], cls.__name__


def _wrong(n):
    return [("short", np.ones(max(n - 1, 0))), ("long", np.ones(n + 1)), ("empty", np.ones(0)),
            ("0-d", np.float64(1.0)), ("2-d", np.ones((1, n))), ("huge", np.ones(10 * n + 7))]  # fmt: skip


@pytest.mark.parametrize("entry,arg", CASES, ids=[f"{e}-{a}" for e, a in CASES])
def test_wrong_sizes_are_value_errors_naming_the_argument(study, entry, arg):
    call, args = TABLE[entry]
    call(study)  # the valid call works, so the failures below come from the size
    n = args[arg](study[1])
    name = re.escape(arg.split("[")[0])
    for label, value in _wrong(n):
        if arg in BROADCAST and (label == "0-d" or np.size(value) == 1):
            continue
        # a nested list where a float or a list of floats is expected is a type error
        kinds = (ValueError, TypeError) if arg in BROADCAST and label == "2-d" else ValueError
        e = expect(kinds, call, study, **{arg: value})
        assert re.search(rf"\b{name}", str(e)), f"{entry} {arg} {label}: {str(e)!r} does not name {arg}"


def test_run_batch_mismatched_simulators(study):
    """run_batch stacks its simulators' buffers: simulators of another size are refused."""
    est, plant, sc = study
    a = _simulator(study)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    b = _core.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 0.1, sc.dt)
    expect(ValueError, _core.run_batch, [a, b], match="simulators")
