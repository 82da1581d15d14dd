"""The fast path of ``uvms_osc.simulate``: built-in tasks and references evaluated by
``_core.LoopEvaluator``, built-in laws stacked; everything user-defined through its methods.

What is proved here:

- the exact-class rule picks the path: built-in tasks, references and laws are not called
  through their Python methods; a subclass that overrides one (and does not opt in with its
  own ``native_spec``) is, every step, and its override shows in the results;
- the stacked built-in laws run the native ``Simulator``'s law loops (``_core.GSTAKernel``,
  ``PDKernel``) on the Python-owned row: a whole run with built-in tasks, references and
  laws equals the native ``Simulator``'s bit for bit (hard and smooth transition, and the
  anti-windup hold of a saturated allocation);
- the stacked laws are the laws: a run with them equals a run with pass-through subclasses
  that ``simulate`` calls law by law (NumPy's ``tanh`` and ``dot``) to rounding, bit for bit
  for PD (whose arithmetic leaves no rounding freedom), and leaves every law object in the
  same state;
- a mixed stack (one user-defined task, reference or law among built-ins) gives the result
  of the all-Python path to rounding, with ``progress``, ``diagnostics``, ``current`` and the
  smooth rank transition;
- the evaluator writes the native ``Simulator``'s numbers: at the first step, where both
  loops have the same state, its records equal the Simulator's bit for bit;
- a controller other than the Rust one has its output read as arrays (the NumPy advance).
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_close
from uvms_osc import _core, eelume
from uvms_osc.control.laws import GSTA, PD
from uvms_osc.scenarios.eelume_study import eelume_study
from uvms_osc.simulation import simulate
from uvms_osc.tasks import FrameTask, JointTask, PositionTask
from uvms_osc.trajectories import JointReference, MinJerkWaypoints, PoseReference

T_FINAL = 1.5
TOL = 1e-12
# smooth-transition bands wide enough that both pose tasks' directions carry weights well
# below 1 on every step of the run (so the weighted advance is exercised, not only w = 1)
WIDTHS = [50.0, 200.0, 25.0]
FIELDS = ("reference", "value", "error", "error_rate", "acceleration", "rank", "sigma", "v")


# pass-through subclasses: the same behaviour, but not the exact class, so simulate calls them
class PyFrameTask(FrameTask):
    pass


class PyJointTask(JointTask):
    pass


class PyWaypoints(MinJerkWaypoints):
    pass


class PyGSTA(GSTA):
    pass


class PyPD(PD):
    pass


def py_waypoints(w: MinJerkWaypoints) -> PyWaypoints:
    return PyWaypoints(w.times, w.positions, w.quaternions)


@pytest.fixture(scope="module")
def setup():
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=T_FINAL)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    return est, plant, sc, ctrl


def run(setup, laws=None, tasks=None, refs=None, **kw):
    _, plant, sc, ctrl = setup
    laws = sc.laws("gsta") if laws is None else laws
    refs = sc.references if refs is None else refs
    return simulate(plant, ctrl, laws, refs, sc.xi0, sc.zeta0, T_FINAL, sc.dt, tasks=tasks, **kw)


def assert_same(a, b, tol=None):
    """Both runs alike: bit for bit (tol None) or to ``tol``."""
    check = (
        np.testing.assert_array_equal
        if tol is None
        else (lambda x, y, err_msg: assert_close(x, y, tol, what=err_msg))
    )
    assert a.status == b.status == "ok"
    for name in ("t", "xi", "zeta", "tau", "xi_final", "zeta_final"):
        check(getattr(a, name), getattr(b, name), err_msg=name)
    for i, (x, y) in enumerate(zip(a.tasks, b.tasks)):
        assert (x.name, x.dim) == (y.name, y.dim)
        for f in FIELDS:
            u, v = getattr(x, f), getattr(y, f)
            assert (u is None) == (v is None), f"task {i} {f}"
            if u is not None:
                assert u.flags.c_contiguous
                check(u, v, err_msg=f"task {i} {f}")


def python_tasks():
    return [PyFrameTask("base"), PyFrameTask("end_effector"), PyJointTask()]


# --------------------------------------------------------------------------------------
# which path
# --------------------------------------------------------------------------------------
def test_evaluator_takes_built_ins_and_leaves_the_rest(setup):
    est, _, sc, _ = setup
    row = np.zeros(200)
    cols = [(0, 10, 20, 30, 40), (50, 60, 70, 80, 90), (100, 110, 120, 130, 140)]
    base_ref, ee_ref, joint_ref = sc.references
    assert _core.LoopEvaluator(est, sc.tasks, sc.references, row, cols).native == [True, True, True]
    mixed = [FrameTask("base"), PyFrameTask("end_effector"), JointTask()]
    assert _core.LoopEvaluator(est, mixed, sc.references, row, cols).native == [True, False, True]
    refs = [py_waypoints(base_ref), ee_ref, lambda t: joint_ref]
    assert _core.LoopEvaluator(est, sc.tasks, refs, row, cols).native == [False, True, False]
    # references that do not fit their task stay in Python (which raises or copes as before)
    wrong = [joint_ref, ee_ref, JointReference(np.zeros(3))]
    assert _core.LoopEvaluator(est, sc.tasks, wrong, row, cols).native == [False, True, False]


def test_evaluator_rejects_a_bad_row(setup):
    est, _, sc, _ = setup
    cols = [(0, 10, 20, 30, 40)] * 3
    with pytest.raises(ValueError, match=r"columns\[0\]"):
        _core.LoopEvaluator(est, sc.tasks, sc.references, np.zeros(45), cols)
    with pytest.raises(ValueError, match="column sets"):
        _core.LoopEvaluator(est, sc.tasks, sc.references, np.zeros(200), cols[:2])
    ro = np.zeros(200)
    ro.flags.writeable = False
    with pytest.raises(TypeError, match="row"):
        _core.LoopEvaluator(est, sc.tasks, sc.references, ro, cols)


def counting(monkeypatch, cls, name, counts):
    original = getattr(cls, name)

    def spy(self, *args, **kwargs):
        counts[(cls.__name__, name)] = counts.get((cls.__name__, name), 0) + 1
        return original(self, *args, **kwargs)

    monkeypatch.setattr(cls, name, spy)


SPIED = [
    (FrameTask, "error"),
    (FrameTask, "error_rate"),
    (FrameTask, "value"),
    (JointTask, "error"),
    (JointTask, "error_rate"),
    (MinJerkWaypoints, "evaluate"),
    (GSTA, "command"),
    (GSTA, "advance"),
    (PD, "command"),
]


def test_built_ins_are_not_called_back(setup, monkeypatch):
    counts = {}
    for cls, name in SPIED:
        counting(monkeypatch, cls, name, counts)
    res = run(setup)
    assert res.status == "ok" and res.t.size == round(T_FINAL / 0.01)
    # only the one evaluation of the references at t = 0 that sizes the records
    assert counts == {("MinJerkWaypoints", "evaluate"): 2}


def test_subclasses_are_called_every_step(setup, monkeypatch):
    _, _, sc, _ = setup
    counts = {}
    for cls, name in SPIED:
        counting(monkeypatch, cls, name, counts)
    K = round(T_FINAL / 0.01)
    base_ref, ee_ref, joint_ref = sc.references
    refs = [py_waypoints(base_ref), py_waypoints(ee_ref), joint_ref]
    res = run(setup, laws=[PyGSTA(), PyGSTA(), PyPD(0.0, 10.0)], tasks=python_tasks(), refs=refs)
    assert res.status == "ok"
    for cls, name in SPIED:
        per_step = 2 if cls in (FrameTask, MinJerkWaypoints, GSTA) else 1
        extra = 2 if cls is MinJerkWaypoints else 0  # the sizing evaluation at t = 0
        assert counts[(cls.__name__, name)] == per_step * K + extra, (cls, name)


def test_an_override_changes_the_result(setup):
    """A subclass that overrides a method is run as written, not as its parent."""
    offset = np.array([0.01, -0.02, 0.03, 0.0, 0.0, 0.0])

    class OffsetTask(FrameTask):
        def error(self, model, xi, reference):
            return super().error(model, xi, reference) + offset

    class Delayed(MinJerkWaypoints):
        def evaluate(self, t):
            return super().evaluate(t - 0.5)

    class HalfPD(PD):
        def command(self, t, error, error_rate, x_ddot_d):
            return 0.5 * super().command(t, error, error_rate, x_ddot_d)

    _, _, sc, _ = setup
    builtin = run(setup)
    tasks = [FrameTask("base"), OffsetTask("end_effector"), JointTask()]
    res = run(setup, tasks=tasks)
    np.testing.assert_array_equal(res.tasks[1].error[0], builtin.tasks[1].error[0] + offset)
    assert np.max(np.abs(res.xi - builtin.xi)) > 1e-6

    w = sc.references[1]
    refs = [sc.references[0], Delayed(w.times, w.positions, w.quaternions), sc.references[2]]
    res = run(setup, refs=refs)
    late = w.evaluate(res.t[-1] - 0.5)
    np.testing.assert_array_equal(
        res.tasks[1].reference[-1], np.concatenate((late.position, late.quaternion))
    )
    assert np.max(np.abs(res.tasks[1].error - builtin.tasks[1].error)) > 1e-6

    laws = sc.laws("gsta")
    laws[2] = HalfPD(0.0, 10.0)
    res = run(setup, laws=laws)
    a = res.tasks[2]
    np.testing.assert_array_equal(a.acceleration, 0.5 * (0.0 - 10.0 * a.error_rate - 0.0 * a.error))


# --------------------------------------------------------------------------------------
# the stacked laws are the laws
# --------------------------------------------------------------------------------------
def law_pairs():
    """Built-in laws and the same laws as pass-through subclasses, with uneven gains."""

    def make(gsta, pd):
        return [
            gsta(A=np.linspace(0.5, 2.0, 6), B=1.5, L=[0.8, 1.0, 1.2, 0.5, 0.7, 0.9], Omega=2.0, eps=0.05),
            gsta(
                A=1.0,
                B=np.linspace(0.5, 1.5, 6),
                L=1.0,
                Omega=np.linspace(2.0, 0.5, 6),
                eps=0.01,
                v0=0.01 * np.ones(6),
            ),
            pd(0.2, np.linspace(5.0, 10.0, 8)),
        ]

    return make(GSTA, PD), make(PyGSTA, PyPD)


def native_run(plant, ctrl, laws, refs, xi0, zeta0, t_final, dt, **kw):
    sim = _core.Simulator(plant, ctrl, laws, refs, xi0, zeta0, t_final, dt, **kw)
    sim.run()
    return sim.result()


def assert_same_projector(F, G, tol):
    """Two orthonormal bases span the same space (bases are defined up to sign/rotation)."""
    assert F.shape == G.shape
    assert_close(F @ F.T, G @ G.T, tol, what="frozen directions")


@pytest.mark.parametrize("transition", ["hard", "smooth"])
def test_stacked_laws_equal_the_native_simulator_bit_for_bit(setup, transition):
    """The stacked laws run the native Simulator's law loops (GSTAKernel, PDKernel) on the
    Python-owned row: with the evaluator, the Rust controller and plant, the whole run equals
    the native loop's bit for bit, every step (not only the first)."""
    est, plant, sc, _ = setup
    ctrl = _core.TaskPriorityController(
        est, sc.tasks, sc.rank_threshold, rank_transition=transition, transition_width=WIDTHS
    )
    stacked, _ = law_pairs()
    args = (sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt)
    a = simulate(plant, ctrl, stacked, *args)
    b = native_run(plant, ctrl, law_pairs()[0], *args)
    assert_same(a, b)
    assert np.linalg.norm(stacked[0].v) > 0.0
    if transition == "smooth":  # the weights the advance used were well below 1
        w = ctrl.compute(a.xi[-1], a.zeta[-1], [np.zeros(6), np.zeros(6), np.zeros(8)]).transition_weights
        assert max(np.min(w[0]), np.min(w[1])) < 0.5


@pytest.mark.parametrize(
    "kw",
    [
        {"integrator": "rk4"},
        {"current": {"kind": "constant", "velocity": [0.1, 0.05, 0.0]}},
        {
            "current": {
                "kind": "sinusoid",
                "mean": [0.1, 0.0, 0.0],
                "amplitude": [0.05, 0.0, 0.0],
                "period": 2.0,
            }
        },
    ],
)
def test_study_run_equals_the_native_simulator_bit_for_bit(setup, kw):
    """The study's laws, with another integrator or a sea current: still the native run."""
    _, plant, sc, ctrl = setup
    args = (sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt)
    laws = sc.laws("gsta")
    assert_same(
        simulate(plant, ctrl, laws, *args, **kw), native_run(plant, ctrl, sc.laws("gsta"), *args, **kw)
    )
    assert np.linalg.norm(laws[0].v) > 0.0


@pytest.mark.parametrize("kind", ["pd", "gsta"])
def test_full_study_equals_the_native_simulator_bit_for_bit(kind):
    """The whole 60 s study, through the end-effector task's rank drop (the ranks the row
    records change, the GSTA advances on shrinking bases): the native run, bit for bit."""
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    args = (sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt)
    a = simulate(plant, ctrl, sc.laws(kind), *args)
    assert a.t.size == 6000 and a.tasks[1].rank.min() < 6 and a.tasks[2].rank.max() > 2
    assert_same(a, native_run(plant, ctrl, sc.laws(kind), *args))


@pytest.mark.parametrize("transition", ["hard", "smooth"])
def test_stacked_laws_equal_the_laws_to_rounding(setup, transition):
    """Against the laws called one by one (their NumPy command and advance): the same run to
    rounding (NumPy's tanh and dot need not round as the native loops do), and every law
    object left in the same state, each owning its arrays."""
    est, plant, sc, _ = setup
    ctrl = _core.TaskPriorityController(
        est, sc.tasks, sc.rank_threshold, rank_transition=transition, transition_width=WIDTHS
    )
    stacked, each = law_pairs()
    a = simulate(plant, ctrl, stacked, sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt)
    b = simulate(plant, ctrl, each, sc.references, sc.xi0, sc.zeta0, T_FINAL, sc.dt)
    assert_same(a, b, TOL)
    np.testing.assert_array_equal(a.tasks[0].rank, b.tasks[0].rank)
    for x, y in zip(stacked[:2], each[:2]):
        for name in ("v", "sigma", "v_dot"):
            assert_close(getattr(x, name), getattr(y, name), TOL, what=name)
            assert getattr(x, name).base is None  # each law owns its arrays
        assert_same_projector(x.frozen_directions, y.frozen_directions, TOL)
        assert_same_projector(x._frozen, y._frozen, TOL)  # the last controllable basis


def test_stacked_pd_equals_the_law_bit_for_bit(setup):
    """The PD kernel is PD.command's arithmetic exactly (no rounding freedom): a run with the
    built-in PD stacked equals, bit for bit, one with the law called through its method."""
    _, plant, sc, ctrl = setup
    a = run(setup, laws=[PyGSTA(), PyGSTA(), PD(0.2, np.linspace(5.0, 10.0, 8))])
    b = run(setup, laws=[PyGSTA(), PyGSTA(), PyPD(0.2, np.linspace(5.0, 10.0, 8))])
    assert_same(a, b)


def test_kernels_reject_bad_arguments(setup):
    row, v_dot = np.zeros(40), np.zeros(6)
    with pytest.raises(ValueError, match="kd: has 5 entries"):
        _core.PDKernel(row, (0, 6, 12, 18), [1.0] * 6, [1.0] * 5)
    with pytest.raises(ValueError, match="acceleration block"):
        _core.PDKernel(row, (0, 6, 12, 38), [1.0] * 6, [1.0] * 6)
    ones = [1.0] * 6
    with pytest.raises(ValueError, match="v_dot: has 6 entries"):
        _core.GSTAKernel(row, (0, 6, 12, 18, 24, 30), v_dot, *[[1.0] * 8] * 5, [0], [8])
    with pytest.raises(ValueError, match="eps: must be positive"):
        _core.GSTAKernel(row, (0, 6, 12, 18, 24, 30), v_dot, *[ones] * 4, [0.0] * 6, [0], [6])
    with pytest.raises(ValueError, match="v block"):
        _core.GSTAKernel(row, (0, 6, 12, 18, 24, 36), v_dot, *[ones] * 5, [0], [6])
    ro = np.zeros(40)
    ro.flags.writeable = False
    with pytest.raises(TypeError, match="row"):
        _core.PDKernel(ro, (0, 6, 12, 18), ones, ones)
    # advance: only a ControlFactors, whose task has the law's dimension
    est, _, sc, ctrl = setup
    k = _core.GSTAKernel(row, (0, 6, 12, 18, 24, 30), v_dot, *[ones] * 5, [2], [6])
    factors = ctrl.compute(sc.xi0, sc.zeta0, [np.zeros(6), np.zeros(6), np.zeros(8)])._factors
    with pytest.raises(ValueError, match="task 2"):
        k.advance(0.01, factors, False)
    with pytest.raises(TypeError):
        k.advance(0.01, object(), False)


def test_gsta_state_is_kept_per_law(setup):
    """After the run each GSTA holds the state of its own task: its last sigma and the
    integrator after the last advance (the record holds v before each advance)."""
    laws, _ = law_pairs()
    res = run(setup, laws=laws)
    for law, rec in zip(laws[:2], res.tasks[:2]):
        np.testing.assert_array_equal(law.sigma, rec.sigma[-1])
        assert law.v.shape == (6,) and not np.array_equal(law.v, rec.v[-1])
        np.testing.assert_array_equal(rec.sigma, rec.error_rate + law.Omega * rec.error)


def test_stacked_laws_check_sizes_like_the_laws(setup):
    with pytest.raises(ValueError, match="A: has 3 entries"):
        run(setup, laws=[GSTA(A=[1.0, 1.0, 1.0]), GSTA(), PD(0.0, 10.0)])
    with pytest.raises(ValueError, match="kd: has 6 entries, the task has dimension 8"):
        run(setup, laws=[GSTA(), GSTA(), PD(0.0, np.ones(6))])
    with pytest.raises(ValueError, match="GSTA: state has 2 entries"):
        run(setup, laws=[GSTA(v0=[0.0, 0.0]), GSTA(), PD(0.0, 10.0)])


def test_zero_steps_leave_the_laws_reset(setup):
    _, plant, sc, ctrl = setup
    laws = sc.laws("gsta")
    res = simulate(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.0, sc.dt)
    assert res.t.size == 0 and res.tasks[0].error.shape == (0, 6) and res.tasks[0].sigma.shape == (0, 6)
    assert laws[0].v is None and laws[0].sigma is None


# --------------------------------------------------------------------------------------
# mixed stacks against the all-Python path
# --------------------------------------------------------------------------------------
def test_mixed_task_stack_matches_the_python_path(setup):
    mixed = run(setup, tasks=[FrameTask("base"), PyFrameTask("end_effector"), JointTask()])
    python = run(setup, tasks=python_tasks())
    native = run(setup)
    assert_same(mixed, python, TOL)
    assert_same(native, python, TOL)


def test_mixed_law_and_reference_stack_matches_the_python_path(setup):
    _, _, sc, _ = setup
    base_ref, ee_ref, joint_ref = sc.references
    laws = [GSTA(), PyGSTA(), PD(0.0, 10.0)]
    mixed = run(setup, laws=laws, refs=[base_ref, py_waypoints(ee_ref), lambda t: joint_ref])
    python = run(
        setup,
        laws=[PyGSTA(), PyGSTA(), PyPD(0.0, 10.0)],
        tasks=python_tasks(),
        refs=[py_waypoints(base_ref), py_waypoints(ee_ref), joint_ref],
    )
    assert_same(mixed, python, TOL)


def test_position_and_constant_references_match_the_python_path(setup):
    est, plant, sc, _ = setup
    p_ee, _ = est.frame_pose(sc.xi0, "end_effector")

    class PyPosition(PositionTask):
        pass

    refs = [
        PoseReference(np.zeros(3), acceleration=[0.001, 0.0, 0.0], angular_velocity=[0.0, 0.0, 0.01]),
        PoseReference(p_ee + [0.2, -0.1, 0.1], velocity=[0.01, 0.0, 0.0]),
        JointReference(eelume.THETA0 * 0.5, theta_dot=np.full(8, 0.01)),
    ]
    ctrl = _core.TaskPriorityController(
        est, [FrameTask("base"), PositionTask("end_effector"), JointTask()], 1e-3
    )
    laws = lambda: [GSTA(), GSTA(A=2.0), PD(0.1, 5.0)]  # noqa: E731
    args = (sc.xi0, sc.zeta0 + 0.05, T_FINAL, sc.dt)
    fast = simulate(plant, ctrl, laws(), refs, *args)
    python = simulate(
        plant,
        ctrl,
        laws(),
        refs,
        *args,
        tasks=[PyFrameTask("base"), PyPosition("end_effector"), PyJointTask()],
    )
    assert_same(fast, python, TOL)
    assert fast.tasks[1].value.shape == (150, 3) and fast.tasks[1].sigma.shape == (150, 3)


def test_progress_diagnostics_and_current(setup):
    calls = []
    kw = dict(diagnostics=25, current={"kind": "constant", "velocity": [0.1, 0.05, 0.0]})
    fast = run(setup, progress=lambda k, n: calls.append((k, n)), **kw)
    python = run(setup, tasks=python_tasks(), laws=[PyGSTA(), PyGSTA(), PyPD(0.0, 10.0)], **kw)
    K = round(T_FINAL / 0.01)
    assert calls == [(k, K) for k in range(1, K + 1)]
    assert_same(fast, python, TOL)
    for a, b in zip(fast.tasks, python.tasks):
        assert a.diagnostics.keys() == b.diagnostics.keys() and len(a.diagnostics["t"]) == K // 25
        for name in a.diagnostics:
            assert_close(a.diagnostics[name], b.diagnostics[name], 1e-9, what=name)


def test_first_step_records_equal_the_native_simulator(setup):
    _, plant, sc, ctrl = setup
    res = run(setup)
    sim = _core.Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 0.01, sc.dt)
    sim.run()
    native = sim.result()
    for a, b in zip(res.tasks, native.tasks):
        for name in ("reference", "value", "error", "error_rate"):
            np.testing.assert_array_equal(getattr(a, name)[0], getattr(b, name)[0], err_msg=name)


def test_a_user_controller_gets_arrays_it_may_keep(setup):
    """Only the Rust controller, which copies its arguments, is handed views of the row."""
    _, plant, sc, ctrl = setup

    class Keeping:
        model, tasks, rank_transition = ctrl.model, ctrl.tasks, "hard"

        def __init__(self):
            self.seen = []

        def compute(self, xi, zeta, accelerations):
            self.seen.append(accelerations)
            return ctrl.compute(xi, zeta, accelerations)

    keeping = Keeping()
    res = simulate(plant, keeping, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 0.1, sc.dt)
    for k, acc in enumerate(keeping.seen):
        for i, a in enumerate(acc):
            np.testing.assert_array_equal(a, res.tasks[i].acceleration[k])
    # its output is read as arrays (the GSTA stack's NumPy advance, not the native one that
    # reads the Rust controller's factors): the same run to rounding
    assert_same(res, simulate(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 0.1, sc.dt), TOL)


def test_stacked_laws_hold_like_the_laws_under_saturation():
    """With real actuators the anti-windup advances with zero weights on saturated steps;
    the stacked GSTA holds on exactly the steps of the native Simulator and of the laws
    called one by one, and runs as both to rounding (the Python loop's actuator lag and
    ``A u`` are NumPy's, so this path is not bitwise the native one)."""
    from uvms_osc import ThrusterAllocator
    from uvms_osc.simulation import SATURATION_TOL

    estimate = eelume.model(limits=eelume.ASSUMED_LIMITS)
    plant = eelume.model(eelume.PERTURBED, limits=eelume.ASSUMED_LIMITS)
    sc = eelume_study(estimate, t_final=T_FINAL)
    ctrl = _core.TaskPriorityController(estimate, sc.tasks, sc.rank_threshold)
    alloc = ThrusterAllocator(estimate, regularization=1e-6)
    stacked, each = law_pairs()
    # an initial push that the thrusters cannot match on about a quarter of the steps
    args = (sc.references, sc.xi0, sc.zeta0 + 0.03, T_FINAL, sc.dt)
    a = simulate(plant, ctrl, stacked, *args, allocator=alloc)
    n = native_run(plant, ctrl, law_pairs()[0], *args, allocator=alloc)
    b = simulate(plant, ctrl, each, *args, allocator=alloc)
    lower, upper = plant.actuator_limits

    def held_steps(r):
        scale = np.maximum(1.0, np.abs(r.tau).max(axis=1))
        sat = np.any((r.u_command <= lower) | (r.u_command >= upper), axis=1)
        return sat & (np.abs(r.allocation_residual).max(axis=1) > SATURATION_TOL * scale)

    held = held_steps(a)
    assert held.any() and not held.all()
    for other in (n, b):
        assert_same(a, other, TOL)
        # the regularized allocation (1e-6) amplifies rounding in tau: about 6e-12 of |u|
        for name in ("u_command", "u_actual", "tau_applied"):
            assert_close(getattr(a, name), getattr(other, name), 1e-10, what=name)
        np.testing.assert_array_equal(held_steps(other), held)
    for r in (a, n, b):
        dv = np.abs(np.diff(r.tasks[0].v, axis=0)).max(axis=1)
        assert np.all(dv[held[:-1]] == 0.0) and np.all(dv[~held[:-1]] > 0.0)


def test_a_gsta_shared_by_two_tasks_runs_as_before(setup):
    """One GSTA object for both pose tasks shares its state between them, as simulate always
    did by calling it per task; it is not stacked into two independent integrators."""
    shared = GSTA()
    res = run(setup, laws=[shared, shared, PD(0.0, 10.0)])
    same = PyGSTA()
    ref = run(setup, laws=[same, same, PyPD(0.0, 10.0)])
    assert_same(res, ref)
    np.testing.assert_array_equal(shared.v, same.v)
