"""Command line.

- ``uvms-osc reproduce --out DIR [--scenario eelume|bluerov2-alpha] [--t-final T]
  [--backend rust|reference|auto] [--animate] [--actuators] [--rank-transition hard|smooth]``:
  a study, its summary.json, runs, figures (the last two flags: the Eelume study only).
- ``uvms-osc animate RUN --out FILE.gif|FILE.mp4 [--fps 25] [--every K]``: 3-D playback of a
  saved run (``RUN`` is the prefix of ``RUN.npz``/``RUN.json``, e.g. ``DIR/runs/gsta``).
- ``uvms-osc robustness --cases N --scales S... --out DIR [...]``: a robustness campaign
  (:mod:`uvms_osc.robustness`), writing ``cases.csv``, ``summary.json`` and
  ``robustness.png``.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uvms-osc", description="Task-priority OSC of UVMSs with model errors")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser(
        "reproduce",
        help="run a study (default: the seed's Eelume study; PD vs GSTA, perfect model) and write "
        "summary.json, the time series and the figures",
    )
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument(
        "--scenario",
        choices=SCENARIOS,
        default="eelume",
        help="eelume (the seed's study, default) or bluerov2-alpha (docs/bluerov2_alpha.md)",
    )
    r.add_argument(
        "--t-final", type=float, default=None, help="simulated time, s (default: the scenario's: 60, 50)"
    )
    r.add_argument(
        "--dt", type=float, default=None, help="step, s (default: the scenario's: 0.01 the paper's, 0.002)"
    )
    r.add_argument(
        "--backend",
        choices=("rust", "reference", "auto"),
        default="auto",
        help="model/controller implementation (auto = rust, the compiled core)",
    )
    r.add_argument("--integrator", choices=("euler", "rk4", "euler_exp", "implicit"), default="euler")
    r.add_argument(
        "--runs",
        default="pd,gsta,pd_perfect,gsta_perfect",
        help="comma-separated subset of pd,gsta,pd_perfect,gsta_perfect",
    )
    r.add_argument(
        "--rank-threshold",
        type=float,
        default=None,
        help="eigenvalue threshold eps_i of Phi_i (default: the study's)",
    )
    r.add_argument(
        "--diagnostics-every",
        type=int,
        default=None,
        help="record the eq. (22) decomposition every N steps (0: off; default 10, or 50 for bluerov2-alpha)",
    )
    r.add_argument(
        "--actuators",
        action="store_true",
        help="add the runs pd_actuated and gsta_actuated: tau through the thruster allocator "
        "(the vehicle's thrust and joint-effort limits) and the thruster lag",
    )
    r.add_argument(
        "--rank-transition",
        choices=("hard", "smooth"),
        default="hard",
        help="hard: the paper's eigenvalue threshold (default); smooth: a C1 blend of each "
        "eigen-direction (adds pd_hard and gsta_hard for comparison)",
    )
    r.add_argument("--jobs", type=int, default=1, help="parallel processes for the runs (eelume)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    r.add_argument("--animate", action="store_true", help="also write pd.gif and gsta.gif (3-D playback)")
    a = sub.add_parser("animate", help="3-D playback of a saved run as GIF or MP4")
    a.add_argument("run", help="prefix of a saved run (RUN.npz, RUN.json), e.g. DIR/runs/gsta")
    a.add_argument("--out", required=True, help="output file, .gif (Pillow) or .mp4 (imageio-ffmpeg)")
    a.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    a.add_argument("--every", type=int, default=None, help="every K-th sample is a frame (default: 0.2 s)")
    a.add_argument(
        "--vehicle",
        choices=("auto",) + SCENARIOS,
        default="auto",
        help="the run's vehicle (default: from the run's metadata)",
    )

    b = sub.add_parser(
        "robustness",
        help="run PD and GSTA on many random perturbed plants per scale of the model error and "
        "write cases.csv, summary.json and robustness.png",
    )
    b.add_argument("--out", required=True, help="output directory")
    b.add_argument("--cases", type=int, required=True, help="random plants per scale")
    b.add_argument(
        "--scales",
        type=float,
        nargs="+",
        required=True,
        help="scales of the model error (0: perfect model, 1: Table 1's ratios)",
    )
    b.add_argument("--laws", nargs="+", default=["pd", "gsta"], choices=("pd", "gsta"))
    b.add_argument(
        "--family",
        nargs="+",
        default=["table1"],
        help="plant families, applied in order: table1 (default), restoring, current, generic",
    )
    b.add_argument("--t-final", type=float, default=60.0, help="simulated time per run, s (default 60)")
    b.add_argument("--dt", type=float, default=0.01, help="step, s (default 0.01)")
    b.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    b.add_argument(
        "--scheduler",
        default="threads",
        help="threads (native rayon threads, default), dask (a local Dask cluster) or tcp://HOST:PORT",
    )
    b.add_argument(
        "--workers",
        type=int,
        default=None,
        help="threads (threads) or worker processes (dask); default: all cores",
    )
    b.add_argument("--chunk-size", type=int, default=None, help="runs per task (default 8)")
    b.add_argument(
        "--keep",
        nargs=3,
        action="append",
        metavar=("SCALE", "CASE", "LAW"),
        default=None,
        help="also save this run in full under DIR/runs/ (repeatable)",
    )
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--no-figures", action="store_true", help="skip robustness.png")
    return p


SCENARIOS = ("eelume", "bluerov2-alpha")


def _vehicle_of(res, choice: str) -> str:
    if choice != "auto":
        return choice
    if res.metadata.get("vehicle") == "bluerov2_alpha" or res.xi.shape[1] == 11:
        return "bluerov2-alpha"
    return "eelume"


def _animate(args) -> int:
    from .animation import animate
    from .simulation import SimulationResult

    res = SimulationResult.load(args.run)
    vehicle = _vehicle_of(res, args.vehicle)
    dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else 1.0
    every = args.every or max(1, int(round(0.2 / dt)))
    if vehicle == "bluerov2-alpha":
        from .vehicles import bluerov2_alpha

        n = animate(res, bluerov2_alpha.model(), args.out, fps=args.fps, every=every, base_box=BLUEROV2_BOX)
    else:
        from . import eelume

        n = animate(res, eelume.model(), args.out, fps=args.fps, every=every)
    print(f"{args.out}: {n} frames")
    return 0


#: BlueROV2 Heavy frame, length x width x height (m), for drawing only
BLUEROV2_BOX = (0.457, 0.575, 0.254)


def _robustness(args) -> int:
    import json
    import os

    from ._metadata import git_commit, package_version
    from .robustness import Study, plot, summarize
    from .simulation import _jsonable

    keep = [(float(s), int(c), law) for s, c, law in args.keep] if args.keep else None
    study = Study(
        laws=tuple(args.laws),
        scales=tuple(args.scales),
        cases=args.cases,
        seed=args.seed,
        t_final=args.t_final,
        dt=args.dt,
        families=tuple(args.family),
        scheduler=args.scheduler,
        workers=args.workers,
        chunk_size=args.chunk_size,
        progress=not args.no_progress,
        keep_runs=keep,
    )
    os.makedirs(args.out, exist_ok=True)
    df = study.run()
    df.to_csv(os.path.join(args.out, "cases.csv"), index=False)
    n = len(df)
    summary = {
        "description": "nominal-model task-priority OSC of the Eelume on random perturbed plants; "
        "RMS errors over the samples where m_2 = 6; statistics over the runs whose status is ok",
        "settings": study.settings(),
        "package_version": package_version(),
        "git_commit": git_commit(),
        "interrupted": study.interrupted,
        "n_runs": n,
        "wall_time_s": study.wall_time_s,
        "runs_per_second": n / study.wall_time_s if study.wall_time_s else None,
        "fraction_not_ok": float((df["status"] != "ok").mean()) if n else None,
        "scales": summarize(df),
    }
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(_jsonable(summary), f, indent=2)
    for (scale, case, law), res in study.runs.items():
        res.save(os.path.join(args.out, "runs", f"scale{scale:g}_case{case}_{law}"))
    if not args.no_figures and n:
        plot(
            summary["scales"],
            os.path.join(args.out, "robustness.png"),
            title=f"{args.cases} plants per scale, families {', '.join(args.family)}, "
            f"{args.t_final:g} s, seed {args.seed}",
        )
    print(
        f"{n} runs in {study.wall_time_s:.1f} s ({summary['runs_per_second'] or 0:.1f} runs/s), "
        f"{summary['fraction_not_ok'] or 0:.1%} not ok; wrote {args.out}"
        + (" (interrupted: partial table)" if study.interrupted else "")
    )
    return 130 if study.interrupted else 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    if args.command == "animate":
        try:
            return _animate(args)
        except (RuntimeError, ValueError, KeyError, OSError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
    if args.command == "reproduce":
        runs = tuple(s.strip() for s in args.runs.split(",") if s.strip())
        try:
            if args.scenario == "bluerov2-alpha":
                from .study_bluerov2_alpha import reproduce as reproduce_bluerov2_alpha

                if args.actuators or args.rank_transition != "hard":
                    raise ValueError("--actuators and --rank-transition: the Eelume study only")

                reproduce_bluerov2_alpha(
                    args.out,
                    t_final=args.t_final,
                    dt=args.dt,
                    backend=args.backend,
                    integrator=args.integrator,
                    runs=runs,
                    rank_threshold=args.rank_threshold,
                    diagnostics_every=50 if args.diagnostics_every is None else args.diagnostics_every,
                    figures=not args.no_figures,
                    animate=args.animate,
                )
                return 0
            from .scenarios.eelume_study import STUDY_RANK_THRESHOLD
            from .study import reproduce

            reproduce(
                args.out,
                t_final=60.0 if args.t_final is None else args.t_final,
                dt=0.01 if args.dt is None else args.dt,
                backend=args.backend,
                integrator=args.integrator,
                runs=runs,
                rank_threshold=STUDY_RANK_THRESHOLD if args.rank_threshold is None else args.rank_threshold,
                diagnostics_every=10 if args.diagnostics_every is None else args.diagnostics_every,
                figures=not args.no_figures,
                jobs=args.jobs,
                actuators=args.actuators,
                rank_transition=args.rank_transition,
            )
            if args.animate:
                _study_gifs(args.out, runs)
        except (RuntimeError, ValueError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.command == "robustness":
        try:
            return _robustness(args)
        except (RuntimeError, ValueError, TypeError, ImportError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
    return 1  # pragma: no cover


def _study_gifs(out_dir: str, runs) -> list:
    """``pd.gif`` and ``gsta.gif`` of the Eelume study's saved runs (0.5 s a frame, 10 fps)."""
    import os

    from . import eelume
    from .animation import animate
    from .simulation import SimulationResult

    paths = []
    for run in [r for r in ("pd", "gsta") if r in runs]:
        res = SimulationResult.load(os.path.join(out_dir, "runs", run))
        every = max(1, int(round(0.5 / float(res.t[1] - res.t[0]))))
        path = os.path.join(out_dir, f"{run}.gif")
        animate(res, eelume.model(), path, fps=10, every=every, title=f"Eelume, {run}")
        paths.append(path)
    return paths


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
