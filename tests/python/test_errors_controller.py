"""Bad input on ``uvms_osc.TaskPriorityController`` (the Rust controller): construction,
``compute`` arguments, malformed native specs and user tasks that misbehave.

Every failing call raises a clean ``ValueError``/``KeyError``/``TypeError`` (never a Rust
panic) and is followed by a correct call compared bitwise with a fresh controller
("nothing is lost").
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import CLEAN, Scripted, expect, run_isolated
from random_models import random_model_dict, random_state
from uvms_osc import _core, eelume
from uvms_osc.tasks import FrameTask, JointTask, PositionTask, Task


def study_tasks():
    return [FrameTask("base"), FrameTask("end_effector"), JointTask()]


def zero_accelerations():
    return [np.zeros(6), np.zeros(6), np.zeros(8)]


def _same_output(a, b):
    np.testing.assert_array_equal(a.tau, b.tau)
    assert a.ranks == b.ranks
    for i in range(a.n_tasks):
        np.testing.assert_array_equal(a.task_torques[i], b.task_torques[i])
        np.testing.assert_array_equal(a.projectors[i], b.projectors[i])
        np.testing.assert_array_equal(a.task_inertias[i], b.task_inertias[i])
        np.testing.assert_array_equal(a.controllable_bases[i], b.controllable_bases[i])


def test_compute_wrong_accelerations():
    m = eelume.model()
    c = _core.TaskPriorityController(m, study_tasks())
    xi, zeta = eelume.initial_state()
    zeta = zeta + 0.1
    a = [np.full(6, 0.1), np.full(6, -0.1), np.full(8, 0.2)]
    good = c.compute(xi, zeta, a)
    expect(ValueError, c.compute, xi, zeta, a[:2], match=r"accelerations.*3")
    expect(ValueError, c.compute, xi, zeta, a + [np.zeros(1)], match=r"accelerations.*3")
    expect(ValueError, c.compute, xi, zeta, [], match="accelerations")
    expect(ValueError, c.compute, xi, zeta, [a[0], np.zeros(5), a[2]], match=r"accelerations\[1\].*\(6,\)")
    expect(ValueError, c.compute, xi, zeta, [a[0], a[1], np.zeros(6)], match=r"accelerations\[2\].*\(8,\)")
    expect(
        ValueError, c.compute, xi, zeta, [a[0], np.zeros((6, 1)), a[2]], match=r"accelerations\[1\].*\(6,\)"
    )
    expect(
        ValueError, c.compute, xi, zeta, [a[0], a[1], np.full(8, np.nan)], match=r"accelerations\[2\].*finite"
    )
    expect(ValueError, c.compute, xi, zeta, [a[0], "abc", a[2]], match=r"accelerations\[1\]")
    expect(ValueError, c.compute, xi, zeta, np.zeros((3, 6)), match=r"accelerations\[2\].*\(8,\)")
    # found by the fuzzer (tests/python/fuzz): a float or None gave Python's own
    # "'float' object is not iterable", which named no argument
    expect(TypeError, c.compute, xi, zeta, None, match=r"^accelerations: expected a sequence")
    expect(TypeError, c.compute, xi, zeta, 3.0, match=r"^accelerations: expected a sequence")
    expect(TypeError, c.compute, xi, zeta, np.float64(3.0), match=r"^accelerations")
    expect(ValueError, c.compute, xi[:-1], zeta, a, match=r"^xi.*\(15,\)")
    expect(ValueError, c.compute, xi, np.full(14, np.inf), a, match=r"^zeta.*finite")
    _same_output(c.compute(xi, zeta, a), good)
    _same_output(good, _core.TaskPriorityController(m, study_tasks()).compute(xi, zeta, a))


def test_controller_construction_errors():
    m = eelume.model()
    expect(KeyError, _core.TaskPriorityController, m, [FrameTask("nope")], match="nope")
    expect(KeyError, _core.TaskPriorityController, m, [JointTask(), PositionTask("tip")], match=r"tasks\[1\]")
    expect(ValueError, _core.TaskPriorityController, m, [], match="task")
    expect(ValueError, _core.TaskPriorityController, m, [JointTask(3)], match="JointTask")
    expect(ValueError, _core.TaskPriorityController, m, study_tasks(), -1.0, match="rank_threshold")
    expect(ValueError, _core.TaskPriorityController, m, study_tasks(), float("nan"), match="rank_threshold")
    expect(ValueError, _core.TaskPriorityController, m, study_tasks(), [1e-3, 1e-3], match="rank_threshold")
    expect(TypeError, _core.TaskPriorityController, m, study_tasks(), "x", match="rank_threshold")
    expect(TypeError, _core.TaskPriorityController, m, [object()], match=r"tasks\[0\]")
    expect(TypeError, _core.TaskPriorityController, m, [None], match=r"tasks\[0\]")
    expect(TypeError, _core.TaskPriorityController, m, 3)
    expect(TypeError, _core.TaskPriorityController, eelume.reference_model(), study_tasks())

    class NegativeDim(Task):
        dim = -1

    class ZeroDim(Task):
        dim = 0

    class WeirdKind(Task):
        dim = 1

        def native_spec(self):
            return ("weird", "base")

    class NotATuple(Task):
        dim = 1

        def native_spec(self):
            return "frame"

    expect(CLEAN, _core.TaskPriorityController, m, [NegativeDim()], match=r"tasks\[0\]")
    expect(CLEAN, _core.TaskPriorityController, m, [ZeroDim()], match=r"tasks\[0\]")
    expect(ValueError, _core.TaskPriorityController, m, [WeirdKind()], match="weird")
    expect(TypeError, _core.TaskPriorityController, m, [NotATuple()], match="native_spec")


@pytest.mark.parametrize("spec", [("frame",), (), (3, 4)], ids=["no-frame", "empty", "ints"])
def test_malformed_native_spec(spec):
    class Malformed(Task):
        dim = 1

        def native_spec(self):
            return spec

    expect(
        (ValueError, TypeError),
        _core.TaskPriorityController,
        eelume.model(),
        [Malformed()],
        match=r"tasks\[0\].*native_spec",
    )


def test_user_task_wrong_jacobian_shape_and_nothing_is_lost():
    m = eelume.model()
    task = Scripted()
    c = _core.TaskPriorityController(m, [task, FrameTask("end_effector"), JointTask()])
    xi, zeta = eelume.initial_state()
    zeta = zeta + 0.2
    a = [np.array([0.3]), np.full(6, 0.1), np.zeros(8)]
    want = _core.TaskPriorityController(m, [Scripted(), FrameTask("end_effector"), JointTask()]).compute(
        xi, zeta, a
    )
    for J in (np.zeros((2, 14)), np.zeros((1, 13)), np.zeros(14), np.zeros((14, 1)), np.zeros((1, 1, 14))):
        task.J = J
        expect(ValueError, c.compute, xi, zeta, a, match=r"tasks\[0\]\.jacobian\(\).*\(1, 14\)")
    task.J = np.full((1, 14), np.nan)
    expect(ValueError, c.compute, xi, zeta, a, match=r"tasks\[0\]\.jacobian\(\).*finite")
    task.J = "not a matrix"
    expect(ValueError, c.compute, xi, zeta, a, match=r"tasks\[0\]\.jacobian\(\)")
    task.J = None
    for b in (np.zeros(3), np.zeros((1, 1)), np.array([np.inf]), "x"):
        task.b = b
        expect(ValueError, c.compute, xi, zeta, a, match=r"tasks\[0\]\.bias_acceleration\(\)")
    task.b = None
    task.fail = True
    with pytest.raises(RuntimeError, match="user task failed"):  # the user's own exception
        c.compute(xi, zeta, a)
    task.fail = False
    # every failure above left the controller usable
    _same_output(c.compute(xi, zeta, a), want)


def test_huge_user_task_dim_does_not_crash():
    code = """
        from uvms_osc import _core, eelume
        from uvms_osc.tasks import Task
        class Huge(Task):
            dim = 10_000_000
        print("start", flush=True)
        try:
            _core.TaskPriorityController(eelume.model(), [Huge()])
        except (ValueError, TypeError, MemoryError) as e:
            print("raised", type(e).__name__)
    """
    proc = run_isolated(code)
    assert proc.returncode == 0, f"exit code {proc.returncode}: {proc.stderr.strip()[:200]}"
    assert "raised" in proc.stdout


def test_random_model_controller_inputs_never_panic():
    """Random junk into a random model's controller: clean errors only."""
    rng = np.random.default_rng(3)
    d = random_model_dict(rng, 4)
    m = _core.Model.from_dict(d)
    c = _core.TaskPriorityController(m, [FrameTask("frame_0"), JointTask()])
    xi, zeta = random_state(rng, 3)
    junk = [
        None,
        "x",
        [],
        np.zeros((2, 2)),
        object(),
        np.full(10, np.nan),
        np.ones(9),
        1.0,
        [np.zeros(6)],
        [np.zeros(6), np.zeros(3), np.zeros(3)],
        [np.zeros(6), None],
    ]
    for _ in range(200):
        args = [xi, zeta, [np.zeros(6), np.zeros(3)]]
        k = int(rng.integers(3))
        args[k] = junk[rng.integers(len(junk))]
        try:
            c.compute(*args)
        except BaseException as e:  # noqa: BLE001
            assert isinstance(e, CLEAN), f"{type(e).__name__}: {e}"
    a = [np.ones(6), np.ones(3)]
    fresh = _core.TaskPriorityController(m, [FrameTask("frame_0"), JointTask()])
    _same_output(c.compute(xi, zeta, a), fresh.compute(xi, zeta, a))
