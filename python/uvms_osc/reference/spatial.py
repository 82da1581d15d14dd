"""Spatial algebra for the NumPy reference, in the conventions of ``docs/design.md``.

Every 6-vector is *linear first*: a motion is ``V = [v; w]`` and a force (wrench) is
``f = [f; n]``. Quaternions are scalar first, ``q = [eta, eps1, eps2, eps3]`` (seed, Sec. 2),
and compose by the Hamilton product.

Frame names follow the monogram habit of ``style.md``: ``R_AB`` rotates B-coordinates into
A-coordinates, ``p_AB`` is the position of B's origin from A's origin in A-coordinates, and
``X_AB`` is the 6x6 motion transform that re-expresses a motion given at B's origin in
B-coordinates at A's origin in A-coordinates.
"""

from __future__ import annotations

import numpy as np

from ..quaternion import conjugate as quat_conjugate
from ..quaternion import multiply_vector_form as quat_multiply
from ..quaternion import rate_matrix as quat_rate_matrix
from ..quaternion import skew
from ..quaternion import to_matrix as quat_to_matrix

__all__ = [
    "skew",
    "crm",
    "crf",
    "motion_transform",
    "rot_x",
    "rot_y",
    "rot_z",
    "rpy_matrix",
    "axis_angle_matrix",
    "quat_to_matrix",
    "quat_multiply",
    "quat_conjugate",
    "quat_from_axis_angle",
    "quat_from_rpy",
    "quat_rate_matrix",
]


# --------------------------------------------------------------------------------------
# 3-vectors and the quaternion maps shared with the runtime
# --------------------------------------------------------------------------------------
# ``skew`` is the skew-symmetry map S(a) of the seed's eq. (2), ``S(a) b = a x b``.
# ``quat_to_matrix`` is ``R(q) = I + 2 eta S(eps) + 2 S(eps)^2`` for a unit quaternion
# (Fossen 2011, Ch. 2; the caller normalizes ``q``), ``quat_rate_matrix`` is
# ``T_q(q) = 1/2 [-eps^T; eta I + S(eps)]`` of eq. (2), ``quat_multiply`` the Hamilton
# product ``a ⊗ b`` in its vector form. They are defined once, in ``uvms_osc.quaternion``.


# --------------------------------------------------------------------------------------
# Spatial cross products (design.md, "Spatial vectors")
# --------------------------------------------------------------------------------------
def crm(V: np.ndarray) -> np.ndarray:
    """Motion cross product matrix: ``crm(V) U = [w x u_lin + v x u_ang; w x u_ang]``."""
    v, w = V[:3], V[3:]
    out = np.zeros((6, 6))
    out[:3, :3] = skew(w)
    out[:3, 3:] = skew(v)
    out[3:, 3:] = skew(w)
    return out


def crf(V: np.ndarray) -> np.ndarray:
    """Force cross product matrix: ``crf(V) h = [w x h_lin; v x h_lin + w x h_ang]``.

    It equals ``-crm(V)^T``; written out here so that the reader sees the Kirchhoff form.
    """
    v, w = V[:3], V[3:]
    out = np.zeros((6, 6))
    out[:3, :3] = skew(w)
    out[3:, :3] = skew(v)
    out[3:, 3:] = skew(w)
    return out


def motion_transform(R_AB: np.ndarray, p_AB: np.ndarray) -> np.ndarray:
    """``X_AB``: a motion at B's origin in B-coordinates, re-expressed at A's origin in A.

    With ``V_B = [v; w]``: ``w_A = R_AB w`` and the velocity of the point at A's origin is
    ``v_A = R_AB v + p_AB x (R_AB w)``, so ``X_AB = [[R, S(p) R], [0, R]]``.
    """
    X = np.zeros((6, 6))
    X[:3, :3] = R_AB
    X[:3, 3:] = skew(p_AB) @ R_AB
    X[3:, 3:] = R_AB
    return X


# --------------------------------------------------------------------------------------
# Rotation matrices
# --------------------------------------------------------------------------------------
def rot_x(a: float) -> np.ndarray:
    """The rotation by ``a`` rad about x, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """The rotation by ``a`` rad about y, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """The rotation by ``a`` rad about z, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF placement rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (api.md, model schema)."""
    roll, pitch, yaw = rpy
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def axis_angle_matrix(axis: np.ndarray, theta: float) -> np.ndarray:
    """Rodrigues: ``Rot(a, theta) = I + sin(theta) S(a) + (1 - cos(theta)) S(a)^2``, |a| = 1."""
    Sa = skew(axis)
    return np.eye(3) + np.sin(theta) * Sa + (1.0 - np.cos(theta)) * (Sa @ Sa)


# --------------------------------------------------------------------------------------
# Quaternions, scalar first (seed, Sec. 2)
# --------------------------------------------------------------------------------------


def quat_from_axis_angle(axis: np.ndarray, theta: float) -> np.ndarray:
    """The unit quaternion of ``Rot(axis, theta)``: ``[cos(theta/2), sin(theta/2) axis]``."""
    out = np.empty(4)
    out[0] = np.cos(0.5 * theta)
    out[1:] = np.sin(0.5 * theta) * np.asarray(axis, dtype=float)
    return out


def quat_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """Quaternion of ``Rz(yaw) Ry(pitch) Rx(roll)``: ``qz(yaw) ⊗ qy(pitch) ⊗ qx(roll)``."""
    roll, pitch, yaw = rpy
    qx = quat_from_axis_angle(np.array([1.0, 0.0, 0.0]), roll)
    qy = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), pitch)
    qz = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), yaw)
    return quat_multiply(quat_multiply(qz, qy), qx)
