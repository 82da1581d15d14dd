"""A starting study for a user's own vehicle: ``uvms-osc new-study --urdf FILE``.

:func:`new_study` reads a URDF (with its hydrodynamics sidecar) and writes a complete,
commented study file (``docs/study-file.md``) that ``uvms-osc reproduce --study FILE``,
``--actuators``, ``--rank-transition smooth`` and ``uvms-osc robustness --study FILE`` run as
written. Everything in it is derived from the model, and each choice is said in a comment:

- **tasks**: station keeping of the root link (a pose task), the end-effector frame (the
  named one, else the deepest: the frame farthest down the tree, a tip frame before its
  link) as a pose task when at least six joints move it, else as a position task (the base
  task above it takes the vehicle's six), and a joint posture task;
- **initial state**: level at the origin, at rest, the arm in the best-conditioned posture
  within its joint limits (the largest smallest singular value of the end-effector task's
  arm Jacobian over a fixed-seed search), so the study starts away from singularities;
- **references**: the base holds its pose; the end-effector holds, then reaches a point
  that is in the arm's workspace by construction (the tool's position at a second
  well-conditioned posture, about a third of the arm's length away), with a minimum-jerk
  profile no faster than 0.1 m/s, then holds;
- **gains**: per base coordinate, ``kp = 0.1 a_max`` (1/s^2) where ``a_max`` is what the
  thrusters can give that coordinate (the sum of ``|B_ik| f_max,k``) divided by its diagonal
  entry of the mass matrix at the start (rigid-body plus added mass), clipped to
  ``[0.05, 4]``: stiffer for a small, strong vehicle, softer for a heavy one; ``kd =
  2 sqrt(kp)`` (critical damping). The end-effector gets ``kp = 4 max(kp_base,linear)``
  (up to 16). GSTA's linear part matches PD's: ``A = B = Omega = sqrt(kp)``, ``L = 1``
  (then ``A L Omega = kp``, ``A L + Omega = kd``). Without thrusters the paper's gains;
- **rank thresholds** ``eps_i``: a tenth of the smallest eigenvalue of ``Phi_i`` at the
  start (the units are the task's inverse inertia, so they scale with the vehicle);
- **allocation**: on, with a small Tikhonov weight, when the vehicle has thrusters;
- **run**: the largest step of 0.01, 0.005, 0.002, 0.001, 0.0005 s at which the chosen
  integrator holds: the PD and GSTA runs on the study's perturbed plant stay finite and
  agree with a run at half the step within 10 % (largest end-effector error).
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["new_study", "DT_CANDIDATES"]

#: the steps tried, largest first (s)
DT_CANDIDATES = (0.01, 0.005, 0.002, 0.001, 0.0005)


def _depths(spec: dict) -> dict:
    parent = {link["name"]: link.get("parent") for link in spec["links"]}
    depth: dict = {}

    def d(name):
        if name not in depth:
            p = parent[name]
            depth[name] = 0 if p is None else d(p) + 1
        return depth[name]

    for n in parent:
        d(n)
    return depth


def _frame_link(spec: dict, frame: str) -> str:
    for f in spec.get("frames", []) or []:
        if f["name"] == frame:
            return f["link"]
    return frame


def deepest_frame(spec: dict) -> str:
    """The frame farthest down the tree: on the deepest link, a tip frame (one that is not
    a link) before the link itself; among equals, the last in the file."""
    depth = _depths(spec)
    best: str = spec["links"][0]["name"]
    key = None
    order = [link["name"] for link in spec["links"]] + [f["name"] for f in spec.get("frames", []) or []]
    for i, name in enumerate(order):
        link = _frame_link(spec, name)
        k = (depth[link], name not in depth, i)
        if key is None or k > key:
            best, key = name, k
    return best


def _chain(spec: dict, frame: str) -> list:
    """The joint indices (velocity order minus 6) that move ``frame``."""
    names = [link["name"] for link in spec["links"]]
    parent = {link["name"]: link.get("parent") for link in spec["links"]}
    link = _frame_link(spec, frame)
    out = []
    while parent[link] is not None:
        out.append(names.index(link) - 1)  # link k (k >= 1) is moved by joint k - 1
        link = parent[link]
    return sorted(out)


def _sigma_min(model, xi, frame, rows, cols) -> float:
    J = model.frame_jacobian(xi, frame)[np.ix_(rows, [6 + c for c in cols])]
    return float(np.linalg.svd(J, compute_uv=False)[-1]) if J.size else 0.0


def _limits(info, n: int) -> tuple:
    lo, hi = np.full(n, -math.pi / 2), np.full(n, math.pi / 2)
    for j, name in enumerate(info.joint_names):
        lim = info.joint_limits.get(name, {})
        if lim.get("lower") is not None and lim.get("upper") is not None and lim["upper"] > lim["lower"]:
            lo[j], hi[j] = float(lim["lower"]), float(lim["upper"])
    margin = 0.1 * (hi - lo)
    return lo + margin, hi - margin


def _xi(theta) -> np.ndarray:
    return np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], np.asarray(theta, dtype=float)])


def _fmt(x, digits: int = 3) -> str:
    if isinstance(x, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_fmt(v, digits) for v in x) + "]"
    x = float(x)
    if x == 0.0:
        return "0.0"
    s = f"{x:.{digits}g}"
    return s if any(c in s for c in ".en") else s + ".0"


def _relpath(path: str, start: str) -> str:
    try:
        return os.path.relpath(os.path.abspath(path), os.path.abspath(start)).replace(os.sep, "/")
    except ValueError:  # another drive (Windows)
        return os.path.abspath(path)


def new_study(
    urdf: str,
    out: str,
    hydrodynamics: str | None = None,
    end_effector: str | None = None,
    base_link: str | None = None,
    integrator: str = "euler",
    name: str | None = None,
    check_dt: bool = True,
) -> dict:
    """Write a study file for the vehicle in ``urdf`` to ``out`` (see the module
    docstring). Returns what was chosen: ``name``, ``end_effector``, ``kind`` (``"frame"``
    or ``"position"``), ``dt``, ``t_final``, ``theta0``, ``reach_offset``, ``kp_base``,
    ``kp_end_effector``, ``rank_threshold``, ``thrusters``. ``check_dt=False`` skips the
    step search (and writes 0.002 s)."""
    from .._core import Model, TaskPriorityController
    from ..tasks import FrameTask, JointTask, PositionTask
    from ..urdf import read_urdf

    info = read_urdf(urdf, hydrodynamics, base_link)
    spec = info.spec
    model = Model.from_dict(spec)
    root = model.link_names[0]
    n = int(model.n_joints)
    frames = list(model.frame_names)
    if end_effector is None:
        end_effector = deepest_frame(spec)
    elif end_effector not in frames:
        raise ValueError(f"end_effector: no frame {end_effector!r} in {urdf} (frames: {', '.join(frames)})")
    chain = _chain(spec, end_effector)
    if not chain:
        raise ValueError(
            f"end_effector: the frame {end_effector!r} is on the base {root!r} (no joint moves it); "
            "name a frame on the arm (--end-effector)"
        )
    kind = "frame" if len(chain) >= 6 else "position"
    rows = list(range(6)) if kind == "frame" else [0, 1, 2]

    # --- the initial posture: the best-conditioned one within the limits
    lo, hi = _limits(info, n)
    rng = np.random.default_rng(0)
    candidates = [np.clip(np.zeros(n), lo, hi)] + [rng.uniform(lo, hi) for _ in range(400)]
    scores = [_sigma_min(model, _xi(q), end_effector, rows, chain) for q in candidates]
    theta0 = candidates[int(np.argmax(scores))]
    s0 = max(scores)
    xi0 = _xi(theta0)

    # --- the reach: the tool's position at a second well-conditioned posture
    p0, _ = model.frame_pose(xi0, end_effector)
    arm_length = _arm_length(model, spec, end_effector, chain, theta0)
    want = arm_length / 3.0
    best, best_key = None, None
    for _ in range(400):
        q = np.clip(theta0 + rng.uniform(-1.0, 1.0, size=n) * (np.isin(np.arange(n), chain)), lo, hi)
        s = _sigma_min(model, _xi(q), end_effector, rows, chain)
        if s < 0.5 * s0:
            continue
        d = model.frame_pose(_xi(q), end_effector)[0] - p0
        key = abs(float(np.linalg.norm(d)) - want)
        if best_key is None or key < best_key:
            best, best_key = d, key
    if best is None:  # pragma: no cover - the start itself is well-conditioned
        raise ValueError(f"{urdf}: found no well-conditioned reach for {end_effector!r}")
    offset = [round(float(v), 3) for v in best]
    dist = float(np.linalg.norm(offset))
    t_hold = 2.0
    t_reach = max(4.0, math.ceil(1.875 * dist / 0.1))
    t_final = t_hold + t_reach + 4.0

    # --- gains from the vehicle's mass matrix and its thrusters
    M = model.mass_matrix(xi0)
    n_thr = int(model.n_thrusters)
    if n_thr:
        B = model.thruster_matrix(xi0)[:6]
        f_lo, f_hi = (np.asarray(x, dtype=float) for x in model.actuator_limits)
        f_cap = np.maximum(np.abs(f_lo[:n_thr]), np.abs(f_hi[:n_thr]))
        f_cap = np.where(np.isfinite(f_cap), f_cap, 100.0)
        a_max = (np.abs(B) @ f_cap) / np.diag(M)[:6]
        kp_base = np.clip(0.1 * a_max, 0.05, 4.0)
        gains_note = "0.1 x (thruster capacity / mass-matrix diagonal), clipped to [0.05, 4]"
    else:
        kp_base = np.array([0.5, 0.5, 0.5, 1.0, 1.0, 1.0])
        gains_note = "the paper's (the vehicle has no thrusters to scale them by)"
    kp_base = np.array([float(_fmt(k, 2)) for k in kp_base])
    kd_base = 2.0 * np.sqrt(kp_base)
    kp_ee = float(_fmt(min(16.0, 4.0 * float(np.max(kp_base[:3]))), 2))
    kd_ee = 2.0 * math.sqrt(kp_ee)

    # --- rank thresholds: a tenth of the smallest eigenvalue of Phi_i at the start
    ee_task = FrameTask(end_effector) if kind == "frame" else PositionTask(end_effector)
    tasks = [FrameTask(root), ee_task, JointTask()]
    zeros = [np.zeros(6), np.zeros(len(rows)), np.zeros(n)]
    ctrl = TaskPriorityController(model, tasks, rank_threshold=[1e-12] * 3)
    projected = ctrl.compute(xi0, np.zeros(model.nv), zeros).eigenvalues
    eps = []
    for i, (task, ev) in enumerate(zip(tasks, projected)):
        alone = TaskPriorityController(model, [task], rank_threshold=1e-12)
        free = np.asarray(alone.compute(xi0, np.zeros(model.nv), [zeros[i]]).eigenvalues[0], dtype=float)
        ev = np.asarray(ev, dtype=float)
        # the task's own eigenvalues if it has full rank at the start, else (a posture with
        # no freedom left) those of the task alone: a threshold above the numerical zeros
        lam = (
            float(np.min(ev)) if ev.size and np.min(ev) > 1e-6 * float(np.max(free)) else float(np.min(free))
        )
        eps.append(float(_fmt(0.1 * lam, 2)))
    study_name = name or _study_name(urdf)
    base_dir = os.path.dirname(os.path.abspath(out)) or "."
    text = _render(
        study_name,
        urdf=_relpath(urdf, base_dir),
        hydrodynamics=None if hydrodynamics is None else _relpath(hydrodynamics, base_dir),
        base_link=base_link,
        root=root,
        ee=end_effector,
        kind=kind,
        chain=len(chain),
        theta0=[round(float(v), 4) for v in theta0],
        s0=s0,
        offset=offset,
        times=[0.0, t_hold, t_hold + t_reach, t_final],
        kp_base=kp_base,
        kd_base=kd_base,
        kp_ee=kp_ee,
        kd_ee=kd_ee,
        gains_note=gains_note,
        eps=eps,
        n_thr=n_thr,
        integrator=integrator,
        t_final=t_final,
        arm_length=arm_length,
        reach_from=model.link_names[min(chain) + 1],
        box=_box(spec["links"][0]),
    )
    dt = 0.002
    _write(out, text.replace("@DT@", _fmt(dt)).replace("@DT_NOTE@", "not checked (check_dt=False)"))
    if check_dt:
        dt, note = _choose_dt(out)
        _write(out, text.replace("@DT@", _fmt(dt)).replace("@DT_NOTE@", note))
    return {
        "name": study_name,
        "end_effector": end_effector,
        "kind": kind,
        "dt": dt,
        "t_final": t_final,
        "theta0": [float(v) for v in theta0],
        "reach_offset": offset,
        "kp_base": [float(k) for k in kp_base],
        "kp_end_effector": kp_ee,
        "rank_threshold": eps,
        "thrusters": n_thr,
    }


def _write(path: str, text: str) -> None:
    parent = os.path.dirname(os.path.abspath(path))
    os.makedirs(parent, exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def _study_name(urdf: str) -> str:
    import xml.etree.ElementTree as ET

    try:
        name = ET.parse(urdf).getroot().get("name")
    except ET.ParseError:
        name = None
    name = name or os.path.splitext(os.path.basename(urdf))[0]
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name)


def _arm_length(model, spec, frame, chain, theta0) -> float:
    """The arm's length: the path from the first joint's origin through each joint's origin
    to the frame (an upper bound on how far the frame reaches from the first joint)."""
    xi = _xi(theta0)
    names = [link["name"] for link in spec["links"]]
    pts = [model.frame_pose(xi, names[j + 1])[0] for j in chain] + [model.frame_pose(xi, frame)[0]]
    return float(sum(np.linalg.norm(b - a) for a, b in zip(pts, pts[1:])))


def _box(link: dict):
    """The box of uniform density with the root link's mass and principal inertia (for
    drawing only), or None."""
    m = float(link.get("mass", 0.0))
    inertia = link.get("inertia")
    if m <= 0.0 or inertia is None:
        return None
    ev = np.linalg.eigvalsh(np.asarray(inertia, dtype=float))
    # I_x = m (b^2 + c^2) / 12, ...: a^2 = 6 (I_y + I_z - I_x) / m
    I_x, I_y, I_z = (float(v) for v in np.diag(np.asarray(inertia, dtype=float)))
    sq = [6.0 * (I_y + I_z - I_x) / m, 6.0 * (I_x + I_z - I_y) / m, 6.0 * (I_x + I_y - I_z) / m]
    if min(sq) <= 0.0 or ev[0] <= 0.0:
        return None
    return [round(math.sqrt(s), 3) for s in sq]


def _choose_dt(path: str) -> tuple:
    """The largest of :data:`DT_CANDIDATES` the study's integrator holds (module docstring)."""
    from . import load, run_case

    def largest_error(dt):
        spec = load(path, {"run": {"dt": dt}})
        worst = 0.0
        for law in ("pd", "gsta"):
            res = run_case(spec, law, diagnostics_every=0)
            if res.status != "ok":
                return None
            e = res.tasks[spec.task_index("end_effector")].error[:, :3]
            worst = max(worst, float(np.max(np.linalg.norm(e, axis=1))))
        return worst

    for dt in DT_CANDIDATES:
        a = largest_error(dt)
        if a is None:
            continue
        b = largest_error(dt / 2)
        if b is not None and abs(a - b) <= 0.1 * max(b, 1e-6):
            return dt, (
                f"the largest of {', '.join(_fmt(d) for d in DT_CANDIDATES)} s at which this integrator "
                f"holds: PD and GSTA on the perturbed plant stay finite, and their largest end-effector "
                f"error ({a:.3g} m) is within 10 % of a run at {_fmt(dt / 2)} s ({b:.3g} m)"
            )
    raise ValueError(
        f"{path}: no step of {', '.join(_fmt(d) for d in DT_CANDIDATES)} s holds (the runs diverge or "
        "change with the step); try --integrator rk4, or softer gains in the written file"
    )


def _render(name, **k) -> str:
    box = k["box"]
    urdf_lines = f'urdf = "{k["urdf"]}"\n'
    if k["hydrodynamics"] is not None:
        urdf_lines += f'hydrodynamics = "{k["hydrodynamics"]}"\n'
    if k["base_link"] is not None:
        urdf_lines += f'base_link = "{k["base_link"]}"\n'
    ee_dim = 6 if k["kind"] == "frame" else 3
    kp_base, kd_base = k["kp_base"], k["kd_base"]
    gsta_base = [math.sqrt(v) for v in kp_base]
    a_ee = math.sqrt(k["kp_ee"])
    alloc = (
        f"""[allocation]  # the vehicle has {k["n_thr"]} thrusters: --actuators runs tau through them
enabled = true
regularization = 1e-6  # Tikhonov weight (N^-2): a unique, continuous allocation
"""
        if k["n_thr"]
        else "# [allocation]: the vehicle has no thrusters, so no actuated runs\n"
    )
    offsets = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], k["offset"], k["offset"]]
    reach = _fmt(math.dist(k["offset"], [0, 0, 0]))
    desc = (
        f"{name}: the base holds station while the end-effector reaches {reach} m and holds; "
        "nominal-model task-priority OSC, plant perturbed (generic family, scale 1) unless the run "
        "name ends in _perfect"
    )
    what = (
        "its pose"
        if k["kind"] == "frame"
        else "its position (fewer than 6 joints cannot also hold its attitude with the base held)"
    )
    g = _fmt(gsta_base)
    gsta_base_line = f'base = {{ kind = "gsta", A = {g}, B = {g}, L = 1.0, Omega = {g}, eps = 0.01 }}'
    a = _fmt(a_ee)
    gsta_ee_line = f'end_effector = {{ kind = "gsta", A = {a}, B = {a}, L = 1.0, Omega = {a}, eps = 0.01 }}'
    box_line = (
        f"box = {_fmt(box)}  # the base as the box of its mass and inertia (drawing only)"
        if box
        else "# box = [length, width, height]  # to draw the base as a box"
    )
    return f"""# A study of {name}, written by `uvms-osc new-study` from its URDF: a starting point to
# edit. docs/study-file.md has every key; each number below says where it came from.
#   uvms-osc reproduce --study THIS_FILE --out DIR            PD and GSTA, perturbed and perfect
#   uvms-osc reproduce --study THIS_FILE --actuators ...      also through the thrusters
#   uvms-osc robustness --study THIS_FILE --family generic --cases 20 --scales 0 1 2 --out DIR
name = "{name}"
description = "{desc}"

[vehicle]  # the controller's model (paths relative to this file)
{urdf_lines}label = "{name}"

[plant]  # the simulated plant: the generic family at scale 1 (docs/study-file.md): per link,
# added mass and damping within x3, volume 3 %, CoG 10 %, mass 5 %, drawn from seed 0
family = "generic"
scale = 1.0
seed = 0

[initial_state]  # level at the origin, at rest; the arm in its best-conditioned posture
# within the joint limits (smallest singular value of the end-effector Jacobian {k["s0"]:.3g})
position = [0.0, 0.0, 0.0]
quaternion = [1.0, 0.0, 0.0, 0.0]
joints = {_fmt(k["theta0"], 4)}

# Tasks, highest priority first.
[[tasks]]  # station keeping of the root link
role = "base"
kind = "frame"
frame = "{k["root"]}"

[[tasks]]  # {k["chain"]} joints move {k["ee"]!r}: {what}
role = "end_effector"
kind = "{k["kind"]}"
frame = "{k["ee"]}"

[[tasks]]  # the joints' posture, in whatever freedom the tasks above leave
role = "posture"
kind = "joint"

# Gains. Base: kp = {k["gains_note"]} (1/s^2);
# kd = 2 sqrt(kp) (critically damped). End-effector: kp = 4 x the base's largest linear kp.
[laws.pd]
base = {{ kind = "pd", kp = {_fmt(kp_base)}, kd = {_fmt(kd_base)} }}
end_effector = {{ kind = "pd", kp = {_fmt(k["kp_ee"])}, kd = {_fmt(k["kd_ee"])} }}
posture = {{ kind = "pd", kp = 1.0, kd = 2.0 }}

# GSTA with the same linear part as PD: A = B = Omega = sqrt(kp), L = 1.
[laws.gsta]
{gsta_base_line}
{gsta_ee_line}
posture = {{ kind = "pd", kp = 1.0, kd = 2.0 }}

[references.base]  # hold the initial pose
kind = "hold"

# Hold, then reach a point in the arm's workspace (the tool's position at a second
# well-conditioned posture; the arm is {_fmt(k["arm_length"])} m long), no faster than 0.1 m/s, then hold.
[references.end_effector]
kind = "waypoints"
times = {_fmt(k["times"])}
offsets = {_fmt(offsets)}

[references.posture]
kind = "posture"
theta = "initial"

[run]
dt = @DT@  # @DT_NOTE@
t_final = {_fmt(k["t_final"])}
integrator = "{k["integrator"]}"
# eps_i: a tenth of the smallest eigenvalue of Phi_i at the start (the task's inverse
# inertia units): base, end-effector, joints
rank_threshold = {_fmt(k["eps"], 2)}
transition_width = [1.0, 1.5, 25.0]  # --rank-transition smooth: each band's relative width

{alloc}
[metrics]
rank_task = "end_effector"  # the {ee_dim}-D task whose rank the summary follows

[figures]
reach = {_fmt(k["arm_length"])}  # the arm's length, from its first joint
reach_from = "{k["reach_from"]}"
reach_label = "first joint"

[animation]
runs = ["pd", "gsta"]
fps = 10
every_s = 0.5
{box_line}
title = "{name}"
"""
