"""The control period: ``control_dt`` (a multiple of ``dt``), the zero-order hold, the
recording per control update or per step, and the ``RunOptions`` wiring of the loops.

- ``control_dt = dt`` is the loop of before, bit for bit (both loops);
- with ``control_dt > dt`` the Python loop equals the native ``Simulator`` bit for bit, and
  both equal a hand-written hold loop (controller and laws every ``control_dt``, the plant
  every ``dt`` under the held ``tau``);
- ``record="step"`` rows: the state every step, the task numbers and ``tau`` held;
- ``options=RunOptions(...)`` equals the keyword arguments, which still override it.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import assert_close
from uvms_osc import RunOptions, _core, eelume, simulate_batch
from uvms_osc.scenarios.eelume_study import eelume_study
from uvms_osc.simulation import simulate
from uvms_osc.trajectories import evaluate

T_FINAL = 1.0
DT = 0.002
FIELDS = ("reference", "value", "error", "error_rate", "acceleration", "rank", "sigma", "v")


@pytest.fixture(scope="module")
def setup():
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=T_FINAL, dt=DT)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    return est, plant, sc, ctrl


def assert_bitwise(a, b):
    assert a.status == b.status == "ok"
    for name in ("t", "xi", "zeta", "tau", "xi_final", "zeta_final"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ("u_command", "u_actual", "allocation_residual", "tau_applied"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None)
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=name)
    for i, (x, y) in enumerate(zip(a.tasks, b.tasks)):
        for f in FIELDS:
            u, v = getattr(x, f), getattr(y, f)
            assert (u is None) == (v is None), f"task {i} {f}"
            if u is not None:
                np.testing.assert_array_equal(u, v, err_msg=f"task {i} {f}")


def both(setup, kind="gsta", **kw):
    _, plant, sc, ctrl = setup
    args = (plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0)
    py = simulate(*args, T_FINAL, DT, **kw)
    sim = _core.Simulator(plant, ctrl, sc.laws(kind), sc.references, sc.xi0, sc.zeta0, T_FINAL, DT, **kw)
    sim.run()
    return py, sim.result()


@pytest.mark.parametrize("kind", ["pd", "gsta"])
def test_control_dt_equal_to_dt_is_the_loop_of_before(setup, kind):
    for a, b in zip(both(setup, kind), both(setup, kind, control_dt=DT)):
        assert_bitwise(a, b)
        assert a.t.size == 500


@pytest.mark.parametrize(
    "kw",
    [
        {"control_dt": 0.01},
        {"control_dt": 0.01, "integrator": "implicit"},
        {"control_dt": 0.01, "integrator": "rosenbrock2"},
        {
            "control_dt": 0.01,
            "integrator": "rosenbrock2",
            "current": {"kind": "constant", "velocity": [0.1, 0.05, 0.0]},
        },
        {"control_dt": 0.006, "record": "step"},
        {"control_dt": 0.01, "current": {"kind": "constant", "velocity": [0.1, 0.05, 0.0]}},
    ],
)
@pytest.mark.parametrize("kind", ["pd", "gsta"])
def test_python_loop_equals_the_native_simulator_with_a_control_period(setup, kind, kw):
    py, native = both(setup, kind, **kw)
    assert_bitwise(py, native)
    every = round(kw["control_dt"] / DT)
    n_rows = 500 if kw.get("record") == "step" else -(-500 // every)
    assert py.t.size == n_rows
    assert native.metadata["control_dt"] == py.metadata["control_dt"] == kw["control_dt"]


def _hand_loop(plant, ctrl, laws, sc, control_dt, dt, t_final):
    """The hold loop written out: every ``control_dt`` the references, task errors, laws and
    controller, the laws advanced by ``control_dt``; every ``dt`` the plant under that tau."""
    for law in laws:
        law.reset()
    every = round(control_dt / dt)
    xi, zeta = np.array(sc.xi0, dtype=float), np.array(sc.zeta0, dtype=float)
    tasks = [t.bind(ctrl.model) for t in ctrl.tasks]
    rows = []
    for k in range(round(t_final / dt)):
        t = k * dt
        if k % every == 0:
            acc = []
            for task, law, ref in zip(tasks, laws, sc.references):
                r = evaluate(ref, t)
                e = task.error(ctrl.model, xi, r)
                ed = task.error_rate(ctrl.model, xi, zeta, r)
                acc.append(law.command(t, e, ed, task.reference_acceleration(r)))
            out = ctrl.compute(xi, zeta, acc)
            tau = np.array(out.tau)
            for law, U in zip(laws, out.controllable_bases):
                law.advance(control_dt, U)
            rows.append((t, xi.copy(), tau))
        xi, zeta = plant.step(xi, zeta, tau, dt, "euler")
    return rows, xi, zeta


@pytest.mark.parametrize("kind", ["pd", "gsta"])
def test_loops_equal_a_hand_written_hold_loop(setup, kind):
    _, plant, sc, ctrl = setup
    # the laws called one by one (GSTA's NumPy command and advance, not the stacked kernels)
    rows, xi, zeta = _hand_loop(plant, ctrl, sc.laws(kind), sc, 0.01, DT, T_FINAL)
    py, native = both(setup, kind, control_dt=0.01)
    assert len(rows) == py.t.size == 100
    for res in (py, native):
        np.testing.assert_array_equal(res.t, [r[0] for r in rows])
        assert_close(res.xi, np.array([r[1] for r in rows]), 1e-11, what="xi")
        assert_close(res.tau, np.array([r[2] for r in rows]), 1e-9, unit=100.0, what="tau")
        assert_close(res.xi_final, xi, 1e-11, what="xi_final")
        assert_close(res.zeta_final, zeta, 1e-10, what="zeta_final")
    # the hold is real: tau changes only at the control updates of a per-step recording
    step = simulate(
        plant,
        ctrl,
        sc.laws(kind),
        sc.references,
        sc.xi0,
        sc.zeta0,
        T_FINAL,
        DT,
        control_dt=0.01,
        record="step",
    )
    assert step.t.size == 500
    same = np.all(step.tau[1:] == step.tau[:-1], axis=1)
    assert not same[4::5].any() and same[np.arange(499) % 5 != 4].all()
    # the state moves every dt (once the vehicle, at rest at t = 0, has picked up speed)
    assert np.all(np.any(step.xi[11:] != step.xi[10:-1], axis=1))
    np.testing.assert_array_equal(step.tau[::5], py.tau)
    np.testing.assert_array_equal(step.xi[::5], py.xi)


@pytest.mark.parametrize("integrator", ["implicit", "rosenbrock2"])
def test_options_equal_the_keywords_and_keywords_override(setup, integrator):
    _, plant, sc, ctrl = setup
    opts = RunOptions(dt=DT, t_final=T_FINAL, control_dt=0.01, integrator=integrator)
    kw = dict(control_dt=0.01, integrator=integrator)
    args = (plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0)
    a = simulate(*args, options=opts)
    b = simulate(*args, T_FINAL, DT, **kw)
    assert_bitwise(a, b)
    sim = _core.Simulator(*args, options=opts)
    sim.run()
    assert_bitwise(sim.result(), b)
    # a keyword given overrides the record's field, a falsy one too
    c = simulate(*args, options=opts, t_final=0.0)
    assert c.t.size == 0 and c.status == "ok"
    sim0 = _core.Simulator(*args, options=opts, t_final=0.0)
    assert sim0.run() == 0
    d = simulate(*args, options=opts, integrator="euler")
    assert d.metadata["integrator"] == "euler"
    out = simulate_batch(
        [
            dict(
                plant=plant,
                controller=ctrl,
                task_laws=sc.laws("gsta"),
                references=sc.references,
                xi0=sc.xi0,
                zeta0=sc.zeta0,
                options=opts,
            )
        ]
    )
    np.testing.assert_array_equal(out["tau"][0], b.tau)
    np.testing.assert_array_equal(out["t"], b.t)
    assert out["steps"] == [500]


def test_bad_control_periods_are_clear_errors(setup):
    _, plant, sc, ctrl = setup
    args = (plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, T_FINAL, DT)
    for fn in (simulate, _core.Simulator):
        with pytest.raises(ValueError, match="control_dt"):
            fn(*args, control_dt=0.003)
        with pytest.raises(ValueError, match="record"):
            fn(*args, record="sometimes")
    with pytest.raises(TypeError, match="options"):
        simulate(*args, options={"dt": 0.01})


def test_actuators_with_a_control_period_native_and_python_agree():
    """With thrusters the command is held, the lag and ``A(xi) u_actual`` run every ``dt``
    (the Python loop's lag is NumPy's, so the two agree to rounding, not bitwise)."""
    from uvms_osc import ThrusterAllocator

    estimate = eelume.model(limits=eelume.ASSUMED_LIMITS)
    plant = eelume.model(eelume.PERTURBED, limits=eelume.ASSUMED_LIMITS)
    sc = eelume_study(estimate, t_final=T_FINAL, dt=DT)
    ctrl = _core.TaskPriorityController(estimate, sc.tasks, sc.rank_threshold)
    alloc = ThrusterAllocator(estimate, regularization=1e-6)
    kw = dict(control_dt=0.01, allocator=alloc, record="step")
    args = (plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, T_FINAL, DT)
    py = simulate(*args, **kw)
    sim = _core.Simulator(*args, **kw)
    sim.run()
    native = sim.result()
    assert py.status == native.status == "ok" and py.t.size == 500
    for name in ("xi", "zeta", "tau", "u_command", "u_actual", "tau_applied"):
        assert_close(getattr(py, name), getattr(native, name), 1e-9, unit=100.0, what=name)
    # the command is held between updates while the lagged thrust moves toward it
    held = np.all(py.u_command[1:] == py.u_command[:-1], axis=1)
    assert held[np.arange(499) % 5 != 4].all()
    assert np.any(py.u_actual[1:5] != py.u_actual[0:4])
