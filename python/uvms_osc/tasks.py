"""Tasks ``x_i = f_i(xi)`` (eqs. 3-4) for the task-priority controller.

A task supplies its Jacobian ``J_i`` (``x_dot_i = J_i zeta``, eq. 4), the bias acceleration
``J_dot_i zeta`` (eq. 5), and, for the task laws, its error against a reference and the
error rate. Users subclass :class:`Task`; the built-in tasks also have a
:meth:`Task.native_spec` that the Rust controller recognises, so it can evaluate them
without calling back into Python.

Conventions (``docs/design.md``):

- :class:`FrameTask` — 6-D pose of a named frame. Velocity ``[p_dot^I; w^I]`` (inertial).
  Error ``[p - p_d; vec(q ⊗ q_d*)]`` with the error quaternion flipped to a nonnegative
  scalar part. Error rate ``[p_dot - p_dot_d; w^I - w_d^I]``.
- :class:`PositionTask` — the three position rows of the above.
- :class:`JointTask` — ``x = theta``, ``J = [0 I_n]``.

Kinematic quantities are evaluated on the ``model`` passed in (the controller passes its
estimate; the kinematics are assumed known, only the hydrodynamics are wrong).
"""

from __future__ import annotations

import numpy as np

from . import quaternion as quat
from ._native import mirrored

__all__ = ["Task", "FrameTask", "PositionTask", "JointTask"]


class Task:
    """Base class of a task. Subclasses set :attr:`dim` and override the kinematic methods.

    Required: :meth:`jacobian`, :meth:`bias_acceleration`, :meth:`error`,
    :meth:`error_rate`, :meth:`reference_acceleration`. :meth:`velocity` defaults to
    ``J zeta``; :meth:`value` / :meth:`reference_value` (used only for logging) default
    to empty vectors.
    """

    #: number of task coordinates (rows of the Jacobian)
    dim: int = 0
    #: a short name used in logs and result files
    name: str = "task"

    def bind(self, model) -> Task:
        """Hook called once by the controller with its model (e.g. to size the task)."""
        return self

    def jacobian(self, model, xi: np.ndarray) -> np.ndarray:
        """``J_i(xi)``, shape ``(dim, nv)``."""
        raise NotImplementedError

    def bias_acceleration(self, model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """``J_dot_i zeta``, shape ``(dim,)``."""
        raise NotImplementedError

    def velocity(self, model, xi: np.ndarray, zeta: np.ndarray) -> np.ndarray:
        """``x_dot_i = J_i zeta``, shape ``(dim,)``."""
        return self.jacobian(model, xi) @ zeta

    def value(self, model, xi: np.ndarray) -> np.ndarray:
        """The task coordinates, in the layout of :meth:`reference_value` (for logging)."""
        return np.zeros(0)

    def reference_value(self, reference) -> np.ndarray:
        """The desired task coordinates of ``reference`` (same layout as :meth:`value`)."""
        return np.zeros(0)

    def error(self, model, xi: np.ndarray, reference) -> np.ndarray:
        """``x_tilde_i = x_i - x_i^d``, shape ``(dim,)``."""
        raise NotImplementedError

    def error_rate(self, model, xi: np.ndarray, zeta: np.ndarray, reference) -> np.ndarray:
        """``x_tilde_dot_i``, shape ``(dim,)``."""
        raise NotImplementedError

    def reference_acceleration(self, reference) -> np.ndarray:
        """Feedforward ``x_ddot_i^d``, shape ``(dim,)``."""
        raise NotImplementedError

    def native_spec(self):
        """The task as plain data that the Rust controller evaluates natively, or ``None``
        (the default: the controller calls :meth:`jacobian` and friends back). The built-in
        kinds are ``{"kind": "frame", "frame": name}``, ``{"kind": "position", "frame": name}``
        and ``{"kind": "joint"}``. A subclass of a built-in task is mirrored only if it defines
        ``native_spec`` itself (the exact-class rule of ``docs/design.md``), since it may
        change what the task computes."""
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim})"


class _FrameKinematics(Task):
    """Shared frame evaluation with a one-entry cache.

    The simulation asks for the Jacobian in the controller and again for the error rate at
    the same state; the cache (keyed on the model object and the bytes of ``xi``)
    avoids the second evaluation, which matters for the pure-NumPy model.
    """

    def __init__(self, frame: str):
        if not isinstance(frame, str):
            raise TypeError("frame: expected a frame name (str)")
        self.frame = frame
        self._J_key: tuple[object, bytes] | None = None
        self._J: np.ndarray | None = None
        self._pose_key: tuple[object, bytes] | None = None
        self._pose: tuple[np.ndarray, np.ndarray] | None = None

    def _jacobian6(self, model, xi):
        key = np.asarray(xi, dtype=float).tobytes()
        if self._J_key is None or self._J_key[0] is not model or self._J_key[1] != key:
            self._J = np.asarray(model.frame_jacobian(xi, self.frame), dtype=float)
            self._J_key = (model, key)
        return self._J

    def _pose6(self, model, xi):
        key = np.asarray(xi, dtype=float).tobytes()
        if self._pose_key is None or self._pose_key[0] is not model or self._pose_key[1] != key:
            p, q = model.frame_pose(xi, self.frame)
            self._pose = (np.asarray(p, dtype=float), np.asarray(q, dtype=float))
            self._pose_key = (model, key)
        return self._pose


class FrameTask(_FrameKinematics):
    """6-D pose task of ``frame``: ``x_dot = [p_dot^I; w^I]`` (see the module docstring).

    References are :class:`~uvms_osc.trajectories.PoseReference`. :meth:`value` is the
    7-vector ``[p; q]`` (position, scalar-first quaternion).
    """

    dim = 6

    def __init__(self, frame: str):
        super().__init__(frame)
        self.name = frame

    def jacobian(self, model, xi):
        """``J_i(xi)``, (6, nv): ``zeta`` to the frame's ``[p_dot^I; w^I]`` (m/s, rad/s)."""
        return self._jacobian6(model, xi)

    def bias_acceleration(self, model, xi, zeta):
        """``J_dot_i zeta``, (6,): ``[p_ddot^I; w_dot^I]`` at ``zeta_dot = 0`` (m/s^2, rad/s^2)."""
        return np.asarray(model.frame_bias_acceleration(xi, zeta, self.frame), dtype=float)

    def velocity(self, model, xi, zeta):
        """``[p_dot^I; w^I]`` of the frame, (6,), m/s and rad/s."""
        return self._jacobian6(model, xi) @ zeta

    def value(self, model, xi):
        """``[p; q]``, (7,): inertial position (m) and scalar-first unit quaternion."""
        p, q = self._pose6(model, xi)
        return np.concatenate((p, q))

    def reference_value(self, reference):
        """``[p_d; q_d]`` of a :class:`~uvms_osc.trajectories.PoseReference`, (7,)."""
        return np.concatenate((reference.position, reference.quaternion))

    def error(self, model, xi, reference):
        """``[p - p_d; vec(q ⊗ q_d*)]``, (6,): m, and the error quaternion's vector part."""
        p, q = self._pose6(model, xi)
        return np.concatenate((p - reference.position, quat.attitude_error(q, reference.quaternion)))

    def error_rate(self, model, xi, zeta, reference):
        """``[p_dot - p_dot_d; w^I - w_d^I]``, (6,), m/s and rad/s."""
        return self.velocity(model, xi, zeta) - reference.twist

    def reference_acceleration(self, reference):
        """``[p_ddot_d; w_dot_d^I]``, (6,), m/s^2 and rad/s^2."""
        return reference.twist_rate

    def native_spec(self):
        """``{"kind": "frame", "frame": name}``, or None for a subclass (see :meth:`Task.native_spec`)."""
        return {"kind": "frame", "frame": self.frame} if mirrored(self, FrameTask) else None

    def __repr__(self):
        return f"FrameTask({self.frame!r})"


class PositionTask(_FrameKinematics):
    """3-D position task of ``frame`` (the position rows of :class:`FrameTask`).

    References need ``position``, ``velocity`` and ``acceleration`` attributes, e.g. a
    :class:`~uvms_osc.trajectories.PoseReference` (its attitude is ignored).
    """

    dim = 3

    def __init__(self, frame: str):
        super().__init__(frame)
        self.name = f"{frame}_position"

    def jacobian(self, model, xi):
        """The position rows of the frame's Jacobian, (3, nv)."""
        return self._jacobian6(model, xi)[:3]

    def bias_acceleration(self, model, xi, zeta):
        """``J_dot_i zeta``, (3,): ``p_ddot^I`` at ``zeta_dot = 0``, m/s^2."""
        return np.asarray(model.frame_bias_acceleration(xi, zeta, self.frame), dtype=float)[:3]

    def velocity(self, model, xi, zeta):
        """``p_dot^I`` of the frame, (3,), m/s."""
        return self._jacobian6(model, xi)[:3] @ zeta

    def value(self, model, xi):
        """The frame's inertial position, (3,), m."""
        return self._pose6(model, xi)[0].copy()

    def reference_value(self, reference):
        """The reference's ``position``, (3,), m."""
        return np.asarray(reference.position, dtype=float)

    def error(self, model, xi, reference):
        """``p - p_d``, (3,), m."""
        return self._pose6(model, xi)[0] - reference.position

    def error_rate(self, model, xi, zeta, reference):
        """``p_dot - p_dot_d``, (3,), m/s."""
        return self.velocity(model, xi, zeta) - reference.velocity

    def reference_acceleration(self, reference):
        """The reference's ``acceleration``, (3,), m/s^2."""
        return np.asarray(reference.acceleration, dtype=float)

    def native_spec(self):
        """``{"kind": "position", "frame": name}``, or None for a subclass (see :meth:`Task.native_spec`)."""
        return {"kind": "position", "frame": self.frame} if mirrored(self, PositionTask) else None

    def __repr__(self):
        return f"PositionTask({self.frame!r})"


class JointTask(Task):
    """All joint angles: ``x = theta``, ``J = [0_{n x 6} I_n]``, ``J_dot = 0``.

    ``n_joints`` may be omitted; the controller sizes the task from its model (:meth:`bind`).
    References are :class:`~uvms_osc.trajectories.JointReference`.
    """

    name = "joints"

    def __init__(self, n_joints: int | None = None):
        self.dim = 0 if n_joints is None else int(n_joints)

    def bind(self, model):
        """Size the task to ``model.n_joints``; a task sized for another count is a ValueError."""
        n = int(model.n_joints)
        if self.dim not in (0, n):
            raise ValueError(f"JointTask: sized for {self.dim} joints, model has {n}")
        self.dim = n
        return self

    def _n(self, xi):
        return xi.shape[0] - 7

    def jacobian(self, model, xi):
        """``[0_{n x 6} I_n]``, (n, nv)."""
        n = self._n(xi)
        J = np.zeros((n, 6 + n))
        J[:, 6:] = np.eye(n)
        return J

    def bias_acceleration(self, model, xi, zeta):
        """Zeros, (n,): the joint task's Jacobian is constant."""
        return np.zeros(self._n(xi))

    def velocity(self, model, xi, zeta):
        """``theta_dot``, (n,), rad/s."""
        return np.array(zeta[6:], dtype=float)

    def value(self, model, xi):
        """``theta``, (n,), rad."""
        return np.array(xi[7:], dtype=float)

    def reference_value(self, reference):
        """The reference's ``theta``, (n,), rad."""
        return np.asarray(reference.theta, dtype=float)

    def error(self, model, xi, reference):
        """``theta - theta_d``, (n,), rad."""
        return xi[7:] - reference.theta

    def error_rate(self, model, xi, zeta, reference):
        """``theta_dot - theta_dot_d``, (n,), rad/s."""
        return zeta[6:] - reference.theta_dot

    def reference_acceleration(self, reference):
        """The reference's ``theta_ddot``, (n,), rad/s^2."""
        return np.asarray(reference.theta_ddot, dtype=float)

    def native_spec(self):
        """``{"kind": "joint"}``, or None for a subclass (see :meth:`Task.native_spec`)."""
        return {"kind": "joint"} if mirrored(self, JointTask) else None

    def __repr__(self):
        return "JointTask()"
