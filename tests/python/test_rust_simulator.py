"""The native closed loop (``uvms_osc._core.Simulator``, ``_core.run_batch``) against the
Python loop (``uvms_osc.simulation.simulate``) driving the same Rust controller and plant.

With built-in tasks, laws and references the Python loop evaluates them natively too (its
fast path: ``_core.LoopEvaluator`` and the stacked law kernels), so without actuators the two
loops agree bit for bit (tests/python/test_sim_python_loop.py asserts that over the full
study). The tolerances here are the looser contract both loops must meet whatever the path,
e.g. with user-defined pieces evaluated in NumPy. ``tau`` is compared relative to its
magnitude: once the end-effector task loses rank (t > ~40 s), ``Lambda_i`` has eigenvalues
up to ``1/eps`` and amplifies rounding differences of the state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from helpers import assert_close
from uvms_osc import _core, eelume
from uvms_osc.control.laws import GSTA, PD, TaskLaw
from uvms_osc.scenarios.eelume_study import eelume_study
from uvms_osc.simulation import SimulationResult, simulate
from uvms_osc.tasks import FrameTask, JointTask, PositionTask
from uvms_osc.trajectories import JointReference, PoseReference

TOL = 1e-12
TASK_FIELDS = ("error", "error_rate", "acceleration", "value", "reference", "sigma", "v")


def assert_results_match(native: SimulationResult, python: SimulationResult, tol=TOL):
    assert native.status == python.status == "ok"
    np.testing.assert_array_equal(native.t, python.t)
    for name in ("xi", "zeta", "tau"):
        assert_close(getattr(native, name), getattr(python, name), tol, what=name)
    assert_close(native.xi_final, python.xi_final, tol, what="xi_final")
    assert_close(native.zeta_final, python.zeta_final, tol, what="zeta_final")
    assert len(native.tasks) == len(python.tasks)
    for i, (a, b) in enumerate(zip(native.tasks, python.tasks)):
        assert a.name == b.name and a.dim == b.dim
        np.testing.assert_array_equal(a.rank, b.rank, err_msg=f"task {i} rank")
        for field in TASK_FIELDS:
            x, y = getattr(a, field), getattr(b, field)
            assert (x is None) == (y is None), f"task {i} {field}: recorded by one loop only"
            if x is not None:
                assert_close(x, y, tol, what=f"task {i} {field}")


@pytest.fixture(scope="module")
def models():
    return eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)


def run_both(models, kind, t_final, integrator="euler"):
    est, plant = models
    sc = eelume_study(est, t_final=t_final)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    python = simulate(
        plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt, integrator=integrator
    )
    sim = _core.Simulator(
        plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt, integrator=integrator
    )
    assert sim.run() == sim.n_steps == round(t_final / sc.dt)
    return sim.result(), python


# --------------------------------------------------------------------------------------
# the full study: native vs Python loop
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module", params=["pd", "gsta"])
def full_study(request, models):
    return request.param, *run_both(models, request.param, 60.0)


def test_full_study_native_equals_python_loop(full_study):
    kind, native, python = full_study
    assert native.xi.shape == (6000, 15) and native.tau.shape == (6000, 14)
    assert_results_match(native, python)
    if kind == "gsta":
        assert native.tasks[0].sigma is not None and native.tasks[2].sigma is None
    else:
        assert all(t.sigma is None for t in native.tasks)


def test_full_study_exercises_the_rank_drop(full_study):
    """The study is the interesting case only if the end-effector task loses rank."""
    _, native, _ = full_study
    ranks = native.tasks[1].rank
    assert ranks[0] == 6 and ranks.min() < 6
    assert np.all(native.tasks[0].rank == 6)


def test_full_study_state_agrees_to_rounding(full_study):
    _, native, python = full_study
    assert np.max(np.abs(native.xi - python.xi)) < 1e-13
    assert np.max(np.abs(native.zeta - python.zeta)) < 1e-13


def test_full_study_metadata(full_study):
    kind, native, python = full_study
    meta = native.metadata
    assert meta["dt"] == python.metadata["dt"] == 0.01
    assert meta["integrator"] == "euler"
    assert meta["laws"] == python.metadata["laws"]
    assert meta["task_specs"] == python.metadata["task_specs"]


@pytest.mark.parametrize("integrator", ["rk4", "euler_exp"])
def test_other_integrators(models, integrator):
    native, python = run_both(models, "gsta", 2.0, integrator)
    assert native.metadata["integrator"] == integrator
    assert_results_match(native, python)


def _custom_case(models, first_task):
    est, plant = models
    xi0, zeta0 = eelume.initial_state()
    p_ee, _ = est.frame_pose(xi0, "end_effector")
    dim = 6 if first_task is FrameTask else 3

    def tasks():
        return [first_task("end_effector"), FrameTask("base"), JointTask()]

    def laws():
        return [
            GSTA(
                A=np.linspace(0.5, 2.0, dim),
                B=1.5,
                L=0.8,
                Omega=np.linspace(2.0, 0.5, dim),
                eps=0.05,
                v0=np.linspace(-0.01, 0.01, dim),
            ),
            PD([0.5, 0.5, 0.5, 1.0, 1.0, 2.0], 3.0),
            PD(0.1, np.linspace(5.0, 10.0, 8)),
        ]

    refs = [
        PoseReference(
            p_ee + np.array([0.2, -0.1, 0.1]),
            velocity=[0.01, 0.0, 0.0],
            quaternion=[0.99, 0.0, 0.1, 0.0],
            angular_velocity=[0.0, 0.0, 0.01],
        ),
        PoseReference(np.zeros(3), acceleration=[0.001, 0.0, 0.0]),
        JointReference(eelume.THETA0 * 0.5, theta_dot=np.full(8, 0.01)),
    ]
    ctrl = _core.TaskPriorityController(est, tasks(), [1e-3, 1e-3, 1e-2])
    python = simulate(plant, ctrl, laws(), refs, xi0, zeta0 + 0.05, 2.0, 0.01)
    sim = _core.Simulator(plant, ctrl, laws(), refs, xi0, zeta0 + 0.05, 2.0, 0.01)
    sim.run()
    return sim.result(), python


def test_constant_references_vector_gains_and_gsta_v0(models):
    """Constant PoseReference/JointReference, per-coordinate gains, GSTA with v0."""
    native, python = _custom_case(models, FrameTask)
    assert_results_match(native, python)


def test_position_task_runs_natively(models):
    native, python = _custom_case(models, PositionTask)
    assert_results_match(native, python)


# --------------------------------------------------------------------------------------
# batches
# --------------------------------------------------------------------------------------
BATCH_PLANTS = [
    eelume.PERTURBED,
    dataclasses.replace(eelume.PERTURBED, C_A=2.0, C_dC=0.3),
    dataclasses.replace(eelume.NOMINAL, C_d1=0.4, gamma=0.3),
    eelume.NOMINAL,
]
BATCH_T_FINAL = 2.0


def batch_laws(b):
    """Different gains per batch member."""
    if b % 2 == 0:
        return [PD(0.5 * (1 + b), 5.0), PD(1.0, 3.0 + b), PD(0.0, 10.0)]
    return [
        GSTA(A=1.0 + 0.5 * b, B=1.0, L=1.0, Omega=1.0, eps=0.01),
        GSTA(A=1.0, B=0.5 * b, L=1.0, Omega=2.0, eps=0.02),
        PD(0.0, 10.0),
    ]


@pytest.fixture(scope="module")
def batch_setup(models):
    est, _ = models
    sc = eelume_study(est, t_final=BATCH_T_FINAL)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    plants = [eelume.model(p) for p in BATCH_PLANTS]

    def make(b):
        return _core.Simulator(
            plants[b], ctrl, batch_laws(b), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt
        )

    return make


BATCH_KEYS = ("t", "xi", "zeta", "tau")


def _assert_batches_equal(a, b):
    for key in BATCH_KEYS:
        assert np.array_equal(a[key], b[key]), key
    assert len(a["errors"]) == len(b["errors"]) == 3
    for x, y in zip(a["errors"], b["errors"]):
        assert np.array_equal(x, y)
    for x, y in zip(a["ranks"], b["ranks"]):
        assert np.array_equal(x, y)
    assert a["steps"] == b["steps"] and a["status"] == b["status"]


def test_batch_is_bitwise_independent_of_the_thread_count(batch_setup):
    sims = [batch_setup(b) for b in range(4)]
    one = _core.run_batch(sims, threads=1)
    two = _core.run_batch([batch_setup(b) for b in range(4)], threads=2)
    again = _core.run_batch(sims, threads=2)  # the same simulators, reset by run_batch
    default = _core.run_batch(sims)  # all cores
    K = round(BATCH_T_FINAL / 0.01)
    assert one["xi"].shape == (4, K, 15) and one["tau"].shape == (4, K, 14)
    assert one["errors"][1].shape == (4, K, 6) and one["ranks"][2].shape == (4, K)
    assert one["steps"] == [K] * 4 and one["status"] == ["ok"] * 4
    _assert_batches_equal(one, two)
    _assert_batches_equal(one, again)
    _assert_batches_equal(one, default)
    # the members really differ (different plants and gains)
    for b in range(1, 4):
        assert not np.array_equal(one["xi"][0], one["xi"][b])


def test_batch_member_equals_the_simulator_alone(batch_setup):
    sims = [batch_setup(b) for b in range(4)]
    out = _core.run_batch(sims, threads=2)
    for b in range(4):
        alone = batch_setup(b)
        alone.run()
        res = alone.result()
        assert np.array_equal(out["t"], res.t)
        for key in ("xi", "zeta", "tau"):
            assert np.array_equal(out[key][b], getattr(res, key)), (b, key)
        for i in range(3):
            assert np.array_equal(out["errors"][i][b], res.tasks[i].error)
            assert np.array_equal(out["ranks"][i][b], res.tasks[i].rank)
        # and the batch member's own recording is the same run
        mine = sims[b].result()
        assert sims[b].k == sims[b].n_steps
        for key in ("xi", "zeta", "tau", "xi_final"):
            assert np.array_equal(getattr(mine, key), getattr(res, key))


def test_batch_member_equals_the_python_loop(models, batch_setup):
    """One batch member against ``simulate`` with the same plant and laws."""
    est, _ = models
    sims = [batch_setup(b) for b in range(2)]
    out = _core.run_batch(sims, threads=2)
    sc = eelume_study(est, t_final=BATCH_T_FINAL)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    res = simulate(
        eelume.model(BATCH_PLANTS[1]), ctrl, batch_laws(1), sc.references, sc.xi0, sc.zeta0, sc.t_final, sc.dt
    )
    assert_close(out["xi"][1], res.xi, TOL, what="xi")
    assert_close(out["tau"][1], res.tau, TOL, what="tau")


def test_batch_resets_simulators_first(batch_setup):
    a, b = batch_setup(0), batch_setup(1)
    a.run(37)  # half-way: run_batch starts it over
    out = _core.run_batch([a, b], threads=2)
    fresh = _core.run_batch([batch_setup(0), batch_setup(1)], threads=1)
    _assert_batches_equal(out, fresh)


# --------------------------------------------------------------------------------------
# step / run / reset
# --------------------------------------------------------------------------------------
@pytest.fixture
def short_sim(models):
    est, plant = models
    sc = eelume_study(est, t_final=0.5)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)

    def make(kind="gsta", t_final=0.5):
        return _core.Simulator(plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0, t_final, sc.dt)

    return make, sc


def test_step_run_semantics(short_sim):
    make, sc = short_sim
    sim = make()
    assert sim.n_steps == 50 and sim.k == 0 and sim.t == 0.0 and sim.status == "ok"
    np.testing.assert_array_equal(sim.xi, sc.xi0)
    np.testing.assert_array_equal(sim.zeta, sc.zeta0)
    empty = sim.result()
    assert empty.xi.shape == (0, 15) and empty.tasks[0].error.shape == (0, 6)

    assert sim.step() is True
    assert sim.k == 1 and sim.t == pytest.approx(0.01)
    assert sim.run(5) == 5 and sim.k == 6
    assert sim.run(0) == 0 and sim.k == 6
    assert sim.run() == 44 and sim.k == 50
    assert sim.step() is False and sim.run() == 0 and sim.run(3) == 0 and sim.k == 50
    res = sim.result()
    assert res.xi.shape == (50, 15) and res.t[-1] == pytest.approx(0.49)
    np.testing.assert_array_equal(res.xi_final, sim.xi)
    np.testing.assert_array_equal(res.zeta_final, sim.zeta)
    np.testing.assert_array_equal(res.xi[0], sc.xi0)
    assert sim.status == res.status == "ok"


def test_step_by_step_equals_run(short_sim):
    make, _ = short_sim
    a, b, c = make(), make(), make()
    while a.step():
        pass
    b.run()
    for n in (7, 13, 1, 100):
        c.run(n)
    ra, rb, rc = a.result(), b.result(), c.result()
    for key in ("xi", "zeta", "tau", "xi_final", "zeta_final"):
        assert np.array_equal(getattr(ra, key), getattr(rb, key))
        assert np.array_equal(getattr(ra, key), getattr(rc, key))
    for i in range(3):
        assert np.array_equal(ra.tasks[i].error, rb.tasks[i].error)
    assert np.array_equal(ra.tasks[1].v, rc.tasks[1].v)


def test_partial_run_equals_the_head_of_the_full_run(short_sim):
    make, _ = short_sim
    part, full = make(), make()
    part.run(20)
    full.run()
    rp, rf = part.result(), full.result()
    assert rp.xi.shape[0] == 20
    assert np.array_equal(rp.xi, rf.xi[:20])
    assert np.array_equal(rp.tau, rf.tau[:20])
    assert np.array_equal(rp.xi_final, rf.xi[20])
    assert np.array_equal(rp.tasks[0].sigma, rf.tasks[0].sigma[:20])


def test_reset(short_sim):
    make, sc = short_sim
    sim, fresh = make(), make()
    fresh.run()
    want = fresh.result()
    sim.run(17)
    sim.reset()
    assert sim.k == 0 and sim.t == 0.0 and sim.status == "ok"
    np.testing.assert_array_equal(sim.xi, sc.xi0)
    np.testing.assert_array_equal(sim.zeta, sc.zeta0)
    assert sim.result().xi.shape == (0, 15)
    sim.run()
    got = sim.result()  # the GSTA state was reset too, so the rerun is the same run
    for key in ("xi", "zeta", "tau", "xi_final"):
        assert np.array_equal(getattr(got, key), getattr(want, key))
    assert np.array_equal(got.tasks[0].v, want.tasks[0].v)
    sim.reset()
    sim.run()
    assert np.array_equal(sim.result().tau, want.tau)


def test_zero_horizon(short_sim):
    make, sc = short_sim
    sim = make(t_final=0.0)
    assert sim.n_steps == 0 and sim.step() is False and sim.run() == 0
    res = sim.result()
    assert res.xi.shape == (0, 15)
    np.testing.assert_array_equal(res.xi_final, sc.xi0)


def test_simulator_does_not_touch_the_python_laws(short_sim, models):
    """The native loop mirrors the laws; the Python law objects keep their state."""
    est, plant = models
    _, sc = short_sim
    laws = sc.laws("gsta")
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    sim = _core.Simulator(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt)
    sim.run()
    assert laws[0].v is None and laws[0].sigma is None


# --------------------------------------------------------------------------------------
# what the native loop does not mirror
# --------------------------------------------------------------------------------------
class DeadbandPD(TaskLaw):
    """A user law: no native mirror."""

    def command(self, t, error, error_rate, x_ddot_d):
        e = np.where(np.abs(error) < 1e-3, 0.0, error)
        return x_ddot_d - 3.0 * error_rate - 0.5 * e


def test_law_without_native_mirror_raises_type_error(short_sim, models):
    est, plant = models
    _, sc = short_sim
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    laws = [DeadbandPD(), PD(1.0, 3.0), PD(0.0, 10.0)]
    with pytest.raises(TypeError, match=r"task_laws\[0\].*uvms_osc\.simulate"):
        _core.Simulator(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt)
    laws = [PD(1.0, 3.0), PD(1.0, 3.0), DeadbandPD()]
    with pytest.raises(TypeError, match=r"task_laws\[2\].*simulate"):
        _core.Simulator(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt)
    # ... and simulate runs it
    res = simulate(
        plant, ctrl, [DeadbandPD(), PD(1.0, 3.0), PD(0.0, 10.0)], sc.references, sc.xi0, sc.zeta0, 0.1, sc.dt
    )
    assert res.status == "ok" and res.xi.shape == (10, 15)


class ClippedPD(PD):
    """A subclass of PD that changes ``command``: the native PD mirror does not apply."""

    def command(self, t, error, error_rate, x_ddot_d):
        return np.clip(super().command(t, error, error_rate, x_ddot_d), -1e-3, 1e-3)


def test_subclassed_law_is_not_silently_replaced(short_sim, models):
    """Only the exact PD/GSTA classes are mirrored: a subclass may override ``command``, so
    running it as the plain law would be silently wrong."""
    est, plant = models
    _, sc = short_sim
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    laws = [ClippedPD(1.0, 1.0), PD(1.0, 1.0), PD(0.0, 10.0)]
    with pytest.raises(TypeError, match=r"task_laws\[0\].*simulate"):
        _core.Simulator(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt)
    python = simulate(plant, ctrl, laws, sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt)
    plain = simulate(
        plant, ctrl, [PD(1.0, 1.0), PD(1.0, 1.0), PD(0.0, 10.0)], sc.references, sc.xi0, sc.zeta0, 0.5, sc.dt
    )
    assert not np.allclose(python.tau, plain.tau)  # the override does matter
