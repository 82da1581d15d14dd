"""Reproduce the seed's simulation study (Sec. 5, Figs. 3-6) on the Eelume vehicle.

The controller uses the nominal model (Table 1, "Nominal"); the plant uses the perturbed
one, and runs once with the PD law (23) and once with the GSTA (28). The perfect-model
case (nominal plant) is run as well, as the baseline where ``x_ddot_i = a_i``.

``reproduce(out_dir)`` writes, in ``out_dir``:

- ``summary.json`` — per run and per pose task: RMS / max position error (m) and attitude
  error (rad) over the whole run and over the samples where ``m_2 = 6``; the time ``m_2``
  first drops below 6; the amplitude and dominant frequency of the oscillation in the base
  forces;
- ``runs/<run>.npz|json|csv`` — the full time series (:meth:`SimulationResult.save`);
- the figures of :mod:`uvms_osc.plotting`.

Every run's entry also has ``max_tau_jump``, the largest ``|tau_{k+1} - tau_k|_inf`` of the
controller's output over the run (N or N m).

Two further modes (``reproduce(actuators=True, rank_transition="smooth")``, the CLI's
``--actuators`` and ``--rank-transition smooth``):

- **actuators**: the runs ``pd_actuated`` and ``gsta_actuated``, the nominal controller on
  the perturbed plant through the :class:`~uvms_osc.ThrusterAllocator` (limits of
  ``eelume.ASSUMED_LIMITS``) and the plant's thruster lag; their entries add
  ``actuators: {saturation_fraction, residual_rms, max_abs_u, ...}`` (:func:`summarize`);
- **smooth rank transitions**: every run with ``rank_transition="smooth"`` and the widths
  ``STUDY_TRANSITION_WIDTHS``, plus ``pd_hard`` and ``gsta_hard`` (the hard threshold, for
  comparison) and a ``transition_comparison`` entry: the largest per-step jump of ``tau``
  within 2 s of the hard run's rank loss, and the smooth/hard ratios of the RMS errors over
  the hard run's ``m_2 = 6`` span.

Attitude error angle: ``2 asin(|vec(q ⊗ q_d*)|)``, the angle of the error rotation.

Backends: ``"rust"`` (``uvms_osc.eelume.model`` and ``uvms_osc.TaskPriorityController``),
``"reference"`` (NumPy model and controller, imported only for this choice) or ``"auto"``
(the same as ``"rust"``: the compiled core is required). Custom ``model_factory(params)`` /
``controller_factory(model, tasks, rank_threshold=...)`` override either part.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from . import eelume
from ._core import Model, Simulator, TaskPriorityController
from ._metadata import git_commit, package_version
from .quaternion import attitude_angle
from .scenarios.eelume_study import (
    STUDY_ALLOCATION_REGULARIZATION,
    STUDY_RANK_THRESHOLD,
    STUDY_TRANSITION_WIDTHS,
    eelume_study,
)
from .simulation import SimulationResult, _jsonable, simulate

__all__ = [
    "RUNS",
    "resolve_backend",
    "run_study_case",
    "summarize",
    "oscillation",
    "attitude_angle",
    "pose_error_norms",
    "rank_drop_time",
    "tracking_rms",
    "reproduce",
]

#: run name -> (law, plant parameters name)
RUNS = {
    "pd": ("pd", "PERTURBED"),
    "gsta": ("gsta", "PERTURBED"),
    "pd_perfect": ("pd", "NOMINAL"),
    "gsta_perfect": ("gsta", "NOMINAL"),
}
#: runs through the thruster allocator and the thruster lag (``actuators=True``)
ACTUATED_RUNS = {"pd_actuated": ("pd", "PERTURBED"), "gsta_actuated": ("gsta", "PERTURBED")}
#: the hard-threshold references of ``rank_transition="smooth"``
HARD_RUNS = {"pd_hard": ("pd", "PERTURBED"), "gsta_hard": ("gsta", "PERTURBED")}


def _reference_model(params):
    return eelume.reference_model(params)  # imports the NumPy reference, in this branch only


def _rust_model(params):
    return eelume.model(params)


def _reference_controller(model, tasks, rank_threshold, **transition):
    # The test oracle is imported here, for the explicit backend="reference" only: the
    # runtime never loads it otherwise.
    from .reference.controller import TaskPriorityController as ReferenceController

    return ReferenceController(model, tasks, rank_threshold=rank_threshold, **transition)


def _rust_controller(model, tasks, rank_threshold, **transition):
    return TaskPriorityController(model, tasks, rank_threshold=rank_threshold, **transition)


def resolve_backend(backend: str = "auto"):
    """``(name, model_factory, controller_factory)`` for ``"rust"``, ``"reference"`` or ``"auto"``.

    ``"auto"`` means ``"rust"``: the compiled core ``uvms_osc._core`` is a requirement of
    the package.
    """
    if backend in ("auto", "rust"):
        return "rust", _rust_model, _rust_controller
    if backend == "reference":
        return "reference", _reference_model, _reference_controller
    raise ValueError(f"backend: expected 'rust', 'reference' or 'auto', got {backend!r}")


def _native_simulator(plant, controller):
    """``uvms_osc._core.Simulator`` if the plant and the controller are both Rust objects."""
    if isinstance(plant, Model) and isinstance(controller, TaskPriorityController):
        return Simulator
    return None


def run_loop(plant, controller, sc, law, integrator, native, diagnostics_every, allocator=None):
    """Run one scenario ``sc`` (its tasks, laws, references, initial state and horizon) with
    ``law``: natively (``uvms_osc.Simulator``) when the plant and the controller are Rust
    objects and ``native`` is not False, else through ``uvms_osc.simulate``. ``native=True``
    insists on the native loop. Diagnostics of eqs. (21)-(22) every ``diagnostics_every``
    steps (0: off); ``metadata["loop"]`` says which loop ran. Shared by every study."""
    simulator = _native_simulator(plant, controller)
    if native and simulator is None:
        raise RuntimeError("native=True needs a Rust plant and a Rust controller")
    if simulator is not None and native is not False:
        extra = {} if allocator is None else {"allocator": allocator}
        sim = simulator(
            plant,
            controller,
            sc.laws(law),
            sc.references,
            sc.xi0,
            sc.zeta0,
            sc.t_final,
            sc.dt,
            integrator,
            **extra,
        )
        sim.run()
        res = sim.result()
        if diagnostics_every:
            from .diagnostics import record_diagnostics

            record_diagnostics(res, plant, controller, every=diagnostics_every, tasks=sc.tasks)
        res.metadata["loop"] = "uvms_osc.Simulator (native)"
    else:
        res = simulate(
            plant,
            controller,
            sc.laws(law),
            sc.references,
            sc.xi0,
            sc.zeta0,
            sc.t_final,
            sc.dt,
            integrator=integrator,
            tasks=sc.tasks,
            diagnostics=diagnostics_every,
            allocator=allocator,
        )
        res.metadata["loop"] = "uvms_osc.simulate (Python)"
    return res


def run_study_case(
    law: str,
    plant_params,
    t_final=60.0,
    dt=0.01,
    integrator="euler",
    backend="auto",
    rank_threshold=STUDY_RANK_THRESHOLD,
    diagnostics_every=10,
    model_factory=None,
    controller_factory=None,
    scenario_kwargs=None,
    native=None,
    actuators: bool = False,
    rank_transition: str = "hard",
    transition_width=STUDY_TRANSITION_WIDTHS,
) -> SimulationResult:
    """One run: the nominal-model controller with ``law`` on the plant with ``plant_params``.

    ``native``: run the closed loop in the Rust ``Simulator`` (same loop as
    :func:`~uvms_osc.simulation.simulate`, to rounding). ``None`` chooses it whenever the
    plant and the controller are Rust objects. The diagnostics are then recorded afterwards
    (:func:`~uvms_osc.diagnostics.record_diagnostics`), which gives the same arrays.

    ``actuators``: allocate ``tau`` to the vehicle's thrusters and joint motors
    (:class:`~uvms_osc.ThrusterAllocator` on the estimate, regularization
    ``STUDY_ALLOCATION_REGULARIZATION``) and pass it through the plant's thruster lag and
    limits; the disturbance diagnostics are then off (they assume the plant gets ``tau``).
    ``rank_transition``, ``transition_width``: as in the controller (``"hard"`` is the paper's).
    """
    name, mf, cf = resolve_backend(backend)
    mf = model_factory or mf
    cf = controller_factory or cf
    if isinstance(plant_params, str):
        plant_params = getattr(eelume, plant_params)
    estimate = mf(eelume.NOMINAL)
    plant = estimate if plant_params == eelume.NOMINAL else mf(plant_params)
    sc = eelume_study(
        estimate, t_final=t_final, dt=dt, rank_threshold=rank_threshold, **(scenario_kwargs or {})
    )
    if rank_transition == "hard":
        controller = cf(estimate, sc.tasks, rank_threshold=sc.rank_threshold)
    else:
        controller = cf(
            estimate,
            sc.tasks,
            rank_threshold=sc.rank_threshold,
            rank_transition=rank_transition,
            transition_width=transition_width,
        )
    allocator = None
    if actuators:
        from .actuators import ThrusterAllocator

        allocator = ThrusterAllocator(estimate, regularization=STUDY_ALLOCATION_REGULARIZATION)
        diagnostics_every = 0
    res = run_loop(plant, controller, sc, law, integrator, native, diagnostics_every, allocator)
    res.metadata.update(
        {
            "law": law,
            "plant_parameters": dict(plant_params.__dict__),
            "estimate_parameters": dict(eelume.NOMINAL.__dict__),
            "backend": name,
            "rank_threshold": sc.rank_threshold,
            "waypoints": sc.waypoints,
        }
    )
    return res


def _run_named(args):
    run, kwargs = args
    kwargs = dict(kwargs)
    if run in ACTUATED_RUNS:
        law, params = ACTUATED_RUNS[run]
        kwargs["actuators"] = True
    elif run in HARD_RUNS:
        law, params = HARD_RUNS[run]
        kwargs["rank_transition"] = "hard"
    else:
        law, params = RUNS[run]
    t0 = time.perf_counter()
    res = run_study_case(law, params, **kwargs)
    res.metadata["wall_time_s"] = time.perf_counter() - t0
    return run, res


# ---------------------------------------------------------------------------- metrics
# ``attitude_angle`` lives in :mod:`uvms_osc.quaternion`; it stays importable from here.


def pose_error_norms(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a pose task's error rows ``e`` (K, 6): the position error ``|p - p_d|``
    (m) and the attitude error angle (rad, :func:`attitude_angle`)."""
    return np.linalg.norm(e[:, :3], axis=1), attitude_angle(e[:, 3:])


def rank_drop_time(t: np.ndarray, rank2: np.ndarray, full: int = 6) -> float | None:
    """The first time the end-effector task's rank ``m_2`` is below ``full`` (None if never),
    rounded to 1e-9 s (summary.json's ``t_m2_below_6``)."""
    drop = np.flatnonzero(rank2 < full)
    return round(float(t[drop[0]]), 9) if drop.size else None


def tracking_rms(e_base: np.ndarray, e_ee: np.ndarray, rank2: np.ndarray) -> dict:
    """The study's headline errors of one run: the RMS of the base and end-effector position
    and attitude errors over the samples where ``m_2 = 6`` (None if there are none).

    These are summary.json's ``runs.<run>.<task>.position_m.m2_full.rms`` (and attitude),
    under flat names; :func:`summarize` and :mod:`uvms_osc.robustness` both use them.
    """
    full = rank2 == 6
    out = {}
    for name, e in (("base", e_base), ("end_effector", e_ee)):
        pos, att = pose_error_norms(e)
        out[f"{name}_position_rms"] = _stats(pos[full])["rms"]
        out[f"{name}_attitude_rms"] = _stats(att[full])["rms"]
    return out


def _stats(x: np.ndarray) -> dict:
    if x.size == 0:
        return {"rms": None, "max": None}
    return {"rms": float(np.sqrt(np.mean(x**2))), "max": float(np.max(np.abs(x)))}


def oscillation(t: np.ndarray, x: np.ndarray, window_s: float = 2.0, f_min: float | None = None) -> dict:
    """Amplitude and dominant frequency of the oscillation in ``x(t)`` (uniform ``t``).

    The slow trend (a centred moving average over ``window_s``) is removed; the residual's
    spectrum (Hann window) gives the dominant frequency above ``f_min`` (default
    ``1 / window_s``, below which the moving average does not separate trend from
    oscillation) and the amplitude of that sinusoid; ``half_peak_to_peak`` is
    ``(max - min) / 2`` of the residual.
    """
    if f_min is None:
        f_min = 1.0 / window_s
    x = np.asarray(x, dtype=float)
    if x.size < 16:
        return {"frequency_hz": None, "amplitude": None, "half_peak_to_peak": None}
    dt = float(t[1] - t[0])
    w = max(1, int(round(window_s / dt)))
    kernel = np.ones(w) / w
    pad = np.pad(x, (w // 2, w - 1 - w // 2), mode="edge")
    r = x - np.convolve(pad, kernel, mode="valid")
    win = np.hanning(r.size)
    X = np.fft.rfft(r * win)
    f = np.fft.rfftfreq(r.size, dt)
    band = f >= f_min
    if not np.any(band):
        return {"frequency_hz": None, "amplitude": None, "half_peak_to_peak": None}
    k = np.flatnonzero(band)[np.argmax(np.abs(X[band]))]
    return {
        "frequency_hz": float(f[k]),
        "amplitude": float(2.0 * np.abs(X[k]) / np.sum(win)),
        "half_peak_to_peak": float(0.5 * (r.max() - r.min())),
    }


def summarize(res: SimulationResult, t_settle: float = 5.0, t_before_drop: float = 2.0) -> dict:
    """The summary.json entry of one run (see the module docstring).

    The base-force oscillation is measured on ``[t_settle, t_drop - t_before_drop]`` (to the
    end of the run if ``m_2`` never drops), per axis of ``tau[0:3]`` (:func:`oscillation`);
    the headline is the axis with the largest amplitude.
    """
    rank2 = res.tasks[1].rank
    full = rank2 == 6
    t_drop = rank_drop_time(res.t, rank2)
    out: dict[str, Any] = {
        "status": res.status,
        "t_m2_below_6": t_drop,
        "m2_min": int(rank2.min()) if rank2.size else None,
        "fraction_m2_full": float(np.mean(full)) if rank2.size else None,
    }
    for i, name in ((0, "base"), (1, "end_effector")):
        e = res.tasks[i].error
        pos, att = pose_error_norms(e)
        out[name] = {
            "position_m": {"all": _stats(pos), "m2_full": _stats(pos[full])},
            "attitude_rad": {"all": _stats(att), "m2_full": _stats(att[full])},
            "rms_per_coordinate_all": np.sqrt(np.mean(e**2, axis=0)).tolist() if e.size else None,
            "rms_per_coordinate_m2_full": np.sqrt(np.mean(e[full] ** 2, axis=0)).tolist()
            if full.any()
            else None,
        }
    # oscillation of the base forces tau[0:3], after the start transient and before the
    # approach to the rank loss (the forces grow in the last seconds before m_2 drops)
    t_end = t_drop - t_before_drop if t_drop is not None else (res.t[-1] if res.t.size else 0.0)
    span = (res.t >= t_settle) & (res.t < t_end)
    axes = [oscillation(res.t[span], res.tau[span, j]) for j in range(3)]
    amps = [a["amplitude"] if a["amplitude"] is not None else -1.0 for a in axes]
    j = int(np.argmax(amps))
    out["base_force_oscillation"] = {
        "span_s": [float(t_settle), float(t_end)],
        "per_axis": dict(zip(("x", "y", "z"), axes)),
        "largest_axis": "xyz"[j],
        "amplitude_N": axes[j]["amplitude"],
        "frequency_hz": axes[j]["frequency_hz"],
    }
    out["max_tau_jump"] = max_tau_jump(res.tau)
    if res.u_command is not None:
        out["actuators"] = actuator_summary(res)
    return out


def tau_jumps(tau: np.ndarray) -> np.ndarray:
    """``|tau_{k+1} - tau_k|_inf`` for every step (K - 1,)."""
    tau = np.asarray(tau, dtype=float)
    if tau.shape[0] < 2:
        return np.zeros(0)
    return np.max(np.abs(np.diff(tau, axis=0)), axis=1)


def max_tau_jump(tau: np.ndarray) -> float | None:
    """The largest per-step change of ``tau`` (infinity norm) over the run."""
    j = tau_jumps(tau)
    return float(j.max()) if j.size else None


def actuator_summary(res: SimulationResult) -> dict:
    """The ``actuators`` entry of a run with real actuators.

    - ``saturation_fraction``: the fraction of steps in which at least one actuator command
      is at its limit (``per_actuator``: the fraction per actuator, thrusters first);
    - ``residual_rms``: RMS over the steps of ``|A u_command - tau|_2``, the part of the
      controller's ``tau`` the actuators could not deliver (N and N m mixed, as ``tau``);
      ``residual_max`` its largest value;
    - ``max_abs_u``: the largest ``|u_actual|`` of the thrusters (N) and of the joint motors
      (N m), and ``limits_respected``: every command and every delivered value within the
      plant's limits at every step.
    """
    meta = res.metadata.get("actuators", {})
    nt = int(meta.get("n_thrusters", 0))
    lower = np.array([-np.inf if x is None else x for x in meta.get("plant_lower", [])], dtype=float)
    upper = np.array([np.inf if x is None else x for x in meta.get("plant_upper", [])], dtype=float)
    u_c, u_a = res.u_command, res.u_actual
    assert u_c is not None and u_a is not None and res.allocation_residual is not None  # an actuated run
    at_limit = (u_c <= lower) | (u_c >= upper)
    r = np.linalg.norm(res.allocation_residual, axis=1)
    within = bool(np.all((u_c >= lower) & (u_c <= upper)) and np.all((u_a >= lower) & (u_a <= upper)))
    return {
        "saturation_fraction": float(np.mean(at_limit.any(axis=1))) if u_c.size else None,
        "saturation_fraction_per_actuator": np.mean(at_limit, axis=0).tolist(),
        "residual_rms": float(np.sqrt(np.mean(r**2))) if r.size else None,
        "residual_max": float(r.max()) if r.size else None,
        "max_abs_u": {
            "thrusters_N": float(np.abs(u_a[:, :nt]).max()) if nt and u_a.size else None,
            "joints_Nm": float(np.abs(u_a[:, nt:]).max()) if u_a.shape[1] > nt and u_a.size else None,
        },
        "limits": {"thrust_N": [float(lower[0]), float(upper[0])] if nt else None},
        "limits_respected": within,
        "max_applied_tau_jump": None if res.tau_applied is None else max_tau_jump(res.tau_applied),
    }


def transition_comparison(smooth: SimulationResult, hard: SimulationResult, window_s: float = 2.0) -> dict:
    """Smooth against hard rank transitions on the same case.

    ``max_tau_jump_near_transition``: the largest ``|tau_{k+1} - tau_k|_inf`` within
    ``window_s`` of the hard run's first ``m_2 < 6`` (the rank transition), for each, and
    their ratio (hard / smooth). ``m2_full_rms_ratio``: RMS errors of the smooth run over the
    hard run's ``m_2 = 6`` span divided by the hard run's (base and end-effector, position
    and attitude): the controllable directions' tracking cost of smoothing.
    """
    drop = np.flatnonzero(hard.tasks[1].rank < 6)
    out: dict = {"t_transition_hard": float(hard.t[drop[0]]) if drop.size else None}
    if drop.size:
        t0 = hard.t[drop[0]]
        jumps = {}
        for name, res in (("hard", hard), ("smooth", smooth)):
            j = tau_jumps(res.tau)
            near = np.abs(res.t[1:] - t0) <= window_s
            jumps[name] = float(j[near].max()) if near.any() else None
        out["window_s"] = window_s
        out["max_tau_jump_near_transition"] = jumps
        out["jump_ratio_hard_over_smooth"] = (
            jumps["hard"] / jumps["smooth"] if jumps["hard"] and jumps["smooth"] else None
        )
    span = hard.tasks[1].rank == 6
    n = min(span.size, smooth.t.size)
    span = span[:n]
    ratios = {}
    for i, name in ((0, "base"), (1, "end_effector")):
        eh, es = hard.tasks[i].error[:n][span], smooth.tasks[i].error[:n][span]
        rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731
        ratios[name] = {
            "position": rms(np.linalg.norm(es[:, :3], axis=1)) / rms(np.linalg.norm(eh[:, :3], axis=1)),
            "attitude": rms(attitude_angle(es[:, 3:])) / rms(attitude_angle(eh[:, 3:])),
        }
    out["m2_full_rms_ratio"] = ratios
    return out


# ------------------------------------------------------------------------- reproduce
def reproduce(
    out_dir,
    t_final: float = 60.0,
    dt: float = 0.01,
    backend: str = "auto",
    integrator: str = "euler",
    runs=("pd", "gsta", "pd_perfect", "gsta_perfect"),
    rank_threshold=STUDY_RANK_THRESHOLD,
    diagnostics_every: int = 10,
    figures: bool = True,
    jobs: int = 1,
    model_factory=None,
    controller_factory=None,
    verbose: bool = True,
    actuators: bool = False,
    rank_transition: str = "hard",
    transition_width=STUDY_TRANSITION_WIDTHS,
) -> dict:
    """Run the study and write ``summary.json``, the run files and the figures to ``out_dir``.

    ``jobs > 1`` runs the cases in parallel processes (not with custom factories).
    ``actuators`` adds the runs ``pd_actuated``, ``gsta_actuated`` (for the laws among
    ``runs``); ``rank_transition="smooth"`` runs everything with smooth rank transitions and
    adds ``pd_hard``, ``gsta_hard`` for comparison (module docstring). Returns the summary
    dict.
    """
    if rank_transition not in ("hard", "smooth"):
        raise ValueError(f"rank_transition: expected 'hard' or 'smooth', got {rank_transition!r}")
    runs = tuple(runs)
    laws = {RUNS[r][0] for r in runs if r in RUNS}
    if actuators:  # the actuated twin of every law in the selection
        runs += tuple(
            f"{law}_actuated" for law in ("pd", "gsta") if law in laws and f"{law}_actuated" not in runs
        )
    if rank_transition == "smooth":
        runs += tuple(f"{law}_hard" for law in ("pd", "gsta") if law in runs and f"{law}_hard" not in runs)
    os.makedirs(os.path.join(out_dir, "runs"), exist_ok=True)
    backend_name = resolve_backend(backend)[0] if model_factory is None else "custom"
    kwargs = dict(
        t_final=t_final,
        dt=dt,
        integrator=integrator,
        backend=backend,
        rank_threshold=rank_threshold,
        diagnostics_every=diagnostics_every,
        model_factory=model_factory,
        controller_factory=controller_factory,
    )
    if rank_transition != "hard":
        kwargs.update(rank_transition=rank_transition, transition_width=transition_width)
    known = {**RUNS, **ACTUATED_RUNS, **HARD_RUNS}
    for r in runs:
        if r not in known:
            raise ValueError(f"runs: unknown run {r!r}; expected some of {list(known)}")
    results = {}
    if jobs > 1 and model_factory is None and controller_factory is None:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            for run, res in ex.map(_run_named, [(r, kwargs) for r in runs]):
                results[run] = res
                if verbose:
                    print(f"  {run}: {res.status}, {res.metadata['wall_time_s']:.1f} s", flush=True)
    else:
        for r in runs:
            run, res = _run_named((r, kwargs))
            results[run] = res
            if verbose:
                print(f"  {run}: {res.status}, {res.metadata['wall_time_s']:.1f} s", flush=True)

    summary = {
        "description": "nominal-model task-priority OSC of the Eelume; plant perturbed (Table 1) "
        "unless the run name ends in _perfect",
        "t_final": t_final,
        "dt": dt,
        "integrator": integrator,
        "backend": backend_name,
        "rank_threshold": rank_threshold,
        "attitude_error_definition": "2*asin(|vec(q ⊗ q_d*)|), rad",
        "m2_full_definition": "samples where the end-effector task has m_2 = 6",
        "package_version": package_version(),
        "git_commit": git_commit(),
        "runs": {},
    }
    if actuators:
        summary["actuators"] = {
            "allocation": "min |A u - tau|^2 + regularization |u|^2 within the limits (BVLS)",
            "regularization": STUDY_ALLOCATION_REGULARIZATION,
            "thrust_limit_N": eelume.ASSUMED_LIMITS.thrust,
            "thruster_time_constant_s": eelume.ASSUMED_LIMITS.time_constant,
            "joint_effort_Nm": eelume.ASSUMED_LIMITS.joint_effort,
            "thruster_layout": "open_simulator",
        }
    if rank_transition != "hard":
        summary["rank_transition"] = rank_transition
        summary["transition_widths"] = list(np.broadcast_to(np.asarray(transition_width, float), (3,)))
    for run, res in results.items():
        res.save(os.path.join(out_dir, "runs", run))
        summary["runs"][run] = summarize(res)
        summary["runs"][run]["wall_time_s"] = res.metadata.get("wall_time_s")
    if rank_transition != "hard":
        summary["transition_comparison"] = {
            law: transition_comparison(results[law], results[f"{law}_hard"])
            for law in ("pd", "gsta")
            if law in results and f"{law}_hard" in results
        }
    # the two headline controllers, by their names in the brief
    for law in ("pd", "gsta"):
        if law in summary["runs"]:
            summary[law] = summary["runs"][law]
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(_jsonable(summary), f, indent=2)
    if figures:
        from . import plotting

        summary["figures"] = plotting.study_figures(results, out_dir)
    if verbose:
        print(format_summary(summary), flush=True)
    return summary


def format_summary(summary: dict) -> str:
    """A short human-readable table of the headline numbers."""
    lines = [
        "run            task          pos RMS/max (m)      att RMS/max (rad)    "
        "pos RMS m2=6   att RMS m2=6   t(m2<6)   base-force osc"
    ]
    for run, s in summary["runs"].items():
        osc = s["base_force_oscillation"]
        for task in ("base", "end_effector"):
            p, a = s[task]["position_m"], s[task]["attitude_rad"]

            def f(x):
                return "   -    " if x is None else f"{x:8.4f}"

            lines.append(
                f"{run:14s} {task:13s} {f(p['all']['rms'])} / {f(p['all']['max'])}  "
                f"{f(a['all']['rms'])} / {f(a['all']['max'])}  {f(p['m2_full']['rms'])}       "
                f"{f(a['m2_full']['rms'])}       "
                + (f"{s['t_m2_below_6']:6.2f}" if s["t_m2_below_6"] is not None else "  none")
                + (
                    f"   {osc['amplitude_N']:.3f} N @ {osc['frequency_hz']:.2f} Hz ({osc['largest_axis']})"
                    if task == "base" and osc["amplitude_N"] is not None
                    else ""
                )
            )
    return "\n".join(lines)
