"""3-D playback of a run: ``animate(result, model, path)`` writes a GIF or an MP4.

Each frame draws the links as thick segments between joint origins (and from a link to
its extra frames, e.g. the jaw tip), the base and end-effector frames as RGB triads, the
reference paths of the pose and position tasks (dashed) with the path travelled so far, the
time and the task ranks. matplotlib's Agg backend renders it. GIFs go through Pillow
(matplotlib's ``PillowWriter``), MP4s through the ffmpeg that ``imageio-ffmpeg`` ships (no
system ffmpeg needed): ``pip install "uvms-osc[animation]"``.

In a world with gravity along +z (NED), the z axis is drawn pointing down.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["animate", "animate_run", "link_segments", "model_of", "run_prefix", "MissingWriterError"]

ANIMATION_EXTRA = 'pip install "uvms-osc[animation]"'


class MissingWriterError(RuntimeError):
    """The writer for the requested file type is not installed."""


def _quat_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def link_segments(model) -> list[tuple[str, str]]:
    """``(from, to)`` frame pairs to draw: parent link -> child link (joint origins), and a
    link -> each extra frame on it that lies away from its origin (merged links, tips)."""
    spec = model.to_dict()
    pairs = [(link["parent"], link["name"]) for link in spec["links"] if link["parent"] is not None]
    for f in spec.get("frames", []) or []:
        if np.linalg.norm(f.get("xyz", [0.0, 0.0, 0.0])) > 1e-9:
            pairs.append((f["link"], f["name"]))
    return pairs


def run_prefix(run) -> str:
    """The prefix of a saved run's files from what a user types: the prefix itself
    (``DIR/runs/gsta``), or any of its files (``DIR/runs/gsta.npz``, ``.json``, ``.csv``)."""
    run = os.fspath(run)
    for ext in (".npz", ".json", ".csv"):
        if run.endswith(ext):
            return run[: -len(ext)]
    return run


def _rerun_hint(meta: dict) -> str:
    name = meta.get("run") or "RUN"
    study = meta.get("vehicle") or meta.get("scenario")
    if isinstance(study, str) and study:
        study = {"bluerov2_alpha": "bluerov2-alpha"}.get(study, study)
        return f"uvms-osc reproduce --study {study} --runs {name} --out DIR"
    return f"uvms-osc reproduce --study STUDY --runs {name} --out DIR"


def model_of(result, which: str = "plant"):
    """The model a saved run was made with, rebuilt from its metadata: ``"plant"`` (what
    moved: what a playback draws) or ``"estimate"`` (the controller's model). No guessing: a
    run saved without its model (before runs carried it) is a ValueError that says how to
    run it again."""
    from ._core import Model

    if which not in ("plant", "estimate"):
        raise ValueError(f"which: expected 'plant' or 'estimate', got {which!r}")
    meta = getattr(result, "metadata", {}) or {}
    d = meta.get(f"{which}_model")
    if d is None:
        raise ValueError(
            f"the run has no {which} model in its metadata (runs saved before runs carried their "
            f"model); run it again with this version to get one, e.g. `{_rerun_hint(meta)}`"
        )
    try:
        return Model.from_dict(d)
    except (ValueError, TypeError, KeyError) as exc:
        raise ValueError(f"the run's {which}_model: {exc}") from exc


def _study_frames(study: dict) -> tuple:
    """``(base, end_effector)`` frames of a study's tasks, by role (None where absent)."""
    frames = {t.get("role"): t.get("frame") for t in study.get("tasks", []) or [] if isinstance(t, dict)}
    base = frames.get("base") or next((f for f in frames.values() if f), None)
    return base, frames.get("end_effector")


def animate_run(run, path, fps: int | None = None, every: int | None = None, **kwargs) -> int:
    """Play back a saved run (its file prefix or one of its files, :func:`run_prefix`) on the
    model it was made with (:func:`model_of`), with the frames, box and title of the study it
    came from when its metadata names one. ``every`` defaults to a frame per 0.2 s (the
    study's ``animation.every_s`` when it has one), ``fps`` to the study's or 25. Other
    keyword arguments go to :func:`animate`. Returns the number of frames."""
    from .simulation import SimulationResult

    res = SimulationResult.load(run_prefix(run))
    model = model_of(res, "plant")
    study = res.metadata.get("study") or {}
    anim = study.get("animation", {}) if isinstance(study, dict) else {}
    base, ee = _study_frames(study) if isinstance(study, dict) else (None, None)
    names = set(model.frame_names)
    kwargs.setdefault("base", base if base in names else None)
    kwargs.setdefault("end_effector", ee if ee in names else None)
    if anim.get("box") is not None:
        kwargs.setdefault("base_box", tuple(anim["box"]))
    label = anim.get("title") or (study.get("vehicle", {}) or {}).get("label") or study.get("name")
    if label:
        kwargs.setdefault("title", f"{label}, {res.metadata['run']}" if res.metadata.get("run") else label)
    dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else 1.0
    if every is None:
        every = max(1, int(round(float(anim.get("every_s") or 0.2) / dt)))
    if fps is None:
        fps = int(anim.get("fps") or 25)
    return animate(res, model, path, fps=fps, every=every, **kwargs)


def _writer(path: str, fps: int):
    from matplotlib import animation

    ext = os.path.splitext(path)[1].lower()
    if ext == ".gif":
        try:
            import PIL  # noqa: F401
        except ImportError:  # pragma: no cover - Pillow comes with matplotlib
            raise MissingWriterError(f"{path}: a GIF needs Pillow; {ANIMATION_EXTRA}") from None
        return animation.PillowWriter(fps=fps)
    if ext == ".mp4":
        try:
            import imageio_ffmpeg
        except ImportError:
            raise MissingWriterError(
                f"{path}: an MP4 needs the ffmpeg that imageio-ffmpeg ships; {ANIMATION_EXTRA}"
            ) from None
        import matplotlib

        matplotlib.rcParams["animation.ffmpeg_path"] = imageio_ffmpeg.get_ffmpeg_exe()
        return animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    raise ValueError(f"path: expected a .gif or .mp4 file, got {path!r}")


def animate(
    result,
    model,
    path,
    fps: int = 25,
    every: int = 10,
    base: str | None = None,
    end_effector: str | None = None,
    size=(6.0, 5.0),
    dpi: int = 80,
    title: str | None = None,
    base_box=None,
    view=(18.0, -70.0),
) -> int:
    """Write the playback of ``result`` (a :class:`~uvms_osc.SimulationResult`) on
    ``model`` (either backend) to ``path`` (``.gif`` or ``.mp4``).

    Every ``every``-th sample is a frame, shown at ``fps`` frames per second. ``base`` and
    ``end_effector`` name the frames drawn as triads (default: the first link, and
    ``"end_effector"`` if the model has it). ``base_box = (length, width, height)`` draws
    the base as a box outline centred on its frame. ``view = (elevation, azimuth)`` in
    degrees. Returns the number of frames written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import animation

    path = os.fspath(path)
    if int(every) < 1:
        raise ValueError(f"every: expected a positive integer, got {every!r}")
    if int(fps) < 1:
        raise ValueError(f"fps: expected a positive integer, got {fps!r}")
    writer = _writer(path, int(fps))  # fail before the rendering if the writer is missing
    t = np.asarray(result.t)
    xi = np.asarray(result.xi)
    if t.size == 0:
        raise ValueError("result: the run has no samples")
    names = model.frame_names
    base = base or model.link_names[0]
    if end_effector is None:
        end_effector = "end_effector" if "end_effector" in names else model.link_names[-1]
    for label, frame in (("base", base), ("end_effector", end_effector)):
        if frame not in names:
            raise KeyError(f"{label}: unknown frame {frame!r}; the model has {', '.join(names)}")
    frames_k = np.arange(0, t.size, int(every))
    pairs = link_segments(model)
    used = sorted({n for pair in pairs for n in pair} | {base, end_effector})

    # Poses of every drawn frame at every frame time.
    pos = {n: np.empty((frames_k.size, 3)) for n in used}
    rot = {n: np.empty((frames_k.size, 3, 3)) for n in (base, end_effector)}
    for j, k in enumerate(frames_k):
        for n in used:
            p, q = model.frame_pose(xi[k], n)
            pos[n][j] = p
            if n in rot:
                rot[n][j] = _quat_matrix(np.asarray(q))
    # Reference paths of the pose/position tasks (their first three coordinates).
    refs = []
    for rec in getattr(result, "tasks", []) or []:
        ref = getattr(rec, "reference", None)
        if ref is not None and np.ndim(ref) == 2 and ref.shape[1] in (3, 7) and "Joint" not in rec.name:
            refs.append((rec.name, np.asarray(ref)[:, :3]))

    everything = np.concatenate([pos[n] for n in used] + [r for _, r in refs])
    lo, hi = everything.min(axis=0), everything.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float(np.max(hi - lo)) / 2.0, 0.05) * 1.1
    triad = 0.25 * half

    fig = plt.figure(figsize=size, dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    gravity = np.asarray(model.to_dict().get("gravity", [0.0, 0.0, 9.81]), dtype=float)
    if gravity[2] > 0.0:  # NED: draw depth downwards
        ax.invert_zaxis()
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=view[0], azim=view[1])
    if title:
        ax.set_title(title, fontsize=9)
    for _name, r in refs:
        ax.plot(r[:, 0], r[:, 1], r[:, 2], "--", lw=0.8, color="0.5")
    (trail,) = ax.plot([], [], [], "-", lw=1.0, color="tab:purple")
    segments = [ax.plot([], [], [], "-", lw=5, color="tab:blue", solid_capstyle="round")[0] for _ in pairs]
    joints = ax.plot([], [], [], "o", ms=3, color="k")[0]
    axes_lines = {
        n: [ax.plot([], [], [], "-", lw=2, color=c)[0] for c in ("tab:red", "tab:green", "tab:blue")]
        for n in (base, end_effector)
    }
    box_corners = None
    box_lines = []
    if base_box is not None:
        hx, hy, hz = (0.5 * float(v) for v in base_box)
        box_corners = np.array(
            [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
        edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
        box_lines = [(a, b, ax.plot([], [], [], "-", lw=1, color="0.3")[0]) for a, b in edges]
    label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=8, family="monospace")
    ranks = [np.asarray(rec.rank) for rec in getattr(result, "tasks", []) or []]

    def draw(j):
        k = frames_k[j]
        for line, (a, b) in zip(segments, pairs):
            pa, pb = pos[a][j], pos[b][j]
            line.set_data_3d([pa[0], pb[0]], [pa[1], pb[1]], [pa[2], pb[2]])
        pts = np.array([pos[n][j] for n in used])
        joints.set_data_3d(pts[:, 0], pts[:, 1], pts[:, 2])
        path_so_far = pos[end_effector][: j + 1]
        trail.set_data_3d(path_so_far[:, 0], path_so_far[:, 1], path_so_far[:, 2])
        for n, lines in axes_lines.items():
            p, R = pos[n][j], rot[n][j]
            for c, line in enumerate(lines):
                e = p + triad * R[:, c]
                line.set_data_3d([p[0], e[0]], [p[1], e[1]], [p[2], e[2]])
        if box_corners is not None:
            c = pos[base][j] + box_corners @ rot[base][j].T
            for a, b, line in box_lines:
                line.set_data_3d([c[a, 0], c[b, 0]], [c[a, 1], c[b, 1]], [c[a, 2], c[b, 2]])
        m = ", ".join(str(int(r[k])) for r in ranks if r.size > k)
        label.set_text(f"t = {t[k]:6.2f} s   ranks m = ({m})")
        artists = [*segments, joints, trail, label, *[line for _, _, line in box_lines]]
        return artists + [line for lines in axes_lines.values() for line in lines]

    anim = animation.FuncAnimation(fig, draw, frames=frames_k.size, blit=False)
    try:
        anim.save(path, writer=writer, dpi=dpi)
    finally:
        plt.close(fig)
    return int(frames_k.size)
