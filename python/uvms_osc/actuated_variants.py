"""The actuated study's variants: how the allocation and the command stage meet the limits.

Every variant runs the study's controller on the perturbed plant through the thrusters
(limits, first-order lag). They differ in two settings:

- the allocation's ``priority`` (:class:`~uvms_osc.ThrusterAllocator`): ``"flat"`` (one
  bounded least squares over ``tau``) or ``"tasks"`` (lexicographic in the tasks' acceleration
  misses, docs/design.md "Prioritized allocation");
- the ``command_stage`` (:data:`uvms_osc.actuators.COMMAND_STAGES`): ``"hold"`` (command the
  allocation) or :data:`LAG_AWARE_STAGE` (allocate within the thrust the lag can deliver
  this step and command through the lag's exact inverse).

:data:`VARIANTS` names them by a suffix of the law: ``gsta_actuated`` (flat, hold: the
original actuated run), ``gsta_actuated_prioritized``, ``gsta_actuated_lag_aware`` and
``gsta_actuated_prioritized_lag_aware``; the same for ``pd``. With ``faults`` every variant
runs with those thruster faults (the allocator told or not).

They plug into the study engine (:mod:`uvms_osc.studies.engine`) as run variants
(:func:`register_variants`, called when the engine loads: ``--actuators`` then adds them to
every study whose vehicle has thrusters); the faults come from ``RunOptions.faults``
(``uvms-osc reproduce --actuators --fault 3@20``). :func:`comparison_table` (the
``actuated_comparison`` of a summary), :func:`format_table`, :func:`task_miss_summary` and
:func:`figures` are plain functions of run results.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = [
    "LAG_AWARE_STAGE",
    "VARIANTS",
    "variant_runs",
    "variant_settings",
    "register_variants",
    "task_miss_summary",
    "comparison_table",
    "format_table",
    "figures",
]

#: The command stage of the ``*_lag_aware`` variants (measured against ``"lag_inverse"`` in
#: docs/study.md: allocating within the lag-reachable thrust tracks better on every task).
LAG_AWARE_STAGE = "lag_allocate"

#: suffix -> (allocation priority, command stage)
VARIANTS = {
    "actuated": ("flat", "hold"),
    "actuated_prioritized": ("tasks", "hold"),
    "actuated_lag_aware": ("flat", LAG_AWARE_STAGE),
    "actuated_prioritized_lag_aware": ("tasks", LAG_AWARE_STAGE),
}


def variant_runs(laws=("pd", "gsta")) -> dict:
    """Run name -> ``(law, priority, command_stage)`` for every variant of every law."""
    return {f"{law}_{suffix}": (law, *setting) for law in laws for suffix, setting in VARIANTS.items()}


def variant_settings(run: str, faults=(), tell_allocator: bool = True) -> tuple[str, dict] | None:
    """``(law, keyword arguments of uvms_osc.study.run_study_case)`` of a variant run name,
    or None if ``run`` is not one."""
    for law in ("pd", "gsta"):
        for suffix, (priority, stage) in VARIANTS.items():
            if run == f"{law}_{suffix}":
                actuation: dict = {"command_stage": stage}
                if faults:
                    actuation.update(faults=list(faults), tell_allocator=tell_allocator)
                return law, {"actuators": True, "priority": priority, "actuation": actuation}
    return None


def register_variants() -> None:
    """Register ``_actuated_prioritized``, ``_actuated_lag_aware`` and
    ``_actuated_prioritized_lag_aware`` as study-engine variants added by ``--actuators``."""
    from .studies.engine import VARIANTS as ENGINE_VARIANTS
    from .studies.engine import Variant, register_variant

    for suffix, (priority, stage) in VARIANTS.items():
        if suffix == "actuated" or f"_{suffix}" in ENGINE_VARIANTS:
            continue
        loop = {} if stage == "hold" else {"command_stage": stage}
        register_variant(
            f"_{suffix}",
            Variant(actuated=True, allocator={"priority": priority}, loop=loop, added_by="actuators"),
        )


def task_miss_summary(res) -> dict | None:
    """Per task: RMS and max of the allocation's acceleration miss ``|J_i M^-1 (A u - tau)|``
    (``res.allocation_miss``), over the run."""
    miss = getattr(res, "allocation_miss", None)
    if miss is None or miss.size == 0:
        return None
    names = [t.name for t in res.tasks]
    return {
        name: {"rms": float(np.sqrt(np.nanmean(miss[:, i] ** 2))), "max": float(np.nanmax(miss[:, i]))}
        for i, name in enumerate(names)
    }


def comparison_table(runs: dict) -> dict:
    """Run name -> headline numbers, for the actuated runs of a study summary's ``runs``: per
    pose task (by its role, e.g. ``base``, ``end_effector``) the position (m) and attitude
    (rad) RMS over the run, then the base-force oscillation amplitude (N) and frequency, the
    saturation fraction, whether the limits held, and each task's acceleration-miss RMS."""
    out = {}
    for name, s in runs.items():
        if not isinstance(s, dict) or "actuators" not in s:
            continue
        row: dict = {}
        for role, entry in s.items():
            if isinstance(entry, dict) and "position_m" in entry:  # a pose or a position task
                row[f"{role}_position_rms_m"] = entry["position_m"]["all"]["rms"]
                if "attitude_rad" in entry:
                    row[f"{role}_attitude_rms_rad"] = entry["attitude_rad"]["all"]["rms"]
        osc = s.get("base_force_oscillation", {})
        row["base_force_oscillation_N"] = osc.get("amplitude_N")
        row["base_force_oscillation_hz"] = osc.get("frequency_hz")
        row["saturation_fraction"] = s["actuators"]["saturation_fraction"]
        row["limits_respected"] = s["actuators"]["limits_respected"]
        row["status"] = s.get("status")
        for role, m in (s["actuators"].get("task_miss") or {}).items():
            row[f"{role}_miss_rms"] = m["rms"]
        out[name] = row
    return out


def format_table(table: dict, time_constant_s=None) -> str:
    """The comparison table as text, one line a run (RMS errors, oscillation, saturation),
    then whether the limits held and the run's status when it did not finish (its numbers
    then cover a diverging run). ``time_constant_s``: the thrusters' lag (the summary's
    ``actuators.thruster_time_constant_s``); without one (None or 0) a last line says that
    the lag-aware stage has nothing to invert, so each ``*_lag_aware`` run is its hold run."""
    if not table:
        return ""
    keys: list = []
    for r in table.values():
        keys += [k for k in r if k.endswith(("_rms_m", "_rms_rad")) and k not in keys]
    keys += ["base_force_oscillation_N", "saturation_fraction"]
    lines = [f"{'run':36s} " + " ".join(f"{k[:14]:>14s}" for k in keys) + " limits"]
    for name, r in table.items():
        cells = [f"{r[k]:14.4g}" if isinstance(r.get(k), float) else f"{'-':>14s}" for k in keys]
        end = " ok" if r["limits_respected"] else " VIOLATED"
        if r.get("status") not in (None, "ok"):
            end += f"  [{r['status']}]"
        lines.append(f"{name:36s} " + " ".join(cells) + end)
    if not time_constant_s and any(name.endswith("_lag_aware") for name in table):
        lines.append("(the thrusters have no lag: each *_lag_aware run is its hold run)")
    return "\n".join(lines)


def figures(results: dict, out_dir: str, base: int = 0) -> list:
    """The variants' figures (matplotlib, Agg): ``actuated_thrusts.png`` (each variant's
    delivered thrusts against the limits), ``actuated_task_miss.png`` (each task's
    acceleration miss over time per variant) and ``actuated_base_attitude.png`` (the base
    attitude error per variant). ``results``: run name -> SimulationResult; runs without
    actuators are skipped. Returns the paths written."""
    runs = {k: r for k, r in results.items() if r.u_actual is not None}
    if not runs:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .studies.metrics import pose_error_norms

    paths = []
    n = len(runs)
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.8 * n + 1), sharex=True, squeeze=False)
    for ax, (name, r) in zip(axes[:, 0], runs.items()):
        nt = int(r.metadata.get("actuators", {}).get("n_thrusters", r.u_actual.shape[1]))
        ax.plot(r.t, r.u_actual[:, :nt], lw=0.6)
        hi = r.metadata.get("actuators", {}).get("plant_upper", [None])[0]
        if hi is not None:
            ax.axhline(hi, color="k", ls="--", lw=0.8)
            ax.axhline(-hi, color="k", ls="--", lw=0.8)
        ax.set_ylabel("N")
        ax.set_title(f"{name}: delivered thrusts against the limits", fontsize=9)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    p = os.path.join(out_dir, "actuated_thrusts.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    with_miss = {k: r for k, r in runs.items() if r.allocation_miss is not None}
    if with_miss:
        ntask = next(iter(with_miss.values())).allocation_miss.shape[1]
        fig, axes = plt.subplots(ntask, 1, figsize=(10, 2.2 * ntask + 1), sharex=True, squeeze=False)
        for i in range(ntask):
            ax = axes[i, 0]
            for name, r in with_miss.items():
                ax.semilogy(r.t, np.maximum(r.allocation_miss[:, i], 1e-12), lw=0.7, label=name)
            ax.set_ylabel(f"|miss| task {i + 1}")
            ax.set_ylim(1e-6, None)
        axes[0, 0].legend(fontsize=7, ncol=2)
        axes[0, 0].set_title("acceleration miss |J_i M^-1 (A u - tau)| of the allocation", fontsize=9)
        axes[-1, 0].set_xlabel("t (s)")
        fig.tight_layout()
        p = os.path.join(out_dir, "actuated_task_miss.png")
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)

    fig, ax = plt.subplots(figsize=(10, 3.5))
    for name, r in runs.items():
        _, att = pose_error_norms(r.tasks[base].error)
        ax.plot(r.t, att, lw=0.8, label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("base attitude error (rad)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    p = os.path.join(out_dir, "actuated_base_attitude.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
