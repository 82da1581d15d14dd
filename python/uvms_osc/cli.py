"""Command line.

- ``uvms-osc reproduce --out DIR [--study NAME|FILE] [--set KEY=VALUE] [--t-final T] [--dt DT]
  [--backend rust|reference|auto] [--animate] [--actuators] [--rank-transition hard|smooth]
  [--jobs N]``: a study (a study file, docs/study-file.md, or a shipped one; ``--scenario`` is
  the old name of ``--study``), its summary.json, runs, figures (:func:`uvms_osc.studies.run`).
- ``uvms-osc animate RUN --out FILE.gif|FILE.mp4 [--fps 25] [--every K]``: 3-D playback of a
  saved run on the model stored in it (``RUN`` is the prefix ``DIR/runs/gsta`` or a file
  ``DIR/runs/gsta.npz``).
- ``uvms-osc robustness --cases N --scales S... --out DIR [--resume] [...]``: a robustness
  campaign (:mod:`uvms_osc.robustness`), journaling its rows as they finish and writing
  ``cases.csv``, ``summary.json`` and ``robustness.png``; ``--resume`` continues it.
  saved run (``RUN`` is the prefix of ``RUN.npz``/``RUN.json``, e.g. ``DIR/runs/gsta``).
- ``uvms-osc robustness --cases N --scales S... --out DIR [...]``: a robustness campaign
  (:mod:`uvms_osc.robustness`), writing ``cases.csv``, ``summary.json`` and
  ``robustness.png``.
- ``uvms-osc inspect FILE [--hydrodynamics F] [--json] [--xacro-arg K=V] [--package P=DIR]``:
  what a URDF or xacro description becomes (:mod:`uvms_osc.inspection`).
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
        "--study",
        "--scenario",
        dest="study",
        default="eelume",
        help="a study file (docs/study-file.md) or a shipped study: eelume (the seed's, default), "
        "bluerov2-alpha (docs/bluerov2_alpha.md); --scenario is the old name",
    )
    r.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the study file, e.g. --set run.dt=0.005 (repeatable; VALUE is TOML)",
    )
    r.add_argument("--t-final", type=float, default=None, help="simulated time, s (default: the study's)")
    r.add_argument("--dt", type=float, default=None, help="integration step, s (default: the study's)")
    r.add_argument(
        "--backend",
        choices=("rust", "reference", "auto"),
        default="auto",
        help="model/controller implementation (auto = rust, the compiled core)",
    )
    from .integrators import INTEGRATORS

    r.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        default=None,
        help="the plant's integrator (default: the study's)",
    )
    r.add_argument(
        "--runs",
        default=None,
        help="comma-separated runs: LAW, LAW_perfect, LAW_actuated, LAW_hard for the study's laws "
        "(default: every law, then every law on the perfect model)",
    )
    r.add_argument(
        "--rank-threshold",
        type=float,
        default=None,
        help="eigenvalue threshold eps_i of Phi_i, every task (default: the study's)",
    )
    r.add_argument(
        "--diagnostics-every",
        type=int,
        default=None,
        help="record the eq. (22) decomposition every N steps (0: off; default: the study's)",
    )
    r.add_argument(
        "--actuators",
        action="store_true",
        help="add the runs LAW_actuated: tau through the thruster allocator (the vehicle's thrust "
        "and joint-effort limits) and the thruster lag (a study whose vehicle has thrusters)",
    )
    r.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="J@T[:KIND=V]",
        help="with --actuators: thruster J fails at T s (dead; or :stuck=N, :weak=S); repeatable",
    )
    r.add_argument(
        "--fault-untold",
        action="store_true",
        help="with --fault: the allocator is not told of the faults (keeps the nominal limits)",
    )
    r.add_argument(
        "--rank-transition",
        choices=("hard", "smooth"),
        default=None,
        help="hard: the paper's eigenvalue threshold (default); smooth: a C1 blend of each "
        "eigen-direction (adds LAW_hard for comparison; a vehicle with joints)",
    )
    r.add_argument("--jobs", type=int, default=1, help="parallel processes for the runs (default 1)")
    r.add_argument("--no-figures", action="store_true", help="skip the figures")
    r.add_argument("--animate", action="store_true", help="also write a GIF of the study's animated runs")
    a = sub.add_parser("animate", help="3-D playback of a saved run as GIF or MP4")
    a.add_argument(
        "run",
        help="a saved run: its prefix (DIR/runs/gsta) or one of its files (DIR/runs/gsta.npz); "
        "the model is the one stored in the run",
    )
    a.add_argument("--out", required=True, help="output file, .gif (Pillow) or .mp4 (imageio-ffmpeg)")
    a.add_argument("--fps", type=int, default=None, help="frames per second (default: the study's, or 25)")
    a.add_argument(
        "--every",
        type=int,
        default=None,
        help="every K-th sample is a frame (default: the study's animation.every_s, or 0.2 s)",
    )

    b = sub.add_parser(
        "robustness",
        help="run a study's laws on many random perturbed plants per scale of the model error and "
        "write cases.csv, summary.json and robustness.png",
    )
    b.add_argument("--out", required=True, help="output directory (the campaign's; with --rerun, read)")
    b.add_argument(
        "--study",
        default=None,
        help="a shipped study (eelume, the default; bluerov2-alpha), a study file, or a study "
        "registered under the entry-point group uvms_osc.studies",
    )
    b.add_argument("--cases", type=int, default=None, help="random plants per scale (required)")
    b.add_argument(
        "--scales",
        type=float,
        nargs="+",
        default=None,
        help="scales of the model error (0: perfect model, 1: the family's ratios; required)",
    )
    b.add_argument("--laws", nargs="+", default=None, help="law sets of the study (default: all)")
    b.add_argument(
        "--family",
        nargs="+",
        default=None,
        help="plant families, applied in order: table1, restoring, current, generic (default: "
        "table1 for the Eelume, generic for any other vehicle)",
    )
    b.add_argument(
        "--t-final", type=float, default=None, help="simulated time per run, s (default: the study's)"
    )
    b.add_argument("--dt", type=float, default=None, help="step, s (default: the study's)")
    b.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    b.add_argument(
        "--rerun",
        nargs=3,
        metavar=("SCALE", "CASE", "LAW"),
        default=None,
        help="run one row of the campaign in --out alone (from its campaign.json: the study and "
        "the case's seed), save it in full under --out/runs/ and print the row",
    )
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
    b.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign in --out: run only the rows its journal (rows.jsonl) lacks; "
        "the settings must be the same",
    )
    b.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a key of the study file, e.g. --set run.rank_threshold=0.01 (repeatable)",
    )
    b.add_argument("--no-progress", action="store_true", help="no progress bar")
    b.add_argument("--no-figures", action="store_true", help="skip robustness.png")

    n = sub.add_parser(
        "new-study",
        help="write a complete, commented study file for a vehicle from its URDF (base station "
        "keeping, an end-effector reach inside the workspace, a posture task; gains, thresholds "
        "and dt derived from the model)",
    )
    n.add_argument("--urdf", required=True, help="the vehicle's URDF")
    n.add_argument("--hydrodynamics", default=None, help="its hydrodynamics sidecar TOML (docs/urdf.md)")
    n.add_argument(
        "--end-effector", default=None, help="the frame to move (default: the deepest frame of the tree)"
    )
    n.add_argument("--base-link", default=None, help="the floating base, if not the URDF's root")
    n.add_argument("--integrator", choices=INTEGRATORS, default="euler")
    n.add_argument("--name", default=None, help="the study's name (default: the URDF robot's)")
    n.add_argument("--out", required=True, help="the study file to write (study.toml)")
    _add_inspect(sub)
    return p


SCENARIOS = ("eelume", "bluerov2-alpha")


def _animate(args) -> int:
    from .animation import animate_run

    n = animate_run(args.run, args.out, fps=args.fps, every=args.every)
    print(f"{args.out}: {n} frames")
    return 0


#: BlueROV2 Heavy frame, length x width x height (m), for drawing only
BLUEROV2_BOX = (0.457, 0.575, 0.254)


def _robustness(args) -> int:
    import json
    import os

    from ._metadata import git_commit, package_version
    from .robustness import Study, plot, rerun, run_name, summarize
    from .simulation import _jsonable

    if args.rerun is not None:
        scale, case, law = float(args.rerun[0]), int(args.rerun[1]), args.rerun[2]
        row, res = rerun(args.out, scale, case, law)
        prefix = os.path.join(args.out, "runs", run_name(scale, case, law))
        res.save(prefix)
        print(json.dumps(_jsonable(row), indent=1))
        print(f"saved the run to {prefix}.npz (uvms-osc animate {prefix}.npz --out RUN.gif)")
        return 0
    missing = [opt for opt, v in (("--cases", args.cases), ("--scales", args.scales)) if v is None]
    if missing:
        raise ValueError(f"{' and '.join(missing)}: required (except with --rerun)")
    keep = [(float(s), int(c), law) for s, c, law in args.keep] if args.keep else None
    study = Study(
        study=args.study,
        laws=None if args.laws is None else tuple(args.laws),
        scales=tuple(args.scales),
        cases=args.cases,
        seed=args.seed,
        t_final=args.t_final,
        dt=args.dt,
        families=None if args.family is None else tuple(args.family),
        scheduler=args.scheduler,
        workers=args.workers,
        chunk_size=args.chunk_size,
        progress=not args.no_progress,
        keep_runs=keep,
        overrides=list(args.overrides) or None,
    )
    df = study.run(out=args.out, resume=args.resume)
    n = len(df)
    rank = study.rank_role
    summary: dict = {
        "description": f"nominal-model task-priority OSC of study {study.spec.name!r} on random perturbed "
        f"plants; RMS errors over the samples where the {rank} task has full rank ({study.rank_label}); "
        "statistics over the runs whose status is ok",
        "study": study.spec.name,
        "rank_task": rank,
        "settings": study.settings(),
        "package_version": package_version(),
        "git_commit": git_commit(),
        "interrupted": study.interrupted,
        "n_runs": n,
        "wall_time_s": study.wall_time_s,
        "n_runs_this_session": study.n_ran,
        "runs_per_second": study.n_ran / study.wall_time_s if study.wall_time_s else None,
        "fraction_not_ok": float((df["status"] != "ok").mean()) if n else None,
        "scales": summarize(df),
    }
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(_jsonable(summary), f, indent=2)
    if not args.no_figures and n:
        label = study.spec.vehicle.get("label") or study.spec.name
        fams = ", ".join(f.name for f in study.families)
        plot(
            summary["scales"],
            os.path.join(args.out, "robustness.png"),
            title=f"{label}: {args.cases} plants per scale, families {fams}, "
            f"{study.t_final:g} s, seed {args.seed}",
            rank_label=study.rank_label,
        )
    print(
        f"{n} runs ({study.n_ran} this session) in {study.wall_time_s:.1f} s "
        f"({summary['runs_per_second'] or 0:.1f} runs/s), "
        f"{summary['fraction_not_ok'] or 0:.1%} not ok; wrote {args.out}"
        + (" (interrupted: partial table)" if study.interrupted else "")
    )
    return 130 if study.interrupted else 0


def _new_study(args) -> int:
    from .studies.new_study import new_study

    r = new_study(
        args.urdf,
        args.out,
        hydrodynamics=args.hydrodynamics,
        end_effector=args.end_effector,
        base_link=args.base_link,
        integrator=args.integrator,
        name=args.name,
    )
    what = "pose" if r["kind"] == "frame" else "position"
    print(
        f"{args.out}: study {r['name']!r}, end-effector {r['end_effector']!r} ({what}), "
        f"reach {r['reach_offset']} m, dt {r['dt']:g} s, t_final {r['t_final']:g} s, "
        f"{r['thrusters']} thrusters"
    )
    print(f"next: uvms-osc reproduce --study {args.out} --out DIR")
    return 0


def _add_inspect(sub) -> None:
    from .inspection import add_parser

    add_parser(sub)


def _inspect(args) -> int:
    from .inspection import run

    return run(args)


def main(argv=None) -> int:
    """The ``uvms-osc`` command (``reproduce``, ``robustness``, ``animate``); returns the exit status."""
    args = _parser().parse_args(argv)
    if args.command == "inspect":
        return _inspect(args)
    if args.command == "animate":
        try:
            return _animate(args)
        except (RuntimeError, ValueError, KeyError, OSError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
    if args.command == "reproduce":
        try:
            _reproduce(args)
        except (RuntimeError, ValueError, TypeError, OSError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
        return 0
    if args.command == "new-study":
        try:
            return _new_study(args)
        except (RuntimeError, ValueError, TypeError, KeyError, OSError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
    if args.command == "robustness":
        try:
            return _robustness(args)
        except (RuntimeError, ValueError, TypeError, ImportError) as exc:
            print(f"uvms-osc: error: {exc}", file=sys.stderr)
            return 2
    return 1  # pragma: no cover


def _reproduce(args) -> dict:
    """``uvms-osc reproduce``: the study with the flags layered over it as overrides (a flag
    given is honoured even when falsy: ``--t-final 0`` is a run of no steps, ``--dt 0`` an
    error)."""
    from . import studies

    run: dict = {}
    for key, value in (
        ("t_final", args.t_final),
        ("dt", args.dt),
        ("integrator", args.integrator),
        ("rank_threshold", args.rank_threshold),
    ):
        if value is not None:
            run[key] = value
    if args.fault:
        from .actuators import ThrusterFault

        if not args.actuators:
            raise ValueError("--fault: needs --actuators")
        run["faults"] = [ThrusterFault.parse(f).native_spec() for f in args.fault]
        run["tell_allocator"] = not args.fault_untold
    overrides: list = list(args.overrides)
    if run:
        overrides.append({"run": run})
    spec = studies.load(args.study, overrides)
    runs = None if args.runs is None else tuple(s.strip() for s in args.runs.split(",") if s.strip())
    if args.diagnostics_every is not None and args.diagnostics_every < 0:
        raise ValueError(f"--diagnostics-every: expected an integer >= 0, got {args.diagnostics_every}")
    if args.jobs < 1:
        raise ValueError(f"--jobs: expected an integer >= 1, got {args.jobs}")
    return studies.run(
        spec,
        runs=runs,
        out=args.out,
        backend=args.backend,
        jobs=args.jobs,
        figures=False if args.no_figures else None,
        animate=args.animate,
        actuators=True if args.actuators else None,
        rank_transition=args.rank_transition,
        diagnostics_every=args.diagnostics_every,
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
