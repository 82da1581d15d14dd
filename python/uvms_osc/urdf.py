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
- a ``revolute`` joint with ``lower == upper`` (locked) and a thruster plugin's propeller
  joint are welded like fixed joints; ``<mimic>`` joints load as independent joints, with a
  warning;
- the simulator blocks (UUV Simulator's underwater-object and thruster plugins, gz-sim's
  Hydrodynamics and Thruster systems) are read in each plugin's own conventions, and a
  sidecar overrides them link by link (docs/urdf.md cites the plugin source lines);
- ``.xacro`` files are expanded by the optional PyPI ``xacro`` package, without ROS;
- ``prismatic``, ``planar``, ``floating``, a second root, a kinematic loop, a missing link
  and refused plugin types and tags raise ``ModelError`` naming the joint or link.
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

from ._paths import key_path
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
_XACRO_UNPREFIXED_TAGS = ("insert_block", "macro", "property", "include", "call")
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


def _eigvalsh(A: np.ndarray, what: str) -> np.ndarray:
    """The eigenvalues of the symmetric ``A`` (ascending); a matrix that is not finite (finite
    entries can overflow when links merge) is a ModelError naming ``what``, not numpy's
    LinAlgError "Eigenvalues did not converge"."""
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        raise _fail(f"{what} is not finite (entries {A.tolist()})")
    return np.linalg.eigvalsh(A)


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
    mimic: dict | None = None
    #: ``None`` for a joint as written; ``"locked"`` (revolute, lower == upper) or
    #: ``"propeller"`` (a thruster plugin's joint) when it is welded like a fixed joint.
    welded: str | None = None
    urdf_type: str = ""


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
    - ``hydrodynamics_source``: ``"sidecar"``, ``"uuv_simulator"``, ``"gz_sim"``, several of
      them joined by ``+`` (a sidecar merged with a plugin block), or ``None`` (dry).
    - ``sources``: per URDF link, per quantity (``volume``, ``cob``, ``added_mass``,
      ``damping``), where it came from (``"sidecar"``, ``"uuv_simulator"``, ``"gz_sim"``).
    - ``thruster_sources``: per thruster, where it came from.
    - ``locked``: the ``revolute`` joints with ``lower == upper`` that were welded.
    - ``propellers``: per thruster plugin's joint, its propeller link (welded, mass lumped).
    - ``mimic``: per ``<mimic>`` joint, ``{"joint", "multiplier", "offset"}`` (loaded as an
      independent joint).
    - ``gazebo_links``: per URDF link that stays a link in Gazebo (sdformat merges only
      ``fixed`` children), the links merged into it.
    - ``ode_offsets``: per link with a plugin's hydrodynamic model and its centre of mass off
      its origin, ``{"com_offset": |c|, "added_mass_difference": ||Phi M_A - M_A|| / ||M_A||}``,
      how far ODE's reading (the force applied at the centre of mass) departs from ours.
    - ``warnings``: every warning of the reading, in order.
    """

    spec: dict
    joint_names: list[str]
    joint_limits: dict[str, dict[str, float]]
    thruster_limits: list[tuple[float, float] | None]
    thruster_names: list[str | None]
    merged: dict[str, str]
    hydrodynamics_source: str | None
    sources: dict[str, dict[str, str]] = field(default_factory=dict)
    thruster_sources: list[str] = field(default_factory=list)
    locked: list[str] = field(default_factory=list)
    propellers: dict[str, str] = field(default_factory=dict)
    mimic: dict[str, dict] = field(default_factory=dict)
    gazebo_links: dict[str, list[str]] = field(default_factory=dict)
    ode_offsets: dict[str, dict[str, float]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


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


def _parse_xml(text: str, source: str) -> ET.Element:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as e:
        if "xacro:" in text:
            raise _fail(
                f"{source}: uses xacro (unbound prefix 'xacro:'); name the file .xacro to expand it here "
                f"({_XACRO_INSTALL}), or run xacro first and load the URDF it writes"
            ) from None
        raise _fail(f"{source}: not well-formed XML ({e})") from None
    for elem in root.iter():
        if isinstance(elem.tag, str) and elem.tag.startswith("{" + _XACRO_NS + "}"):
            local = elem.tag.split("}", 1)[1]
            raise _fail(
                f"{source}: uses xacro (<xacro:{local}>); name the file .xacro to expand it here "
                f"({_XACRO_INSTALL}), or run xacro first and load the URDF it writes"
            )
    if root.tag != "robot":
        raise _fail(f"{source}: the root element is <{root.tag}>, expected <robot>")
    for elem in root.iter():
        if elem.tag in _XACRO_UNPREFIXED_TAGS and (elem.tag != "include" or elem.get("filename")):
            raise _fail(
                f"{source}: <{elem.tag}> is a xacro tag without the xacro: prefix; the PyPI xacro leaves it "
                f"unexpanded (a part could land in the wrong place). Write <xacro:{elem.tag}>"
            )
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
    mimic = None
    mimic_elem = elem.find("mimic")
    if mimic_elem is not None:
        if not mimic_elem.get("joint"):
            raise _fail(f"{where}.mimic: missing joint=...")
        mimic = {
            "joint": mimic_elem.get("joint"),
            "multiplier": _float(mimic_elem.get("multiplier"), f"{where}.mimic.multiplier", 1.0),
            "offset": _float(mimic_elem.get("offset"), f"{where}.mimic.offset", 0.0),
        }
    return _Joint(name, jtype, parent_link, child_link, xyz, rpy, axis, limit, mimic, None, jtype)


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
            raise _fail(
                f"{key_path(where, key)}: unknown field (expected one of: {', '.join(sorted(allowed))})"
            )


def _added_mass_value(value: Any, where: str) -> np.ndarray:
    try:
        a = np.array(value, dtype=float) if not isinstance(value, (str, bytes)) else None
    except (TypeError, ValueError):  # ragged or not numbers: _np names the path
        a = None
    if a is not None and a.shape == (6,):
        return np.diag(_np(value, (6,), where))
    return _np(value, (6, 6), where)


def _load_sidecar(hydrodynamics: Any) -> tuple[dict, str]:
    if isinstance(hydrodynamics, Mapping):
        return dict(hydrodynamics), "hydrodynamics"
    if not isinstance(hydrodynamics, (str, bytes, os.PathLike)):
        raise TypeError(f"hydrodynamics: expected a path, a dict or None, got {type(hydrodynamics).__name__}")
    path = os.fsdecode(hydrodynamics)
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except UnicodeDecodeError as e:
        raise _fail(f"{os.path.basename(path)}: not valid UTF-8 (at byte {e.start})") from None
    except tomllib.TOMLDecodeError as e:
        raise _fail(f"{path}: not valid TOML ({e})") from None
    except ValueError as e:  # open(): "embedded null byte"
        raise ValueError(f"hydrodynamics: {e}") from None
    return data, os.path.basename(path)


def _apply_sidecar(data: dict, where: str, bodies: dict[str, _Body]) -> dict:
    """Fill the bodies' hydrodynamics from the sidecar; return the top-level settings."""
    _keys(data, _SIDECAR_TOP, where)
    links = data.get("links", {}) or {}
    if not isinstance(links, Mapping):
        raise _fail(f"{where}.links: expected a table of link names")
    for name, d in links.items():
        lwhere = key_path(f"{where}.links", name)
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


# --------------------------------------------------------------------------------------
# Simulator plugin blocks (UUV Simulator, gz-sim). docs/urdf.md cites the source lines.
# --------------------------------------------------------------------------------------
#: ``T = diag(1, -1, -1, 1, -1, -1)``: UUV Simulator's ``ToNED``/``FromNED`` (HydrodynamicModel.cc)
#: negate y and z of the velocity before its Fossen terms act and of the force after, so its
#: 36 numbers are a matrix in those flipped axes; in link axes it is ``T M T``.
UUV_FLIP = np.array([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
#: The density HMSphere/HMCylinder/HMSpheroid/HMBox see: BuoyantObject's default, because the
#: plugin's ``<fluid_density>`` is set only after the model has been built.
UUV_BUILD_DENSITY = 1028.0

_UUV_LINK_KNOWN = {
    "neutrally_buoyant",
    "volume",
    "box",
    "center_of_buoyancy",
    "hydrodynamic_model",
    "metacentric_width",
    "metacentric_length",
    "submerged_height",
}
_UUV_SURFACE = ("metacentric_width", "metacentric_length", "submerged_height")
#: Read by the plugin's ROS services at run time only: HMFossen's constructor sets them to
#: these values whatever the file says.
_UUV_RUNTIME_ONLY = {
    "scaling_added_mass": 1.0,
    "scaling_damping": 1.0,
    "scaling_volume": 1.0,
    "offset_volume": 0.0,
    "offset_added_mass": 0.0,
    "offset_linear_damping": 0.0,
    "offset_lin_forward_speed_damping": 0.0,
    "offset_nonlin_damping": 0.0,
}
_UUV_MODEL_KNOWN = {
    "type",
    "added_mass",
    "linear_damping",
    "quadratic_damping",
    "linear_damping_forward_speed",
    "radius",
    "length",
    "width",
    "height",
    "axis",
    "cd",
}
_UUV_TYPES = ("fossen", "sphere", "cylinder", "spheroid", "box")
_UUV_OBJECT_PLUGINS = ("libuuv_underwater_object_ros_plugin.so", "libuuv_underwater_object_plugin.so")
_UUV_THRUSTER_PLUGINS = ("libuuv_thruster_ros_plugin.so", "libuuv_thruster_plugin.so")
_GZ_HYDRO_NAMES = ("gz::sim::systems::Hydrodynamics", "ignition::gazebo::systems::Hydrodynamics")
_GZ_THRUSTER_NAMES = ("gz::sim::systems::Thruster", "ignition::gazebo::systems::Thruster")
_SNAME_FORCE = "xyzkmn"
_SNAME_VEL = "UVWPQR"


@dataclass
class _Hydro:
    """What one plugin block says about one URDF link (link axes, link origin)."""

    volume: float | None = None
    neutral: bool = False
    cob: np.ndarray | None = None  # from the link's centre of mass (Gazebo, see docs)
    added_mass: np.ndarray | None = None
    damping: dict | None = None
    source: str = "uuv_simulator"


def _text_floats(elem: ET.Element | None, where: str) -> np.ndarray | None:
    if elem is None or elem.text is None:
        return None
    parts = elem.text.split()
    return _floats(elem.text, len(parts), where)


def _plugin_kind(plugin: ET.Element) -> str | None:
    filename = os.path.basename(plugin.get("filename") or "")
    name = plugin.get("name") or ""
    if filename in _UUV_OBJECT_PLUGINS or (
        "underwater_object" in filename and plugin.find("link") is not None
    ):
        return "uuv_object"
    if filename in _UUV_THRUSTER_PLUGINS or "uuv_thruster" in filename:
        return "uuv_thruster"
    if name in _GZ_HYDRO_NAMES or "hydrodynamics-system" in filename:
        return "gz_hydro"
    if name in _GZ_THRUSTER_NAMES or "thruster-system" in filename:
        return "gz_thruster"
    return None


def _plugins(root: ET.Element):
    """``(kind, element)`` of every simulator plugin block we read, in file order."""
    for gazebo in root.iter("gazebo"):
        for plugin in gazebo.iter("plugin"):
            kind = _plugin_kind(plugin)
            if kind is not None:
                yield kind, plugin


def _uuv_bbox(le: ET.Element, where: str) -> np.ndarray | None:
    """The bounding box the plugin sees: ``<box>`` with width -> x, length -> y, height -> z
    (HydrodynamicModel.cc builds it that way); ``None`` without one."""
    box = le.find("box")
    if box is None:
        return None
    dims = []
    for key in ("width", "length", "height"):
        dims.append(_float(box.findtext(key), f"{where}.box.{key}"))
    return np.array(dims)


def _need_bbox(bbox, where: str, what: str) -> np.ndarray:
    if bbox is None:
        raise _fail(
            f"{where}.hydrodynamic_model: no <{what}> given, and the plugin would take it from the link's "
            "bounding box (its collision geometry in the world), which we do not compute; give "
            f"<{what}> explicitly, or a <box> with width/length/height in the link block"
        )
    return bbox


def _uuv_fossen(hm: ET.Element, where: str, warnings: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """HMFossen's ``Ma``, ``DLin`` and the diagonal of ``DNonLin`` as the plugin stores them
    (its own axes, its own signs: damping coefficients negative)."""
    Ma = np.zeros((6, 6))
    DLin = np.zeros((6, 6))
    DNonLin = np.zeros(6)
    a = _text_floats(hm.find("added_mass"), f"{where}.added_mass")
    if a is not None:
        if a.size != 36:
            raise _fail(
                f"{where}.added_mass: {a.size} values; HMFossen reads exactly 36 (the 6x6 matrix row by row)"
            )
        Ma = a.reshape(6, 6)
    d = _text_floats(hm.find("linear_damping"), f"{where}.linear_damping")
    if d is not None:
        if d.size == 6:
            DLin = np.diag(d)
        elif d.size == 36:
            DLin = d.reshape(6, 6)
        else:
            raise _fail(f"{where}.linear_damping: {d.size} values; the plugin reads 6 (diagonal) or 36")
    q = _text_floats(hm.find("quadratic_damping"), f"{where}.quadratic_damping")
    if q is not None:
        if q.size == 6:
            DNonLin = q
        elif q.size == 36:
            Q = q.reshape(6, 6)
            DNonLin = np.diag(Q).copy()
            if np.any(Q - np.diag(DNonLin)):
                warnings.append(
                    f"{where}.quadratic_damping: 36 values with off-diagonal entries; the plugin uses only "
                    "the diagonal (HMFossen::ComputeDampingMatrix), and so do we"
                )
        else:
            raise _fail(f"{where}.quadratic_damping: {q.size} values; the plugin reads 6 (diagonal) or 36")
    f = _text_floats(hm.find("linear_damping_forward_speed"), f"{where}.linear_damping_forward_speed")
    if f is not None and np.any(f):
        raise _fail(
            f"{where}.linear_damping_forward_speed: the plugin adds -u * D_fwd to its damping matrix "
            "(a force proportional to the surge speed u times the velocity, sign-indefinite in u); our "
            "damping forms have no such term. Fold it into linear_damping at your operating speed "
            "(D_lin + u0 * D_fwd) and remove the tag"
        )
    return Ma, DLin, DNonLin


def _cylinder_cd(ratio: float, where: str) -> tuple[float, float]:
    """HMCylinder's drag-coefficient table: ``(cdCirc, cdLength)`` of ``length / (2 radius)``."""
    if ratio <= 1:
        cd_circ = 0.91
    elif ratio <= 2:
        cd_circ = 0.85
    elif ratio <= 4:
        cd_circ = 0.87
    elif ratio <= 7:
        cd_circ = 0.99
    else:
        raise _fail(
            f"{where}: length / (2 radius) = {ratio:g} is above 7, where HMCylinder's table leaves the "
            "end-on drag coefficient (cdCirc) unset (an uninitialised value in Gazebo); give the link a "
            "'fossen' model with its coefficients instead"
        )
    if ratio <= 1:
        cd_len = 0.63
    elif ratio <= 2:
        cd_len = 0.68
    elif ratio <= 5:
        cd_len = 0.74
    elif ratio <= 10:
        cd_len = 0.82
    else:
        cd_len = 0.98
    return cd_circ, cd_len


def _uuv_model(
    hm: ET.Element, le: ET.Element, body: _Body, where: str, warnings: list[str]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Ma, DLin, DNonLin_diag)`` in the plugin's axes and signs, for any model type."""
    mtype = (hm.findtext("type") or "").strip()
    mwhere = f"{where}.hydrodynamic_model"
    if mtype not in _UUV_TYPES:
        raise _fail(
            f"{mwhere}.type: {mtype!r} is not a UUV Simulator model type (expected one of: "
            f"{', '.join(_UUV_TYPES)})"
        )
    for child in hm:
        if child.tag in _UUV_RUNTIME_ONLY:
            value = _float(child.text, f"{mwhere}.{child.tag}")
            if value != _UUV_RUNTIME_ONLY[child.tag]:
                warnings.append(
                    f"{mwhere}.{child.tag} = {value:g} has no effect: HMFossen's constructor sets it to "
                    f"{_UUV_RUNTIME_ONLY[child.tag]:g} whatever the file says (the plugin changes it only "
                    "through its ROS service at run time); ignored, as in Gazebo"
                )
        elif child.tag not in _UUV_MODEL_KNOWN:
            raise _fail(f"{mwhere}.{child.tag}: not a parameter of the plugin's '{mtype}' model")
    Ma, DLin, DNonLin = _uuv_fossen(hm, mwhere, warnings)
    rho = UUV_BUILD_DENSITY
    bbox = _uuv_bbox(le, where)
    if mtype == "fossen":
        return Ma, DLin, DNonLin
    if mtype in ("sphere", "cylinder", "spheroid"):
        r_text = hm.findtext("radius")
        r = (
            _float(r_text, f"{mwhere}.radius")
            if r_text is not None
            else float(np.min(_need_bbox(bbox, where, "radius")))
        )
    if mtype in ("cylinder", "spheroid"):
        l_text = hm.findtext("length")
        L = (
            _float(l_text, f"{mwhere}.length")
            if l_text is not None
            else float(np.max(_need_bbox(bbox, where, "length")))
        )
    if mtype == "sphere":
        # HMSphere: Cd = 0.5, added mass 2/3 rho pi r^3 on the three translations.
        Ma = Ma.copy()
        DNonLin = DNonLin.copy()
        ma = 2.0 / 3.0 * rho * math.pi * r**3
        dq = -0.5 * rho * 0.5 * math.pi * r**2
        for i in range(3):
            Ma[i, i] = ma
            DNonLin[i] = dq
        return Ma, DLin, DNonLin
    if mtype == "cylinder":
        if r <= 0.0 or L <= 0.0:
            raise _fail(f"{mwhere}: radius and length must be positive (got {r}, {L})")
        cd_circ, cd_len = _cylinder_cd(L / (2.0 * r), mwhere)
        axis = (hm.findtext("axis") or "").strip()
        if not axis:
            ext = _need_bbox(bbox, where, "axis")
            m = float(np.max(ext))
            axis = "i" if m == ext[0] else ("j" if m == ext[1] else "k")
        if axis not in ("i", "j", "k"):
            raise _fail(f"{mwhere}.axis: {axis!r}; the plugin takes 'i', 'j' or 'k'")
        ma_len = rho * math.pi * r**2 * L  # across the axis
        ma_circ = rho * math.pi * r**2  # along the axis: the plugin's formula, without the length
        ma_torque = rho * math.pi * r**2 * L**3 / 12.0
        d_circ = -0.5 * cd_circ * math.pi * r**2 * rho
        d_len = -0.5 * cd_len * r * L * rho  # the plugin's projected area r L (not 2 r L)
        k = "ijk".index(axis)
        Ma = Ma.copy()
        DNonLin = DNonLin.copy()
        for i in range(3):
            Ma[i, i] = ma_circ if i == k else ma_len
            DNonLin[i] = d_circ if i == k else d_len
        for i in range(3):
            if i != k:
                Ma[3 + i, 3 + i] = ma_torque
        return Ma, DLin, DNonLin
    if mtype == "spheroid":
        warnings.append(
            f"{mwhere}: the plugin marks 'spheroid' as still in development; its formulas are followed as "
            "written"
        )
        if not (0.0 < r < L):
            raise _fail(
                f"{mwhere}: the spheroid needs 0 < radius < length (got {r}, {L}); the plugin's "
                "eccentricity is undefined otherwise"
            )
        ecc = math.sqrt(1.0 - (r / L) ** 2)
        ln = math.log((1.0 + ecc) / (1.0 - ecc))
        alpha = 2.0 * (1.0 - ecc**2) / ecc**3 * (0.5 * ln - ecc)
        beta = 1.0 / ecc**2 - (1.0 - ecc**2 / (2.0 * ecc**3)) * ln
        mass = body.mass  # the Gazebo link's own mass (HMSpheroid reads link->GetInertial())
        Ma = Ma.copy()
        Ma[0, 0] = mass * alpha / (2.0 - alpha)
        Ma[1, 1] = mass * beta / (2.0 - beta)
        Ma[2, 2] = Ma[1, 1]
        Ma[3, 3] = 0.0
        bm = r**2 - L**2
        bp = r**2 + L**2
        Ma[4, 4] = -0.2 * mass * bm**2 * (alpha - beta) / (2.0 * bm - bp * (alpha - beta))
        Ma[5, 5] = Ma[4, 4]
        if np.min(_eigvalsh(0.5 * (Ma + Ma.T), f"{mwhere}: the spheroid added mass")) < 0.0:
            raise _fail(
                f"{mwhere}: the plugin's spheroid formulas give a negative added mass for radius {r:g}, "
                f"length {L:g} (diagonal {np.diag(Ma).tolist()}); give the link a 'fossen' model instead"
            )
        return Ma, DLin, DNonLin
    # box: HMBox computes drag coefficients into a vector it never applies; only the
    # Fossen parameters act. length, width and height are required (GZ_ASSERT).
    for key in ("length", "width", "height"):
        if hm.find(key) is None:
            raise _fail(
                f"{mwhere}.{key}: missing; the plugin's 'box' model requires length, width and height"
            )
        _float(hm.findtext(key), f"{mwhere}.{key}")
    warnings.append(
        f"{mwhere}: 'box' computes a quadratic drag from cd, length, width and height but never applies it "
        "(HMBox); only its Fossen parameters act, as in Gazebo"
    )
    return Ma, DLin, DNonLin


def _uuv_hydro_from_plugin(
    Ma, DLin, DNonLin, where: str, warnings: list[str]
) -> tuple[np.ndarray | None, dict | None]:
    """Our positive ``M_A`` and damping, in link axes, from the plugin's matrices."""
    T = UUV_FLIP
    added = None
    if np.any(Ma):
        M_A = T[:, None] * Ma * T[None, :]
        asym = float(np.max(np.abs(M_A - M_A.T)))
        if asym > 0.0:
            if asym > 1e-6 * max(1.0, float(np.max(np.abs(M_A)))):
                warnings.append(
                    f"{where}.added_mass: not symmetric (largest difference {asym:g}); the plugin uses it as "
                    "given, we use its symmetric part (a kinetic energy has no antisymmetric part)"
                )
            M_A = 0.5 * (M_A + M_A.T)
        eig = _eigvalsh(M_A, f"{where}.added_mass")
        if eig[-1] <= 0.0 and eig[0] < 0.0:
            raise _fail(
                f"{where}.added_mass: negative definite; UUV Simulator takes the positive M_A "
                "(= -[X_udot ...], SNAME derivatives negated), negate the values"
            )
        added = M_A
    D = T[:, None] * (-DLin) * T[None, :]  # force -(-DLin) v in flipped axes
    if np.any(D - np.diag(np.diag(D))):
        raise _fail(
            f"{where}.linear_damping: a full 6x6 matrix with off-diagonal entries; our damping forms are "
            "diagonal at the link origin, so its couplings cannot be kept"
        )
    lin = np.diag(D).copy()
    quad = -np.asarray(DNonLin, dtype=float)  # |T v| = |v|: the flip leaves it alone
    for key, a in (("linear_damping", lin), ("quadratic_damping", quad)):
        if np.any(a < 0.0):
            raise _fail(
                f"{where}.{key}: positive coefficients {(-a).tolist()}; UUV Simulator's damping "
                "force is (coef * v) with negative coefficients, a positive one adds energy"
            )
    damping = None
    if np.any(lin) or np.any(quad):
        damping = {"kind": "diagonal", "linear": lin + 0.0, "quadratic": quad + 0.0}
    return added, damping


def _read_uuv_object(
    plugin: ET.Element, bodies: dict[str, _Body], warnings: list[str]
) -> tuple[dict, float | None]:
    """``({link: _Hydro}, fluid_density)`` of one UUV underwater-object plugin block."""
    rho = None
    rho_elem = plugin.find("fluid_density")
    if rho_elem is not None:
        rho = _float(rho_elem.text, "uuv plugin fluid_density")
    out: dict[str, _Hydro] = {}
    for le in plugin.findall("link"):
        name = le.get("name")
        where = f"uuv plugin link {name!r}"
        if name not in bodies:
            raise _fail(f"{where}: no link {name!r} in the URDF")
        for child in le:
            if child.tag in _UUV_RUNTIME_ONLY:
                warnings.append(
                    f"{where}.{child.tag}: has no effect (read only at run time by the ROS service); ignored"
                )
            elif child.tag not in _UUV_LINK_KNOWN:
                raise _fail(f"{where}.{child.tag}: unknown element")
        if all(le.find(k) is not None for k in _UUV_SURFACE):
            raise _fail(
                f"{where}: metacentric_width, metacentric_length and submerged_height make it a surface "
                "vessel "
                "(waterline buoyancy); only fully submerged links are supported"
            )
        h = _Hydro(source="uuv_simulator")
        if le.find("volume") is not None:
            h.volume = _float(le.find("volume").text, f"{where}.volume")
        if le.find("center_of_buoyancy") is not None:
            h.cob = _floats(le.find("center_of_buoyancy").text, 3, f"{where}.center_of_buoyancy")
        neutral = le.find("neutrally_buoyant")
        if neutral is not None and (neutral.text or "").strip().lower() in ("1", "true"):
            h.neutral = True
        hm = le.find("hydrodynamic_model")
        if hm is not None:
            Ma, DLin, DNonLin = _uuv_model(hm, le, bodies[name], where, warnings)
            h.added_mass, h.damping = _uuv_hydro_from_plugin(Ma, DLin, DNonLin, where, warnings)
        out[name] = h
    return out, rho


def _read_gz_hydro(plugin: ET.Element, bodies: dict[str, _Body], warnings: list[str]) -> tuple[str, _Hydro]:
    """One gz-sim Hydrodynamics system: SNAME tags, gz-sim >= 7 signs (Hydrodynamics.cc)."""
    name = (plugin.findtext("link_name") or "").strip()
    where = f"gz-sim Hydrodynamics {name!r}"
    if not name:
        raise _fail("gz-sim Hydrodynamics: <link_name> missing")
    if name not in bodies:
        raise _fail(f"{where}: no link {name!r} in the URDF")
    Ma = np.zeros((6, 6))
    lin = np.zeros((6, 6))
    quad_abs = np.zeros((6, 6, 6))
    known = {
        "link_name",
        "namespace",
        "default_current",
        "disable_coriolis",
        "disable_added_mass",
        "lookup_current_x",
        "lookup_current_y",
        "lookup_current_z",
        "water_density",
        "topic",
    }
    for child in plugin:
        tag = child.tag
        if tag in known:
            continue
        where_t = f"{where}.<{tag}>"
        if len(tag) == 5 and tag[1:4] == "Dot" and tag[0] in _SNAME_FORCE and tag[4] in _SNAME_VEL:
            Ma[_SNAME_FORCE.index(tag[0]), _SNAME_VEL.index(tag[4])] = _float(child.text, where_t)
        elif len(tag) == 2 and tag[0] in _SNAME_FORCE and tag[1] in _SNAME_VEL:
            lin[_SNAME_FORCE.index(tag[0]), _SNAME_VEL.index(tag[1])] = _float(child.text, where_t)
        elif (
            len(tag) == 6
            and tag[2:5] == "abs"
            and tag[0] in _SNAME_FORCE
            and tag[1] in _SNAME_VEL
            and tag[5] in _SNAME_VEL
        ):
            quad_abs[_SNAME_FORCE.index(tag[0]), _SNAME_VEL.index(tag[1]), _SNAME_VEL.index(tag[5])] = _float(
                child.text, where_t
            )
        elif len(tag) == 3 and tag[0] in _SNAME_FORCE and tag[1] in _SNAME_VEL and tag[2] in _SNAME_VEL:
            raise _fail(
                f"{where_t}: a quadratic term in v*v without abs (gz-sim multiplies it by the signed "
                "velocity "
                "since gz-sim 7, see its PR 1888); use <"
                + tag[:2]
                + "abs"
                + tag[2]
                + "> for Fossen's |v| v drag"
            )
        else:
            raise _fail(f"{where_t}: not a tag of gz::sim::systems::Hydrodynamics")
    h = _Hydro(source="gz_sim")
    if (plugin.findtext("disable_added_mass") or "").strip().lower() in ("1", "true"):
        Ma = np.zeros((6, 6))
    if np.any(Ma):
        M_A = -Ma  # the force is +Ma * accel (Fossen's negative X_udot), so M_A = -Ma
        if np.any(M_A - M_A.T):
            warnings.append(f"{where}: the added-mass tags are not symmetric; we use the symmetric part")
            M_A = 0.5 * (M_A + M_A.T)
        eig = _eigvalsh(M_A, f"{where}: the added-mass tags' matrix")
        if eig[0] < -1e-9 * max(1.0, float(np.max(np.abs(eig)))):
            raise _fail(
                f"{where}: the added-mass tags (xDotU, ...) give a matrix that is not negative "
                "semi-definite; "
                "gz-sim 7 and later apply +xDotU * accel, so they must be negative (Fossen's X_udot). "
                "Positive "
                "values are the ign-gazebo 6 (Fortress) convention: negate them"
            )
        h.added_mass = M_A
    if np.any(lin - np.diag(np.diag(lin))):
        raise _fail(
            f"{where}: linear cross terms (e.g. <xV>) are not supported; our damping forms are diagonal"
        )
    diag_quad = np.array([quad_abs[i, i, i] for i in range(6)])
    off = quad_abs.copy()
    for i in range(6):
        off[i, i, i] = 0.0
    if np.any(off):
        raise _fail(
            f"{where}: quadratic cross terms (e.g. <xUabsV>) are not supported; only <xUabsU>, <yVabsV>, ..."
        )
    lin_d = -np.diag(lin)
    quad_d = -diag_quad
    for key, a in (("linear (xU ...)", lin_d), ("quadratic (xUabsU ...)", quad_d)):
        if np.any(a < 0.0):
            raise _fail(
                f"{where}: {key} damping tags must be negative or zero (gz-sim applies (coef * v) as the "
                "force); "
                f"got {(-a).tolist()}"
            )
    if np.any(lin_d) or np.any(quad_d):
        h.damping = {"kind": "diagonal", "linear": lin_d + 0.0, "quadratic": quad_d + 0.0}
    return name, h


def _conversion_image(conv: ET.Element | None, lo: float, hi: float, where: str) -> tuple[float, float]:
    """The range of UUV's thrust conversion over rotor commands in ``[lo, hi]``."""
    kind = (conv.findtext("type") if conv is not None else "") or ""
    kind = kind.strip()
    if kind == "Basic":
        k = _float(conv.findtext("rotorConstant"), f"{where}.conversion.rotorConstant")

        def f(x: float) -> float:
            return k * abs(x) * x

        pts = [lo, hi]
    elif kind == "Bessa":
        kl = _float(conv.findtext("rotorConstantL"), f"{where}.conversion.rotorConstantL")
        kr = _float(conv.findtext("rotorConstantR"), f"{where}.conversion.rotorConstantR")
        dl = _float(conv.findtext("deltaL"), f"{where}.conversion.deltaL")
        dr = _float(conv.findtext("deltaR"), f"{where}.conversion.deltaR")

        def f(x: float) -> float:
            b = x * abs(x)
            if b <= dl:
                return kl * (b - dl)
            if b >= dr:
                return kr * (b - dr)
            return 0.0

        pts = [lo, hi]
    elif kind == "LinearInterp":
        xs = _text_floats(conv.find("inputValues"), f"{where}.conversion.inputValues")
        ys = _text_floats(conv.find("outputValues"), f"{where}.conversion.outputValues")
        if xs is None or ys is None or xs.size == 0 or xs.size != ys.size:
            raise _fail(
                f"{where}.conversion: LinearInterp needs inputValues and outputValues of equal, nonzero "
                "length"
            )
        table = dict(zip(xs.tolist(), ys.tolist()))  # later pairs win, as std::map assignment
        kx = sorted(table)

        def f(x: float) -> float:
            if x >= kx[-1]:
                return table[kx[-1]] if x > kx[-1] else table[kx[-1]]
            if x <= kx[0]:
                return table[kx[0]]
            return float(np.interp(x, kx, [table[v] for v in kx]))

        inner = [v for v in kx if lo < v < hi]
        pts = [max(lo, min(kx[0], hi)), min(hi, max(kx[-1], lo))] + inner
        if not np.isfinite(lo):
            pts.append(kx[0])
        if not np.isfinite(hi):
            pts.append(kx[-1])
        vals = [f(x) for x in pts if np.isfinite(x)]
        return min(vals), max(vals)
    else:
        raise _fail(
            f"{where}.conversion.type: {kind!r} is not supported (UUV Simulator's Basic, Bessa, LinearInterp)"
        )
    vals = []
    for x in pts:
        # An unbounded command: the conversion's limit, by a huge finite argument (it
        # overflows to +-inf where the conversion grows without bound).
        v = f(x if np.isfinite(x) else math.copysign(1e200, x))
        vals.append(0.0 if math.isnan(v) else v)
    return min(vals), max(vals)


def _read_uuv_thruster(plugin: ET.Element, joints: dict[str, _Joint], warnings: list[str]) -> dict:
    """One ``libuuv_thruster_ros_plugin`` block (ThrusterPlugin.cc)."""
    link_name = (plugin.findtext("linkName") or "").strip()
    where = f"uuv thruster plugin {link_name or '?'!r}"
    if not link_name:
        raise _fail("uuv thruster plugin: <linkName> missing (the propeller link)")
    tid_text = plugin.findtext("thrusterID")
    if tid_text is None:
        raise _fail(f"{where}: <thrusterID> missing")
    try:
        tid = int(tid_text.strip())
    except ValueError:
        raise _fail(f"{where}.thrusterID: {tid_text!r} is not an integer") from None
    where = f"uuv thruster plugin {tid} ({link_name!r})"
    joint_name = (plugin.findtext("jointName") or "").strip()
    if joint_name:
        if joint_name not in joints:
            raise _fail(f"{where}.jointName: no joint {joint_name!r} in the URDF")
        j = joints[joint_name]
        if j.child != link_name:
            raise _fail(
                f"{where}: joint {joint_name!r} moves {j.child!r}, not the propeller link {link_name!r}"
            )
    else:
        found = [j for j in joints.values() if j.child == link_name]
        if not found:
            raise _fail(f"{where}: no joint has the propeller link {link_name!r} as its child")
        j = found[0]
        warnings.append(
            f"{where}: no <jointName>; the thrust axis is that of {j.name!r}, the propeller's parent joint"
        )
    if j.type not in ("continuous", "revolute"):
        raise _fail(
            f"{where}: the thruster joint {j.name!r} is {j.type!r}; the plugin needs a joint with an axis"
        )
    dyn = plugin.find("dynamics")
    kind = (dyn.findtext("type") if dyn is not None else "") or ""
    kind = kind.strip()
    if kind == "ZeroOrder":
        tau = None
    elif kind == "FirstOrder":
        tau = _float(dyn.findtext("timeConstant"), f"{where}.dynamics.timeConstant")
        if tau < 0.0:
            raise _fail(f"{where}.dynamics.timeConstant: negative ({tau})")
    else:
        raise _fail(
            f"{where}.dynamics.type: {kind!r} is not supported (ZeroOrder or FirstOrder); Yoerger and Bessa "
            "rotor dynamics have no thrust-lag equivalent"
        )

    def opt(tag: str, default: float) -> float:
        t = plugin.findtext(tag)
        return default if t is None else _float(t, f"{where}.{tag}")

    cmin, cmax = opt("clampMin", -math.inf), opt("clampMax", math.inf)
    if cmin >= cmax:
        cmin, cmax = -math.inf, math.inf  # the plugin falls back to its defaults
    tmin, tmax = opt("thrustMin", -math.inf), opt("thrustMax", math.inf)
    if tmin >= tmax:
        tmin, tmax = -math.inf, math.inf
    gain = opt("gain", 1.0)
    te = opt("thrust_efficiency", 1.0)
    te = te if 0.0 <= te <= 1.0 else 1.0
    pe = opt("propeller_efficiency", 1.0)
    pe = pe if 0.0 <= pe <= 1.0 else 1.0
    # The rotor state settles at propeller_efficiency * gain * clamp(command); thrust is
    # thrust_efficiency * conversion(state), then clamped to [thrustMin, thrustMax].
    s = pe * gain
    lo, hi = sorted((s * cmin, s * cmax)) if s != 0.0 else (0.0, 0.0)
    lo = -math.inf if math.isnan(lo) else lo
    hi = math.inf if math.isnan(hi) else hi
    c_lo, c_hi = _conversion_image(plugin.find("conversion"), lo, hi, where)
    f_lo, f_hi = sorted((te * c_lo, te * c_hi)) if te != 0.0 else (0.0, 0.0)
    f_lo = max(f_lo, tmin)
    f_hi = min(f_hi, tmax)
    if not (np.isfinite(f_lo) and np.isfinite(f_hi)):
        warnings.append(
            f"{where}: no clampMin/clampMax or thrustMin/thrustMax bound the thrust "
            + (
                "on either side: it is unlimited"
                if not (np.isfinite(f_lo) or np.isfinite(f_hi))
                else "on one side: that side is unlimited"
            )
        )
    return {
        "id": tid,
        "name": f"thruster_{tid}",
        "joint": j.name,
        "propeller": link_name,
        "limits": (float(f_lo), float(f_hi)),
        "time_constant": tau,
        "source": "uuv_simulator",
    }


def _read_gz_thruster(plugin: ET.Element, joints: dict[str, _Joint], warnings: list[str]) -> dict:
    """One gz-sim Thruster system (Thruster.cc): force along the joint axis on its child."""
    joint_name = (plugin.findtext("joint_name") or "").strip()
    where = f"gz-sim Thruster {joint_name!r}"
    if not joint_name:
        raise _fail("gz-sim Thruster: <joint_name> missing")
    if joint_name not in joints:
        raise _fail(f"{where}: no joint {joint_name!r} in the URDF")
    if (plugin.findtext("use_angvel_cmd") or "").strip().lower() in ("1", "true"):
        raise _fail(
            f"{where}: use_angvel_cmd makes the command a propeller speed; only thrust commands are supported"
        )
    j = joints[joint_name]
    lo = _float(plugin.findtext("min_thrust_cmd"), f"{where}.min_thrust_cmd", -1000.0)
    hi = _float(plugin.findtext("max_thrust_cmd"), f"{where}.max_thrust_cmd", 1000.0)
    if hi < lo:
        lo, hi = -1000.0, 1000.0  # gz-sim reverts to its defaults
    if plugin.find("min_thrust_cmd") is None or plugin.find("max_thrust_cmd") is None:
        warnings.append(f"{where}: a missing min/max_thrust_cmd is gz-sim's default of -1000/1000 N")
    return {
        "id": None,
        "name": joint_name,
        "joint": joint_name,
        "propeller": j.child,
        "limits": (lo, hi),
        "time_constant": None,
        "source": "gz_sim",
    }


# ======================================================================================
# The mapping
# ======================================================================================
@dataclass
class _Cluster:
    """Links welded together by fixed joints; ``rep`` is the one that stays a link."""

    rep: str
    members: dict[str, tuple[np.ndarray, np.ndarray]]  # name -> (R_rep_k, p_rep_k)


def _lump(cluster: _Cluster, bodies: dict[str, _Body], warnings: list[str] | None = None) -> dict:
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
    out["damping"], out["attached"] = _lump_damping(cluster.rep, damping_parts, warnings)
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


def _lump_damping(rep: str, parts: list, warnings: list[str] | None = None) -> tuple[dict | None, list[dict]]:
    """``(damping, attached)`` of a cluster: the damping at the representative's origin, and
    every welded member's damping as an attached body at its own frame (api.md, ``attached``),
    which is exact: the body's own velocity at its own frame, its wrench moved back.

    A member exactly at the origin with the same axes keeps its damping as the link's own
    (diagonal forms there add exactly); the rest are attached.
    """
    own: list[dict] = []
    attached: list[dict] = []
    for name, R, p, d in parts:
        at_origin = np.array_equal(R, np.eye(3)) and not np.any(p)
        if at_origin and (not own or (d["kind"] == "diagonal" and own[0]["kind"] == "diagonal")):
            own.append(d)
        else:
            attached.append(
                {
                    "name": name,
                    "xyz": p.tolist(),
                    "rpy": matrix_to_rpy(R).tolist(),
                    "damping": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()},
                }
            )
    damping = None
    if len(own) == 1:
        damping = own[0]
    elif own:
        damping = {
            "kind": "diagonal",
            "linear": sum(np.asarray(d["linear"], dtype=float) for d in own),
            "quadratic": sum(np.asarray(d["quadratic"], dtype=float) for d in own),
        }
    return damping, attached


def _ode_offsets(
    links: set[str], bodies: dict[str, _Body], coms: dict[str, np.ndarray]
) -> dict[str, dict[str, float]]:
    """How far ODE's reading departs from ours on links whose centre of mass is off the origin.

    The plugins read the velocity at the link origin, and ODE applies ``AddRelativeForce`` at
    the centre of mass ``c``: the wrench about the origin is then ``Phi w`` with ``Phi =
    [[1, 0], [S(c), 1]]``, so ODE's added mass is ``Phi M_A`` (not even symmetric) where ours
    is ``M_A``. The number is ``||Phi M - M||_F / ||M||_F`` for the added mass (or, without
    one, the linear damping).
    """
    out: dict[str, dict[str, float]] = {}
    for name in sorted(links):
        b = bodies[name]
        c = np.asarray(coms.get(name, b.com), dtype=float)
        if not np.any(c):
            continue
        M = b.added_mass
        if M is None and b.damping is not None and b.damping.get("kind") == "diagonal":
            M = np.diag(np.asarray(b.damping["linear"], dtype=float))
        if M is None or not np.any(M):
            continue
        extra = skew(c) @ M[:3, :]
        out[name] = {
            "com_offset": float(np.linalg.norm(c)),
            "added_mass_difference": float(np.linalg.norm(extra) / np.linalg.norm(M)),
        }
    return out


def _merged_link(name: str, members: list[str]) -> str:
    """``link 'base'`` or ``link 'base' (with foam, arm_base merged in)``, for messages."""
    return (
        f"link {name!r}" if len(members) == 1 else f"link {name!r} (with {', '.join(members[1:])} merged in)"
    )


def _check_inertia(name: str, mass: float, I_c: np.ndarray, members: list[str]) -> None:
    what = _merged_link(name, members)
    if mass <= 0.0:
        raise _fail(
            f"{what}: no mass; a link moved by a joint (or the base) needs an <inertial> with a positive "
            "mass. "
            "If it should not move (a sensor, a propeller without a thruster plugin), weld it: make its "
            "joint "
            "fixed, or a revolute joint with lower == upper"
        )
    moments = _eigvalsh(I_c, f"{what}: inertia")
    scale = max(1e-300, float(abs(moments[2])))
    if moments[0] <= 1e-12 * abs(moments[2]):  # the models' MOMENT_TOL (uvms_osc.reference.model)
        raise _fail(
            f"{what}: inertia is not positive definite (principal moments {moments.tolist()}); give it a "
            "positive inertia, or weld it (a fixed joint, or a revolute joint with lower == upper)"
        )
    if moments[0] + moments[1] < moments[2] - _TOL * scale:
        raise _fail(f"{what}: principal moments {moments.tolist()} violate the triangle inequality")


def parse_urdf(
    text: str,
    hydrodynamics: Any = None,
    base_link: str | None = None,
    *,
    source: str = "<urdf>",
    lock_zero_range: bool = True,
) -> URDFModel:
    """Map URDF text (and an optional sidecar: path or dict) to our schema; see the module doc."""
    root = _parse_xml(text, source)
    warnings: list[str] = []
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

    # Simulator plugins: thrusters weld their propeller joints; the hydrodynamic blocks are
    # read below, once the structure is known.
    by_name = {j.name: j for j in joints}
    plugin_thrusters: list[dict] = []
    plugin_blocks = list(_plugins(root))
    for kind, plugin in plugin_blocks:
        if kind == "uuv_thruster":
            plugin_thrusters.append(_read_uuv_thruster(plugin, by_name, warnings))
        elif kind == "gz_thruster":
            plugin_thrusters.append(_read_gz_thruster(plugin, by_name, warnings))
    ids = [t["id"] for t in plugin_thrusters if t["id"] is not None]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise _fail(f"uuv thruster plugins: thrusterID {dup[0]} is used twice")
    plugin_thrusters.sort(key=lambda t: (t["id"] is None, t["id"] if t["id"] is not None else 0))
    propellers: dict[str, str] = {}
    for t in plugin_thrusters:
        j = by_name[t["joint"]]
        if j.name in propellers:
            raise _fail(f"joint {j.name!r}: driven by two thruster plugins")
        propellers[j.name] = j.child
        norm = float(np.linalg.norm(j.axis))
        if norm < 1e-12:
            raise _fail(f"joint {j.name!r}: axis has zero length")
        t["direction"] = rpy_matrix(j.rpy) @ (j.axis / norm)
        t["link"] = j.parent
        t["xyz"] = j.xyz.copy()
        prop = bodies[j.child]
        off_axis = prop.com - float(prop.com @ (j.axis / norm)) * (j.axis / norm)
        if prop.mass > 0.0 and float(np.linalg.norm(off_axis)) > 1e-9:
            warnings.append(
                f"propeller {j.child!r}: its centre of mass is {float(np.linalg.norm(off_axis)):g} m off the "
                "thrust axis; ODE applies the thrust there, we apply it on the axis at the joint origin"
            )
        j.welded = "propeller"
        j.type = "fixed"
    locked: list[str] = []
    mimic: dict[str, dict] = {}
    for j in joints:
        if j.mimic is not None:
            if j.mimic["joint"] not in by_name:
                raise _fail(f"joint {j.name!r}.mimic: no joint {j.mimic['joint']!r}")
            mimic[j.name] = dict(j.mimic)
            warnings.append(
                f"joint {j.name!r}: <mimic> of {j.mimic['joint']!r} (x{j.mimic['multiplier']:g} + "
                f"{j.mimic['offset']:g}) is loaded as an independent joint, as Gazebo classic simulates it "
                "without a mimic plugin; enforce the relation in your controller if you need it"
            )
        if (
            lock_zero_range
            and j.type == "revolute"
            and j.welded is None
            and "lower" in j.limit
            and "upper" in j.limit
            and j.limit["lower"] == j.limit["upper"]
        ):
            if j.limit["lower"] != 0.0:
                raise _fail(
                    f"joint {j.name!r}: locked (lower == upper = {j.limit['lower']}) at a nonzero angle; "
                    "welding it would need the angle folded into the origin: write it as a fixed joint with "
                    "that rotation, or pass lock_zero_range=False"
                )
            j.welded = "locked"
            j.type = "fixed"
            locked.append(j.name)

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

    # Hydrodynamics: the plugin blocks (UUV Simulator, gz-sim), then the sidecar on top of
    # them, link by link and quantity by quantity.
    sources: dict[str, dict[str, str]] = {}
    kinds: list[str] = []
    plugin_rho: float | None = None
    neutral: dict[str, str] = {}
    plugin_cob: dict[str, np.ndarray] = {}
    hydro_links: set[str] = set()
    for kind, plugin in plugin_blocks:
        if kind == "uuv_object":
            blocks, rho_p = _read_uuv_object(plugin, bodies, warnings)
            if rho_p is not None:
                plugin_rho = rho_p
        elif kind == "gz_hydro":
            name, h = _read_gz_hydro(plugin, bodies, warnings)
            blocks = {name: h}
        else:
            continue
        for name, h in blocks.items():
            body = bodies[name]
            got = sources.setdefault(name, {})
            if h.added_mass is not None or h.damping is not None:
                hydro_links.add(name)
            for key in ("volume", "cob", "added_mass", "damping"):
                value = getattr(h, key)
                if key == "volume" and h.neutral:
                    neutral[name] = h.source
                    value = -1.0  # resolved below, once the density is known
                if value is None:
                    continue
                if key in got:
                    warnings.append(f"link {name!r}: {key} given by two plugin blocks; the later one is used")
                got[key] = h.source
                if key == "cob":
                    # Gazebo applies buoyancy with AddForceAtRelativePosition, a point taken from
                    # the Gazebo link's centre of mass (docs/urdf.md), not from its origin;
                    # resolved below, once the Gazebo links are known.
                    plugin_cob[name] = value
                else:
                    setattr(body, key, value)
            if "volume" in got and name not in plugin_cob:
                plugin_cob[name] = np.zeros(3)  # no center_of_buoyancy: buoyed at the centre of mass
            if h.source not in kinds:
                kinds.append(h.source)
    settings: dict = {"thrusters": []}
    if plugin_thrusters:
        settings["thrusters"] = [
            {
                "link": t["link"],
                "xyz": t["xyz"],
                "direction": t["direction"],
                "limits": None if t["limits"] == (-math.inf, math.inf) else t["limits"],
                "time_constant": t["time_constant"],
                "name": t["name"],
                "source": t["source"],
            }
            for t in plugin_thrusters
        ]
        for t in plugin_thrusters:
            if t["source"] not in kinds:
                kinds.append(t["source"])
    if plugin_rho is not None:
        settings["fluid_density"] = plugin_rho
    if hydrodynamics is not None:
        data, where = _load_sidecar(hydrodynamics)
        side = _apply_sidecar(data, where, bodies)
        for name, d in (data.get("links", {}) or {}).items():
            got = sources.setdefault(name, {})
            for key in d:
                if key in got:
                    warnings.append(f"link {name!r}: the sidecar's {key} replaces the {got[key]} block's")
                got[key] = "sidecar"
                if key == "volume":
                    neutral.pop(name, None)
                if key == "cob":
                    plugin_cob.pop(name, None)
                if key in ("added_mass", "damping"):
                    hydro_links.discard(name)
        if side["thrusters"]:
            if settings["thrusters"]:
                warnings.append(
                    f"{where}: its {len(side['thrusters'])} thrusters replace the "
                    f"{len(settings['thrusters'])} "
                    "of the thruster plugins"
                )
            for t in side["thrusters"]:
                t["source"] = "sidecar"
            settings["thrusters"] = side["thrusters"]
        for key in ("fluid_density", "gravity"):
            if key in side:
                settings[key] = side[key]
        kinds.insert(0, "sidecar")
    source_kind = "+".join(kinds) if kinds else None
    rho = float(settings.get("fluid_density", DEFAULT_FLUID_DENSITY))

    # Gazebo's links: sdformat merges fixed children into their parent (keeping the
    # parent's name); locked and propeller joints keep their child a link of its own.
    fixed_children: dict[str, list[str]] = {name: [] for name in bodies}
    for j in joints:
        if j.urdf_type == "fixed":
            fixed_children[j.parent].append(j.child)
    fixed_parent = {j.child: j.parent for j in joints if j.urdf_type == "fixed"}

    fixed_joint_of = {j.child: j for j in joints if j.urdf_type == "fixed"}

    def gazebo_members(name: str) -> list[str]:
        out = [name]
        stack = [name]
        while stack:
            for c in fixed_children[stack.pop()]:
                out.append(c)
                stack.append(c)
        return out

    def gazebo_com(name: str) -> tuple[float, np.ndarray]:
        """Mass and centre of mass (in ``name``'s frame) of the Gazebo link ``name`` heads."""
        place = {name: (np.eye(3), np.zeros(3))}
        for k in gazebo_members(name)[1:]:
            j = fixed_joint_of[k]
            R, p = place[j.parent]
            place[k] = (R @ rpy_matrix(j.rpy), p + R @ j.xyz)
        m = sum(bodies[k].mass for k in place)
        if m <= 0.0:
            return 0.0, np.zeros(3)
        c = sum(bodies[k].mass * (place[k][1] + place[k][0] @ bodies[k].com) for k in place) / m
        return m, c

    gazebo_links = {name: gazebo_members(name) for name in bodies if name not in fixed_parent}
    for name in sources:
        if name in fixed_parent and any(s != "sidecar" for s in sources[name].values()):
            up = name
            while up in fixed_parent:
                up = fixed_parent[up]
            warnings.append(
                f"link {name!r}: a plugin block names it, but sdformat merges it into {up!r} (fixed "
                "joint), so "
                "Gazebo finds no such link and skips the block; we keep it, merged into its parent"
            )
    for name, offset in plugin_cob.items():
        bodies[name].cob = gazebo_com(name)[1] + offset
    for name in neutral:
        members = gazebo_members(name)
        m_gz = gazebo_com(name)[0]
        if not (rho > 0.0 and math.isfinite(rho)):
            raise _fail(f"link {name!r}: neutrally_buoyant needs a positive fluid_density, got {rho}")
        bodies[name].volume = m_gz / rho  # neutrally_buoyant: buoyancy = the Gazebo link's weight
        if len(members) > 1:
            warnings.append(
                f"link {name!r}: neutrally buoyant on the mass of the Gazebo link ({m_gz:g} kg, with "
                f"{', '.join(members[1:])} merged in by fixed joints)"
            )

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
        lumped = _lump(cluster, bodies, warnings)
        members = list(cluster.members)
        _check_inertia(rep, lumped["mass"], lumped.get("inertia", np.zeros((3, 3))), members)
        if lumped["added_mass"] is not None:
            eig = _eigvalsh(lumped["added_mass"], f"{_merged_link(rep, members)}: added mass")
            if eig[0] < -_TOL * max(1.0, float(np.max(np.abs(eig)))):
                raise _fail(
                    f"link {rep!r}: added mass is not positive semi-definite (eigenvalues {eig.tolist()})"
                )
        if rep == base:
            parent = None
            joint = None
        else:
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
        if lumped["attached"]:
            link["attached"] = lumped["attached"]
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
    thruster_sources: list[str] = []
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
        thruster_sources.append(t.get("source", "sidecar"))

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
        sources=sources,
        thruster_sources=thruster_sources,
        locked=locked,
        propellers=propellers,
        mimic=mimic,
        gazebo_links=gazebo_links,
        ode_offsets=_ode_offsets(
            hydro_links, bodies, {n: gazebo_com(n)[1] for n in hydro_links if n in gazebo_links}
        ),
        warnings=warnings,
    )


# --------------------------------------------------------------------------------------
# xacro, without ROS
# --------------------------------------------------------------------------------------
#: The xacro tags that ROS 1's xacro also took without the ``xacro:`` prefix (deprecated
#: there); the PyPI xacro leaves them in the output as literal elements.
_XACRO_UNPREFIXED = ("insert_block", "macro", "property", "include", "if", "unless", "arg", "call")
_XACRO_INSTALL = "pip install 'uvms-osc[urdf]' (or: pip install xacro)"


def find_package(name: str, packages: Mapping[str, Any] | None = None) -> str:
    """The directory of ROS package ``name`` for ``$(find name)``.

    ``packages`` (name -> path) first, then ``ROS_PACKAGE_PATH`` (a directory holding a
    ``package.xml`` naming it, or named after it), then ``AMENT_PREFIX_PATH``
    (``prefix/share/name``). A package found nowhere is a ``ModelError`` naming it.
    """
    if packages and name in packages:
        path = os.fspath(packages[name])
        if not os.path.isdir(path):
            raise _fail(f"packages[{name!r}]: {path!r} is not a directory")
        return path
    for base in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        for dirpath, dirnames, filenames in os.walk(base):
            if "package.xml" in filenames:
                try:
                    pkg = ET.parse(os.path.join(dirpath, "package.xml")).getroot().findtext("name")
                except ET.ParseError:
                    pkg = None
                if (pkg or "").strip() == name or (pkg is None and os.path.basename(dirpath) == name):
                    return dirpath
                dirnames[:] = []  # a package does not hold packages
            dirnames[:] = [d for d in dirnames if not d.startswith(".")]
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        share = os.path.join(prefix, "share", name)
        if os.path.isdir(share):
            return share
    raise _fail(
        f"$(find {name}): package {name!r} not found; pass packages={{{name!r}: 'path/to/{name}'}}, or put "
        "it "
        "on ROS_PACKAGE_PATH or AMENT_PREFIX_PATH"
    )


def expand_xacro(
    path: str | os.PathLike,
    xacro_args: Mapping[str, Any] | None = None,
    packages: Mapping[str, Any] | None = None,
) -> tuple[str, list[str]]:
    """``(urdf_text, warnings)``: a xacro file expanded by the PyPI ``xacro`` package, no ROS.

    ``$(find pkg)`` resolves through :func:`find_package`. Tags that ROS 1's xacro also read
    without the ``xacro:`` prefix (``<insert_block>``, ``<property>``, ``<macro>``, ...) are
    expanded as it did, with a warning; any left in the output is an error naming it.
    """
    path = os.fspath(path)
    try:
        import xacro
        import xacro.substitution_args as xsub
    except ImportError:
        raise _fail(
            f"{os.path.basename(path)}: xacro files need the optional xacro package: {_XACRO_INSTALL}; or "
            "run "
            f"`xacro {os.path.basename(path)} > robot.urdf` first and load the URDF it writes"
        ) from None
    notes: list[str] = []
    renamed: dict[str, int] = {}

    def parse(inp, filename=None):
        doc = original_parse(inp, filename)
        root = doc.documentElement if hasattr(doc, "documentElement") else doc
        for elem in root.getElementsByTagName("*"):
            tag = elem.tagName
            if tag in _XACRO_UNPREFIXED and (tag != "include" or elem.hasAttribute("filename")):
                elem.tagName = elem.nodeName = "xacro:" + tag
                renamed[tag] = renamed.get(tag, 0) + 1
        return doc

    def find(pkg):
        return find_package(pkg, packages)

    original_parse, original_find = xacro.parse, xsub._eval_find
    xacro.parse, xsub._eval_find = parse, find
    mappings = {str(k): str(v) for k, v in (xacro_args or {}).items()}
    try:
        doc = xacro.process_file(path, mappings=mappings)
    except Exception as e:
        if isinstance(e, _model_error()):
            raise
        cause = e.__cause__ or e.__context__
        if isinstance(cause, _model_error()):
            raise cause from None
        raise _fail(f"{os.path.basename(path)}: xacro failed: {e}") from None
    finally:
        xacro.parse, xsub._eval_find = original_parse, original_find
    for tag, n in sorted(renamed.items()):
        notes.append(
            f"{os.path.basename(path)}: {n} <{tag}> without the xacro: prefix, expanded as ROS 1's xacro did "
            "(deprecated; write <xacro:" + tag + ">)"
        )
    text = doc.toxml()
    return text, notes


def read_urdf(
    path: str | os.PathLike,
    hydrodynamics: Any = None,
    base_link: str | None = None,
    *,
    lock_zero_range: bool = True,
    xacro_args: Mapping[str, Any] | None = None,
    packages: Mapping[str, Any] | None = None,
) -> URDFModel:
    """Read a URDF (or xacro) file, and an optional sidecar TOML path or dict, into a ``URDFModel``.

    A ``.xacro`` file (or any file when ``xacro_args`` or ``packages`` is given) is expanded
    first (:func:`expand_xacro`, the optional ``urdf`` extra). ``lock_zero_range=False``
    keeps revolute joints with ``lower == upper`` as joints.
    """
    path = os.fspath(path)
    notes: list[str] = []
    if path.endswith(".xacro") or xacro_args is not None or packages is not None:
        text, notes = expand_xacro(path, xacro_args, packages)
    else:
        with open(path, "rb") as fh:
            data = fh.read()
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as e:  # a bad document, not an I/O failure
            raise _fail(f"{os.path.basename(path)}: not valid UTF-8 (at byte {e.start})") from None
    out = parse_urdf(
        text, hydrodynamics, base_link, source=os.path.basename(path), lock_zero_range=lock_zero_range
    )
    out.warnings[:0] = notes
    return out


def spec_from_urdf(
    path: str | os.PathLike,
    hydrodynamics: Any = None,
    base_link: str | None = None,
    *,
    lock_zero_range: bool = True,
    xacro_args: Mapping[str, Any] | None = None,
    packages: Mapping[str, Any] | None = None,
) -> dict:
    """The api.md schema dict of a URDF file: what ``Model.from_urdf`` builds. Warnings go to
    Python's ``warnings`` (``read_urdf(...).warnings`` lists them too)."""
    out = read_urdf(
        path,
        hydrodynamics,
        base_link,
        lock_zero_range=lock_zero_range,
        xacro_args=xacro_args,
        packages=packages,
    )
    if out.warnings:
        import warnings as _warnings

        for w in out.warnings:
            _warnings.warn(w, UserWarning, stacklevel=2)
    return out.spec


# ======================================================================================
# Writing
# ======================================================================================
#: The velocity limit written beside a joint's effort limit (the schema has no velocity limit).
_NO_VELOCITY_LIMIT = 1.0e9


def _attached_bodies(spec: Mapping) -> list[tuple[str, str, list, list, Mapping, bool]]:
    """``(link, urdf_name, xyz, rpy, damping, new_link)`` of every attached body: written as
    the frame of the same name and pose when there is one, else as a new massless link on a
    fixed joint; its damping goes to the sidecar under that name."""
    frames = {f["name"]: f for f in spec.get("frames", []) or []}
    taken = {link["name"] for link in spec["links"]} | set(frames)
    out = []
    for link in spec["links"]:
        for k, a in enumerate(link.get("attached", []) or []):
            xyz = [float(x) for x in a.get("xyz", [0, 0, 0])]
            rpy = [float(x) for x in a.get("rpy", [0, 0, 0])]
            name = a.get("name")
            f = frames.get(name) if name else None
            if (
                f is not None
                and f["link"] == link["name"]
                and np.allclose(f.get("xyz", [0, 0, 0]), xyz, rtol=0, atol=1e-15)
                and np.allclose(rpy_matrix(f.get("rpy", [0, 0, 0])), rpy_matrix(rpy), rtol=0, atol=1e-15)
            ):
                out.append((link["name"], name, xyz, rpy, a["damping"], False))
                continue
            base = name if name and name not in taken else f"{link['name']}_attached_{k}"
            new = base
            i = 1
            while new in taken:
                new = f"{base}_{i}"
                i += 1
            taken.add(new)
            out.append((link["name"], new, xyz, rpy, a["damping"], True))
    return out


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
    placed = [
        (f["name"], f["link"], f.get("xyz", [0, 0, 0]), f.get("rpy", [0, 0, 0]))
        for f in spec.get("frames", []) or []
    ]
    placed += [(n, link, xyz, rpy) for link, n, xyz, rpy, _, new_link in _attached_bodies(spec) if new_link]
    for fname, flink, xyz, rpy in placed:
        lines += [
            f'  <link name="{fname}"/>',
            f'  <joint name="{fname}_fixed" type="fixed">',
            f'    <parent link="{flink}"/>',
            f'    <child link="{fname}"/>',
            f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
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
    for _, fname, _, _, damping, _ in _attached_bodies(spec):
        lines.append(f'[links."{fname}"]  # an attached body (api.md, attached)')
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
