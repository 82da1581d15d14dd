"""Unit quaternions, scalar first: ``q = [eta, e1, e2, e3]`` (Hamilton product).

A quaternion here always maps a frame to the inertial frame, as ``q`` in ``xi`` does
(see ``docs/design.md``). This is the one Python home of the quaternion maps, the
exponential and the attitude-error sign rule: the tasks, the trajectories, the
integrators, the study and the NumPy reference (``uvms_osc.reference.spatial``) all use
these. They are small on purpose so the Rust side can mirror them.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

__all__ = [
    "skew",
    "multiply",
    "multiply_vector_form",
    "conjugate",
    "normalize",
    "to_matrix",
    "from_rpy",
    "to_rpy",
    "exp",
    "log",
    "attitude_error",
    "attitude_angle",
    "rate_matrix",
]


def skew(a: np.ndarray) -> np.ndarray:
    """``S(a)`` with ``S(a) b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q``."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def multiply_vector_form(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b = [a0 b0 - a_v . b_v; a0 b_v + b0 a_v + a_v x b_v]``.

    The same product as :func:`multiply`, summed in another order, so the two agree to
    rounding only. The NumPy reference (``uvms_osc.reference.spatial.quat_multiply``) and
    the ``"euler_exp"`` integrator use this vector form, the tasks and the trajectories the
    component form; both are kept so that every number stays bitwise what it was.
    """
    a0, av = a[0], a[1:]
    b0, bv = b[0], b[1:]
    out = np.empty(4)
    out[0] = a0 * b0 - av @ bv
    out[1:] = a0 * bv + b0 * av + np.cross(av, bv)
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """``q*`` (the inverse of a unit quaternion)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def normalize(q: np.ndarray) -> np.ndarray:
    """``q / |q|``."""
    return np.asarray(q, dtype=float) / np.linalg.norm(q)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``R(q) = I + 2 eta S(e) + 2 S(e)^2`` (frame to inertial)."""
    eta = q[0]
    e = np.asarray(q[1:4], dtype=float)
    S = skew(e)
    return np.eye(3) + 2.0 * eta * S + 2.0 * S @ S


def from_rpy(rpy: Iterable[float]) -> np.ndarray:
    """Quaternion of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (URDF / ZYX Euler convention)."""
    r, p, y = (0.5 * float(a) for a in rpy)
    qx = np.array([np.cos(r), np.sin(r), 0.0, 0.0])
    qy = np.array([np.cos(p), 0.0, np.sin(p), 0.0])
    qz = np.array([np.cos(y), 0.0, 0.0, np.sin(y)])
    return multiply(qz, multiply(qy, qx))


def to_rpy(q: np.ndarray) -> np.ndarray:
    """Inverse of :func:`from_rpy` (pitch in ``[-pi/2, pi/2]``)."""
    R = to_matrix(q)
    pitch = -np.arcsin(np.clip(R[2, 0], -1.0, 1.0))
    roll = np.arctan2(R[2, 1], R[2, 2])
    yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def exp(r: np.ndarray) -> np.ndarray:
    """``exp(r / 2)`` as a unit quaternion: the rotation by angle ``|r|`` about ``r / |r|``.

    The one quaternion exponential of the package: the trajectories interpolate with it, and
    ``q <- q ⊗ exp(dt w)`` is the attitude update of the ``"euler_exp"`` integrator (the
    exact rotation by a constant body rate ``w`` over ``dt``, design.md).
    """
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return normalize(np.array([1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]]))
    half = 0.5 * angle
    return np.concatenate(([np.cos(half)], np.sin(half) / angle * np.asarray(r, dtype=float)))


def log(q: np.ndarray) -> np.ndarray:
    """Rotation vector ``angle * axis`` of ``q``, the shorter rotation (angle in ``[0, pi]``)."""
    q = np.asarray(q, dtype=float)
    if q[0] < 0.0:
        q = -q
    s = float(np.linalg.norm(q[1:4]))
    if s < 1e-12:
        return 2.0 * q[1:4]
    return 2.0 * np.arctan2(s, q[0]) / s * q[1:4]


def attitude_error(q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
    """Vector part of ``q_e = q ⊗ q_d*``, with ``q_e`` flipped to a nonnegative scalar part.

    "Actual minus desired", expressed in the inertial frame (eelume.md pitfall: this
    sign, not eq. (37) read literally, is the stabilizing one with eq. (23)).
    """
    q_e = multiply(q, conjugate(q_d))
    return -q_e[1:4] if q_e[0] < 0.0 else q_e[1:4]


def attitude_angle(e_att: np.ndarray) -> np.ndarray:
    """Angle of the error rotation, ``2 asin(|vec(q_e)|)`` (rad), row-wise.

    ``e_att`` is :func:`attitude_error` (or rows of it); the angle is in ``[0, pi]``.
    """
    return 2.0 * np.arcsin(np.clip(np.linalg.norm(e_att, axis=-1), 0.0, 1.0))


def rate_matrix(q: np.ndarray) -> np.ndarray:
    """``T_q(q) = 1/2 [-e^T; eta I + S(e)]`` (eq. 2): ``q_dot = T_q(q) w_B``."""
    eta = q[0]
    e = np.asarray(q[1:4], dtype=float)
    T = np.empty((4, 3))
    T[0] = -0.5 * e
    T[1:] = 0.5 * (eta * np.eye(3) + skew(e))
    return T
