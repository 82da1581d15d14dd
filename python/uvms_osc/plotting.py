"""Figures of the study, in the spirit of the seed's Figs. 3-6, plus ranks and disturbances.

Every function takes :class:`~uvms_osc.simulation.SimulationResult` objects and a path,
writes one PNG and returns its path. Matplotlib runs headless (Agg).
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import quaternion as quat  # noqa: E402
from .animation import animate  # noqa: E402  (3-D playback; uvms_osc.plotting.animate)
from .diagnostics import PARTS  # noqa: E402

__all__ = [
    "animate",
    "plot_scenario_references",
    "plot_references",
    "plot_task_errors",
    "plot_forces",
    "plot_ranks",
    "plot_disturbances",
    "plot_error_norms",
    "plot_actuator_commands",
    "plot_tau_jumps",
    "study_figures",
]

_XYZ = ("x", "y", "z")
_LABELS = {
    "pd": "PD",
    "gsta": "GSTA",
    "pd_perfect": "PD, perfect model",
    "gsta_perfect": "GSTA, perfect model",
    "pd_actuated": "PD, through the thrusters",
    "gsta_actuated": "GSTA, through the thrusters",
    "pd_hard": "PD, hard rank threshold",
    "gsta_hard": "GSTA, hard rank threshold",
}


#: the task whose rank loss the figures shade (``study_figures(tasks=...)`` sets it per call)
_RANK_TASK = [1]


def _shade_rank_loss(ax, res, task=None):
    """Grey background where the task (default: the study's rank task) has lost rank."""
    task = _RANK_TASK[0] if task is None else task
    rank = res.tasks[task].rank
    full = res.tasks[task].dim
    lost = rank < full
    if not lost.any():
        return
    t = res.t
    edges = np.flatnonzero(np.diff(np.concatenate(([0], lost.astype(int), [0]))))
    for a, b in zip(edges[::2], edges[1::2]):
        ax.axvspan(t[a], t[min(b, t.size - 1)], color="0.85", lw=0, zorder=0)


def _rpy(q_rows):
    return np.unwrap(np.array([quat.to_rpy(q) for q in q_rows]), axis=0)


def _save(fig, path, dpi=110):
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_references(
    res,
    path,
    others=None,
    reach=None,
    reach_distances=None,
    reach_label="base origin",
    tasks=(0, 1),
    labels=("base", "end-effector"),
):
    """Fig. 3: desired base and end-effector trajectories; the distance between them.

    ``reach_distances`` (run name -> (K,) array) replaces the base-origin distances by
    distances from another point (e.g. a shoulder axis), labelled ``reach_label``. ``tasks``:
    the indices of the two tasks to draw (a base and an end-effector task), ``labels`` their
    names; ``reach=None`` draws no reach line.
    """
    i_base, i_ee = tasks
    base, ee = res.tasks[i_base], res.tasks[i_ee]
    t = res.t
    fig, axs = plt.subplots(3, 2, figsize=(11, 9), sharex=False)
    for col, (rec, title) in enumerate(((base, labels[0]), (ee, labels[1]))):
        ax = axs[0, col]
        for j in range(3):
            ax.plot(t, rec.reference[:, j], label=_XYZ[j])
        ax.set_title(f"desired {title} position")
        ax.set_ylabel("m")
        ax.legend(loc="best", fontsize=8)
        ax = axs[1, col]
        if rec.reference.shape[1] < 7:  # a position task has no attitude
            ax.text(0.5, 0.5, "position task: no attitude", ha="center", va="center", transform=ax.transAxes)
            ax.set_title(f"desired {title} attitude")
            continue
        rpy = _rpy(rec.reference[:, 3:7])
        for j, lab in enumerate(("roll", "pitch", "yaw")):
            ax.plot(t, rpy[:, j], label=lab)
        ax.set_title(f"desired {title} attitude (Z-Y-X angles)")
        ax.set_ylabel("rad")
        ax.set_xlabel("t (s)")
        ax.legend(loc="best", fontsize=8)
    ax = axs[2, 0]
    ax.plot(base.reference[:, 0], base.reference[:, 1], label=f"{labels[0]} (desired)")
    ax.plot(ee.reference[:, 0], ee.reference[:, 1], label=f"{labels[1]} (desired)")
    ax.set_xlabel("x (m, north)")
    ax.set_ylabel("y (m, east)")
    ax.set_title("top view")
    ax.axis("equal")
    ax.legend(fontsize=8)
    ax = axs[2, 1]
    if reach_distances is None:
        dist_ref = np.linalg.norm(ee.reference[:, :3] - base.reference[:, :3], axis=1)
        ax.plot(t, dist_ref, "k", label="desired")
    for name, r in (others or {}).items():
        if reach_distances is not None:
            d = reach_distances[name]
        else:
            d = np.linalg.norm(r.tasks[i_ee].value[:, :3] - r.tasks[i_base].value[:, :3], axis=1)
        ax.plot(r.t, d, label=f"actual, {_LABELS.get(name, name)}", lw=1)
    if reach is not None:
        ax.axhline(reach, color="r", ls="--", lw=1, label=f"reach {reach:.2f} m")
    ax.set_title(f"distance {reach_label} - {labels[1]}")
    ax.set_ylabel("m")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_scenario_references(scenario, path, dt: float = 0.05, reach=None):
    """The desired base and end-effector trajectories of a scenario (no simulation needed):
    positions, attitudes, speeds, and the distance between them against the reach."""
    t = np.arange(0.0, scenario.t_final + 0.5 * dt, dt)
    rb = [scenario.references[0](tk) for tk in t]
    re = [scenario.references[1](tk) for tk in t]
    fig, axs = plt.subplots(2, 3, figsize=(14, 6.5))
    for row, (refs, title) in enumerate(((rb, "base"), (re, "end-effector"))):
        p = np.array([r.position for r in refs])
        rpy = _rpy([r.quaternion for r in refs])
        for j in range(3):
            axs[row, 0].plot(t, p[:, j], label=_XYZ[j])
        axs[row, 0].set_title(f"desired {title} position (inertial, NED)", fontsize=9)
        axs[row, 0].set_ylabel("m")
        for j, lab in enumerate(("roll", "pitch", "yaw")):
            axs[row, 1].plot(t, rpy[:, j], label=lab)
        axs[row, 1].set_title(f"desired {title} attitude (Z-Y-X angles)", fontsize=9)
        axs[row, 1].set_ylabel("rad")
        axs[1, 2].plot(t, [np.linalg.norm(r.velocity) for r in refs], label=title)
        axs[row, 0].legend(fontsize=8)
        axs[row, 1].legend(fontsize=8)
    d = np.linalg.norm(np.array([r.position for r in re]) - np.array([r.position for r in rb]), axis=1)
    axs[0, 2].plot(t, d, "k", label="|p_ee,d - p_base,d|")
    if reach is not None:
        axs[0, 2].axhline(reach, color="r", ls="--", lw=1, label=f"straight reach {reach:.2f} m")
    axs[0, 2].set_title("desired distance base origin - end-effector", fontsize=9)
    axs[0, 2].set_ylabel("m")
    axs[0, 2].legend(fontsize=8)
    axs[1, 2].set_title("desired speed |p_dot|", fontsize=9)
    axs[1, 2].set_ylabel("m/s")
    axs[1, 2].legend(fontsize=8)
    for ax in axs.flat:
        ax.grid(alpha=0.3)
    for ax in axs[1]:
        ax.set_xlabel("t (s)")
    return _save(fig, path)


def plot_task_errors(results: dict, task: int, path, title: str):
    """Figs. 4/5: position and attitude errors of one pose task, one column per run."""
    names = list(results)
    fig, axs = plt.subplots(2, len(names), figsize=(5.5 * len(names), 6.5), sharex=True, squeeze=False)
    for c, name in enumerate(names):
        res = results[name]
        e = res.tasks[task].error
        for r, (sl, unit, lab) in enumerate(
            ((slice(0, 3), "m", "position error"), (slice(3, 6), "-", "attitude error vec(q ⊗ q_d*)"))
        ):
            ax = axs[r, c]
            _shade_rank_loss(ax, res)
            if e[:, sl].shape[1] == 0:  # a position task: no attitude rows
                ax.text(
                    0.5, 0.5, "position task: no attitude", ha="center", va="center", transform=ax.transAxes
                )
                continue
            for j in range(3):
                ax.plot(res.t, e[:, sl][:, j], label=_XYZ[j], lw=1)
            ax.set_title(f"{title}: {lab}, {_LABELS.get(name, name)}", fontsize=9)
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
        axs[1, c].set_xlabel(f"t (s)  (grey: m_{_RANK_TASK[0] + 1} < {res.tasks[_RANK_TASK[0]].dim})")
    # same y-limits across runs, row by row
    for r in range(2):
        lo = min(ax.get_ylim()[0] for ax in axs[r])
        hi = max(ax.get_ylim()[1] for ax in axs[r])
        for ax in axs[r]:
            ax.set_ylim(lo, hi)
    return _save(fig, path)


def plot_forces(results: dict, path):
    """Fig. 6: base control forces and moments ``tau[0:6]`` (base frame), one row per run."""
    names = list(results)
    fig, axs = plt.subplots(len(names), 2, figsize=(11, 3.2 * len(names)), sharex=True, squeeze=False)
    for r, name in enumerate(names):
        res = results[name]
        for c, (sl, lab, unit) in enumerate(((slice(0, 3), "force", "N"), (slice(3, 6), "moment", "N m"))):
            ax = axs[r, c]
            _shade_rank_loss(ax, res)
            for j in range(3):
                ax.plot(res.t, res.tau[:, sl][:, j], label=_XYZ[j], lw=0.8)
            ax.set_title(f"base control {lab}, {_LABELS.get(name, name)}", fontsize=9)
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
            # robust limits: the rank transition spikes would hide the rest
            y = res.tau[:, sl]
            if y.size:
                lo, hi = np.percentile(y, [0.5, 99.5])
                pad = 0.2 * (hi - lo + 1e-9)
                ax.set_ylim(lo - pad, hi + pad)
    for ax in axs[-1]:
        ax.set_xlabel(
            f"t (s)  (grey: m_{_RANK_TASK[0] + 1} < {res.tasks[_RANK_TASK[0]].dim}; "
            "y-limits clip the 0.5 % extremes)"
        )
    return _save(fig, path)


def plot_ranks(results: dict, path):
    """``m_i`` over time for every run."""
    names = list(results)
    fig, axs = plt.subplots(len(names), 1, figsize=(9, 2.2 * len(names)), sharex=True, squeeze=False)
    for r, name in enumerate(names):
        res = results[name]
        ax = axs[r, 0]
        for i, rec in enumerate(res.tasks):
            ax.step(res.t, rec.rank, where="post", label=f"m_{i + 1} ({rec.name})")
        ax.set_title(_LABELS.get(name, name), fontsize=9)
        ax.set_ylabel("m_i")
        ax.legend(fontsize=8, loc="center left")
        ax.grid(alpha=0.3)
    axs[-1, 0].set_xlabel("t (s)")
    return _save(fig, path)


def plot_disturbances(results: dict, path):
    """Norms of the four parts of ``d_i`` (eq. 22) and of ``Lambda_tilde_i - I``."""
    names = [n for n in results if results[n].tasks[0].diagnostics]
    if not names:
        return None
    fig, axs = plt.subplots(2, len(names), figsize=(5.5 * len(names), 6.5), sharex=True, squeeze=False)
    for c, name in enumerate(names):
        res = results[name]
        for r, (task, title) in enumerate(((0, "base"), (1, "end-effector"))):
            d = res.tasks[task].diagnostics
            ax = axs[r, c]
            _shade_rank_loss(ax, res)
            for part in PARTS:
                y = np.linalg.norm(d[part], axis=1)
                if not np.any(y > 0.0):  # e.g. no task above the first: no top-down part
                    continue
                ax.semilogy(d["t"], y + 1e-16, label=part.replace("_", " "), lw=1)
            dim = d["Lambda_tilde"].shape[1]
            dev = np.linalg.norm(d["Lambda_tilde"] - np.eye(dim), ord=2, axis=(1, 2))
            ax.semilogy(d["t"], dev + 1e-16, "k--", lw=1, label="|Lambda~ - I| (-)")
            ax.set_title(f"{title}: |d_i| parts, {_LABELS.get(name, name)}", fontsize=9)
            ax.set_ylabel("m/s^2, rad/s^2")
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7, loc="best")
        axs[1, c].set_xlabel("t (s)")
    return _save(fig, path)


def plot_error_norms(results: dict, path):
    """Position and attitude error norms of both pose tasks, all runs on one axis each."""
    fig, axs = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    for c, (task, title) in enumerate(((0, "base"), (1, "end-effector"))):
        for name, res in results.items():
            e = res.tasks[task].error
            axs[0, c].semilogy(
                res.t, np.linalg.norm(e[:, :3], axis=1) + 1e-12, label=_LABELS.get(name, name), lw=1
            )
            if e.shape[1] >= 6:  # pose tasks only
                axs[1, c].semilogy(
                    res.t, quat.attitude_angle(e[:, 3:]) + 1e-12, label=_LABELS.get(name, name), lw=1
                )
        axs[0, c].set_title(f"{title}: |position error| (m)", fontsize=9)
        axs[1, c].set_title(f"{title}: attitude error angle (rad)", fontsize=9)
        for ax in axs[:, c]:
            ax.grid(alpha=0.3, which="both")
            if ax.get_lines():
                ax.legend(fontsize=8)
            else:
                ax.text(
                    0.5, 0.5, "position task: no attitude", ha="center", va="center", transform=ax.transAxes
                )
        axs[1, c].set_xlabel("t (s)")
    return _save(fig, path)


def plot_actuator_commands(results: dict, path):
    """Thruster forces and joint torques of the actuated runs against their limits: the
    allocator's commands (thin) and what the lagged actuators delivered (thick), one row of
    thrusters and one of joint motors per run."""
    names = [n for n, r in results.items() if r.u_command is not None]
    if not names:
        return None
    fig, axs = plt.subplots(len(names), 2, figsize=(12, 3.4 * len(names)), sharex=True, squeeze=False)
    for r, name in enumerate(names):
        res = results[name]
        meta = res.metadata.get("actuators", {})
        nt = int(meta.get("n_thrusters", 0))
        upper = [np.inf if x is None else x for x in meta.get("plant_upper", [])]
        lower = [-np.inf if x is None else x for x in meta.get("plant_lower", [])]
        for c, (sl, lab, unit) in enumerate(
            ((slice(0, nt), "thrusters", "N"), (slice(nt, res.u_command.shape[1]), "joint motors", "N m"))
        ):
            ax = axs[r, c]
            _shade_rank_loss(ax, res)
            cols = range(res.u_command.shape[1])[sl]
            for j in cols:
                line = ax.plot(res.t, res.u_actual[:, j], lw=1.0, label=f"{j - sl.start + 1}")[0]
                ax.plot(res.t, res.u_command[:, j], lw=0.4, color=line.get_color(), alpha=0.6)
            lims = {v for j in cols for v in (lower[j], upper[j]) if np.isfinite(v)} if upper else set()
            for v in lims:
                ax.axhline(v, color="k", ls="--", lw=0.8)
            sat = (
                np.mean(
                    np.any(
                        (res.u_command[:, sl] <= np.array(lower)[sl])
                        | (res.u_command[:, sl] >= np.array(upper)[sl]),
                        axis=1,
                    )
                )
                if upper
                else 0.0
            )
            ax.set_title(
                f"{lab}, {_LABELS.get(name, name)}: saturated {100 * sat:.0f} % of the steps", fontsize=9
            )
            ax.set_ylabel(unit)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=8, loc="lower left")
    for ax in axs[-1]:
        ax.set_xlabel("t (s)  (thick: delivered; thin: commanded; dashed: limits; grey: rank lost)")
    return _save(fig, path)


def plot_tau_jumps(results: dict, path):
    """``|tau_{k+1} - tau_k|_inf`` per step, hard against smooth rank transitions (the runs
    ``<law>_hard`` and ``<law>``), on a log scale, with the hard run's rank-loss span shaded."""
    pairs = [(law, f"{law}_hard") for law in ("gsta", "pd") if law in results and f"{law}_hard" in results]
    if not pairs:
        return None
    fig, axs = plt.subplots(len(pairs), 1, figsize=(10, 3.2 * len(pairs)), sharex=True, squeeze=False)
    for r, (smooth, hard) in enumerate(pairs):
        ax = axs[r, 0]
        _shade_rank_loss(ax, results[hard])
        for name, lw in ((hard, 0.9), (smooth, 0.9)):
            res = results[name]
            j = np.max(np.abs(np.diff(res.tau, axis=0)), axis=1)
            lab = "hard" if name == hard else "smooth"
            ax.semilogy(res.t[1:], j + 1e-9, lw=lw, label=f"{lab} (max {j.max():.1f})")
        ax.set_title(f"per-step torque jump, {_LABELS.get(smooth, smooth).split(',')[0]}", fontsize=9)
        ax.set_ylabel("|Δτ|∞ (N, N m)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axs[-1, 0].set_xlabel("t (s)  (grey: the rank task's rank lost in the hard run)")
    return _save(fig, path)


def study_figures(
    results: dict,
    out_dir: str,
    reach=None,
    reach_distances=None,
    reach_label="base origin",
    tasks=(0, 1),
    labels=("base", "end-effector"),
) -> list:
    """All study figures for a dict ``run name -> SimulationResult``; returns the paths.

    ``reach``, ``reach_distances``, ``reach_label``, ``tasks``, ``labels``: see
    :func:`plot_references`; the second of ``tasks`` is the rank task whose rank loss is
    shaded. The study engine passes its study's (``uvms_osc.studies.engine.study_figures``).
    """
    _RANK_TASK[0] = int(tasks[1])
    try:
        return _study_figures(results, out_dir, reach, reach_distances, reach_label, tasks, labels)
    finally:
        _RANK_TASK[0] = 1


def _study_figures(results, out_dir, reach, reach_distances, reach_label, tasks, labels) -> list:
    paths = []
    main = {k: results[k] for k in ("pd", "gsta") if k in results} or dict(results)
    first = next(iter(main.values()))
    paths.append(
        plot_references(
            first,
            os.path.join(out_dir, "fig3_references.png"),
            others=main,
            reach=reach,
            reach_distances=reach_distances,
            reach_label=reach_label,
            tasks=tasks,
            labels=labels,
        )
    )
    paths.append(plot_task_errors(main, tasks[0], os.path.join(out_dir, "fig4_base_errors.png"), labels[0]))
    paths.append(
        plot_task_errors(main, tasks[1], os.path.join(out_dir, "fig5_end_effector_errors.png"), labels[1])
    )
    paths.append(
        plot_forces(
            {k: main[k] for k in ("gsta", "pd") if k in main} or main,
            os.path.join(out_dir, "fig6_forces.png"),
        )
    )
    paths.append(plot_ranks(results, os.path.join(out_dir, "ranks.png")))
    p = plot_disturbances(main, os.path.join(out_dir, "disturbances.png"))
    if p:
        paths.append(p)
    paths.append(plot_error_norms(results, os.path.join(out_dir, "error_norms.png")))
    for p in (
        plot_actuator_commands(results, os.path.join(out_dir, "actuators.png")),
        plot_tau_jumps(results, os.path.join(out_dir, "tau_jumps.png")),
    ):
        if p:
            paths.append(p)
    return paths
