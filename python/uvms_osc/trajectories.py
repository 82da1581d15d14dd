"""Smooth analytic task references (the paper's ``x_i^d(t)`` and its derivatives).

Two reference *values* and the trajectories that produce them:

- :class:`PoseReference` — desired pose and its first two derivatives, for
  :class:`~uvms_osc.tasks.FrameTask` and :class:`~uvms_osc.tasks.PositionTask`.
  Angular velocity and acceleration are inertial-frame vectors, to match the task
  velocity ``[p_dot^I; w^I]``.
- :class:`JointReference` — desired joint angles, rates and accelerations, for
  :class:`~uvms_osc.tasks.JointTask`.

A *trajectory* is any callable ``t -> reference``; a reference value that is not
callable is a constant trajectory. :class:`MinJerkWaypoints` is the family the study
uses; the Rust native simulator mirrors exactly this math (each of the three classes hands
it its data through ``native_spec()``), so keep it simple:

On segment ``k`` (``t_k <= t <= t_{k+1}``, ``T = t_{k+1} - t_k``, ``u = (t - t_k) / T``) the
minimum-jerk rest-to-rest time scaling is

    s(u) = 10 u^3 - 15 u^4 + 6 u^5,   s_dot = s'(u) / T,   s_ddot = s''(u) / T^2,

the position moves on the straight line ``p = p_k + s (p_{k+1} - p_k)``, and the attitude
turns about one constant *inertial* axis,

    r_k = log(q_{k+1} ⊗ q_k*) = phi_k * axis_k      (the shorter rotation, phi_k in [0, pi])
    q(t) = exp(s r_k / 2) ⊗ q_k,   w^I = s_dot r_k,   w_dot^I = s_ddot r_k.

Before the first waypoint the reference rests at the first pose; after the last one it
rests at the last. Velocity and acceleration are zero at every waypoint, so the pieces
join with continuous position, velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import quaternion as quat
from ._native import mirrored

__all__ = [
    "PoseReference",
    "JointReference",
    "MinJerkWaypoints",
    "min_jerk",
    "evaluate",
]


def _vec(x: ArrayLike, n: int, name: str) -> np.ndarray:
    a = np.array(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: non-finite value")
    return a


@dataclass(frozen=True)
class PoseReference:
    """Desired pose of a frame: inertial position and frame-to-inertial quaternion.

    ``velocity``/``acceleration`` are ``p_dot^I``/``p_ddot^I``; ``angular_velocity`` and
    ``angular_acceleration`` are ``w^I``/``w_dot^I`` (inertial frame). Missing rates are zero.
    """

    position: np.ndarray
    quaternion: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    angular_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vec(self.position, 3, "position"))
        q = _vec(self.quaternion, 4, "quaternion")
        nq = np.linalg.norm(q)
        if nq < 1e-9:
            raise ValueError("quaternion: zero norm")
        object.__setattr__(self, "quaternion", q / nq)
        for name in ("velocity", "angular_velocity", "acceleration", "angular_acceleration"):
            object.__setattr__(self, name, _vec(getattr(self, name), 3, name))

    @classmethod
    def _trusted(
        cls,
        position: np.ndarray,
        quaternion: np.ndarray,
        velocity: np.ndarray,
        angular_velocity: np.ndarray,
        acceleration: np.ndarray,
        angular_acceleration: np.ndarray,
    ) -> PoseReference:
        """Build from float arrays already known to be finite and of the right shapes (the
        trajectory classes' hot path); only the quaternion normalisation of ``__post_init__``
        is kept."""
        self = object.__new__(cls)
        for name, value in (
            ("position", position),
            ("velocity", velocity),
            ("angular_velocity", angular_velocity),
            ("acceleration", acceleration),
            ("angular_acceleration", angular_acceleration),
        ):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "quaternion", quaternion / np.linalg.norm(quaternion))
        return self

    @property
    def twist(self) -> np.ndarray:
        """``[p_dot^I; w^I]`` (6,)."""
        return np.concatenate((self.velocity, self.angular_velocity))

    @property
    def twist_rate(self) -> np.ndarray:
        """``[p_ddot^I; w_dot^I]`` (6,), the feedforward ``x_ddot_d`` of a pose task."""
        return np.concatenate((self.acceleration, self.angular_acceleration))

    def native_spec(self) -> dict[str, Any] | None:
        """The reference as plain data for the native loop (``docs/design.md``, "The native
        protocol"): ``{"kind": "pose", "position", "quaternion", "velocity",
        "angular_velocity", "acceleration", "angular_acceleration"}``, lists of floats.
        ``None`` for a subclass that does not define its own ``native_spec``."""
        if not mirrored(self, PoseReference):
            return None
        return {
            "kind": "pose",
            "position": self.position.tolist(),
            "quaternion": self.quaternion.tolist(),
            "velocity": self.velocity.tolist(),
            "angular_velocity": self.angular_velocity.tolist(),
            "acceleration": self.acceleration.tolist(),
            "angular_acceleration": self.angular_acceleration.tolist(),
        }


@dataclass(frozen=True)
class JointReference:
    """Desired joint angles ``theta_d`` with rates and accelerations (zero if omitted)."""

    theta: np.ndarray
    theta_dot: np.ndarray | None = None
    theta_ddot: np.ndarray | None = None

    def __post_init__(self) -> None:
        th = np.array(self.theta, dtype=float).reshape(-1)
        if not np.all(np.isfinite(th)):
            raise ValueError("theta: non-finite value")
        n = th.size
        object.__setattr__(self, "theta", th)
        for name in ("theta_dot", "theta_ddot"):
            v = getattr(self, name)
            object.__setattr__(self, name, np.zeros(n) if v is None else _vec(v, n, name))

    def native_spec(self) -> dict[str, Any] | None:
        """``{"kind": "joint", "theta", "theta_dot", "theta_ddot"}``, lists of floats (see
        :meth:`PoseReference.native_spec`)."""
        if not mirrored(self, JointReference):
            return None
        assert self.theta_dot is not None and self.theta_ddot is not None  # set by __post_init__
        return {
            "kind": "joint",
            "theta": self.theta.tolist(),
            "theta_dot": self.theta_dot.tolist(),
            "theta_ddot": self.theta_ddot.tolist(),
        }


def min_jerk(u: float) -> tuple[float, float, float]:
    """Quintic rest-to-rest scaling ``s(u)`` and its first two derivatives in ``u``."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    u2 = u * u
    u3 = u2 * u
    s = u3 * (10.0 - 15.0 * u + 6.0 * u2)
    ds = 30.0 * u2 * (1.0 - 2.0 * u + u2)
    dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    return s, ds, dds


class MinJerkWaypoints:
    """Piecewise minimum-jerk pose trajectory through waypoints (see the module docstring).

    Calling the object with a time ``t`` (s) returns a :class:`PoseReference`.

    Parameters
    ----------
    times : array_like, shape (K,)
        Strictly increasing times, s.
    positions : array_like, shape (K, 3)
        Inertial positions, m.
    attitudes : array_like, shape (K, 4) or (K, 3), optional
        Frame-to-inertial quaternions (scalar first), or roll-pitch-yaw angles with
        ``R = Rz(yaw) Ry(pitch) Rx(roll)``, rad; ``None`` keeps the identity.
    """

    def __init__(self, times: ArrayLike, positions: ArrayLike, attitudes: ArrayLike | None = None) -> None:
        t = np.array(times, dtype=float).reshape(-1)
        if t.size < 1 or not np.all(np.isfinite(t)):
            raise ValueError("times: expected a non-empty finite 1-D array")
        if np.any(np.diff(t) <= 0.0):
            raise ValueError("times: must be strictly increasing")
        p = np.array(positions, dtype=float)
        if p.shape != (t.size, 3) or not np.all(np.isfinite(p)):
            raise ValueError(f"positions: expected finite shape ({t.size}, 3), got {p.shape}")
        if attitudes is None:
            q = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
        else:
            a = np.array(attitudes, dtype=float)
            if a.shape == (t.size, 4):
                q = a / np.linalg.norm(a, axis=1, keepdims=True)
            elif a.shape == (t.size, 3):
                q = np.array([quat.from_rpy(r) for r in a])
            else:
                raise ValueError(
                    f"attitudes: expected shape ({t.size}, 4) quaternions or ({t.size}, 3) rpy, got {a.shape}"
                )
            if not np.all(np.isfinite(q)):
                raise ValueError("attitudes: non-finite value")
        self.times = t
        self.positions = p
        self.quaternions = q
        # r_k = phi_k axis_k (inertial), the constant rotation vector of segment k.
        self.rotation_vectors = np.array(
            [quat.log(quat.multiply(q[k + 1], quat.conjugate(q[k]))) for k in range(t.size - 1)]
        ).reshape(-1, 3)

    def __call__(self, t: float) -> PoseReference:
        """The same as :meth:`evaluate`."""
        return self.evaluate(t)

    def evaluate(self, t: float) -> PoseReference:
        """The :class:`PoseReference` at time ``t`` (s); at rest outside the waypoints' span."""
        times = self.times
        if t <= times[0] or times.size == 1:
            return self._rest(0)
        if t >= times[-1]:
            return self._rest(-1)
        k = int(np.searchsorted(times, t, side="right")) - 1
        T = times[k + 1] - times[k]
        s, ds, dds = min_jerk((t - times[k]) / T)
        s_dot, s_ddot = ds / T, dds / (T * T)
        dp = self.positions[k + 1] - self.positions[k]
        r = self.rotation_vectors[k]
        return PoseReference._trusted(
            position=self.positions[k] + s * dp,
            quaternion=quat.multiply(quat.exp(s * r), self.quaternions[k]),
            velocity=s_dot * dp,
            angular_velocity=s_dot * r,
            acceleration=s_ddot * dp,
            angular_acceleration=s_ddot * r,
        )

    def _rest(self, k: int) -> PoseReference:
        z = np.zeros(3)
        return PoseReference._trusted(
            self.positions[k].copy(), self.quaternions[k], z, z.copy(), z.copy(), z.copy()
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data description (times, positions, quaternions), e.g. for a Rust mirror."""
        return {
            "kind": "min_jerk_waypoints",
            "times": self.times.tolist(),
            "positions": self.positions.tolist(),
            "quaternions": self.quaternions.tolist(),
        }

    def native_spec(self) -> dict[str, Any] | None:
        """:meth:`to_dict` plus the segments' ``rotation_vectors`` ((K-1) x 3), the data the
        native loop evaluates with the same math (see :meth:`PoseReference.native_spec`).
        ``None`` for a subclass that does not define its own ``native_spec``."""
        if not mirrored(self, MinJerkWaypoints):
            return None
        spec = self.to_dict()
        spec["rotation_vectors"] = self.rotation_vectors.tolist()
        return spec

    def __repr__(self) -> str:
        return f"MinJerkWaypoints({self.times.size} waypoints, t in [{self.times[0]}, {self.times[-1]}])"


def evaluate(trajectory: Any, t: float) -> Any:
    """The reference of ``trajectory`` at ``t``: ``trajectory(t)`` if callable, else itself."""
    return trajectory(t) if callable(trajectory) else trajectory
