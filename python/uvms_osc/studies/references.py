"""Study reference builders: references as data, resolved against the study's model and state.

A study's ``[references.<role>]`` table is any reference kind of the registry
(:mod:`uvms_osc.studies.registry`): the native kinds (``pose``, ``joint``,
``min_jerk_waypoints``), or one of these builders, which need the model, the initial state,
the horizon and the other tasks' references (:class:`Context`):

- ``hold``: the task's value at the initial state, held over ``[0, t_final]`` (a pose or
  position task: two equal minimum-jerk waypoints at 0 and ``t_final``; a joint task: the
  initial joint angles at rest);
- ``waypoints``: minimum-jerk waypoints at ``times``, given as absolute ``positions`` or as
  ``offsets`` from the task frame's initial position, with ``rpy`` or ``quaternions`` (none:
  the identity for absolute positions, the initial attitude for offsets of a pose task);
- ``posture``: a joint reference, ``theta = "initial"`` (the initial joint angles) or a list;
- ``carry_then_reach``: the paper's analytic end-effector reference (its Fig. 3, seed Sec. 5):
  the initial pose of the task's frame carried rigidly with the ``base`` task's reference at
  each of its waypoints before ``pull_start`` and at ``pull_start``, then at ``pull_end`` the
  pose ``p_base + R_base (far_distance, 0, 0)`` with the base attitude: a reach
  ``far_distance`` along the base's x axis (beyond the arm's reach, the study's rank loss).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import quaternion as quat
from ..trajectories import JointReference, MinJerkWaypoints
from .registry import check_arguments, factory, from_spec, needs_context, register

__all__ = [
    "Context",
    "hold",
    "waypoints",
    "posture",
    "carry_then_reach",
    "check_reference",
    "build_references",
]


@dataclass
class Context:
    """What a reference builder sees: the controller's model, the initial state, the horizon,
    the task (its ``kind`` and arguments, e.g. ``frame``) and the other references by role."""

    model: Any
    xi0: np.ndarray
    t_final: float
    task: dict
    role: str
    specs: Mapping[str, Any]
    built: dict = field(default_factory=dict)
    _stack: list = field(default_factory=list)

    @property
    def frame(self) -> str:
        frame = self.task.get("frame")
        if frame is None:
            raise ValueError(f"references.{self.role}: the task ({self.task['kind']}) has no frame")
        return frame

    def reference(self, role: str) -> Any:
        """The built reference of another task (built now if it is not yet)."""
        if role not in self.built:
            if role in self._stack:
                raise ValueError(f"references.{role}: refers to itself through {' -> '.join(self._stack)}")
            if role not in self.specs:
                raise ValueError(f"references.{self.role}: no task with role {role!r}")
            self._stack.append(role)
            try:
                self.built[role] = _build_one(self, role)
            finally:
                self._stack.pop()
        return self.built[role]


def hold(ctx: Context) -> Any:
    """The task's initial value, held (see the module docstring)."""
    kind = ctx.task["kind"]
    if kind == "joint":
        return JointReference(np.array(ctx.xi0[7:], dtype=float))
    p, q = ctx.model.frame_pose(ctx.xi0, ctx.frame)
    t = [0.0, float(ctx.t_final)]
    if kind == "position":
        return MinJerkWaypoints(t, [p, p])
    return MinJerkWaypoints(t, [p, p], [q, q])


def waypoints(ctx: Context, times, positions=None, offsets=None, rpy=None, quaternions=None) -> Any:
    """Minimum-jerk waypoints (see the module docstring)."""
    path = f"references.{ctx.role}"
    if (positions is None) == (offsets is None):
        raise ValueError(f"{path}: give positions or offsets (one of them)")
    if rpy is not None and quaternions is not None:
        raise ValueError(f"{path}: give rpy or quaternions, not both")
    if offsets is not None:
        p0, q0 = ctx.model.frame_pose(ctx.xi0, ctx.frame)
        pos = [p0 + np.asarray(off, dtype=float) for off in offsets]
        if rpy is None and quaternions is None and ctx.task["kind"] != "position":
            quaternions = [q0] * len(pos)
    else:
        pos = positions
    return MinJerkWaypoints(times, pos, quaternions if quaternions is not None else rpy)


def posture(ctx: Context, theta="initial", theta_dot=None, theta_ddot=None) -> Any:
    """A joint reference at ``theta`` (``"initial"``: the initial joint angles)."""
    if isinstance(theta, str):
        if theta != "initial":
            raise ValueError(f"references.{ctx.role}.theta: expected 'initial' or a list, got {theta!r}")
        theta = np.array(ctx.xi0[7:], dtype=float)
    return JointReference(theta, theta_dot, theta_ddot)


def carry_then_reach(ctx: Context, base: str, pull_start: float, pull_end: float, far_distance: float) -> Any:
    """The paper's end-effector reference (see the module docstring)."""
    path = f"references.{ctx.role}"
    ref = ctx.reference(base)
    if not isinstance(ref, MinJerkWaypoints):
        raise ValueError(f"{path}.base: the {base!r} reference must be waypoints of a pose")
    if not ref.times[0] < pull_start < pull_end:
        raise ValueError(f"{path}: expected first base waypoint time < pull_start < pull_end")
    specs = ctx.specs
    base_task = specs.get("__tasks__", {}).get(base, {})
    base_frame = base_task.get("frame")
    if base_frame is not None:
        p_b, q_b = ctx.model.frame_pose(ctx.xi0, base_frame)
        if not (np.allclose(p_b, ref.positions[0]) and np.allclose(np.abs(q_b @ ref.quaternions[0]), 1.0)):
            raise ValueError(
                f"references.{base}: the first waypoint must be the initial pose of {base_frame!r}"
            )
    p_ee0, q_ee0 = ctx.model.frame_pose(ctx.xi0, ctx.frame)
    R_b0 = quat.to_matrix(ref.quaternions[0])
    p_rel = R_b0.T @ (np.asarray(p_ee0, dtype=float) - ref.positions[0])  # the frame in the base frame
    q_rel = quat.multiply(quat.conjugate(ref.quaternions[0]), np.asarray(q_ee0, dtype=float))

    def carried(t, offset):
        r = ref(t)
        return r.position + quat.to_matrix(r.quaternion) @ offset, r.quaternion

    times = [t for t in ref.times if t < pull_start] + [pull_start]
    positions, quaternions = [], []
    for t in times:
        p, q_b = carried(t, p_rel)
        positions.append(p)
        quaternions.append(quat.multiply(q_b, q_rel))
    p, q_b = carried(pull_end, np.array([far_distance, 0.0, 0.0]))
    times.append(pull_end)
    positions.append(p)
    quaternions.append(q_b)
    return MinJerkWaypoints(np.array(times), np.array(positions), np.array(quaternions))


register("reference", "hold", hold, context=True)
register("reference", "waypoints", waypoints, context=True)
register("reference", "posture", posture, context=True)
register("reference", "carry_then_reach", carry_then_reach, context=True)


def check_reference(spec: Any, path: str, roles: list[str]) -> None:
    """Check a ``[references.<role>]`` table without building it (kind, argument names, roles)."""
    if not isinstance(spec, Mapping):
        raise TypeError(f"{path}: expected a table with a 'kind', got {type(spec).__name__}")
    if "kind" not in spec:
        raise ValueError(f"{path}.kind: required")
    fn = factory("reference", spec["kind"], f"{path}.kind")
    rest = {k: v for k, v in spec.items() if k != "kind"}
    check_arguments(fn, rest, path, skip=1 if needs_context("reference", spec["kind"]) else 0)
    if spec["kind"] == "carry_then_reach" and rest["base"] not in roles:
        raise ValueError(f"{path}.base: no task with role {rest['base']!r} (roles: {', '.join(roles)})")


def _build_one(ctx: Context, role: str) -> Any:
    sub = Context(
        ctx.model, ctx.xi0, ctx.t_final, ctx.specs["__tasks__"][role], role, ctx.specs, ctx.built, ctx._stack
    )
    return from_spec("reference", ctx.specs[role], f"references.{role}", context=sub)


def build_references(spec, model, xi0) -> list:
    """The references of a study, in task order."""
    specs = dict(spec.references)
    specs["__tasks__"] = {t["role"]: t for t in spec.tasks}
    ctx = Context(model, xi0, spec.run.t_final, {}, "", specs)
    return [ctx.reference(role) for role in spec.roles]
