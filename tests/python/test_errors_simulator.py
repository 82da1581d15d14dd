"""Bad input on ``uvms_osc.Simulator`` and ``run_batch`` / ``simulate_batch``: construction
errors, bad initial states, non-finite runs, huge horizons, and objects that stay usable.

Inputs that would abort the process run in a subprocess.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import Scripted, expect, run_isolated
from random_models import random_model_dict
from uvms_osc import _core, eelume
from uvms_osc.control.laws import GSTA, PD, TaskLaw
from uvms_osc.scenarios.eelume_study import eelume_study
from uvms_osc.trajectories import JointReference, PoseReference


@pytest.fixture(scope="module")
def study():
    est, plant = eelume.model(eelume.NOMINAL), eelume.model(eelume.PERTURBED)
    sc = eelume_study(est, t_final=0.2)
    ctrl = _core.TaskPriorityController(est, sc.tasks, sc.rank_threshold)
    return est, plant, sc, ctrl


def _sim(study, **kw):
    est, plant, sc, ctrl = study
    args = dict(
        plant=plant,
        controller=ctrl,
        task_laws=sc.laws("gsta"),
        references=sc.references,
        xi0=sc.xi0,
        zeta0=sc.zeta0,
        t_final=sc.t_final,
        dt=sc.dt,
    )
    args.update(kw)
    return _core.Simulator(**args)


def test_simulator_construction_errors(study):
    est, plant, sc, ctrl = study

    class MyLaw(TaskLaw):
        def command(self, t, e, e_dot, x_ddot_d):
            return -e

    laws = sc.laws("pd")
    expect(TypeError, _sim, study, task_laws=[MyLaw(), laws[1], laws[2]], match=r"task_laws\[0\].*simulate")
    expect(
        TypeError,
        _sim,
        study,
        references=[sc.references[0], lambda t: sc.references[1](t), sc.references[2]],
        match=r"references\[1\].*simulate",
    )
    expect(ValueError, _sim, study, task_laws=laws[:2], match="laws")
    expect(ValueError, _sim, study, references=sc.references[:2], match="references")
    expect(ValueError, _sim, study, xi0=sc.xi0[:3], match=r"\(15,\)")
    expect(ValueError, _sim, study, xi0=np.r_[sc.xi0[:3], 0.0, 0.0, 0.0, 0.0, sc.xi0[7:]], match="quaternion")
    expect(ValueError, _sim, study, zeta0=np.full(14, np.nan), match=r"^zeta0.*finite")
    for dt, t_final in ((0.0, 1.0), (-0.01, 1.0), (float("nan"), 1.0), (0.01, -1.0), (0.01, float("inf"))):
        expect(ValueError, _sim, study, dt=dt, t_final=t_final, match=r"dt|t_final")
    expect(ValueError, _sim, study, integrator="foo", match="integrator")
    expect(
        ValueError,
        _sim,
        study,
        task_laws=[PD([1.0, 2.0], 1.0), laws[1], laws[2]],
        match=r"task_laws\[0\]\.native_spec\(\)\['kp'\]",
    )
    expect(
        ValueError,
        _sim,
        study,
        task_laws=[GSTA(v0=[1.0, 2.0]), laws[1], laws[2]],
        match=r"task_laws\[0\]\.native_spec\(\)\['v0'\]",
    )
    expect(
        ValueError,
        _sim,
        study,
        references=[sc.references[2], sc.references[1], sc.references[0]],
        match=r"references\[0\]",
    )
    expect(
        ValueError,
        _sim,
        study,
        references=[sc.references[0], sc.references[1], JointReference(np.zeros(3))],
        match=r"references\[2\]",
    )
    small = _core.Model.from_dict(random_model_dict(np.random.default_rng(0), 3))
    expect(ValueError, _sim, study, plant=small)
    expect(TypeError, _sim, study, plant=eelume.reference_model())
    expect(TypeError, _sim, study, controller=object())
    # a user task cannot run natively
    user = _core.TaskPriorityController(est, [Scripted()])
    expect(
        ValueError,
        _sim,
        study,
        controller=user,
        task_laws=[PD(1.0, 1.0)],
        references=[PoseReference(np.zeros(3))],
        match=r"tasks\[0\].*simulate",
    )


def test_simulator_bad_xi0_names_xi0(study):
    est, plant, sc, ctrl = study
    expect(ValueError, _sim, study, xi0=sc.xi0[:3], match=r"^xi0.*\(15,\)")


def test_simulator_non_finite_run_stops_cleanly(study):
    est, plant, sc, ctrl = study
    laws = [PD(1e300, 1e300), PD(1.0, 1.0), PD(0.0, 10.0)]
    xi0 = sc.xi0.copy()
    xi0[0] += 1.0  # a base error, so the enormous gains overflow
    sim = _sim(study, task_laws=laws, xi0=xi0)
    sim.run()
    assert sim.status != "ok" and "non-finite" in sim.status
    res = sim.result()
    assert res.status == sim.status and res.xi.shape[0] == sim.k < sim.n_steps
    assert sim.step() is False
    sim.reset()
    assert sim.k == 0 and sim.status == "ok"


def test_huge_horizon_does_not_crash():
    code = """
        from uvms_osc import _core, eelume
        from uvms_osc.scenarios.eelume_study import eelume_study
        m = eelume.model()
        sc = eelume_study(m, t_final=1.0)
        c = _core.TaskPriorityController(m, sc.tasks, sc.rank_threshold)
        print("start", flush=True)
        try:
            _core.Simulator(m, c, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 1e10, 1e-3)
        except (ValueError, MemoryError) as e:
            print("raised", type(e).__name__)
    """
    proc = run_isolated(code)
    assert proc.returncode == 0, f"exit code {proc.returncode}: {proc.stderr.strip()[:200]}"


def test_run_batch_errors_and_nothing_is_lost(study):
    a, b = _sim(study), _sim(study)
    a.run(5)
    expect(ValueError, _core.run_batch, [], match="simulators")
    expect(ValueError, _core.run_batch, [a, b, a], match=r"simulators\[2\].*twice")
    expect(ValueError, _core.run_batch, [a, _sim(study, t_final=0.1)], match=r"simulators\[1\]")
    expect(TypeError, _core.run_batch, [a, 1])
    expect(TypeError, _core.run_batch, a)
    expect(ValueError, _core.run_batch, [a], threads=-1, match="threads")
    expect(TypeError, _core.run_batch, [a], threads="2")
    # the failed batches left both simulators alone ...
    assert a.k == 5 and b.k == 0
    # ... and usable
    out = _core.run_batch([a, b], threads=1)
    ref = _sim(study)
    ref.run()
    res = ref.result()
    for i in range(2):
        np.testing.assert_array_equal(out["xi"][i], res.xi)
        np.testing.assert_array_equal(out["tau"][i], res.tau)


def test_simulator_bad_calls_leave_it_usable(study):
    sim = _sim(study)
    sim.run(3)
    expect(ValueError, sim.run, -1, match="n_steps")
    expect(TypeError, sim.run, "3")
    expect(TypeError, sim.run, 2.5)
    expect(TypeError, sim.step, 1)
    assert sim.k == 3
    sim.run()
    fresh = _sim(study)
    fresh.run()
    r1, r2 = sim.result(), fresh.result()
    np.testing.assert_array_equal(r1.xi, r2.xi)
    np.testing.assert_array_equal(r1.tau, r2.tau)
    np.testing.assert_array_equal(r1.tasks[1].v, r2.tasks[1].v)
