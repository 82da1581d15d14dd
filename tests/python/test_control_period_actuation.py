"""The control period together with the actuator chain of issue 18 (prioritized allocation,
lag-aware command stages, thruster faults), in both loops:

- the allocation and the command stage run at control updates; ``"lag_inverse"`` inverts
  the lag over the hold interval (the command held for ``control_dt / dt`` steps of the
  exact discrete lag), so on the nominal plant the lag delivers the allocation at the last
  step of the interval wherever the command is inside the limits;
- faults act on the plant at every integration step (``dt``), between control updates too;
  a told allocator sees them at the next control update;
- native ``Simulator`` and Python ``simulate`` agree with all of it at once;
- ``control_dt = dt`` is the loop of before, bit for bit, with all of it.
"""

from __future__ import annotations

import numpy as np
import pytest

import uvms_osc
from helpers import assert_close
from uvms_osc import Simulator, ThrusterAllocator, ThrusterFault, eelume, simulate
from uvms_osc.scenarios.eelume_study import (
    STUDY_ALLOCATION_REGULARIZATION,
    STUDY_RANK_THRESHOLD,
    eelume_study,
)

DT = 0.01
CONTROL_DT = 0.05
EVERY = 5


@pytest.fixture(scope="module")
def setup():
    est = eelume.model(eelume.NOMINAL)
    plant = eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=4.0, dt=DT, rank_threshold=STUDY_RANK_THRESHOLD)
    ctrl = uvms_osc.TaskPriorityController(est, sc.tasks, rank_threshold=sc.rank_threshold)
    return est, plant, sc, ctrl


def allocator(est, priority="flat"):
    return ThrusterAllocator(est, regularization=STUDY_ALLOCATION_REGULARIZATION, priority=priority)


def native(plant, ctrl, sc, t_final, **kw):
    sim = Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, t_final, DT, "euler", **kw)
    sim.run()
    return sim.result()


@pytest.mark.parametrize("loop", ["native", "python"])
def test_lag_inverse_inverts_the_lag_over_the_hold_interval(setup, loop):
    est, _, sc, ctrl = setup
    # the nominal plant: its lags and kinematics are the controller's, so the inverse is exact
    kw = dict(allocator=allocator(est), command_stage="lag_inverse", control_dt=CONTROL_DT, record="step")
    if loop == "native":
        res = native(est, ctrl, sc, 4.0, **kw)
    else:
        res = simulate(est, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 4.0, DT, **kw)
    assert res.status == "ok" and res.t.size == 400
    lo, hi = est.actuator_limits
    fresh = allocator(est)
    T = np.asarray(est.actuator_time_constants, dtype=float)
    g1 = np.ones_like(T)  # the lag's one-step gain (1: no lag)
    g1[T > 0] = -np.expm1(-DT / T[T > 0])
    checked = 0
    for k0 in range(0, res.t.size - EVERY, EVERY):
        c = res.u_command[k0]
        np.testing.assert_array_equal(res.u_command[k0 : k0 + EVERY], np.tile(c, (EVERY, 1)))
        if not np.all((c > lo) & (c < hi)):
            continue
        # the flat allocation is unique (regularized), so a fresh allocator gives the run's u
        u = fresh.allocate(res.xi[k0], res.tau[k0]).u
        scale = max(1.0, float(np.abs(u).max()))
        # the delivered thrust reaches u at the last step the command is held ...
        assert np.abs(res.u_actual[k0 + EVERY - 1] - u).max() <= 1e-8 * scale, k0
        # ... and follows the exact discrete lag on the way (one-step gain, command c)
        for j in range(k0 + 1, k0 + EVERY):
            step = res.u_actual[j - 1] + g1 * (c - res.u_actual[j - 1])
            np.testing.assert_allclose(res.u_actual[j], step, rtol=0, atol=1e-9 * scale)
        checked += 1
    assert checked > 20
    # a one-step inverse (the command of control_dt = dt) would overshoot: the held command
    # differs from u by (1/G - 1) (u - u_before), G the gain over the interval
    assert np.abs(res.u_command - res.u_actual).max() > 1.0


@pytest.mark.parametrize("tell", [True, False], ids=["told", "untold"])
def test_a_fault_between_control_updates_acts_on_the_plant_at_its_step(setup, tell):
    est, plant, sc, ctrl = setup
    t_fault = 2.02  # between the control updates at 2.00 and 2.05
    fault = ThrusterFault(3, t_fault, "dead")
    kw = dict(
        allocator=allocator(est, "tasks"),
        faults=[fault],
        tell_allocator=tell,
        command_stage="lag_allocate",
        control_dt=CONTROL_DT,
        record="step",
    )
    res = native(plant, ctrl, sc, 3.0, **kw)
    assert res.status == "ok"
    after = res.t >= t_fault - 1e-12
    assert np.all(res.u_actual[after, 3] == 0.0)
    assert np.any(res.u_actual[~after, 3] != 0.0)
    # the command of the update at 2.00 is held over 2.02-2.04, where the plant already has
    # the dead thruster; a told allocator commands 0 from the update at 2.05 on
    k = int(round(2.0 / DT))
    np.testing.assert_array_equal(res.u_command[k : k + EVERY], np.tile(res.u_command[k], (EVERY, 1)))
    assert res.u_command[k, 3] != 0.0
    later = res.t >= 2.05 - 1e-12
    if tell:
        assert np.all(res.u_command[later, 3] == 0.0)
    else:
        assert np.any(res.u_command[later, 3] != 0.0)
    lo, hi = plant.actuator_limits
    assert np.all(res.u_actual >= lo) and np.all(res.u_actual <= hi)
    # the Python loop agrees (its lag and stage are NumPy's, its allocation the same Rust)
    py = simulate(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 3.0, DT, **kw)
    assert py.status == "ok" and py.t.size == res.t.size
    for name in ("xi", "zeta", "tau", "u_command", "u_actual", "tau_applied"):
        assert_close(getattr(py, name), getattr(res, name), 1e-9, unit=100.0, what=name)
    np.testing.assert_allclose(py.allocation_miss, res.allocation_miss, rtol=1e-6, atol=1e-9)
    assert res.metadata["control_dt"] == CONTROL_DT
    assert res.metadata["actuators"]["command_stage"] == "lag_allocate"


@pytest.mark.parametrize("record", ["control", "step"])
def test_native_and_python_agree_with_everything_at_once(setup, record):
    est, plant, sc, ctrl = setup
    kw = dict(
        allocator=allocator(est, "tasks"),
        faults=[ThrusterFault(2, 1.0, "weak", 0.5), ThrusterFault(5, 1.53, "stuck", 4.0)],
        command_stage="lag_allocate",
        control_dt=CONTROL_DT,
        record=record,
    )
    nat = native(plant, ctrl, sc, 2.5, **kw)
    py = simulate(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, 2.5, DT, **kw)
    rows = 250 if record == "step" else 50
    assert nat.status == py.status == "ok" and nat.t.size == py.t.size == rows
    for name in ("xi", "zeta", "tau", "u_command", "u_actual", "tau_applied", "allocation_residual"):
        assert_close(getattr(py, name), getattr(nat, name), 1e-9, unit=100.0, what=name)
    np.testing.assert_allclose(py.allocation_miss, nat.allocation_miss, rtol=1e-6, atol=1e-9)
    # the stuck thruster delivers its value from its step on, also between updates
    if record == "step":
        assert np.all(nat.u_actual[nat.t >= 1.53 - 1e-12, 5] == 4.0)
    # the same through options=RunOptions
    opts = uvms_osc.RunOptions(t_final=2.5, dt=DT, **kw)
    sim = Simulator(plant, ctrl, sc.laws("gsta"), sc.references, sc.xi0, sc.zeta0, options=opts)
    sim.run()
    via = sim.result()
    for name in ("xi", "u_command", "u_actual", "allocation_miss"):
        np.testing.assert_array_equal(getattr(via, name), getattr(nat, name), err_msg=name)


def test_control_dt_equal_to_dt_is_the_actuated_loop_of_before(setup):
    est, plant, sc, ctrl = setup
    kw = dict(faults=[ThrusterFault(3, 1.0, "dead")], command_stage="lag_inverse")
    a = native(plant, ctrl, sc, 2.0, allocator=allocator(est, "tasks"), **kw)
    b = native(plant, ctrl, sc, 2.0, allocator=allocator(est, "tasks"), control_dt=DT, **kw)
    for name in ("xi", "tau", "u_command", "u_actual", "allocation_miss"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
