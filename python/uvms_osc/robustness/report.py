"""What a campaign's table says: summary.json's statistics and robustness.png."""

from __future__ import annotations

import numpy as np

__all__ = ["summarize", "plot", "metrics_of"]

#: The percentiles of summary.json (and the figure's bands).
PERCENTILES = (10, 50, 90)


def metrics_of(df) -> list:
    """The metric columns of a campaign's table: those between ``status`` and
    ``max_abs_tau`` (:attr:`Study.columns <uvms_osc.robustness.Study.columns>`)."""
    cols = list(df.columns)
    return cols[cols.index("status") + 1 : cols.index("max_abs_tau")]


def summarize(df) -> dict:
    """Per scale and law: ``n``, ``n_ok``, ``fraction_not_ok`` and, for each RMS column, the
    median, 10th and 90th percentiles over the runs whose status is ``"ok"`` (None if none).

    A run that stopped (non-finite, or the controller failed) has no meaningful RMS; it is
    counted in ``fraction_not_ok`` instead, which is where a breakdown shows first.
    """
    out: dict = {}
    for scale in sorted(df["scale"].unique()):
        per_law = {}
        at = df[df["scale"] == scale]
        for law in list(dict.fromkeys(at["law"])):
            rows = at[at["law"] == law]
            ok = rows[rows["status"] == "ok"]
            entry: dict = {
                "n": int(len(rows)),
                "n_ok": int(len(ok)),
                "fraction_not_ok": float(1.0 - len(ok) / len(rows)) if len(rows) else None,
            }
            for m in (*metrics_of(df), "max_abs_tau"):
                x = ok[m].to_numpy(dtype=float)
                x = x[np.isfinite(x)]
                if x.size:
                    p10, p50, p90 = np.percentile(x, PERCENTILES)
                    entry[m] = {"median": float(p50), "p10": float(p10), "p90": float(p90)}
                else:
                    entry[m] = {"median": None, "p10": None, "p90": None}
            t = ok["t_rank_drop"].to_numpy(dtype=float)
            entry["fraction_rank_drop"] = float(np.mean(np.isfinite(t))) if t.size else None
            per_law[law] = entry
        out[repr(float(scale))] = per_law
    return out


def _title(metric: str) -> tuple:
    """``(what, unit)`` of a metric column: ``end_effector_position_rms`` -> ("end-effector
    position", "m")."""
    for suffix, what, unit in (
        ("_position_rms", "position", "m"),
        ("_attitude_rms", "attitude", "rad"),
        ("_error_rms", "error", ""),
    ):
        if metric.endswith(suffix):
            return f"{metric[: -len(suffix)].replace('_', '-')} {what}", unit
    return metric, ""


_COLORS = {"pd": "tab:red", "gsta": "tab:blue"}


def plot(summary: dict, path: str, title: str | None = None, rank_label: str = "m_2 = 6", xlabel=None) -> str:
    """robustness.png: each RMS error (over the samples where the rank task has full rank,
    ``rank_label``) against the scale of the model error, median lines and 10-90 % bands,
    one colour per law, log y-axis; one panel per metric column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scales = sorted(float(s) for s in summary)
    laws = list(dict.fromkeys(law for s in summary.values() for law in s))
    metrics = list(
        dict.fromkeys(
            m
            for s in summary.values()
            for entry in s.values()
            for m in entry
            if m.endswith("_rms") and isinstance(entry[m], dict)
        )
    )
    ncols = 2 if len(metrics) > 1 else 1
    nrows = max(1, -(-len(metrics) // ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(5 * ncols, 3.5 * nrows), sharex=True, squeeze=False)
    for ax in axes.flat[len(metrics) :]:
        ax.set_visible(False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, m in zip(axes.flat, metrics):
        for i, law in enumerate(laws):
            rows = [summary[repr(s)].get(law, {}).get(m, {}) for s in scales]
            med = np.array([r.get("median") if r.get("median") is not None else np.nan for r in rows], float)
            lo = np.array([r.get("p10") if r.get("p10") is not None else np.nan for r in rows], float)
            hi = np.array([r.get("p90") if r.get("p90") is not None else np.nan for r in rows], float)
            c = _COLORS.get(law, colors[(i + 2) % len(colors)])
            ax.fill_between(scales, lo, hi, color=c, alpha=0.2, linewidth=0)
            ax.plot(scales, med, "o-", color=c, label=f"{law.upper()} median, 10-90 %")
            for s, r in zip(scales, (summary[repr(s)].get(law, {}) for s in scales)):
                bad = r.get("fraction_not_ok")
                if bad:
                    ax.annotate(
                        f"{100 * bad:.1f}% not ok",
                        (s, np.nanmax(hi) if np.isfinite(hi).any() else 1),
                        color=c,
                        fontsize=7,
                        ha="center",
                    )
        name, unit = _title(m)
        ax.set_yscale("log")
        ax.set_title(f"{name} RMS while {rank_label}")
        ax.set_ylabel(unit)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel(xlabel or "scale of the model error (0: perfect model, 1: Table 1's ratios)")
    axes[0, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
