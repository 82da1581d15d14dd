"""The actuated loops with prioritized allocation, lag-aware command stages and thruster
faults (rust/sim/simulator.rs ``Actuation``, ``uvms_osc.simulate``'s ``_CommandStage``):

- saturation goes to the lowest priority first: along a saturating closed-loop GSTA run, at
  every recorded step where the flat allocation saturates, task 1's acceleration miss of the
  prioritized allocation is no larger than the flat one's at the same state and ``tau``;
- the lag-aware stage makes the lag deliver the allocation wherever its command is inside
  the limits (the exact discrete inverse);
- faults: a dead thruster delivers 0, a stuck one its value, a weak one within its scaled
  limits; told, the allocator commands within them; both loops agree;
- the study with one of seven thrusters dead from t = 20 s finishes within the limits.
"""

from __future__ import annotations

import numpy as np
import pytest

import uvms_osc
from uvms_osc import Simulator, ThrusterAllocator, ThrusterFault, eelume, simulate
from uvms_osc.scenarios.eelume_study import (
    STUDY_ALLOCATION_REGULARIZATION,
    STUDY_RANK_THRESHOLD,
    eelume_study,
)


@pytest.fixture(scope="module")
def setup():
    est = eelume.model(eelume.NOMINAL)
    plant = eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=12.0, dt=0.01, rank_threshold=STUDY_RANK_THRESHOLD)
    ctrl = uvms_osc.TaskPriorityController(est, sc.tasks, rank_threshold=sc.rank_threshold)
    return est, plant, sc, ctrl


def native_run(setup, priority="flat", t_final=None, **kw):
    est, plant, sc, ctrl = setup
    alloc = ThrusterAllocator(est, regularization=STUDY_ALLOCATION_REGULARIZATION, priority=priority)
    sim = Simulator(
        plant,
        ctrl,
        sc.laws("gsta"),
        sc.references,
        sc.xi0,
        sc.zeta0,
        t_final or sc.t_final,
        sc.dt,
        "euler",
        allocator=alloc,
        **kw,
    )
    sim.run()
    return sim.result()


def test_task1_miss_never_exceeds_the_flat_one_where_both_saturate(setup):
    est, plant, sc, ctrl = setup
    res = native_run(setup, priority="tasks")
    assert res.status == "ok"
    flat = ThrusterAllocator(est, regularization=STUDY_ALLOCATION_REGULARIZATION)
    pri = ThrusterAllocator(est, regularization=STUDY_ALLOCATION_REGULARIZATION, priority="tasks")
    both = 0
    for k in range(0, res.t.size, 3):
        acc = [rec.acceleration[k] for rec in res.tasks]
        out = ctrl.compute(res.xi[k], res.zeta[k], acc)
        np.testing.assert_allclose(
            out.tau, res.tau[k], rtol=0, atol=1e-9 * max(1.0, np.abs(res.tau[k]).max())
        )
        f = out._factors
        J, Minv = f.jacobians(), f.mass_inverse()
        a = flat.allocate(res.xi[k], out.tau, jacobians=J, mass_inverse=Minv)
        b = pri.allocate(res.xi[k], out.tau, jacobians=J, mass_inverse=Minv)
        # the run's own (warm-started) allocation reached the same task-1 optimum
        np.testing.assert_allclose(res.allocation_miss[k, 0] ** 2, b.level_costs[0], rtol=1e-6, atol=1e-12)
        if np.any(a.saturated) and np.any(b.saturated):
            both += 1
            g1 = float(np.sum((J[0] @ Minv @ out.tau) ** 2))
            assert b.level_costs[0] <= a.level_costs[0] * (1 + 1e-9) + 1e-12 * g1, k
    assert both > 50  # the run does saturate


def test_lag_aware_stage_delivers_the_allocation_where_the_command_is_inside(setup):
    est, plant, sc, ctrl = setup
    # nominal plant: its lags and kinematics are the controller's, so the inverse is exact
    est_, _, _, _ = setup
    sim = Simulator(
        est_,
        ctrl,
        sc.laws("gsta"),
        sc.references,
        sc.xi0,
        sc.zeta0,
        4.0,
        sc.dt,
        "euler",
        allocator=ThrusterAllocator(est_, regularization=STUDY_ALLOCATION_REGULARIZATION),
        command_stage="lag_inverse",
    )
    sim.run()
    r = sim.result()
    lo, hi = est_.actuator_limits
    inside = np.all((r.u_command > lo) & (r.u_command < hi), axis=1)
    assert inside.sum() > 100
    # the delivered force is the allocation's A u = tau + residual
    err = r.tau_applied - (r.tau + r.allocation_residual)
    scale = np.abs(r.tau[inside]).max()
    assert np.abs(err[inside]).max() <= 1e-9 * scale
    hold = native_run((est_, est_, sc, ctrl), t_final=4.0)
    err_hold = hold.tau_applied - (hold.tau + hold.allocation_residual)
    assert np.abs(err_hold).max() > 1e-3 * scale  # with the plain hold the lag shows


@pytest.mark.parametrize(
    "fault,check",
    [
        (ThrusterFault(3, 2.0, "dead"), lambda u: np.all(u == 0.0)),
        (ThrusterFault(3, 2.0, "stuck", 12.5), lambda u: np.all(u == 12.5)),
        (ThrusterFault(3, 2.0, "weak", 0.25), lambda u: np.all(np.abs(u) <= 10.0)),
    ],
    ids=["dead", "stuck", "weak"],
)
@pytest.mark.parametrize("tell", [True, False], ids=["told", "untold"])
def test_faults_act_on_the_plant_and_on_a_told_allocator(setup, fault, check, tell):
    est, plant, sc, ctrl = setup
    for priority in ("flat", "tasks"):
        res = native_run(setup, priority=priority, t_final=4.0, faults=[fault], tell_allocator=tell)
        assert res.status == "ok"
        after = res.t >= 2.0 - 1e-12
        assert check(res.u_actual[after, 3])
        assert not check(res.u_actual[~after, 3]) or fault.kind == "weak"
        lo, hi = plant.actuator_limits
        assert np.all(res.u_actual >= lo) and np.all(res.u_actual <= hi)
        if tell:
            assert check(res.u_command[after, 3])
        assert res.metadata["actuators"]["faults"][0]["kind"] == fault.kind
    # the Python loop agrees
    alloc = ThrusterAllocator(est, regularization=STUDY_ALLOCATION_REGULARIZATION, priority="tasks")
    py = simulate(
        plant,
        ctrl,
        sc.laws("gsta"),
        sc.references,
        sc.xi0,
        sc.zeta0,
        3.0,
        sc.dt,
        allocator=alloc,
        faults=[fault],
        tell_allocator=tell,
        command_stage="lag_allocate",
    )
    nat = native_run(
        setup,
        priority="tasks",
        t_final=3.0,
        faults=[fault],
        tell_allocator=tell,
        command_stage="lag_allocate",
    )
    np.testing.assert_allclose(py.xi, nat.xi, rtol=0, atol=1e-9)
    np.testing.assert_allclose(py.u_actual, nat.u_actual, rtol=0, atol=1e-7)
    np.testing.assert_allclose(py.allocation_miss, nat.allocation_miss, rtol=1e-6, atol=1e-9)


def test_fault_arguments_are_checked(setup):
    est, plant, sc, ctrl = setup
    with pytest.raises(ValueError, match="thruster"):
        native_run(setup, t_final=0.1, faults=[ThrusterFault(7, 1.0)])
    with pytest.raises(ValueError, match="stuck"):
        native_run(setup, t_final=0.1, faults=[ThrusterFault(2, 1.0, "stuck", 99.0)])
    with pytest.raises(ValueError, match="command_stage"):
        native_run(setup, t_final=0.1, command_stage="predict")
    with pytest.raises(ValueError, match="kind"):
        ThrusterFault(1, 1.0, "broken")
    with pytest.raises(ValueError, match="scale"):
        ThrusterFault(1, 1.0, "weak", 2.0)
    with pytest.raises(ValueError, match="need actuators"):
        simulate(
            plant,
            ctrl,
            sc.laws("pd"),
            sc.references,
            sc.xi0,
            sc.zeta0,
            0.1,
            0.01,
            faults=[ThrusterFault(1, 0)],
        )
    assert ThrusterFault.parse("3@20") == ThrusterFault(3, 20.0, "dead")
    assert ThrusterFault.parse("2@5.5:weak=0.5") == ThrusterFault(2, 5.5, "weak", 0.5)
    with pytest.raises(ValueError, match="THRUSTER@T"):
        ThrusterFault.parse("three@20")


@pytest.mark.parametrize("law", ["pd", "gsta"])
def test_study_with_a_dead_thruster_finishes_within_the_limits(law):
    from uvms_osc import studies
    from uvms_osc.studies.metrics import summarize

    spec = studies.load("eelume", [{"run": {"faults": [ThrusterFault(3, 20.0).native_spec()]}}])
    res = studies.run_case(spec, f"{law}_actuated_prioritized_lag_aware")
    s = summarize(res)
    assert s["status"] == "ok" and res.t.size == 6000
    assert s["actuators"]["limits_respected"]
    assert s["actuators"]["priority"] == "tasks" and s["actuators"]["command_stage"] == "lag_allocate"
    assert np.all(res.u_actual[res.t >= 20.0, 3] == 0.0)
    assert np.all(res.u_command[res.t >= 20.0, 3] == 0.0)  # told


def test_thruster_fault_family_draws_reproducibly():
    from uvms_osc.robustness.sampling import sample_plant

    spec = eelume.spec()
    a = sample_plant(spec, ["thruster_fault"], 1.0, 123)
    b = sample_plant(spec, ["thruster_fault"], 0.5, 123)
    c = sample_plant(spec, ["thruster_fault"], 0.0, 123)
    assert len(a.faults) == 1 and a.faults[0].kind == "dead"
    assert b.faults[0].kind == "weak" and b.faults[0].value == 0.5
    assert (a.faults[0].thruster, a.faults[0].t) == (b.faults[0].thruster, b.faults[0].t)
    assert c.faults == [] and c.factors["fault_thruster"] == a.factors["fault_thruster"]
    assert 0 <= a.faults[0].thruster < 7 and 10.0 <= a.faults[0].t <= 50.0
    draws = {sample_plant(spec, ["thruster_fault"], 1.0, s).faults[0].thruster for s in range(40)}
    assert len(draws) == 7


def test_run_options_carry_faults_and_the_command_stage():
    from uvms_osc.options import RunOptions

    o = RunOptions(dt=0.01, t_final=1.0, faults=[ThrusterFault(3, 20.0)], command_stage="lag_allocate")
    assert o.faults == (ThrusterFault(3, 20.0),) and o.tell_allocator
    assert RunOptions.from_dict(o.to_dict()) == o
    with pytest.raises(ValueError, match="command_stage"):
        RunOptions(dt=0.01, t_final=1.0, command_stage="nope")
    with pytest.raises(TypeError, match="faults"):
        RunOptions(dt=0.01, t_final=1.0, faults=[3])
