"""Actuators in the closed loop (``simulate(..., allocator=...)`` and
``Simulator(..., allocator=...)``) and smooth rank transitions in both loops; the study's
new modes and metrics.

- With unlimited, lag-free actuators and a full-rank ``A``, the actuated loop is the ideal
  one (``A u = tau`` to round-off).
- The native and the Python loop agree with actuators and with smooth transitions, as they
  do without. With saturation, GSTA's loop amplifies rounding differences (about 1e-14 in
  ``tau``, from the native controller applying ``N_i`` factor by factor) by roughly e every
  2 s after t = 30 s, so that case is compared over its first 25 s.
- Every command and every delivered value is within the limits; the delivered value is the
  first-order response to the command; the GSTA integrator holds on saturated steps.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import uvms_osc
from uvms_osc import _core, actuated_variants, eelume, study
from uvms_osc.scenarios.eelume_study import STUDY_TRANSITION_WIDTHS, eelume_study
from uvms_osc.simulation import SATURATION_TOL, SimulationResult, simulate

ACTUATOR_FIELDS = ("u_command", "u_actual", "allocation_residual", "tau_applied")


def close(a, b, tol):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= tol * scale, f"{err:.3e} > {tol * scale:.3e}"


def case(law, t_final, plant_params=eelume.PERTURBED, limits=eelume.ASSUMED_LIMITS, smooth=False, reg=1e-6):
    estimate = eelume.model(limits=limits)
    plant = eelume.model(plant_params, limits=limits)
    sc = eelume_study(estimate, t_final=t_final)
    kw = dict(rank_transition="smooth", transition_width=STUDY_TRANSITION_WIDTHS) if smooth else {}
    ctrl = _core.TaskPriorityController(estimate, sc.tasks, rank_threshold=sc.rank_threshold, **kw)
    alloc = uvms_osc.ThrusterAllocator(estimate, regularization=reg)
    return plant, ctrl, alloc, sc


def run_both(law, t_final, allocate=True, **kw):
    plant, ctrl, alloc, sc = case(law, t_final, **kw)
    extra = {"allocator": alloc} if allocate else {}
    py = simulate(
        plant, ctrl, sc.laws(law), sc.references, sc.xi0, sc.zeta0, t_final, 0.01, tasks=sc.tasks, **extra
    )
    sim = _core.Simulator(plant, ctrl, sc.laws(law), sc.references, sc.xi0, sc.zeta0, t_final, 0.01, **extra)
    sim.run()
    return py, sim.result(), (plant, ctrl, alloc, sc)


def test_ideal_actuators_reproduce_the_ideal_loop():
    """Unlimited, no lag, regularization 0: A u = tau exactly enough that the trajectories
    agree to 1e-9 (A has full rank 14 all along the first 20 s)."""
    plant, ctrl, alloc, sc = case("pd", 20.0, limits=None, reg=0.0)
    ideal = simulate(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 20.0, 0.01, tasks=sc.tasks)
    act = simulate(
        plant,
        ctrl,
        sc.laws("pd"),
        sc.references,
        sc.xi0,
        sc.zeta0,
        20.0,
        0.01,
        tasks=sc.tasks,
        allocator=alloc,
    )
    assert ideal.u_command is None and act.u_command.shape == (2000, 15)
    close(act.xi, ideal.xi, 1e-9)
    close(act.tau_applied, act.tau, 1e-9)
    np.testing.assert_array_equal(act.u_actual, act.u_command)  # no lag
    assert np.abs(act.allocation_residual).max() < 1e-9 * np.abs(act.tau).max()


@pytest.mark.parametrize("law,t_final", [("pd", 60.0), ("gsta", 25.0)])
def test_native_and_python_loops_agree_with_actuators(law, t_final):
    py, nat, _ = run_both(law, t_final)
    assert py.status == nat.status == "ok"
    for name in ("xi", "zeta", "tau") + ACTUATOR_FIELDS:
        close(getattr(nat, name), getattr(py, name), 1e-9)
    assert nat.metadata["actuators"] == py.metadata["actuators"]
    assert np.any(py.u_command >= 40.0) or law == "gsta"  # PD saturates in the pull phase


@pytest.mark.parametrize("law", ["pd", "gsta"])
def test_native_and_python_loops_agree_with_smooth_transitions(law):
    py, nat, _ = run_both(law, 45.0, allocate=False, limits=None, smooth=True)
    for name in ("xi", "zeta", "tau"):
        close(getattr(nat, name), getattr(py, name), 1e-9)
    for a, b in zip(nat.tasks, py.tasks):
        np.testing.assert_array_equal(a.rank, b.rank)
        if a.v is not None:
            close(a.v, b.v, 1e-9)
    assert nat.metadata["rank_transition"] == "smooth"


def test_limits_lag_and_anti_windup():
    py, nat, (plant, ctrl, alloc, sc) = run_both("gsta", 40.0)
    lower, upper = plant.actuator_limits
    T = plant.actuator_time_constants
    g = np.where(T > 0, -np.expm1(-0.01 / np.where(T > 0, T, 1.0)), 1.0)
    for res in (py, nat):
        for u in (res.u_command, res.u_actual):
            assert np.all(u >= lower) and np.all(u <= upper)
        # first-order response: u_k = clip(u_{k-1} + g (cmd_k - u_{k-1}))
        prev = np.vstack([np.zeros(15), res.u_actual[:-1]])
        want = np.clip(prev + g * (res.u_command - prev), lower, upper)
        np.testing.assert_allclose(res.u_actual, want, atol=1e-12)
        np.testing.assert_allclose(
            res.tau_applied, np.einsum("kij,kj->ki", _actuation(plant, res.xi), res.u_actual), atol=1e-9
        )
    # anti-windup: on steps where the allocation saturated and missed tau, GSTA's v held
    res = py
    scale = np.maximum(1.0, np.abs(res.tau).max(axis=1))
    sat = np.any((res.u_command <= lower) | (res.u_command >= upper), axis=1)
    held = sat & (np.abs(res.allocation_residual).max(axis=1) > SATURATION_TOL * scale)
    assert 0.05 < held.mean() < 0.9
    v = res.tasks[0].v
    dv = np.abs(np.diff(v, axis=0)).max(axis=1)
    assert np.all(dv[held[:-1]] == 0.0)
    assert np.all(dv[~held[:-1]][1:100] > 0.0)  # (at t = 0 the error, so v_dot, is 0)


def _actuation(model, xi_rows):
    return np.array([model.actuation_matrix(x) for x in xi_rows])


def test_results_save_and_load_the_actuator_arrays(tmp_path):
    py, _, _ = run_both("pd", 1.0)
    py.save(tmp_path / "run")
    back = SimulationResult.load(str(tmp_path / "run"))
    for name in ACTUATOR_FIELDS:
        np.testing.assert_array_equal(getattr(back, name), getattr(py, name))
    meta = json.loads((tmp_path / "run.json").read_text())
    assert meta["actuators"]["plant_upper"][:7] == [40.0] * 7


def test_allocator_must_fit_the_plant():
    plant, ctrl, alloc, sc = case("pd", 1.0)
    other = uvms_osc.ThrusterAllocator(eelume.model(thrusters="axial"))  # same sizes: accepted
    _core.Simulator(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.1, 0.01, allocator=other)
    small = _core.Model.from_dict({**eelume.spec(), "thrusters": eelume.spec()["thrusters"][:3]})
    bad = uvms_osc.ThrusterAllocator(small)
    with pytest.raises(ValueError, match="allocator"):
        _core.Simulator(plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.1, 0.01, allocator=bad)
    with pytest.raises(ValueError, match="allocator"):
        simulate(small, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.1, 0.01, allocator=alloc)
    with pytest.raises(TypeError):
        _core.Simulator(
            plant, ctrl, sc.laws("pd"), sc.references, sc.xi0, sc.zeta0, 0.1, 0.01, allocator="no"
        )


def test_tau_jump_metric():
    tau = np.array([[0.0, 0.0], [1.0, -3.0], [1.5, -3.0]])
    np.testing.assert_array_equal(study.tau_jumps(tau), [3.0, 0.5])
    assert study.max_tau_jump(tau) == 3.0
    assert study.max_tau_jump(tau[:1]) is None


def test_short_study_with_both_modes(tmp_path):
    s = study.reproduce(
        str(tmp_path),
        t_final=3.0,
        runs=("pd", "gsta"),
        figures=True,
        actuators=True,
        rank_transition="smooth",
        diagnostics_every=0,
        verbose=False,
    )
    variants = {f"{law}_{v}" for law in ("pd", "gsta") for v in actuated_variants.VARIANTS}
    assert set(s["runs"]) == {"pd", "gsta", "pd_hard", "gsta_hard"} | variants
    assert set(s["actuated_comparison"]) == variants
    for entry in s["runs"].values():
        assert entry["status"] == "ok" and math.isfinite(entry["max_tau_jump"])
    act = s["runs"]["gsta_actuated"]["actuators"]
    assert act["limits_respected"] and 0.0 <= act["saturation_fraction"] <= 1.0
    assert act["max_abs_u"]["thrusters_N"] <= 40.0 and act["max_abs_u"]["joints_Nm"] <= 40.0
    assert "actuators" not in s["runs"]["pd"]
    assert s["rank_transition"] == "smooth" and "transition_comparison" in s
    for name in (
        "actuators.png",
        "tau_jumps.png",
        "actuated_thrusts.png",
        "actuated_task_miss.png",
        "actuated_base_attitude.png",
    ):
        assert (tmp_path / name).stat().st_size > 10_000
    with pytest.raises(ValueError, match="rank_transition"):
        study.reproduce(str(tmp_path), t_final=0.1, rank_transition="soft", figures=False, verbose=False)


@pytest.mark.parametrize("copy_fn", ["pickle", "deepcopy"])
def test_allocator_and_smooth_controller_copy_bitwise(copy_fn):
    import copy
    import pickle

    dup = (lambda o: pickle.loads(pickle.dumps(o))) if copy_fn == "pickle" else copy.deepcopy
    plant, ctrl, alloc, sc = case("gsta", 1.0, smooth=True)
    xi, zeta = sc.xi0.copy(), sc.zeta0.copy()
    xi[7:] *= 0.2  # inside the end-effector task's blend band
    a = [np.ones(6), np.ones(6), np.zeros(8)]
    ctrl2, alloc2 = dup(ctrl), dup(alloc)
    assert ctrl2.rank_transition == "smooth" and ctrl2.transition_widths == ctrl.transition_widths
    o1, o2 = ctrl.compute(xi, zeta, a), ctrl2.compute(xi, zeta, a)
    assert 0.0 < o1.transition_weights[1].min() < 1.0
    np.testing.assert_array_equal(o1.tau, o2.tau)
    tau = 5.0 * o1.tau
    r1, r2 = alloc.allocate(xi, tau), alloc2.allocate(xi, tau)
    np.testing.assert_array_equal(r1.u, r2.u)
    assert alloc2.regularization == alloc.regularization
    np.testing.assert_array_equal(alloc2.limits[1], alloc.limits[1])


def test_reference_backend_runs_both_modes_like_the_core():
    """The NumPy reference model and controller, through the same allocator and lag, follow
    the core's trajectory (0.5 s of the study, smooth transitions, actuators)."""
    kw = dict(t_final=0.5, diagnostics_every=0, actuators=True, rank_transition="smooth")
    ref = study.run_study_case("gsta", "PERTURBED", backend="reference", **kw)
    core = study.run_study_case("gsta", "PERTURBED", backend="rust", **kw)
    assert ref.status == core.status == "ok"
    assert ref.metadata["loop"].startswith("uvms_osc.simulate") and "native" in core.metadata["loop"]
    for name in ("xi", "tau", "u_command", "u_actual"):
        close(getattr(ref, name), getattr(core, name), 1e-9)


def test_cli_flags(tmp_path):
    from uvms_osc.cli import main

    out = tmp_path / "study"
    argv = ["reproduce", "--out", str(out), "--t-final", "1", "--runs", "gsta", "--no-figures"]
    assert main(argv + ["--actuators", "--rank-transition", "smooth", "--diagnostics-every", "0"]) == 0
    s = json.loads((out / "summary.json").read_text())
    variants = {f"gsta_{v}" for v in actuated_variants.VARIANTS}
    assert set(s["runs"]) == {"gsta", "gsta_hard"} | variants
    assert s["actuators"]["thrust_limit_N"] == 40.0 and s["rank_transition"] == "smooth"
    # a dead thruster, the allocator told or not
    out2 = tmp_path / "fault"
    argv2 = ["reproduce", "--out", str(out2), "--t-final", "1", "--runs", "gsta", "--no-figures"]
    assert main(argv2 + ["--actuators", "--fault", "3@0.5", "--diagnostics-every", "0"]) == 0
    s = json.loads((out2 / "summary.json").read_text())
    assert s["actuators"]["faults"] == [{"thruster": 3, "t": 0.5, "kind": "dead", "value": 0.0}]
    assert s["actuators"]["tell_allocator"] is True
    assert all(r["actuators"]["limits_respected"] for n, r in s["runs"].items() if n != "gsta")
    assert main(argv2 + ["--fault", "3@0.5"]) == 2  # needs --actuators
    assert main(argv2 + ["--actuators", "--fault", "x@1"]) == 2
    with pytest.raises(SystemExit):
        main(argv + ["--rank-transition", "soft"])
