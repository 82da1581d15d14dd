"""URDF in and out: a robot description plus hydrodynamics, as the api.md schema dict.

``read_urdf(path, hydrodynamics=None, base_link=None)`` turns a URDF file (and optionally a
TOML sidecar with the hydrodynamics) into the schema dict that ``Model.from_dict`` builds,
for the Rust core and the NumPy reference alike; ``Model.from_urdf`` is that plus
``from_dict``. ``write_urdf(spec, path, hydrodynamics=None)`` writes a schema dict back out
as URDF plus sidecar, so that reading it back gives the same dynamics. docs/urdf.md is the
user's page: the mapping, the sidecar format, the UUV Simulator block and its conventions,
what is exact and what is an approximation.

Only the standard library's XML parser is used; meshes and visuals are ignored. The module
does not load the NumPy reference (``uvms_osc.reference``), so ``uvms_osc.Model.from_urdf``
stays on the runtime's side of the package layers.

The mapping, in short (conventions of docs/design.md):

- the root link is the floating base; ``revolute`` and ``continuous`` joints are our joints,
  numbered in file order (parents before children);
- ``<joint><origin xyz rpy/>`` is our joint placement (same ``Rz Ry Rx`` convention) and
  ``<axis>`` our axis (normalized); the child link frame is the joint frame;
- ``<inertial><origin xyz rpy/>``: ``com = xyz``, ``I_c = R(rpy) I R(rpy)^T`` (the inertia
  tensor is given in the inertial frame; ours is in link axes);
- a ``fixed`` joint merges its child into the parent: masses, CoGs and inertias by the
  parallel-axis theorem (exact), volumes and CoBs by the volume-weighted centroid (exact),
  added mass by the 6x6 congruence ``X^T M_A X`` to the parent origin (exact), diagonal
  damping by the diagonal of the same congruence (an approximation, see docs/urdf.md);
  the merged link's name stays as an extra frame;
- ``prismatic``, ``planar``, ``floating``, ``<mimic>``, a second root, a kinematic loop, a
  missing link and xacro raise ``ModelError`` naming the joint or link.
"""

from __future__ import annotations

import math
import os
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .quaternion import skew

__all__ = [
    "URDFModel",
    "read_urdf",
    "parse_urdf",
    "spec_from_urdf",
    "write_urdf",
    "urdf_string",
    "sidecar_string",
    "matrix_to_rpy",
    "rpy_matrix",
    "DEFAULT_GRAVITY",
    "DEFAULT_FLUID_DENSITY",
]

#: URDF worlds are z-up (ROS REP 103, Gazebo), so gravity points along -z unless the
#: sidecar says otherwise.
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
#: Fresh water, kg/m^3, unless the sidecar or the UUV Simulator plugin says otherwise.
DEFAULT_FLUID_DENSITY = 1000.0

_XACRO_NS = "http://www.ros.org/wiki/xacro"
_SUPPORTED_MOVING = ("revolute", "continuous")
#: Relative tolerance of the inertia checks (as the model's own validation).
_TOL = 1e-9


def _model_error():
    """``uvms_osc.ModelError`` (the core's; the reference raises it for URDF input too)."""
    from ._core import ModelError

    return ModelError


def _fail(message: str):
    return _model_error()(message)


# ======================================================================================
# Small geometry helpers
# ======================================================================================
def rpy_matrix(rpy) -> np.ndarray:
    """URDF's placement rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (docs/design.md)."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """``(roll, pitch, yaw)`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (the URDF convention).

    At gimbal lock (``|pitch| = pi/2``) roll is set to 0 and the rest goes into yaw.
    """
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    else:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def _principal_axes(I_c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(moments, R)`` with ``I_c = R diag(moments) R^T`` and ``det R = +1``."""
    moments, R = np.linalg.eigh(0.5 * (I_c + I_c.T))
    if np.linalg.det(R) < 0.0:
        R[:, 0] = -R[:, 0]
    return moments, R


def _fmt(x: float) -> str:
    """A float written so that it reads back bit for bit."""
    return repr(float(x))


def _vec(xs) -> str:
    return " ".join(_fmt(x) for x in xs)


# ======================================================================================
# What a URDF says, before the mapping
# ======================================================================================
@dataclass
class _Body:
    """One URDF link, its own numbers, in its own link frame."""

    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about com, link axes
    volume: float = 0.0
    cob: np.ndarray = field(default_factory=lambda: np.zeros(3))
    added_mass: np.ndarray | None = None  # 6x6 at the link origin, link axes
    damping: dict | None = None


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    xyz: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    limit: dict


@dataclass
class URDFModel:
    """The result of reading a URDF.

    - ``spec``: the api.md schema dict (``Model.from_dict(spec)``).
    - ``joint_names``: the URDF joint of each of our joints, in velocity order.
    - ``joint_limits``: per URDF joint name, its ``<limit>`` attributes (``effort``,
      ``lower``, ``upper``, ``velocity``; floats). The schema has no place for them yet;
      they are kept here (docs/urdf.md).
    - ``thruster_limits``: per thruster (in ``spec["thrusters"]`` order), ``(lower,
      upper)`` in N from the sidecar, or ``None``.
    - ``thruster_names``: per thruster, its sidecar name or ``None``.
    - ``merged``: per URDF link merged away by a fixed joint, the link it was merged into.
    - ``hydrodynamics_source``: ``"sidecar"``, ``"uuv_simulator"`` or ``None`` (dry).
    """

    spec: dict
    joint_names: list[str]
    joint_limits: dict[str, dict[str, float]]
    thruster_limits: list[tuple[float, float] | None]
    thruster_names: list[str | None]
    merged: dict[str, str]
    hydrodynamics_source: str | None


# ======================================================================================
# XML parsing
# ======================================================================================
def _floats(text: str | None, n: int, where: str, default=None) -> np.ndarray:
    if text is None:
        if default is None:
            raise _fail(f"{where}: missing")
        return np.array(default, dtype=float)
    parts = text.split()
    try:
        values = np.array([float(p) for p in parts], dtype=float)
    except ValueError:
        if "${" in text or "$(" in text:
            raise _fail(f"{where}: {text!r} is a xacro expression; run xacro first") from None
        raise _fail(f"{where}: expected {n} numbers, got {text!r}") from None
    if values.size != n:
        raise _fail(f"{where}: expected {n} numbers, got {values.size} ({text!r})")
    if not np.all(np.isfinite(values)):
        raise _fail(f"{where}: not finite ({text!r})")
    return values


def _float(text: str | None, where: str, default: float | None = None) -> float:
    return float(_floats(text, 1, where, None if default is None else [default])[0])


def _origin(elem: ET.Element | None, where: str) -> tuple[np.ndarray, np.ndarray]:
    if elem is None:
        return np.zeros(3), np.zeros(3)
    xyz = _floats(elem.get("xyz"), 3, f"{where}.origin.xyz", [0.0, 0.0, 0.0])
    rpy = _floats(elem.get("rpy"), 3, f"{where}.origin.rpy", [0.0, 0.0, 0.0])
    return xyz, rpy


def _check_xacro(text: str, source: str) -> None:
    if source.endswith(".xacro"):
        raise _fail(
            f"{source}: xacro files are not supported; run `xacro {os.path.basename(source)} > robot.urdf` "
            "first and load the URDF it writes"
        )


def _parse_xml(text: str, source: str) -> ET.Element:
    _check_xacro(text, source)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        if "xacro:" in text:
            raise _fail(
                f"{source}: uses xacro (unbound prefix 'xacro:'); run xacro first and load the URDF it writes"
            ) from None
        raise _fail(f"{source}: not well-formed XML ({e})") from None
    for elem in root.iter():
        if isinstance(elem.tag, str) and elem.tag.startswith("{" + _XACRO_NS + "}"):
            local = elem.tag.split("}", 1)[1]
            raise _fail(
                f"{source}: uses xacro (<xacro:{local}>); xacro is not supported, run xacro first "
                "and load the URDF it writes"
            )
    if root.tag != "robot":
        raise _fail(f"{source}: the root element is <{root.tag}>, expected <robot>")
    return root


def _inertia_tensor(elem: ET.Element, where: str) -> np.ndarray:
    vals = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        vals[key] = _float(elem.get(key), f"{where}.inertia.{key}", 0.0)
    return np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )


def _parse_link(elem: ET.Element) -> _Body:
    name = elem.get("name")
    if not name:
        raise _fail("robot: a <link> without a name")
    where = f"link {name!r}"
    body = _Body(name)
    inertial = elem.find("inertial")
    if inertial is not None:
        xyz, rpy = _origin(inertial.find("origin"), f"{where}.inertial")
        mass_elem = inertial.find("mass")
        mass = _float(None if mass_elem is None else mass_elem.get("value"), f"{where}.inertial.mass", 0.0)
        if mass < 0.0:
            raise _fail(f"{where}.inertial.mass: must be nonnegative, got {mass}")
        inertia_elem = inertial.find("inertia")
        I_inertial = np.zeros((3, 3)) if inertia_elem is None else _inertia_tensor(inertia_elem, where)
        R = rpy_matrix(rpy)  # inertial frame -> link frame
        body.mass = mass
        body.com = xyz
        body.inertia = R @ I_inertial @ R.T
    return body


def _parse_joint(elem: ET.Element) -> _Joint:
    name = elem.get("name")
    if not name:
        raise _fail("robot: a <joint> without a name")
    where = f"joint {name!r}"
    jtype = elem.get("type")
    if jtype is None:
        raise _fail(f"{where}: missing type")
    parent = elem.find("parent")
    child = elem.find("child")
    parent_link = None if parent is None else parent.get("link")
    child_link = None if child is None else child.get("link")
    if not parent_link:
        raise _fail(f"{where}: missing <parent link=...>")
    if not child_link:
        raise _fail(f"{where}: missing <child link=...>")
    xyz, rpy = _origin(elem.find("origin"), where)
    axis_elem = elem.find("axis")
    axis = _floats(None if axis_elem is None else axis_elem.get("xyz"), 3, f"{where}.axis", [1.0, 0.0, 0.0])
    limit: dict[str, float] = {}
    limit_elem = elem.find("limit")
    if limit_elem is not None:
        for key in ("effort", "lower", "upper", "velocity"):
            if limit_elem.get(key) is not None:
                limit[key] = _float(limit_elem.get(key), f"{where}.limit.{key}")
    if elem.find("mimic") is not None:
        raise _fail(f"{where}: <mimic> joints are not supported (every joint is an independent coordinate)")
    return _Joint(name, jtype, parent_link, child_link, xyz, rpy, axis, limit)


# ======================================================================================
# Hydrodynamics: the sidecar and the UUV Simulator block
# ======================================================================================
_SIDECAR_TOP = {"fluid_density", "gravity", "links", "thrusters"}
_SIDECAR_LINK = {"volume", "cob", "added_mass", "damping"}
_SIDECAR_THRUSTER = {"link", "xyz", "direction", "limits", "time_constant", "name"}


def _np(value: Any, shape: tuple, where: str, allow_inf: bool = False) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise _fail(f"{where}: expected numbers of shape {shape}") from None
    if a.shape != shape:
        raise _fail(f"{where}: expected shape {shape}, got {a.shape}")
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        raise _fail(f"{where}: not finite")
    return a


def _keys(d: Any, allowed: set, where: str) -> None:
    if not isinstance(d, Mapping):
        raise _fail(f"{where}: expected a table, got {type(d).__name__}")
    for key in d:
        if key not in allowed:
            raise _fail(f"{where}.{key}: unknown field (expected one of: {', '.join(sorted(allowed))})")


def _added_mass_value(value: Any, where: str) -> np.ndarray:
    a = np.array(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    if a is not None and a.shape == (6,):
        return np.diag(_np(value, (6,), where))
    return _np(value, (6, 6), where)


def _load_sidecar(hydrodynamics: Any) -> tuple[dict, str]:
    if isinstance(hydrodynamics, Mapping):
        return dict(hydrodynamics), "hydrodynamics"
    path = os.fspath(hydrodynamics)
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as e:
        raise _fail(f"{path}: not valid TOML ({e})") from None
    return data, os.path.basename(path)


def _apply_sidecar(data: dict, where: str, bodies: dict[str, _Body]) -> dict:
    """Fill the bodies' hydrodynamics from the sidecar; return the top-level settings."""
    _keys(data, _SIDECAR_TOP, where)
    links = data.get("links", {}) or {}
    if not isinstance(links, Mapping):
        raise _fail(f"{where}.links: expected a table of link names")
    for name, d in links.items():
        lwhere = f"{where}.links.{name}"
        if name not in bodies:
            raise _fail(f"{lwhere}: no link {name!r} in the URDF (it has: {', '.join(bodies)})")
        _keys(d, _SIDECAR_LINK, lwhere)
        body = bodies[name]
        if "volume" in d:
            body.volume = float(_np(d["volume"], (), f"{lwhere}.volume"))
            if body.volume < 0.0:
                raise _fail(f"{lwhere}.volume: must be nonnegative, got {body.volume}")
        if "cob" in d:
            body.cob = _np(d["cob"], (3,), f"{lwhere}.cob")
        if "added_mass" in d:
            body.added_mass = _added_mass_value(d["added_mass"], f"{lwhere}.added_mass")
        if "damping" in d:
            body.damping = _sidecar_damping(d["damping"], f"{lwhere}.damping")
    settings: dict = {}
    if "fluid_density" in data:
        settings["fluid_density"] = float(_np(data["fluid_density"], (), f"{where}.fluid_density"))
    if "gravity" in data:
        settings["gravity"] = _np(data["gravity"], (3,), f"{where}.gravity").tolist()
    thrusters = data.get("thrusters", []) or []
    if isinstance(thrusters, (str, bytes)) or not isinstance(thrusters, Sequence):
        raise _fail(f"{where}.thrusters: expected a list of tables")
    parsed = []
    for j, t in enumerate(thrusters):
        twhere = f"{where}.thrusters[{j}]"
        _keys(t, _SIDECAR_THRUSTER, twhere)
        if "link" not in t:
            raise _fail(f"{twhere}.link: missing")
        if t["link"] not in bodies:
            raise _fail(f"{twhere}.link: no link {t['link']!r} in the URDF")
        direction = _np(t.get("direction"), (3,), f"{twhere}.direction")
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            raise _fail(f"{twhere}.direction: zero vector")
        limits = None
        if "limits" in t:
            # an infinite side is an unlimited side (the schema's absent f_min or f_max)
            lo, hi = _np(t["limits"], (2,), f"{twhere}.limits", allow_inf=True)
            if not lo <= hi:
                raise _fail(f"{twhere}.limits: lower {lo} above upper {hi}")
            limits = (float(lo), float(hi))
        time_constant = None
        if "time_constant" in t:
            time_constant = float(_np(t["time_constant"], (), f"{twhere}.time_constant"))
            if not time_constant >= 0.0:
                raise _fail(f"{twhere}.time_constant: expected a nonnegative number, got {time_constant}")
        parsed.append(
            {
                "link": t["link"],
                "xyz": _np(t.get("xyz", [0.0, 0.0, 0.0]), (3,), f"{twhere}.xyz"),
                "direction": direction / norm,
                "limits": limits,
                "time_constant": time_constant,
                "name": t.get("name"),
            }
        )
    settings["thrusters"] = parsed
    return settings


def _sidecar_damping(value: Any, where: str) -> dict:
    if not isinstance(value, Mapping):
        raise _fail(f"{where}: expected a table")
    kind = value.get("kind", "diagonal")
    if kind == "diagonal":
        _keys(value, {"kind", "linear", "quadratic"}, where)
        lin = _np(value.get("linear", [0.0] * 6), (6,), f"{where}.linear")
        quad = _np(value.get("quadratic", [0.0] * 6), (6,), f"{where}.quadratic")
        for key, a in (("linear", lin), ("quadratic", quad)):
            if np.any(a < 0.0):
                raise _fail(
                    f"{where}.{key}: must be nonnegative (damping opposes the motion), got {a.tolist()}"
                )
        return {"kind": "diagonal", "linear": lin, "quadratic": quad}
    if kind == "slender_cylinder":
        return dict(value)  # validated by the model (api.md, slender_cylinder)
    raise _fail(f"{where}.kind: expected 'diagonal' or 'slender_cylinder', got {kind!r}")


_UUV_KNOWN = {
    "neutrally_buoyant",
    "volume",
    "box",
    "center_of_buoyancy",
    "hydrodynamic_model",
    "metacentric_width",
    "metacentric_length",
    "submerged_height",
}
_UUV_MODEL_KNOWN = {"type", "added_mass", "linear_damping", "quadratic_damping"}
_UUV_IDENTITY = {
    "scaling_added_mass": 1.0,
    "scaling_damping": 1.0,
    "scaling_volume": 1.0,
    "offset_volume": 0.0,
    "offset_added_mass": 0.0,
    "offset_linear_damping": 0.0,
    "offset_lin_forward_speed_damping": 0.0,
    "offset_nonlin_damping": 0.0,
}


def _apply_uuv(root: ET.Element, bodies: dict[str, _Body]) -> dict | None:
    """Read UUV Simulator ``<gazebo><plugin><link name=...>`` blocks; ``None`` if there are none.

    Conventions (uuv_gazebo_plugins, ``HMFossen``/``BuoyantObject``): velocities and forces
    at the link origin in link axes; damping force ``(lin + quad |v|) v`` with negative
    coefficients, so ours are their negatives; ``added_mass`` is the positive 6x6 ``M_A``
    row by row (force ``-M_A a``), ours as is; CoB relative to the link origin, link axes.
    """
    found = False
    settings: dict = {}
    for gazebo in root.findall("gazebo"):
        for plugin in gazebo.findall("plugin"):
            links = [
                e
                for e in plugin.findall("link")
                if e.find("hydrodynamic_model") is not None or e.find("volume") is not None
            ]
            if not links:
                continue
            found = True
            rho_elem = plugin.find("fluid_density")
            if rho_elem is not None:
                settings["fluid_density"] = _float(rho_elem.text, "uuv plugin fluid_density")
            for le in links:
                name = le.get("name")
                where = f"uuv plugin link {name!r}"
                if name not in bodies:
                    raise _fail(f"{where}: no link {name!r} in the URDF")
                body = bodies[name]
                for child in le:
                    if child.tag in _UUV_IDENTITY:
                        value = _float(child.text, f"{where}.{child.tag}")
                        if value != _UUV_IDENTITY[child.tag]:
                            raise _fail(
                                f"{where}.{child.tag}: {value} is not supported; fold it into the numbers"
                            )
                    elif child.tag not in _UUV_KNOWN:
                        raise _fail(f"{where}.{child.tag}: unknown element")
                neutral = le.find("neutrally_buoyant")
                volume = le.find("volume")
                if volume is not None:
                    body.volume = _float(volume.text, f"{where}.volume")
                cob = le.find("center_of_buoyancy")
                if cob is not None:
                    body.cob = _floats(cob.text, 3, f"{where}.center_of_buoyancy")
                if (
                    neutral is not None
                    and neutral.text is not None
                    and neutral.text.strip().lower() in ("1", "true")
                ):
                    body.volume = -1.0  # resolved below, once the density is known
                hm = le.find("hydrodynamic_model")
                if hm is None:
                    continue
                mtype = (hm.findtext("type") or "").strip()
                if mtype != "fossen":
                    raise _fail(
                        f"{where}.hydrodynamic_model.type: {mtype!r} is not supported (only 'fossen'; give "
                        "the coefficients explicitly)"
                    )
                for child in hm:
                    if child.tag in _UUV_IDENTITY:
                        value = _float(child.text, f"{where}.hydrodynamic_model.{child.tag}")
                        if value != _UUV_IDENTITY[child.tag]:
                            raise _fail(
                                f"{where}.hydrodynamic_model.{child.tag}: {value} is not supported; "
                                "fold it into the coefficients"
                            )
                    elif child.tag not in _UUV_MODEL_KNOWN:
                        raise _fail(f"{where}.hydrodynamic_model.{child.tag}: not supported")
                am = hm.findtext("added_mass")
                if am is not None:
                    n = len(am.split())
                    M_A = (
                        np.diag(_floats(am, 6, f"{where}.added_mass"))
                        if n == 6
                        else _floats(am, 36, f"{where}.added_mass").reshape(6, 6)
                    )
                    eig = np.linalg.eigvalsh(0.5 * (M_A + M_A.T))
                    if eig[-1] <= 0.0 and eig[0] < 0.0:
                        raise _fail(
                            f"{where}.added_mass: negative definite; UUV Simulator takes the positive M_A "
                            "(= -[X_udot ...], SNAME derivatives negated), negate the values"
                        )
                    body.added_mass = M_A
                lin = np.zeros(6)
                quad = np.zeros(6)
                text = hm.findtext("linear_damping")
                if text is not None:
                    if len(text.split()) == 36:
                        D = _floats(text, 36, f"{where}.linear_damping").reshape(6, 6)
                        if np.any(D - np.diag(np.diag(D))):
                            raise _fail(
                                f"{where}.linear_damping: a full 6x6 matrix is not supported (diagonal only)"
                            )
                        lin = -np.diag(D)
                    else:
                        lin = -_floats(text, 6, f"{where}.linear_damping")
                text = hm.findtext("quadratic_damping")
                if text is not None:
                    quad = -_floats(text, 6, f"{where}.quadratic_damping")
                for key, a in (("linear_damping", lin), ("quadratic_damping", quad)):
                    if np.any(a < 0.0):
                        raise _fail(
                            f"{where}.{key}: positive coefficients {(-a).tolist()}; UUV Simulator's damping "
                            "force is (coef * v) with negative coefficients, a positive one adds energy"
                        )
                if np.any(lin) or np.any(quad):
                    body.damping = {"kind": "diagonal", "linear": lin, "quadratic": quad}
    if not found:
        return None
    settings["thrusters"] = []
    return settings


# ======================================================================================
# The mapping
# ======================================================================================
@dataclass
class _Cluster:
    """Links welded together by fixed joints; ``rep`` is the one that stays a link."""

    rep: str
    members: dict[str, tuple[np.ndarray, np.ndarray]]  # name -> (R_rep_k, p_rep_k)


def _lump(cluster: _Cluster, bodies: dict[str, _Body]) -> dict:
    """The merged body of a cluster, in the representative's frame (docs/urdf.md)."""
    mass = 0.0
    first = np.zeros(3)
    parts = []
    volume = 0.0
    vfirst = np.zeros(3)
    M_A = np.zeros((6, 6))
    has_added_mass = False
    damping_parts = []
    for name, (R, p) in cluster.members.items():
        b = bodies[name]
        c = p + R @ b.com
        parts.append((b.mass, c, R @ b.inertia @ R.T))
        mass += b.mass
        first += b.mass * c
        volume += b.volume
        vfirst += b.volume * (p + R @ b.cob)
        if b.added_mass is not None:
            has_added_mass = True
            X_k_rep = _motion_k_from_rep(R, p)
            M_A += X_k_rep.T @ b.added_mass @ X_k_rep  # same kinetic energy, exact
        if b.damping is not None:
            damping_parts.append((name, R, p, b.damping))
    out: dict = {"mass": mass}
    if mass > 0.0:
        com = first / mass
        inertia = np.zeros((3, 3))
        for m, c, I in parts:
            d = c - com
            inertia += I + m * (float(d @ d) * np.eye(3) - np.outer(d, d))  # parallel axis
        out["com"] = com
        out["inertia"] = 0.5 * (inertia + inertia.T)
    out["volume"] = volume
    out["cob"] = vfirst / volume if volume > 0.0 else np.zeros(3)
    out["added_mass"] = 0.5 * (M_A + M_A.T) if has_added_mass else None
    out["damping"] = _lump_damping(cluster.rep, damping_parts)
    return out


def _motion_k_from_rep(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``X_{k<-rep}``: the velocity of frame k (origin, k axes) from the representative's.

    Frame k sits at ``p`` with axes ``R`` in the representative's frame; ``v_k = R^T (v +
    w x p)``, ``w_k = R^T w``. It is the inverse of ``motion_transform(R, p)``.
    """
    X = np.zeros((6, 6))
    X[:3, :3] = R.T
    X[:3, 3:] = -R.T @ skew(p)
    X[3:, 3:] = R.T
    return X


def _lump_damping(rep: str, parts: list) -> dict | None:
    if not parts:
        return None
    if len(parts) == 1:
        name, R, p, d = parts[0]
        if np.allclose(R, np.eye(3), atol=0.0, rtol=0.0) and not np.any(p):
            return d
    kinds = {d["kind"] for _, _, _, d in parts}
    if "slender_cylinder" in kinds:
        names = [n for n, _, _, _ in parts]
        raise _fail(
            f"link {rep!r}: slender_cylinder damping on links merged by fixed joints ({', '.join(names)}) "
            "cannot be moved to the parent origin; give the merged link one diagonal damping in the sidecar"
        )
    lin = np.zeros(6)
    quad = np.zeros(6)
    for _, R, p, d in parts:
        X = _motion_k_from_rep(R, p)
        # The diagonal of the exact congruence X^T diag(.) X (docs/urdf.md: exact for the
        # linear part's diagonal; the off-diagonal couplings are dropped).
        lin += np.einsum("ki,k,ki->i", X, np.asarray(d["linear"], dtype=float), X)
        quad += np.einsum("ki,k,ki->i", X, np.asarray(d["quadratic"], dtype=float), X)
    return {"kind": "diagonal", "linear": lin, "quadratic": quad}


def _check_inertia(name: str, mass: float, I_c: np.ndarray, members: list[str]) -> None:
    what = (
        f"link {name!r}" if len(members) == 1 else f"link {name!r} (with {', '.join(members[1:])} merged in)"
    )
    if mass <= 0.0:
        raise _fail(
            f"{what}: no mass; a link moved by a joint (or the base) needs an <inertial> with a positive mass"
        )
    moments = np.linalg.eigvalsh(I_c)
    scale = max(1e-300, float(abs(moments[2])))
    if moments[0] <= 0.0:
        raise _fail(f"{what}: inertia is not positive definite (principal moments {moments.tolist()})")
    if moments[0] + moments[1] < moments[2] - _TOL * scale:
        raise _fail(f"{what}: principal moments {moments.tolist()} violate the triangle inequality")


def parse_urdf(
    text: str, hydrodynamics: Any = None, base_link: str | None = None, *, source: str = "<urdf>"
) -> URDFModel:
    """Map URDF text (and an optional sidecar: path or dict) to our schema; see the module doc."""
    root = _parse_xml(text, source)
    bodies: dict[str, _Body] = {}
    for elem in root.findall("link"):
        body = _parse_link(elem)
        if body.name in bodies:
            raise _fail(f"link {body.name!r}: defined twice")
        bodies[body.name] = body
    if not bodies:
        raise _fail(f"{source}: no <link>")
    joints: list[_Joint] = []
    seen: set[str] = set()
    for elem in root.findall("joint"):
        j = _parse_joint(elem)
        if j.name in seen:
            raise _fail(f"joint {j.name!r}: defined twice")
        seen.add(j.name)
        joints.append(j)

    # Structure: names, types, one parent per link, one root, no loops.
    parent_joint: dict[str, _Joint] = {}
    for j in joints:
        for role, name in (("parent", j.parent), ("child", j.child)):
            if name not in bodies:
                raise _fail(f"joint {j.name!r}: {role} link {name!r} is not defined")
        if j.type in ("prismatic", "planar", "floating"):
            hint = (
                " (the root link is already the floating base; remove the world link and this joint)"
                if j.type == "floating"
                else ""
            )
            raise _fail(
                f"joint {j.name!r}: type {j.type!r} is not supported (only revolute, continuous, fixed){hint}"
            )
        if j.type not in _SUPPORTED_MOVING + ("fixed",):
            raise _fail(f"joint {j.name!r}: unknown type {j.type!r}")
        if j.child in parent_joint:
            raise _fail(
                f"joint {j.name!r}: link {j.child!r} is already the child of joint "
                f"{parent_joint[j.child].name!r}; a kinematic loop (closed chain) is not supported"
            )
        if j.child == j.parent:
            raise _fail(f"joint {j.name!r}: link {j.child!r} is its own parent (a kinematic loop)")
        parent_joint[j.child] = j
        if j.type in _SUPPORTED_MOVING:
            norm = float(np.linalg.norm(j.axis))
            if norm < 1e-12:
                raise _fail(f"joint {j.name!r}: axis has zero length")
            j.axis = j.axis / norm
    roots = [name for name in bodies if name not in parent_joint]
    if not roots:
        raise _fail(
            "robot: every link has a parent joint, so the joints form a kinematic loop; there is no root"
        )
    if len(roots) > 1:
        raise _fail(
            f"robot: {len(roots)} root links ({', '.join(repr(r) for r in roots)}); a URDF tree has one root "
            "(the floating base), connect the others with a joint"
        )
    root_name = roots[0]
    children: dict[str, list[_Joint]] = {name: [] for name in bodies}
    for j in joints:
        children[j.parent].append(j)
    reached = {root_name}
    stack = [root_name]
    while stack:
        for j in children[stack.pop()]:
            reached.add(j.child)
            stack.append(j.child)
    if len(reached) != len(bodies):
        lost = [name for name in bodies if name not in reached]
        raise _fail(
            f"link {lost[0]!r}: not connected to the root {root_name!r}; the joints among "
            f"{', '.join(repr(n) for n in lost)} form a kinematic loop"
        )

    # Hydrodynamics: the sidecar if given, else the UUV Simulator block, else dry.
    source_kind: str | None = None
    settings: dict = {"thrusters": []}
    if hydrodynamics is not None:
        data, where = _load_sidecar(hydrodynamics)
        settings = _apply_sidecar(data, where, bodies)
        source_kind = "sidecar"
    else:
        uuv = _apply_uuv(root, bodies)
        if uuv is not None:
            settings = uuv
            source_kind = "uuv_simulator"
    rho = float(settings.get("fluid_density", DEFAULT_FLUID_DENSITY))
    for body in bodies.values():
        if body.volume < 0.0:  # UUV neutrally_buoyant: buoyancy equals the link's weight
            body.volume = body.mass / rho

    # The base: the root, or a link welded to it by fixed joints.
    base = root_name if base_link is None else base_link
    if base not in bodies:
        raise _fail(f"base_link: no link {base!r} in the URDF")
    # Clusters: walk from the base over fixed joints in both directions.
    cluster_of: dict[str, str] = {}
    clusters: dict[str, _Cluster] = {}

    def grow(rep: str) -> None:
        members = {rep: (np.eye(3), np.zeros(3))}
        cluster_of[rep] = rep
        stack = [rep]
        while stack:
            name = stack.pop()
            R, p = members[name]
            for j in children[name]:
                if j.type == "fixed" and j.child not in members:
                    R_j = rpy_matrix(j.rpy)
                    members[j.child] = (R @ R_j, p + R @ j.xyz)
                    cluster_of[j.child] = rep
                    stack.append(j.child)
            up = parent_joint.get(name)
            if up is not None and up.type == "fixed" and up.parent not in members:
                # Walking up a fixed joint (only from the base when base_link is below the root).
                R_j = rpy_matrix(up.rpy)
                R_up = R @ R_j.T
                members[up.parent] = (R_up, p - R_up @ up.xyz)
                cluster_of[up.parent] = rep
                stack.append(up.parent)
        clusters[rep] = _Cluster(rep, members)

    grow(base)
    if root_name not in clusters[base].members:
        j = parent_joint[base]
        while j.type == "fixed":
            j = parent_joint[j.parent]
        raise _fail(
            f"base_link: {base!r} is moved by joint {j.name!r} ({j.type}) from the root {root_name!r}; "
            "the base must be the root or fixed to it"
        )

    # Moving joints in file order, parents before children.
    order: list[_Joint] = []
    pending = [j for j in joints if j.type in _SUPPORTED_MOVING]
    while pending:
        progress = False
        rest = []
        for j in pending:
            if j.parent in cluster_of:
                grow(j.child)
                order.append(j)
                progress = True
            else:
                rest.append(j)
        if not progress:  # pragma: no cover - excluded by the reachability check above
            raise _fail(f"joint {rest[0].name!r}: its parent link is not connected to the base")
        pending = rest

    # Links of the schema.
    links = []
    merged: dict[str, str] = {}
    frames = []
    reps = [base] + [j.child for j in order]
    for rep in reps:
        cluster = clusters[rep]
        lumped = _lump(cluster, bodies)
        members = list(cluster.members)
        _check_inertia(rep, lumped["mass"], lumped.get("inertia", np.zeros((3, 3))), members)
        if lumped["added_mass"] is not None:
            eig = np.linalg.eigvalsh(lumped["added_mass"])
            if eig[0] < -_TOL * max(1.0, float(np.max(np.abs(eig)))):
                raise _fail(
                    f"link {rep!r}: added mass is not positive semi-definite (eigenvalues {eig.tolist()})"
                )
        parent: str | None = None
        joint: dict[str, Any] | None = None
        if rep != base:
            j = parent_joint[rep]
            P = clusters[cluster_of[j.parent]]
            R_Pp, p_Pp = P.members[j.parent]
            R_PJ = R_Pp @ rpy_matrix(j.rpy)
            parent = P.rep
            joint = {
                "axis": j.axis.tolist(),
                "xyz": (p_Pp + R_Pp @ j.xyz).tolist(),
                "rpy": matrix_to_rpy(R_PJ).tolist(),
            }
            if j.parent == P.rep:
                joint["rpy"] = j.rpy.tolist()  # as written, when no fixed joint intervenes
            effort = (j.limit or {}).get("effort")
            if effort is not None and effort > 0.0:  # URDF's 0 (or no <limit>) means "not given"
                joint["effort"] = float(effort)
        link = {
            "name": rep,
            "parent": parent,
            "joint": joint,
            "mass": lumped["mass"],
            "com": lumped["com"].tolist(),
            "inertia": lumped["inertia"].tolist(),
            "volume": lumped["volume"],
            "cob": lumped["cob"].tolist(),
        }
        if lumped["added_mass"] is not None:
            link["added_mass"] = lumped["added_mass"].tolist()
        if lumped["damping"] is not None:
            link["damping"] = {
                k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in lumped["damping"].items()
            }
        links.append(link)
        for name, (R, p) in cluster.members.items():
            if name == rep:
                continue
            merged[name] = rep
            frames.append({"name": name, "link": rep, "xyz": p.tolist(), "rpy": matrix_to_rpy(R).tolist()})

    # Merged links as frames, in the file order of their fixed joints.
    fixed_index = {j.child: i for i, j in enumerate(joints)}
    frames.sort(key=lambda f: fixed_index.get(f["name"], -1))

    # Thrusters, moved into their (possibly merged) link's frame.
    thrusters = []
    thruster_limits = []
    thruster_names = []
    for t in settings.get("thrusters", []):
        rep = cluster_of[t["link"]]
        R, p = clusters[rep].members[t["link"]]
        thruster = {
            "link": rep,
            "xyz": (p + R @ t["xyz"]).tolist(),
            "direction": (R @ t["direction"]).tolist(),
        }
        if t["limits"] is not None:  # an infinite side is an unlimited side
            lo, hi = t["limits"]
            if np.isfinite(lo):
                thruster["f_min"] = lo
            if np.isfinite(hi):
                thruster["f_max"] = hi
        if t["time_constant"]:
            thruster["time_constant"] = t["time_constant"]
        thrusters.append(thruster)
        thruster_limits.append(t["limits"])
        thruster_names.append(t["name"])

    spec = {
        "gravity": list(settings.get("gravity", DEFAULT_GRAVITY)),
        "fluid_density": rho,
        "links": links,
        "frames": frames,
        "thrusters": thrusters,
    }
    return URDFModel(
        spec=spec,
        joint_names=[j.name for j in order],
        joint_limits={j.name: dict(j.limit) for j in joints if j.limit},
        thruster_limits=thruster_limits,
        thruster_names=thruster_names,
        merged=merged,
        hydrodynamics_source=source_kind,
    )


def read_urdf(path: str | os.PathLike, hydrodynamics: Any = None, base_link: str | None = None) -> URDFModel:
    """Read a URDF file (and an optional sidecar TOML path or dict) into a ``URDFModel``."""
    path = os.fspath(path)
    _check_xacro("", path)
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    return parse_urdf(text, hydrodynamics, base_link, source=os.path.basename(path))


def spec_from_urdf(path: str | os.PathLike, hydrodynamics: Any = None, base_link: str | None = None) -> dict:
    """The api.md schema dict of a URDF file: what ``Model.from_urdf`` builds."""
    return read_urdf(path, hydrodynamics, base_link).spec


# ======================================================================================
# Writing
# ======================================================================================
#: The velocity limit written beside a joint's effort limit (the schema has no velocity limit).
_NO_VELOCITY_LIMIT = 1.0e9


def urdf_string(spec: Mapping, name: str = "uvms") -> str:
    """The URDF of a schema dict: links with principal-axis inertials, continuous joints,
    extra frames as massless links on fixed joints. Hydrodynamics go to the sidecar."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{name}">']
    for link in spec["links"]:
        I_c = np.asarray(link["inertia"], dtype=float)
        moments, R = _principal_axes(I_c)
        lines += [
            f'  <link name="{link["name"]}">',
            "    <inertial>",
            f'      <origin xyz="{_vec(link["com"])}" rpy="{_vec(matrix_to_rpy(R))}"/>',
            f'      <mass value="{_fmt(link["mass"])}"/>',
            f'      <inertia ixx="{_fmt(moments[0])}" ixy="0" ixz="0" iyy="{_fmt(moments[1])}" iyz="0" '
            f'izz="{_fmt(moments[2])}"/>',
            "    </inertial>",
            "  </link>",
        ]
    for link in spec["links"][1:]:
        joint = link["joint"]
        lines += [
            f'  <joint name="{link["name"]}_joint" type="continuous">',
            f'    <parent link="{link["parent"]}"/>',
            f'    <child link="{link["name"]}"/>',
            f'    <origin xyz="{_vec(joint.get("xyz", [0, 0, 0]))}" '
            f'rpy="{_vec(joint.get("rpy", [0, 0, 0]))}"/>',
            f'    <axis xyz="{_vec(joint["axis"])}"/>',
        ]
        if joint.get("effort") is not None:
            # URDF requires a velocity limit beside the effort; the schema has none, so it is
            # written as unbounded for practical purposes (and ignored on reading).
            lines.append(
                f'    <limit effort="{_fmt(joint["effort"])}" velocity="{_fmt(_NO_VELOCITY_LIMIT)}"/>'
            )
        lines.append("  </joint>")
    for f in spec.get("frames", []) or []:
        lines += [
            f'  <link name="{f["name"]}"/>',
            f'  <joint name="{f["name"]}_fixed" type="fixed">',
            f'    <parent link="{f["link"]}"/>',
            f'    <child link="{f["name"]}"/>',
            f'    <origin xyz="{_vec(f.get("xyz", [0, 0, 0]))}" rpy="{_vec(f.get("rpy", [0, 0, 0]))}"/>',
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return _fmt(float(v))
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def sidecar_string(spec: Mapping) -> str:
    """The hydrodynamics sidecar (docs/urdf.md) of a schema dict."""
    lines = [
        "# uvms-osc hydrodynamics sidecar (docs/urdf.md): per link at its origin, link axes.",
        f"fluid_density = {_fmt(spec.get('fluid_density', DEFAULT_FLUID_DENSITY))}",
        f"gravity = {_toml_value([float(g) for g in spec.get('gravity', [0.0, 0.0, 9.81])])}",
        "",
    ]
    for link in spec["links"]:
        lines.append(f'[links."{link["name"]}"]')
        lines.append(f"volume = {_fmt(link.get('volume', 0.0))}")
        lines.append(f"cob = {_toml_value([float(x) for x in link.get('cob', [0, 0, 0])])}")
        if link.get("added_mass") is not None:
            rows = np.asarray(link["added_mass"], dtype=float).tolist()
            lines.append(f"added_mass = {_toml_value(rows)}")
        damping = link.get("damping")
        if damping is not None:
            d = {
                k: (np.asarray(v, dtype=float).tolist() if isinstance(v, (list, np.ndarray)) else v)
                for k, v in damping.items()
            }
            lines.append(f"damping = {_toml_value(d)}")
        lines.append("")
    for t in spec.get("thrusters", []) or []:
        lines += [
            "[[thrusters]]",
            f'link = "{t["link"]}"',
            f"xyz = {_toml_value([float(x) for x in t.get('xyz', [0, 0, 0])])}",
            f"direction = {_toml_value([float(x) for x in t['direction']])}",
        ]
        if t.get("f_min") is not None or t.get("f_max") is not None:
            lo = -np.inf if t.get("f_min") is None else float(t["f_min"])
            hi = np.inf if t.get("f_max") is None else float(t["f_max"])
            lines.append(f"limits = {_toml_value([lo, hi])}")
        if t.get("time_constant"):
            lines.append(f"time_constant = {_fmt(t['time_constant'])}")
        lines.append("")
    return "\n".join(lines)


def write_urdf(
    spec: Mapping, path: str | os.PathLike, hydrodynamics: str | os.PathLike | None = None
) -> None:
    """Write a schema dict as URDF at ``path`` and its hydrodynamics as a TOML sidecar.

    ``hydrodynamics`` defaults to ``path`` with the suffix ``.hydro.toml``. Reading both back
    with ``read_urdf(path, hydrodynamics)`` gives the same dynamics (docs/urdf.md).
    """
    path = os.fspath(path)
    if hydrodynamics is None:
        hydrodynamics = os.path.splitext(path)[0] + ".hydro.toml"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(urdf_string(spec, name=os.path.splitext(os.path.basename(path))[0]))
    with open(os.fspath(hydrodynamics), "w", encoding="utf-8") as fh:
        fh.write(sidecar_string(spec))
