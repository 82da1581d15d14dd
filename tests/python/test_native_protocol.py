"""The one protocol between Python objects and the Rust core (docs/design.md, "The native
protocol"): laws, references and tasks describe themselves through ``native_spec()``, plain
data that the core parses with path-named errors. The core recognises no class and reads no
other attribute, so a duck-typed object with the same spec runs bitwise the same as the
built-in one, and a subclass that may change behaviour is not mirrored unless it opts in.

Also here: the defaults and names the two sides share once (``DEFAULT_RANK_THRESHOLD``,
``ModelError``, the run metadata) and the count arguments of the native loop.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import uvms_osc
from random_models import random_model_dict
from uvms_osc import _core, eelume, reference
from uvms_osc.batch import simulate_batch
from uvms_osc.control.laws import GSTA, PD
from uvms_osc.scenarios.eelume_study import eelume_study
from uvms_osc.simulation import simulate
from uvms_osc.tasks import FrameTask, JointTask, Task
from uvms_osc.trajectories import JointReference, MinJerkWaypoints, PoseReference

T_FINAL = 0.3


@pytest.fixture(scope="module")
def setup():
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=T_FINAL)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    return est, plant, sc, ctrl


def native(setup, laws=None, references=None, controller=None):
    est, plant, sc, ctrl = setup
    sim = _core.Simulator(
        plant,
        controller or ctrl,
        laws if laws is not None else sc.laws("gsta"),
        references if references is not None else sc.references,
        sc.xi0,
        sc.zeta0,
        sc.t_final,
        sc.dt,
    )
    sim.run()
    return sim.result()


def assert_bitwise_same_run(a, b):
    assert a.status == b.status == "ok"
    for name in ("xi", "zeta", "tau"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for ra, rb in zip(a.tasks, b.tasks):
        for name in ("error", "acceleration", "rank", "sigma", "v"):
            x, y = getattr(ra, name), getattr(rb, name)
            assert (x is None and y is None) or np.array_equal(x, y), name


def _plain(x) -> bool:
    """Only dicts with string keys, lists, floats, ints, strings and None."""
    if isinstance(x, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in x.items())
    if isinstance(x, list):
        return all(_plain(v) for v in x)
    return x is None or type(x) in (float, int, str)


# --------------------------------------------------------------------------------------
# what the built-in objects say about themselves
# --------------------------------------------------------------------------------------
def test_law_specs_are_plain_data_that_describe_the_law():
    pd = PD(kp=[0.5, 0.5, 0.5, 1.0, 1.0, 1.0], kd=2.0)
    assert pd.native_spec() == {"kind": "pd", "kp": [0.5, 0.5, 0.5, 1.0, 1.0, 1.0], "kd": 2.0}
    g = GSTA(A=2.0, B=[1.0, 2.0], L=0.5, Omega=np.eye(2) * 3.0, eps=0.02, v0=[0.1, -0.2])
    assert g.native_spec() == {
        "kind": "gsta",
        "A": 2.0,
        "B": [1.0, 2.0],
        "L": 0.5,
        "Omega": [3.0, 3.0],
        "eps": 0.02,
        "v0": [0.1, -0.2],
    }
    assert GSTA().native_spec()["v0"] is None
    for law in (pd, g, GSTA()):
        spec = law.native_spec()
        assert _plain(spec) and json.loads(json.dumps(spec)) == spec


def test_reference_specs_are_plain_data_that_describe_the_reference():
    ref = PoseReference([1.0, 2.0, 3.0], [0.0, 0.0, 0.0, 2.0], velocity=[0.1, 0.0, 0.0])
    spec = ref.native_spec()
    assert spec["kind"] == "pose" and spec["quaternion"] == [0.0, 0.0, 0.0, 1.0]  # normalised
    assert spec["velocity"] == [0.1, 0.0, 0.0] and spec["angular_acceleration"] == [0.0, 0.0, 0.0]
    j = JointReference([0.1, 0.2], theta_dot=[1.0, 2.0]).native_spec()
    assert j == {"kind": "joint", "theta": [0.1, 0.2], "theta_dot": [1.0, 2.0], "theta_ddot": [0.0, 0.0]}
    w = MinJerkWaypoints(
        [0.0, 1.0, 3.0], np.arange(9.0).reshape(3, 3), [[0, 0, 0], [0, 0, 1.0], [0, 0.5, 1.0]]
    )
    spec = w.native_spec()
    assert spec["kind"] == "min_jerk_waypoints" and spec["times"] == [0.0, 1.0, 3.0]
    assert np.array_equal(spec["rotation_vectors"], w.rotation_vectors)
    assert np.array_equal(spec["quaternions"], w.quaternions)
    one = MinJerkWaypoints([0.0], [[1.0, 2.0, 3.0]]).native_spec()
    assert one["rotation_vectors"] == []
    for s in (ref.native_spec(), j, spec, one):
        assert _plain(s) and json.loads(json.dumps(s)) == s


# --------------------------------------------------------------------------------------
# the spec is the only channel
# --------------------------------------------------------------------------------------
class DuckLaw:
    """Not a TaskLaw: only a native_spec."""

    def __init__(self, spec):
        self.spec = spec

    def native_spec(self):
        return self.spec


class DuckReference:
    def __init__(self, spec):
        self.spec = spec

    def native_spec(self):
        return self.spec


def test_duck_typed_objects_run_bitwise_like_the_built_in_ones(setup):
    """The core learns about a law or a reference only from its spec: an unrelated class
    with the same spec gives bitwise the same run."""
    est, plant, sc, ctrl = setup
    laws = sc.laws("gsta")
    want = native(setup, laws=laws)
    ducks = [DuckLaw(law.native_spec()) for law in sc.laws("gsta")]
    refs = [DuckReference(r.native_spec()) for r in sc.references]
    got = native(setup, laws=ducks, references=refs)
    assert_bitwise_same_run(got, want)
    assert got.metadata["laws"] == [{"law": "DuckLaw"}] * 3  # no parameters(): the class name


def test_numpy_arrays_in_a_spec_read_as_lists(setup):
    """A spec may hold NumPy arrays and scalars instead of lists and floats; a 1-element
    array is read as a sequence, not through its (deprecated) scalar conversion."""
    est, plant, sc, ctrl = setup
    want = native(setup, laws=[PD(0.5, 2.0), PD(0.5, 2.0), PD(0.0, 10.0)])
    spec = {"kind": "pd", "kp": np.array([0.5]), "kd": np.full(6, 2.0)}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = native(setup, laws=[DuckLaw(spec), DuckLaw({**spec, "kp": np.float64(0.5)}), PD(0.0, 10.0)])
    assert not caught, [str(w.message) for w in caught]
    assert_bitwise_same_run(got, want)


def test_gsta_v0_reaches_the_core_through_the_spec(setup):
    est, plant, sc, ctrl = setup
    v0 = [0.01, -0.02, 0.0, 0.0, 0.01, 0.0]
    laws = [GSTA(v0=v0), GSTA(), PD(0.0, 10.0)]
    got = native(setup, laws=laws)
    assert np.array_equal(got.tasks[0].v[0], v0)
    python = simulate(
        plant, ctrl, [GSTA(v0=v0), GSTA(), PD(0.0, 10.0)], sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt
    )
    np.testing.assert_allclose(got.tasks[0].v, python.tasks[0].v, rtol=0, atol=1e-12)


class ClippedPD(PD):
    """Changes command(): must not be mirrored as a plain PD."""

    def command(self, t, error, error_rate, x_ddot_d):
        return np.clip(super().command(t, error, error_rate, x_ddot_d), -1e-3, 1e-3)


class NamedPD(PD):
    """Behaves as PD and says so by defining its own native_spec."""

    def native_spec(self):
        return super().native_spec()


class GrandchildPD(NamedPD):
    """Inherits NamedPD's opt-in, but each level opts in on its own."""

    def command(self, t, error, error_rate, x_ddot_d):
        return 0.0 * error


class SlowWaypoints(MinJerkWaypoints):
    def evaluate(self, t):
        return super().evaluate(0.5 * t)


def test_subclasses_are_mirrored_only_when_they_opt_in(setup):
    est, plant, sc, ctrl = setup
    assert ClippedPD(1.0, 1.0).native_spec() is None
    assert GrandchildPD(1.0, 1.0).native_spec() is None
    assert NamedPD(1.0, 1.0).native_spec() == PD(1.0, 1.0).native_spec()
    with pytest.raises(TypeError, match=r"^task_laws\[1\]: .*ClippedPD.*native_spec.*uvms_osc\.simulate"):
        native(setup, laws=[GSTA(), ClippedPD(1.0, 1.0), PD(0.0, 10.0)])
    opted = native(setup, laws=[PD(1.0, 1.0), NamedPD(1.0, 1.0), PD(0.0, 10.0)])
    plain = native(setup, laws=[PD(1.0, 1.0), PD(1.0, 1.0), PD(0.0, 10.0)])
    assert_bitwise_same_run(opted, plain)
    base = sc.references[0]
    slow = SlowWaypoints(base.times, base.positions, base.quaternions)
    assert slow.native_spec() is None
    with pytest.raises(TypeError, match=r"^references\[0\]: .*SlowWaypoints.*uvms_osc\.simulate"):
        native(setup, references=[slow, sc.references[1], sc.references[2]])


class OptOutGSTA(GSTA):
    """Defines ``native_spec`` only to return None: a user law with GSTA's state, not GSTA."""

    def native_spec(self):
        return None

    def command(self, t, error, error_rate, x_ddot_d):
        return -2.0 * error - 3.0 * error_rate

    def advance(self, dt, controllable_basis=None, weights=None):
        pass


def test_a_subclass_that_opts_out_runs_its_own_methods_in_simulate(setup):
    """A GSTA subclass whose native_spec is None is not stacked as the built-in GSTA by the
    Python loop: its own command runs (it was once silently replaced by GSTA's law)."""
    est, plant, sc, ctrl = setup
    laws = sc.laws("gsta")

    def run(law):
        laws3 = [law, laws[1], laws[2]]
        return simulate(
            plant, ctrl, laws3, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt, tasks=sc.tasks
        ).tasks[0]

    g = laws[0]
    own = run(OptOutGSTA(A=g.A, B=g.B, L=g.L, Omega=g.Omega, eps=g.eps))
    # the law's own command, a = -2 e - 3 e_dot, at every recorded step; not GSTA's
    np.testing.assert_allclose(own.acceleration, -2.0 * own.error - 3.0 * own.error_rate, rtol=0, atol=1e-12)
    assert not np.allclose(own.acceleration, run(g).acceleration)


def test_task_specs_in_dict_form(setup):
    """Tasks follow the same protocol; the dict form and the built-in tasks' tuple form give
    the same controller."""
    est, plant, sc, ctrl = setup

    class DictFrame(Task):
        dim = 6

        def __init__(self, frame):
            self.frame = frame

        def native_spec(self):
            return {"kind": "frame", "frame": self.frame}

    class DictJoint(Task):
        def native_spec(self):
            return {"kind": "joint"}

    dict_ctrl = _core.TaskPriorityController(
        est, [DictFrame("base"), DictFrame("end_effector"), DictJoint()], sc.rank_threshold
    )
    assert dict_ctrl.dims == ctrl.dims == [6, 6, 8]
    xi, zeta = sc.xi0, np.linspace(-0.2, 0.2, 14)
    a = [np.full(6, 0.1), np.full(6, -0.1), np.zeros(8)]
    assert np.array_equal(dict_ctrl.compute(xi, zeta, a).tau, ctrl.compute(xi, zeta, a).tau)


# --------------------------------------------------------------------------------------
# errors name the path into the spec
# --------------------------------------------------------------------------------------
GOOD_GSTA = {"kind": "gsta", "A": 1.0, "B": 1.0, "L": 1.0, "Omega": 1.0, "eps": 0.01, "v0": None}


@pytest.mark.parametrize(
    "spec, error, match",
    [
        ([1, 2], TypeError, r"^task_laws\[1\]\.native_spec\(\): expected a dict or None"),
        ({"kp": 1.0, "kd": 1.0}, ValueError, r"^task_laws\[1\]\.native_spec\(\): missing key 'kind'"),
        ({"kind": "pid"}, ValueError, r"^task_laws\[1\]\.native_spec\(\)\['kind'\]: unknown law kind 'pid'"),
        ({"kind": "pd", "kp": 1.0}, ValueError, r"^task_laws\[1\]\.native_spec\(\): missing key 'kd'"),
        (
            {"kind": "pd", "kp": 1.0, "kd": 1.0, "ki": 1.0},
            ValueError,
            r"^task_laws\[1\]\.native_spec\(\)\['ki'\]: unknown key",
        ),
        (
            {**GOOD_GSTA, "A": [1.0, 2.0]},
            ValueError,
            r"^task_laws\[1\]\.native_spec\(\)\['A'\]: cannot broadcast 2 values to \(6,\)",
        ),
        ({**GOOD_GSTA, "A": "big"}, TypeError, r"^task_laws\[1\]\.native_spec\(\)\['A'\]: expected a number"),
        ({**GOOD_GSTA, "B": [1.0, np.nan]}, ValueError, r"^task_laws\[1\]\.native_spec\(\)\['B'\]: cannot"),
        (
            {**GOOD_GSTA, "L": np.inf},
            ValueError,
            r"^task_laws\[1\]\.native_spec\(\)\['L'\]: entry 0 is not finite",
        ),
        (
            {**GOOD_GSTA, "eps": 0.0},
            ValueError,
            r"^task_laws\[1\]\.native_spec\(\)\['eps'\]: must be positive",
        ),
        ({**GOOD_GSTA, "v0": [0.0] * 5}, ValueError, r"^task_laws\[1\]\.native_spec\(\)\['v0'\]: expected 6"),
    ],
    ids=lambda x: x if isinstance(x, str) else None,
)
def test_bad_law_specs_name_the_path(setup, spec, error, match):
    est, plant, sc, ctrl = setup
    with pytest.raises(error, match=match):
        native(setup, laws=[GSTA(), DuckLaw(spec), PD(0.0, 10.0)])


def _ref_spec(setup, i):
    return setup[2].references[i].native_spec()


@pytest.mark.parametrize(
    "i, change, match",
    [
        (
            0,
            {"times": [0.0, 0.0]},
            r"^references\[0\]\.native_spec\(\)\['times'\]: expected a non-empty, strictly",
        ),
        (
            0,
            {"positions": [[0.0, 0.0, 0.0]]},
            r"^references\[0\]\.native_spec\(\)\['positions'\]: expected 2 rows",
        ),
        (
            0,
            {"quaternions": [[1.0, 0.0, 0.0]] * 2},
            r"^references\[0\]\.native_spec\(\)\['quaternions'\]\[0\]: expected 4",
        ),
        (
            1,
            {"rotation_vectors": []},
            r"^references\[1\]\.native_spec\(\)\['rotation_vectors'\]: expected 3 rows",
        ),
        (
            1,
            {"kind": "spline"},
            r"^references\[1\]\.native_spec\(\)\['kind'\]: unknown reference kind 'spline'",
        ),
        (
            2,
            {"theta_dot": [0.0]},
            r"^references\[2\]\.native_spec\(\)\['theta_dot'\]: expected 8 numbers, got 1",
        ),
        (2, {"theta": "S"}, r"^references\[2\]\.native_spec\(\)\['theta'\]: expected a list of numbers"),
    ],
)
def test_bad_reference_specs_name_the_path(setup, i, change, match):
    refs = [DuckReference(_ref_spec(setup, k)) for k in range(3)]
    refs[i] = DuckReference({**_ref_spec(setup, i), **change})
    with pytest.raises((ValueError, TypeError), match=match):
        native(setup, references=refs)


def test_bad_task_specs_name_the_path(setup):
    est = setup[0]

    class Spec(Task):
        dim = 6

        def __init__(self, spec):
            self.spec = spec

        def native_spec(self):
            return self.spec

    for spec, error, match in [
        ({"kind": "frame"}, ValueError, r"^tasks\[0\]\.native_spec\(\): missing key 'frame'"),
        ({"kind": "frame", "frame": "tip"}, KeyError, r"tasks\[0\]: unknown frame 'tip'"),
        (
            {"kind": "joint", "frame": "base"},
            ValueError,
            r"^tasks\[0\]\.native_spec\(\)\['frame'\]: unknown key",
        ),
        ({"kind": "spin"}, ValueError, r"^tasks\[0\]\.native_spec\(\): unknown task kind 'spin'"),
        ("frame", TypeError, r"^tasks\[0\]\.native_spec\(\): expected None"),
    ]:
        with pytest.raises(error, match=match):
            _core.TaskPriorityController(est, [Spec(spec)])


# --------------------------------------------------------------------------------------
# defined once, shared by both sides
# --------------------------------------------------------------------------------------
def test_the_default_rank_threshold_is_the_cores():
    """One constant, owned by the Rust core; the NumPy reference takes the same object."""
    assert reference.DEFAULT_RANK_THRESHOLD is _core.DEFAULT_RANK_THRESHOLD
    m = eelume.model()
    tasks = [FrameTask("base"), JointTask()]
    assert _core.TaskPriorityController(m, tasks).rank_thresholds == [_core.DEFAULT_RANK_THRESHOLD] * 2
    assert reference.TaskPriorityController(eelume.reference_model(), tasks).rank_thresholds == (
        [_core.DEFAULT_RANK_THRESHOLD] * 2
    )


@pytest.mark.parametrize("backend", ["core", "reference"])
def test_one_model_error_for_both_backends(backend):
    """``except uvms_osc.ModelError`` catches a bad spec from either backend."""
    Model = uvms_osc.Model if backend == "core" else reference.Model
    bad = random_model_dict(np.random.default_rng(0), 3)
    bad["links"][2]["mass"] = -1.0
    with pytest.raises(uvms_osc.ModelError, match=r"^links\[2\]\.mass") as info:
        Model.from_dict(bad)
    assert type(info.value) is uvms_osc.ModelError is _core.ModelError is reference.ModelError
    assert isinstance(info.value, ValueError)


def test_native_and_python_runs_share_their_metadata(setup):
    """Both loops describe a run with uvms_osc._metadata.run_metadata."""
    est, plant, sc, ctrl = setup
    ours = native(setup, laws=sc.laws("pd")).metadata
    python = simulate(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt).metadata
    assert ours.pop("plant_integration") == "native" and python.pop("plant_integration") == "plant.step"
    assert ours.pop("simulator") == "uvms_osc._core.Simulator"
    assert ours == python
    assert python["laws"][0] == {
        "law": "PD",
        "kp": [0.5, 0.5, 0.5, 1.0, 1.0, 1.0],
        "kd": [5.0, 5.0, 5.0, 3.0, 3.0, 3.0],
    }
    assert python["controller"] == "uvms_osc._core.TaskPriorityController"
    assert python["rank_thresholds"] == [sc.rank_threshold] * 3
    assert python["package_version"] == uvms_osc.__version__ and "git_commit" in python


# --------------------------------------------------------------------------------------
# counts
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("threads", [-1, 0, -(2**70)])
def test_bad_thread_counts_are_value_errors(setup, threads):
    est, plant, sc, ctrl = setup
    case = dict(
        plant=plant,
        controller=ctrl,
        task_laws=sc.laws("pd"),
        references=sc.references,
        xi0=sc.xi0,
        zeta0=sc.zeta0,
        t_final=0.02,
        dt=sc.dt,
    )
    sim = _core.Simulator(**case)
    with pytest.raises(ValueError, match=r"^threads: expected None or a positive integer"):
        _core.run_batch([sim], threads=threads)
    with pytest.raises(ValueError, match=r"^threads"):
        simulate_batch([case], threads=threads)
    assert sim.k == 0


@pytest.mark.parametrize("threads", [True, 1.0, "2"])
def test_non_integer_thread_counts_are_type_errors(setup, threads):
    est, plant, sc, ctrl = setup
    sim = _core.Simulator(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.02, sc.dt)
    with pytest.raises(TypeError, match=r"^threads"):
        _core.run_batch([sim], threads=threads)


def test_good_thread_counts(setup):
    est, plant, sc, ctrl = setup
    sims = [
        _core.Simulator(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.02, sc.dt)
        for _ in range(2)
    ]
    outs = [_core.run_batch(sims, threads=t) for t in (None, 1, np.int64(2), 10**6, 2**70)]
    for out in outs[1:]:
        assert np.array_equal(out["xi"], outs[0]["xi"])


@pytest.mark.parametrize("n_steps", [-1, -(2**70)])
def test_bad_step_counts_are_value_errors(setup, n_steps):
    est, plant, sc, ctrl = setup
    sim = _core.Simulator(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.05, sc.dt)
    with pytest.raises(ValueError, match=r"^n_steps: expected None or a nonnegative integer"):
        sim.run(n_steps)
    assert sim.run(0) == 0 and sim.run(2) == 2 and sim.run(2**70) == 3 and sim.k == 5


def test_a_task_subclass_is_mirrored_only_if_it_opts_in():
    """A subclass of a built-in task may change what it computes, so the controller calls it
    back unless it defines native_spec itself (the exact-class rule, as for laws)."""
    from uvms_osc import FrameTask, JointTask, PositionTask

    class ShiftedFrame(FrameTask):
        def error(self, model, xi, reference):
            return super().error(model, xi, reference) + 1.0

    class NamedJoints(JointTask):
        def native_spec(self):
            return super().native_spec()

    class Position2(PositionTask):
        pass

    assert FrameTask("base").native_spec() == {"kind": "frame", "frame": "base"}
    assert ShiftedFrame("base").native_spec() is None
    assert Position2("base").native_spec() is None
    assert NamedJoints().native_spec() == {"kind": "joint"}
