"""A study's metrics, by task role and by ``rank == dim``: nothing assumes a task index or a
task dimension.

Per run (:func:`summarize`), with ``k`` the study's rank task (``metrics.rank_task``, by
default the ``end_effector`` task; ``m_k`` its rank, ``d`` its dimension):

- ``status``; ``t_m{k}_below_{d}`` the first time ``m_k < d`` (None if never); ``m{k}_min``;
  ``fraction_m{k}_full``;
- per task, under its role: for a pose task (``frame``) ``position_m`` and ``attitude_rad``,
  for a position task ``position_m``, for any other task ``error_norm``; each with ``rms``
  and ``max`` over ``all`` samples, over ``m{k}_full`` (the samples where the rank task has
  full rank), over ``full_rank`` (where this task has full rank) and over each named window of
  ``metrics.windows``; ``rms_per_coordinate_<span>`` of the error rows; ``t_rank_drop``,
  ``rank_min`` and ``fraction_full_rank`` of the task itself;
- ``base_force_oscillation`` of ``tau[0:3]`` (:func:`oscillation`) over
  ``[t_settle, t_end)``: ``t_end`` is ``metrics.oscillation_end`` if set, else 2 s
  (``before_drop``) before the rank task's first drop, else the end of the run;
- ``max_tau_jump``, ``max_joint_torque_Nm`` and, when the vehicle's actuators say so,
  ``joint_effort_limits_Nm``, ``max_thrust_N`` (a least-squares allocation of the base wrench
  when every thruster is on the root link) and ``thrust_limit_N``;
- ``actuators`` (:func:`actuator_summary`) for a run through real actuators.

:func:`transition_comparison` compares a smooth-transition run with its hard twin.
"""

from __future__ import annotations

import numpy as np

from ..quaternion import attitude_angle

__all__ = [
    "attitude_angle",
    "pose_error_norms",
    "rank_drop_time",
    "tracking_rms",
    "oscillation",
    "tau_jumps",
    "max_tau_jump",
    "actuator_summary",
    "summarize",
    "transition_comparison",
    "TaskInfo",
]


class TaskInfo:
    """What the metrics know of one task: its role, kind and dimension."""

    def __init__(self, role: str, kind: str, dim: int):
        self.role, self.kind, self.dim = role, kind, int(dim)

    def __repr__(self) -> str:
        return f"TaskInfo({self.role!r}, {self.kind!r}, {self.dim})"


def pose_error_norms(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a pose task's error rows ``e`` (K, 6): the position error ``|p - p_d|``
    (m) and the attitude error angle (rad, :func:`attitude_angle`)."""
    return np.linalg.norm(e[:, :3], axis=1), attitude_angle(e[:, 3:])


def rank_drop_time(t: np.ndarray, rank: np.ndarray, full: int = 6) -> float | None:
    """The first time ``rank`` is below ``full`` (None if never), rounded to 1e-9 s."""
    drop = np.flatnonzero(np.asarray(rank) < full)
    return round(float(t[drop[0]]), 9) if drop.size else None


def tracking_rms(e_base: np.ndarray, e_ee: np.ndarray, rank2: np.ndarray, full: int | None = None) -> dict:
    """The headline errors of a run with a base pose task and an end-effector task: the RMS
    of their position (and, for a pose task, attitude) errors over the samples where the
    end-effector task has full rank (``full``, by default its number of error columns).

    These are summary.json's ``runs.<run>.<role>.position_m.m2_full.rms`` (and attitude),
    under flat names; the robustness campaigns use them too.
    """
    full = e_ee.shape[1] if full is None else full
    mask = np.asarray(rank2) == full
    out = {}
    for name, e in (("base", e_base), ("end_effector", e_ee)):
        pos = np.linalg.norm(e[:, :3], axis=1)
        out[f"{name}_position_rms"] = _stats(pos[mask])["rms"]
        if e.shape[1] == 6:
            out[f"{name}_attitude_rms"] = _stats(attitude_angle(e[:, 3:])[mask])["rms"]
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


def actuator_summary(res) -> dict:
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
        "max_applied_tau_jump": max_tau_jump(res.tau_applied),
        "task_miss": _task_miss(res),
        "priority": meta.get("priority", "flat"),
        "command_stage": meta.get("command_stage", "hold"),
    }


def _task_miss(res):
    from ..actuated_variants import task_miss_summary

    return task_miss_summary(res)


def task_infos(res) -> list[TaskInfo]:
    """The tasks of a run from its metadata (``metadata["study"]["tasks"]``, written by the
    study engine), else by the recorded names and dimensions (kind guessed from dim 6/3)."""
    study = res.metadata.get("study") or {}
    specs = study.get("tasks")
    if specs and len(specs) == len(res.tasks):
        return [TaskInfo(s["role"], s["kind"], rec.dim) for s, rec in zip(specs, res.tasks)]
    out = []
    for i, rec in enumerate(res.tasks):
        kind = (
            "frame" if rec.dim == 6 and rec.name != "joints" else "joint" if rec.name == "joints" else "other"
        )
        out.append(TaskInfo(rec.name or f"task{i}", kind, rec.dim))
    return out


def _error_parts(info: TaskInfo, e: np.ndarray) -> dict[str, np.ndarray]:
    if info.kind == "frame" and e.shape[1] == 6:
        pos, att = pose_error_norms(e)
        return {"position_m": pos, "attitude_rad": att}
    if info.kind == "position":
        return {"position_m": np.linalg.norm(e, axis=1)}
    return {"error_norm": np.linalg.norm(e, axis=1)}


def summarize(
    res,
    tasks: list[TaskInfo] | None = None,
    rank_task: int | None = None,
    metrics: dict | None = None,
    estimate=None,
) -> dict:
    """The summary.json entry of one run (see the module docstring). ``tasks``,
    ``rank_task`` and ``metrics`` default to the run's study (its metadata); ``estimate`` is
    the controller's model (for the actuator limits and the thrust estimate)."""
    from .spec import DEFAULTS

    study = res.metadata.get("study") or {}
    tasks = tasks or task_infos(res)
    m = {**DEFAULTS["metrics"], **(metrics if metrics is not None else study.get("metrics") or {})}
    if rank_task is None:
        rank_task = res.metadata.get("rank_task_index", min(1, len(tasks) - 1))
    t_settle = float(m["t_settle"])
    before_drop = float(m["before_drop"])
    windows = m["windows"] or {}
    k = rank_task
    label = f"m{k + 1}"
    rk, dk = res.tasks[k].rank, res.tasks[k].dim
    full = rk == dk
    t_drop = rank_drop_time(res.t, rk, dk)
    out: dict = {
        "status": res.status,
        f"t_{label}_below_{dk}": t_drop,
        f"{label}_min": int(rk.min()) if rk.size else None,
        f"fraction_{label}_full": float(np.mean(full)) if rk.size else None,
    }
    spans = {"all": np.ones(res.t.size, dtype=bool), f"{label}_full": full}
    for wname, (a, b) in windows.items():
        spans[wname] = (res.t >= a) & (res.t < b)
    for i, info in enumerate(tasks):
        rec = res.tasks[i]
        e = rec.error
        own = rec.rank == rec.dim
        masks = {**spans, "full_rank": own}
        entry: dict = {}
        for part, x in _error_parts(info, e).items():
            entry[part] = {name: _stats(x[mask]) for name, mask in masks.items()}
        for name, mask in masks.items():
            entry[f"rms_per_coordinate_{name}"] = (
                np.sqrt(np.mean(e[mask] ** 2, axis=0)).tolist() if e.size and mask.any() else None
            )
        entry["t_rank_drop"] = rank_drop_time(res.t, rec.rank, rec.dim)
        entry["rank_min"] = int(rec.rank.min()) if rec.rank.size else None
        entry["fraction_full_rank"] = float(np.mean(own)) if rec.rank.size else None
        out[info.role] = entry
    # oscillation of the base forces tau[0:3], after the start transient and before the
    # approach to the rank loss (the forces grow in the last seconds before it)
    if m.get("oscillation_end") is not None:
        t_end = float(m["oscillation_end"])
    else:
        t_end = t_drop - before_drop if t_drop is not None else (res.t[-1] if res.t.size else 0.0)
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
    n_joints = res.tau.shape[1] - 6 if res.tau.ndim == 2 else 0
    if n_joints > 0:
        out["max_joint_torque_Nm"] = (
            np.abs(res.tau[:, 6:]).max(axis=0).tolist() if res.tau.size else [0.0] * n_joints
        )
    if estimate is not None:
        out.update(_actuator_capacity(res, estimate))
    if res.u_command is not None:
        out["actuators"] = actuator_summary(res)
    return out


def _actuator_capacity(res, model) -> dict:
    """Joint effort limits and, for thrusters all on the root link, the largest thrust of a
    least-squares allocation of the base wrench (the thruster matrix is then constant in the
    body frame) against the thrust limit."""
    out: dict = {}
    lo, hi = (np.asarray(a, dtype=float) for a in model.actuator_limits)
    nt = int(model.n_thrusters)
    if hi.size > nt and np.all(np.isfinite(hi[nt:])):
        out["joint_effort_limits_Nm"] = hi[nt:].tolist()
    d = model.to_dict()
    thrusters = d.get("thrusters") or []
    root = d["links"][0]["name"] if d.get("links") else None
    if nt and all(t.get("link") == root for t in thrusters) and res.xi.size:
        B = model.thruster_matrix(res.xi[0])[:6]
        u = res.tau[:, :6] @ np.linalg.pinv(B).T
        out["max_thrust_N"] = float(np.abs(u).max()) if u.size else None
        if np.all(np.isfinite(lo[:nt])):
            out["thrust_limit_N"] = float(-min(lo[:nt]))
    return out


def transition_comparison(
    smooth, hard, tasks: list[TaskInfo] | None = None, rank_task: int | None = None, window_s: float = 2.0
) -> dict:
    """Smooth against hard rank transitions on the same case.

    ``max_tau_jump_near_transition``: the largest ``|tau_{k+1} - tau_k|_inf`` within
    ``window_s`` of the hard run's first rank loss of the rank task, for each, and their
    ratio (hard / smooth). ``m2_full_rms_ratio`` (``m{k}``): RMS errors of the smooth run
    over the hard run's full-rank span divided by the hard run's, per task role (position and
    attitude of a pose task, position of a position task, the error norm otherwise): the
    controllable directions' tracking cost of smoothing.
    """
    tasks = tasks or task_infos(hard)
    k = hard.metadata.get("rank_task_index", min(1, len(tasks) - 1)) if rank_task is None else rank_task
    dk = hard.tasks[k].dim
    drop = np.flatnonzero(hard.tasks[k].rank < dk)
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
    span = hard.tasks[k].rank == dk
    n = min(span.size, smooth.t.size)
    span = span[:n]

    def rms(x):
        return float(np.sqrt(np.mean(x**2)))

    ratios = {}
    for i, info in enumerate(tasks):
        eh, es = hard.tasks[i].error[:n][span], smooth.tasks[i].error[:n][span]
        parts_h, parts_s = _error_parts(info, eh), _error_parts(info, es)
        names = {"position_m": "position", "attitude_rad": "attitude", "error_norm": "error_norm"}
        entry = {}
        for part in parts_h:
            den = rms(parts_h[part]) if parts_h[part].size else 0.0
            entry[names[part]] = rms(parts_s[part]) / den if den > 0.0 else None
        ratios[info.role] = entry
    out[f"m{k + 1}_full_rms_ratio"] = ratios
    return out
