"""The NumPy reference model of a vehicle-manipulator system: eq. (1) of the seed, by hand.

This module is written to be read beside the seed paper (Sec. 2) and ``docs/design.md``.
Every generalized quantity is assembled link by link from the **body Jacobian** of each link,
``V_L = J_L(theta) zeta``, exactly as a textbook writes it:

- ``M(theta) = sum_L J_L^T M_L J_L``                                   (the M of eq. 1b)
- ``C zeta   = sum_L J_L^T (M_L J_dot_L zeta + crf(V_L) M_L V_L)``     (Kirchhoff form)
- ``D zeta   = sum_L J_L^T d_L(V_L)``
- ``g(xi)    = -sum_L J_L^T ([W; c x W] + [B; r_b x B])``
- ``n = C zeta + D zeta + g``                                           (eq. 6)
- ``M zeta_dot + n = tau``                                              (eq. 1b)
- ``xi_dot = J_xi(q) zeta``                                             (eqs. 1a, 2)

In a sea current (``current=`` of ``bias_forces``, ``forward_dynamics``, ``step``): a
uniform, irrotational inertial current ``v_c`` with acceleration ``a_c``. Per link, with
``R = R_IL``, the current in link axes ``nu_c = [R^T v_c; 0]``, its rate seen from the link
``nu_c_dot = [R^T a_c - w x R^T v_c; 0]`` and the relative velocity ``nu_r = V_L - nu_c``,
Fossen's relative-velocity form (2011, Sec. 10.3) link by link:

- ``n = sum_L J_L^T ( M_L J_dot_L zeta + C_RB(V_L) V_L + C_A(nu_r) nu_r + d_L(nu_r)
  - M_A nu_c_dot - f_FK ) + g``, with ``f_FK`` the Froude-Krylov wrench of
  :func:`~.hydro.froude_krylov_wrench` (``M_A`` acts on ``nu_r_dot = a_L - nu_c_dot``).

There is deliberately no recursion here (no RNEA, no CRBA, no ABA): the Rust core uses those,
and the parity tests only mean something if the two are written differently. It is slow.
"""

from __future__ import annotations

import json
import math
import os
import sys
import unicodedata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._core import ModelError
from . import integrate
from .hydro import (
    buoyancy_wrench,
    diagonal_damping,
    diagonal_damping_derivative,
    froude_krylov_wrench,
    gravity_wrench,
    kirchhoff_coriolis,
    rigid_body_inertia,
    slender_cylinder_damping,
    slender_cylinder_damping_derivative,
)
from .spatial import (
    axis_angle_matrix,
    crf,
    crm,
    motion_transform,
    quat_from_axis_angle,
    quat_from_rpy,
    quat_multiply,
    quat_rate_matrix,
    quat_to_matrix,
    rpy_matrix,
    skew,
)

__all__ = ["Model", "ModelError"]

#: Relative tolerance of the symmetry, triangle-inequality and semi-definiteness checks.
SYMMETRY_TOL = 1e-9
#: Tolerance on ``| |axis| - 1 |`` for joint axes and thruster directions.
UNIT_TOL = 1e-6
#: A rotational inertia's smallest principal moment must exceed this fraction of its largest:
#: below it an eigenvalue solver cannot tell the moment from zero or from a negative number
#: (its error is a few ulp of the largest moment), and the core's (nalgebra) and LAPACK's
#: answers differ in sign. Found by the fuzzer: moments -1.1e-37 and 9e-5.
MOMENT_TOL = 1e-12


# ModelError is the core's (a ValueError whose message starts with the field path, e.g.
# ``links[3].inertia``), so that ``except uvms_osc.ModelError`` catches both backends.


# ======================================================================================
# The immutable model description
# ======================================================================================
@dataclass(frozen=True)
class _Link:
    name: str
    parent: int  # index of the parent link; -1 for the base
    axis: np.ndarray  # unit joint axis, joint (= link) frame; unused for the base
    xyz: np.ndarray  # p_PJ, joint origin in the parent link frame
    rpy: np.ndarray
    R_PJ: np.ndarray  # Rz(yaw) Ry(pitch) Rx(roll)
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # I_c, about the CoG, link axes
    volume: float
    cob: np.ndarray
    added_mass: np.ndarray  # M_A, 6x6, link origin, link axes
    damping: dict | None
    M_L: np.ndarray  # M_RB + M_A
    effort: float | None = None  # joint motor limit |tau_j| <= effort (N m); None: unlimited
    # Rigidly attached bodies (api.md, ``attached``): ``(X_FL, damping, given)`` each, with
    # ``X_FL`` the motion transform from the link origin to the body's frame F.
    attached: tuple = ()


@dataclass(frozen=True)
class _Frame:
    name: str
    link: int
    xyz: np.ndarray  # p_LF
    rpy: np.ndarray
    R_LF: np.ndarray


@dataclass(frozen=True)
class _Thruster:
    link: int
    xyz: np.ndarray  # p_j, link frame
    direction: np.ndarray  # d_j, unit, link frame
    f_min: float | None = None  # thrust limits (N); None: unlimited on that side
    f_max: float | None = None
    time_constant: float | None = None  # first-order lag (s); None: no lag


class _Kinematics:
    """Poses and body Jacobians of every link at one configuration ``xi``.

    - ``R_IL[L]``, ``p_IL[L]``: pose of link L in the inertial frame.
    - ``X[L][k]``: the motion transform ``X_{L<-k}`` from link k to link L, for every link k
      on the path from the base to L (k = 0 is the base, k = L gives the identity).
    - ``J[L]``: the body Jacobian of link L (6 x nv), ``V_L = J[L] zeta``.
    """

    __slots__ = ("R_IL", "p_IL", "X", "J")

    def __init__(self, R_IL, p_IL, X, J):
        self.R_IL = R_IL
        self.p_IL = p_IL
        self.X = X
        self.J = J


# ======================================================================================
# Parsing and validation of the schema dict (api.md, "Model schema")
# ======================================================================================
_TOP_KEYS = {"gravity", "fluid_density", "links", "frames", "thrusters"}
_LINK_KEYS = {
    "name",
    "parent",
    "joint",
    "mass",
    "com",
    "inertia",
    "volume",
    "cob",
    "added_mass",
    "damping",
    "attached",
}
_ATTACHED_KEYS = {"name", "xyz", "rpy", "damping"}
_JOINT_KEYS = {"axis", "xyz", "rpy", "effort"}
_FRAME_KEYS = {"name", "link", "xyz", "rpy"}
# An optional name is accepted, unused; the limits and the lag are optional (unlimited, none).
_THRUSTER_KEYS = {"link", "xyz", "direction", "name", "f_min", "f_max", "time_constant"}
_SLENDER_KEYS = ("radius", "length", "C_d1", "C_d4", "C_dC", "C_dL", "beta", "gamma")
_DIAGONAL_KEYS = ("linear", "quadratic")


def _odd_key_char(c: str) -> bool:
    """Whitespace, a control character or a path character: the key is quoted in a path."""
    return c.isspace() or unicodedata.category(c) == "Cc" or c in '.[]:"'


def _check_keys(d: Any, allowed: set, path: str) -> None:
    if not isinstance(d, Mapping):
        raise ModelError(f"{path}: expected a table (dict), got {type(d).__name__}")
    for key in d:
        if key not in allowed:
            expected = ", ".join(sorted(allowed))
            # a key that would not read as one path component is quoted (as the core does)
            odd = not isinstance(key, str) or key == "" or any(_odd_key_char(c) for c in key)
            shown = json.dumps(key, ensure_ascii=False) if odd and isinstance(key, str) else key
            raise ModelError(f"{path}.{shown}: unknown field (expected one of: {expected})")


def _require(d: Mapping, key: str, path: str) -> Any:
    if key not in d or d[key] is None:
        raise ModelError(f"{path}.{key}: missing")
    return d[key]


#: Integers of the schema are 64-bit (TOML's range, and the core's).
_INT64 = (-(2**63), 2**63 - 1)


def _number(value: Any, path: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ModelError(f"{path}: expected a number, got {value!r}")
    if isinstance(value, int) and not _INT64[0] <= value <= _INT64[1]:
        raise ModelError(f"{path}: integer out of range")
    x = float(value)
    if not math.isfinite(x):
        raise ModelError(f"{path}: not finite ({x})")
    return x


def _first_non_number(value: Any, path: str) -> tuple[str, str] | None:
    """The first entry of a nested list that is not a number (a string or a bool that
    ``np.array(..., dtype=float)`` would convert, an integer beyond 64 bits), as ``(its
    path, what is wrong)``."""
    if isinstance(value, np.ndarray):
        return None if value.dtype.kind in "iuf" else (path, f"expected numbers, got dtype {value.dtype}")
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            bad = _first_non_number(v, f"{path}[{i}]")
            if bad is not None:
                return bad
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return path, f"expected a number, got {value!r}"
    if isinstance(value, int) and not _INT64[0] <= value <= _INT64[1]:
        return path, "integer out of range"
    return None


def _array(value: Any, shape: tuple, path: str) -> np.ndarray:
    bad = _first_non_number(value, path) if isinstance(value, (list, tuple, np.ndarray)) else None
    if bad is not None:
        raise ModelError(f"{bad[0]}: {bad[1]}")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{path}: expected numbers of shape {shape}") from None
    if a.shape != shape:
        raise ModelError(f"{path}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{path}: not finite")
    return a


def _get(d: Mapping, key: str, default: Any) -> Any:
    """``d[key]``, or ``default`` when it is missing or None (as the core and TOML read it)."""
    value = d.get(key)
    return default if value is None else value


def _optional_number(d: Mapping, key: str, path: str) -> float | None:
    value = d.get(key)
    return None if value is None else _number(value, f"{path}.{key}")


def _name(value: Any, path: str) -> str:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{path}: expected a non-empty string, got {value!r}")
    return value


def _unit(value: Any, path: str) -> np.ndarray:
    a = _array(value, (3,), path)
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > UNIT_TOL:
        raise ModelError(f"{path}: not a unit vector (norm {norm:.9g})")
    return a / norm


def _symmetric(value: Any, n: int, path: str) -> np.ndarray:
    A = _array(value, (n, n), path)
    scale = max(1.0, float(np.max(np.abs(A))))
    if float(np.max(np.abs(A - A.T))) > SYMMETRY_TOL * scale:
        raise ModelError(f"{path}: not symmetric")
    return 0.5 * A + 0.5 * A.T  # not (A + A.T) / 2: finite entries near 1e308 would overflow


def _eigvalsh(A: np.ndarray, path: str) -> np.ndarray:
    """Ascending eigenvalues of the symmetric ``A``; a failure is a ModelError at ``path``."""
    try:
        return np.linalg.eigvalsh(A)
    except np.linalg.LinAlgError as e:
        raise ModelError(f"{path}: its eigenvalues cannot be computed ({e}): entries too large?") from None


def _rotational_inertia(value: Any, path: str) -> np.ndarray:
    """Symmetric positive definite, principal moments obeying the triangle inequality."""
    I_c = _symmetric(value, 3, path)
    moments = _eigvalsh(I_c, path)  # ascending
    if moments[0] <= MOMENT_TOL * abs(moments[2]):
        raise ModelError(f"{path}: not symmetric positive definite (principal moments {moments.tolist()})")
    scale = max(1.0, float(moments[2]))
    if moments[0] + moments[1] < moments[2] - SYMMETRY_TOL * scale:
        raise ModelError(f"{path}: principal moments {moments.tolist()} violate the triangle inequality")
    return I_c


def _added_mass(value: Any, path: str) -> np.ndarray:
    if value is None:
        return np.zeros((6, 6))
    M_A = _symmetric(value, 6, path)
    eig = _eigvalsh(M_A, path)
    scale = max(1.0, float(np.max(np.abs(eig))))
    if eig[0] < -SYMMETRY_TOL * scale:
        raise ModelError(f"{path}: not positive semi-definite (smallest eigenvalue {eig[0]:.6g})")
    return M_A


def _attached(value: Any, path: str) -> tuple:
    """A link's rigidly attached bodies: ``(X_FL, damping, given)`` per body, where ``X_FL``
    maps the link's velocity to the body frame's, ``v_F = R^T (v + w x p)``, ``w_F = R^T w``."""
    if value is None:
        return ()
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ModelError(f"{path}: expected a list of {{xyz, rpy, damping}} tables")
    out = []
    for k, item in enumerate(value):
        where = f"{path}[{k}]"
        if not isinstance(item, Mapping):
            raise ModelError(f"{where}: expected a table (dict), got {type(item).__name__}")
        _check_keys(item, _ATTACHED_KEYS, where)
        xyz = _array(item.get("xyz", [0.0, 0.0, 0.0]), (3,), f"{where}.xyz")
        rpy = _array(item.get("rpy", [0.0, 0.0, 0.0]), (3,), f"{where}.rpy")
        damping = _damping(_require(item, "damping", where), f"{where}.damping")
        R = rpy_matrix(rpy)
        X_FL = np.zeros((6, 6))
        X_FL[:3, :3] = R.T
        X_FL[:3, 3:] = -R.T @ skew(xyz)
        X_FL[3:, 3:] = R.T
        given = {"xyz": xyz.tolist(), "rpy": rpy.tolist()}
        if item.get("name") is not None:
            given = {"name": str(item["name"]), **given}
        out.append((X_FL, damping, given))
    return tuple(out)


def _damping(value: Any, path: str) -> dict | None:
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ModelError(f"{path}: expected a table (dict), got {type(value).__name__}")
    kind = value.get("kind")
    if kind == "slender_cylinder":
        _check_keys(value, {"kind", "segments", *_SLENDER_KEYS}, path)
        out: dict = {"kind": kind}
        for key in _SLENDER_KEYS:
            x = _number(_require(value, key, path), f"{path}.{key}")
            if key in ("radius", "length"):
                if x <= 0.0:
                    raise ModelError(f"{path}.{key}: must be positive, got {x}")
            elif x < 0.0:
                raise ModelError(f"{path}.{key}: must be nonnegative, got {x}")
            out[key] = x
        segments = _get(value, "segments", 10)
        if isinstance(segments, bool) or not isinstance(segments, (int, np.integer)) or segments < 1:
            raise ModelError(f"{path}.segments: expected a positive integer, got {segments!r}")
        out["segments"] = int(segments)
        return out
    if kind == "diagonal":
        _check_keys(value, {"kind", *_DIAGONAL_KEYS}, path)
        out = {"kind": kind}
        for key in _DIAGONAL_KEYS:
            # a missing coefficient list is zeros, as in the core (api.md)
            a = _array(_get(value, key, [0.0] * 6), (6,), f"{path}.{key}")
            if np.any(a < 0.0):
                raise ModelError(f"{path}.{key}: must be nonnegative")
            out[key] = a
        return out
    raise ModelError(f"{path}.kind: expected 'slender_cylinder' or 'diagonal', got {kind!r}")


def _parse_links(links: Any) -> list[_Link]:
    if isinstance(links, (str, bytes)) or not isinstance(links, Sequence) or len(links) == 0:
        raise ModelError("links: expected a non-empty list of links")
    index: dict[str, int] = {}
    out: list[_Link] = []
    for i, d in enumerate(links):
        path = f"links[{i}]"
        _check_keys(d, _LINK_KEYS, path)
        name = _name(_require(d, "name", path), f"{path}.name")
        if name in index:
            raise ModelError(f"{path}.name: duplicate link name {name!r}")

        parent_name = d.get("parent")
        joint = d.get("joint")
        if i == 0:
            if parent_name is not None:
                raise ModelError(f"{path}.parent: the first link is the floating base; must be None")
            if joint is not None:
                raise ModelError(f"{path}.joint: the floating base has no joint; must be None")
            parent = -1
            axis = np.zeros(3)
            xyz = np.zeros(3)
            rpy = np.zeros(3)
            effort = None
        else:
            if parent_name is None:
                raise ModelError(f"{path}.parent: missing (only the first link may have no parent)")
            if not isinstance(parent_name, str):
                raise ModelError(f"{path}.parent: expected a link name, got {parent_name!r}")
            if parent_name not in index:
                later = any(isinstance(e, Mapping) and e.get("name") == parent_name for e in links[i:])
                if later:
                    raise ModelError(f"{path}.parent: parent {parent_name!r} must come before its child")
                raise ModelError(f"{path}.parent: unknown link {parent_name!r}")
            parent = index[parent_name]
            jpath = f"{path}.joint"
            if joint is None:
                raise ModelError(f"{jpath}: missing (every link but the base has a joint)")
            _check_keys(joint, _JOINT_KEYS, jpath)
            axis = _unit(_require(joint, "axis", jpath), f"{jpath}.axis")
            xyz = _array(_get(joint, "xyz", [0.0, 0.0, 0.0]), (3,), f"{jpath}.xyz")
            rpy = _array(_get(joint, "rpy", [0.0, 0.0, 0.0]), (3,), f"{jpath}.rpy")
            effort = _optional_number(joint, "effort", jpath)
            if effort is not None and not effort > 0.0:
                raise ModelError(f"{jpath}.effort: must be positive, got {effort}")

        mass = _number(_require(d, "mass", path), f"{path}.mass")
        if mass <= 0.0:
            raise ModelError(f"{path}.mass: must be positive, got {mass}")
        com = _array(_require(d, "com", path), (3,), f"{path}.com")
        inertia = _rotational_inertia(_require(d, "inertia", path), f"{path}.inertia")
        volume = _number(_get(d, "volume", 0.0), f"{path}.volume")
        if volume < 0.0:
            raise ModelError(f"{path}.volume: must be nonnegative, got {volume}")
        cob = _array(_get(d, "cob", [0.0, 0.0, 0.0]), (3,), f"{path}.cob")
        M_A = _added_mass(d.get("added_mass"), f"{path}.added_mass")
        damping = _damping(d.get("damping"), f"{path}.damping")
        attached = _attached(d.get("attached"), f"{path}.attached")

        out.append(
            _Link(
                name=name,
                parent=parent,
                axis=axis,
                xyz=xyz,
                rpy=rpy,
                R_PJ=rpy_matrix(rpy),
                mass=mass,
                com=com,
                inertia=inertia,
                volume=volume,
                cob=cob,
                added_mass=M_A,
                damping=damping,
                M_L=rigid_body_inertia(mass, com, inertia) + M_A,
                effort=effort,
                attached=attached,
            )
        )
        index[name] = i
    return out


# ======================================================================================
# The model
# ======================================================================================
class Model:
    """A vehicle-manipulator system, eq. (1) of the seed, in plain NumPy.

    ``Model(spec)`` and ``Model.from_dict(spec)`` take the schema dict of api.md.
    """

    # ----------------------------------------------------------------------------------
    # construction
    # ----------------------------------------------------------------------------------
    def __init__(self, spec: Mapping):
        _check_keys(spec, _TOP_KEYS, "model")
        if "links" not in spec:
            raise ModelError("links: missing")
        self._gravity = _array(_get(spec, "gravity", [0.0, 0.0, 9.81]), (3,), "gravity")
        self._rho = _number(_get(spec, "fluid_density", 1000.0), "fluid_density")
        if self._rho < 0.0:
            raise ModelError(f"fluid_density: must be nonnegative, got {self._rho}")

        self._links = _parse_links(spec["links"])
        # Numbers as given (before normalizing axes and symmetrizing matrices), so that
        # to_dict reproduces them exactly.
        self._given: dict = {"links": [], "thrusters": []}
        for d in spec["links"]:
            joint = d.get("joint")
            self._given["links"].append(
                {
                    "axis": None if joint is None else np.array(joint["axis"], dtype=float),
                    "inertia": np.array(d["inertia"], dtype=float),
                    "added_mass": None
                    if d.get("added_mass") is None
                    else np.array(d["added_mass"], dtype=float),
                }
            )
        link_index = {link.name: i for i, link in enumerate(self._links)}

        # Extra frames; every link name and every frame name is a valid frame.
        self._frames: list[_Frame] = []
        frames = _get(spec, "frames", [])
        if isinstance(frames, (str, bytes)) or not isinstance(frames, Sequence):
            raise ModelError("frames: expected a list")
        names = set(link_index)
        for j, f in enumerate(frames):
            path = f"frames[{j}]"
            _check_keys(f, _FRAME_KEYS, path)
            name = _name(_require(f, "name", path), f"{path}.name")
            if name in names:
                raise ModelError(f"{path}.name: duplicate frame name {name!r}")
            link = _require(f, "link", path)
            if not isinstance(link, str) or link not in link_index:
                raise ModelError(f"{path}.link: unknown link {link!r}")
            xyz = _array(_get(f, "xyz", [0.0, 0.0, 0.0]), (3,), f"{path}.xyz")
            rpy = _array(_get(f, "rpy", [0.0, 0.0, 0.0]), (3,), f"{path}.rpy")
            self._frames.append(_Frame(name, link_index[link], xyz, rpy, rpy_matrix(rpy)))
            names.add(name)

        # Thrusters (eelume.md, "Thrusters").
        self._thrusters: list[_Thruster] = []
        thrusters = _get(spec, "thrusters", [])
        if isinstance(thrusters, (str, bytes)) or not isinstance(thrusters, Sequence):
            raise ModelError("thrusters: expected a list")
        for j, t in enumerate(thrusters):
            path = f"thrusters[{j}]"
            _check_keys(t, _THRUSTER_KEYS, path)
            link = _require(t, "link", path)
            if not isinstance(link, str) or link not in link_index:
                raise ModelError(f"{path}.link: unknown link {link!r}")
            if "name" in t:
                _name(t["name"], f"{path}.name")
            xyz = _array(_get(t, "xyz", [0.0, 0.0, 0.0]), (3,), f"{path}.xyz")
            direction = _unit(_require(t, "direction", path), f"{path}.direction")
            f_min = _optional_number(t, "f_min", path)
            f_max = _optional_number(t, "f_max", path)
            lo = -math.inf if f_min is None else f_min
            hi = math.inf if f_max is None else f_max
            if not lo <= hi:
                raise ModelError(f"{path}.f_min: must not exceed f_max ({lo} > {hi})")
            time_constant = _optional_number(t, "time_constant", path)
            if time_constant is not None and not time_constant >= 0.0:
                raise ModelError(f"{path}.time_constant: must be nonnegative, got {time_constant}")
            self._thrusters.append(_Thruster(link_index[link], xyz, direction, f_min, f_max, time_constant))
            self._given["thrusters"].append(np.array(t["direction"], dtype=float))

        self._link_index = link_index
        self._frame_index = {f.name: i for i, f in enumerate(self._frames)}
        # support[L]: the links from the base to L, base first, L last.
        self._support: list[list[int]] = []
        for i, link in enumerate(self._links):
            self._support.append([i] if link.parent < 0 else self._support[link.parent] + [i])

    @classmethod
    def from_dict(cls, d: Mapping) -> Model:
        """Build a model from the schema dict of api.md."""
        return cls(d)

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Model:
        """Read the schema from TOML (the base link simply omits ``parent`` and ``joint``)."""
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # pragma: no cover - Python 3.10
            import tomli as tomllib
        with open(path, "rb") as fh:
            data = fh.read()
        try:
            doc = tomllib.loads(data.decode("utf-8"))
        except UnicodeDecodeError as e:
            raise ModelError(f"toml: {os.fspath(path)}: not valid UTF-8 (at byte {e.start})") from None
        except tomllib.TOMLDecodeError as e:
            raise ModelError(f"toml: {e}") from None
        return cls(doc)

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        hydrodynamics: Any = None,
        base_link: str | None = None,
        *,
        lock_zero_range: bool = True,
        xacro_args: Any = None,
        packages: Any = None,
    ) -> Model:
        """Build from a URDF (or xacro) file and an optional hydrodynamics sidecar (docs/urdf.md)."""
        from ..urdf import spec_from_urdf

        return cls(
            spec_from_urdf(
                path,
                hydrodynamics,
                base_link,
                lock_zero_range=lock_zero_range,
                xacro_args=xacro_args,
                packages=packages,
            )
        )

    def to_urdf(self, path: str | os.PathLike, hydrodynamics: str | os.PathLike | None = None) -> None:
        """Write the model as URDF plus hydrodynamics sidecar; ``from_urdf`` reads it back."""
        from ..urdf import write_urdf

        write_urdf(self.to_dict(), path, hydrodynamics)

    def to_dict(self) -> dict:
        """The schema dict; ``Model.from_dict(m.to_dict())`` rebuilds the same model.

        Joint axes, thruster directions, inertias and added masses are returned as they were
        given (the model uses them normalized and symmetrized), so the round trip is exact.
        """
        links = []
        for link, given in zip(self._links, self._given["links"]):
            M_A = given["added_mass"] if given["added_mass"] is not None else link.added_mass
            d: dict = {
                "name": link.name,
                "parent": None if link.parent < 0 else self._links[link.parent].name,
                "joint": None
                if link.parent < 0
                else {
                    "axis": given["axis"].tolist(),
                    "xyz": link.xyz.tolist(),
                    "rpy": link.rpy.tolist(),
                    **({} if link.effort is None else {"effort": link.effort}),
                },
                "mass": link.mass,
                "com": link.com.tolist(),
                "inertia": given["inertia"].tolist(),
                "volume": link.volume,
                "cob": link.cob.tolist(),
                "added_mass": M_A.tolist(),
            }
            if link.damping is not None:
                d["damping"] = {
                    k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in link.damping.items()
                }
            if link.attached:
                d["attached"] = [
                    {
                        **given,
                        "damping": {
                            k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in dmp.items()
                        },
                    }
                    for _, dmp, given in link.attached
                ]
            links.append(d)
        return {
            "gravity": self._gravity.tolist(),
            "fluid_density": self._rho,
            "links": links,
            "frames": [
                {
                    "name": f.name,
                    "link": self._links[f.link].name,
                    "xyz": f.xyz.tolist(),
                    "rpy": f.rpy.tolist(),
                }
                for f in self._frames
            ],
            "thrusters": [
                {
                    "link": self._links[t.link].name,
                    "xyz": t.xyz.tolist(),
                    "direction": direction.tolist(),
                    **{
                        k: v
                        for k, v in (
                            ("f_min", t.f_min),
                            ("f_max", t.f_max),
                            ("time_constant", t.time_constant),
                        )
                        if v is not None
                    },
                }
                for t, direction in zip(self._thrusters, self._given["thrusters"])
            ],
        }

    def __repr__(self) -> str:
        return (
            f"reference.Model(n_joints={self.n_joints}, links={self.link_names}, "
            f"n_thrusters={self.n_thrusters})"
        )

    # ----------------------------------------------------------------------------------
    # attributes
    # ----------------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """``n``, the number of revolute joints (links but the base)."""
        return len(self._links) - 1

    @property
    def nq(self) -> int:
        """``7 + n``, the length of ``xi = [p (3, m); q (4, unit, scalar first); theta (n, rad)]``."""
        return 7 + self.n_joints

    @property
    def nv(self) -> int:
        """``6 + n``, the length of ``zeta`` (``v``, ``omega`` in the base frame, ``theta_dot``), ``tau``."""
        return 6 + self.n_joints

    @property
    def link_names(self) -> list[str]:
        """The link names, parents before children; ``link_names[0]`` is the floating base."""
        return [link.name for link in self._links]

    @property
    def frame_names(self) -> list[str]:
        """Every name ``frame_pose`` accepts: the links, then the named frames."""
        return self.link_names + [f.name for f in self._frames]

    @property
    def n_thrusters(self) -> int:
        """The number of thrusters, the columns of ``thruster_matrix``."""
        return len(self._thrusters)

    @property
    def gravity(self) -> np.ndarray:
        """The gravity vector, (3,), m/s^2, inertial frame (NED: z down)."""
        return self._gravity.copy()

    @property
    def fluid_density(self) -> float:
        """The fluid density ``rho``, kg/m^3."""
        return self._rho

    # ----------------------------------------------------------------------------------
    # input checks
    # ----------------------------------------------------------------------------------
    @staticmethod
    def _vector(value: Any, n: int, name: str) -> np.ndarray:
        if np.iscomplexobj(value):  # a cast to float64 would drop the imaginary part
            raise ValueError(f"{name}: expected real numbers of shape ({n},), got a complex array")
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a float array of shape ({n},)") from None
        if a.shape != (n,):
            raise ValueError(f"{name}: expected shape ({n},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name}: expected finite values, shape ({n},)")
        return a

    def _xi(self, xi: Any) -> np.ndarray:
        """Checked ``xi`` with its quaternion normalized, ``q <- q / |q|``.

        Every function of ``xi`` sees a unit quaternion. (RK4's intermediate stages are
        slightly off the unit sphere, and with a non-orthogonal ``R(q)`` the answer would
        depend on how an algorithm inverts rotations.)
        """
        xi = np.array(self._vector(xi, self.nq, "xi"), dtype=float)
        norm = float(np.linalg.norm(xi[3:7]))
        if not norm > 0.0:
            raise ValueError(f"xi: the quaternion xi[3:7] is zero, shape ({self.nq},)")
        xi[3:7] /= norm
        return xi

    def _zeta(self, zeta: Any, name: str = "zeta") -> np.ndarray:
        return self._vector(zeta, self.nv, name)

    def _frame(self, frame: Any) -> tuple[int, np.ndarray, np.ndarray]:
        """(link index, R_LF, p_LF) of a named frame; KeyError if unknown."""
        if not isinstance(frame, str):
            raise TypeError(f"frame: expected a frame name (str), got {type(frame).__name__}")
        if frame in self._link_index:
            return self._link_index[frame], np.eye(3), np.zeros(3)
        if frame in self._frame_index:
            f = self._frames[self._frame_index[frame]]
            return f.link, f.R_LF, f.xyz
        raise KeyError(f"frame: unknown frame {frame!r}; known frames: {self.frame_names}")

    def _link(self, link: Any) -> int:
        if isinstance(link, str) and link in self._link_index:
            return self._link_index[link]
        if isinstance(link, (int, np.integer)) and not isinstance(link, bool):
            if 0 <= link < len(self._links):
                return int(link)
        raise KeyError(f"link: unknown link {link!r}; known links: {self.link_names}")

    # ----------------------------------------------------------------------------------
    # kinematics
    # ----------------------------------------------------------------------------------
    def _kinematics(self, xi: np.ndarray) -> _Kinematics:
        """Link poses, link-to-link motion transforms and body Jacobians at ``xi``."""
        nv = self.nv
        q = xi[3:7]  # unit (see _xi)
        theta = xi[7:]

        # Forward kinematics (design.md, "Kinematics"):
        #   R_IL = R_IP R_PJ Rot(axis, theta),  p_IL = p_IP + R_IP xyz.
        R_IL: list[np.ndarray] = []
        p_IL: list[np.ndarray] = []
        for i, link in enumerate(self._links):
            if link.parent < 0:
                R_IL.append(quat_to_matrix(q))  # R_IB = R(q), eq. (2)
                p_IL.append(xi[0:3].copy())
            else:
                R_IP, p_IP = R_IL[link.parent], p_IL[link.parent]
                R_IL.append(R_IP @ link.R_PJ @ axis_angle_matrix(link.axis, theta[i - 1]))
                p_IL.append(p_IP + R_IP @ link.xyz)

        # Body Jacobian of link L. The base columns re-express the base velocity at L:
        # X_{L<-B}. The column of joint k (an ancestor of L, or L itself) is X_{L<-k} S_k,
        # where S_k = [0; axis_k] is the joint's motion subspace in link k's own frame
        # (the link frame origin lies on the joint axis).
        X: list[dict[int, np.ndarray]] = []
        J: list[np.ndarray] = []
        for L in range(len(self._links)):
            X_L: dict[int, np.ndarray] = {}
            J_L = np.zeros((6, nv))
            for k in self._support[L]:
                if k == L:
                    X_L[k] = np.eye(6)
                else:
                    R_Lk = R_IL[L].T @ R_IL[k]
                    p_Lk = R_IL[L].T @ (p_IL[k] - p_IL[L])
                    X_L[k] = motion_transform(R_Lk, p_Lk)
                if k == 0:
                    J_L[:, 0:6] = X_L[k]
                else:
                    J_L[:, 6 + k - 1] = X_L[k] @ self._motion_subspace(k)
            X.append(X_L)
            J.append(J_L)
        return _Kinematics(R_IL, p_IL, X, J)

    def _motion_subspace(self, k: int) -> np.ndarray:
        """``S_k = [0; axis_k]``: a revolute joint turns link k about its own frame origin."""
        return np.concatenate([np.zeros(3), self._links[k].axis])

    def _jacobian_derivative(self, kin: _Kinematics, L: int, V: list[np.ndarray]) -> np.ndarray:
        """``J_dot_L``, the exact time derivative of link L's body Jacobian (6 x nv).

        A motion transform between two moving frames obeys
        ``d/dt X_{L<-k} = X_{L<-k} crm(V_k) - crm(V_L) X_{L<-k}``, and ``S_k`` is constant in
        frame k, so column by column
            base columns:   X_{L<-B} crm(V_B) - crm(V_L) X_{L<-B}
            joint k column: X_{L<-k} crm(V_k) S_k - crm(V_L) X_{L<-k} S_k.
        Hence ``J_dot_L = Jt_L - crm(V_L) J_L``; since ``crm(V_L) V_L = 0``,
        ``J_dot_L zeta = Jt_L zeta = sum_k X_{L<-k} crm(V_k) S_k theta_dot_k``.
        """
        Jt = np.zeros((6, self.nv))
        for k in self._support[L]:
            if k == 0:
                Jt[:, 0:6] = kin.X[L][0] @ crm(V[0])
            else:
                Jt[:, 6 + k - 1] = kin.X[L][k] @ crm(V[k]) @ self._motion_subspace(k)
        return Jt - crm(V[L]) @ kin.J[L]

    @staticmethod
    def _link_velocities(kin: _Kinematics, zeta: np.ndarray) -> list[np.ndarray]:
        return [J_L @ zeta for J_L in kin.J]

    def body_jacobian(self, xi: Any, link: Any) -> np.ndarray:
        """``J_L`` (6 x nv): maps ``zeta`` to the link's body velocity ``V_L = [v; w]``."""
        L = self._link(link)
        return self._kinematics(self._xi(xi)).J[L].copy()

    def configuration_rate(self, xi: Any, zeta: Any) -> np.ndarray:
        """``xi_dot = J_xi(q) zeta = [R(q) v; T_q(q) w; theta_dot]`` (eqs. 1a and 2), at the
        normalized ``q``."""
        xi, zeta = self._xi(xi), self._zeta(zeta)
        q = xi[3:7]
        R_IB = quat_to_matrix(q)
        return np.concatenate([R_IB @ zeta[0:3], quat_rate_matrix(q) @ zeta[3:6], zeta[6:]])

    def frame_pose(self, xi: Any, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """Inertial position and scalar-first unit quaternion of a frame.

        The quaternion is the product ``q_IL = q_IP ⊗ q_PJ ⊗ q(axis, theta)`` along the tree,
        then ``q_IF = q_IL ⊗ q_LF``, from the (normalized) base quaternion; it is returned
        normalized and with a nonnegative scalar part (``q`` and ``-q`` are one attitude).
        """
        xi = self._xi(xi)
        L, R_LF, p_LF = self._frame(frame)
        kin = self._kinematics(xi)
        theta = xi[7:]
        quats: dict[int, np.ndarray] = {}
        for i in self._support[L]:
            link = self._links[i]
            if link.parent < 0:
                quats[i] = xi[3:7]
            else:
                q_PJ = quat_from_rpy(link.rpy)
                q_JL = quat_from_axis_angle(link.axis, theta[i - 1])
                quats[i] = quat_multiply(quat_multiply(quats[link.parent], q_PJ), q_JL)
        q_IF = quats[L]
        if frame not in self._link_index:
            q_IF = quat_multiply(q_IF, quat_from_rpy(self._frames[self._frame_index[frame]].rpy))
        q_IF = q_IF / np.linalg.norm(q_IF)
        if q_IF[0] < 0.0:
            q_IF = -q_IF
        p_IF = kin.p_IL[L] + kin.R_IL[L] @ p_LF
        return p_IF, q_IF

    @staticmethod
    def _frame_jacobian_from(R_IL: np.ndarray, p_LF: np.ndarray, J_L: np.ndarray) -> np.ndarray:
        # The frame origin moves with v_F = v_L + w_L x p_LF (link coordinates); rotate both
        # rows into the inertial frame: J_F = diag(R_IL, R_IL) [[I, -S(p_LF)], [0, I]] J_L.
        shift = np.eye(6)
        shift[:3, 3:] = -skew(p_LF)
        rotate = np.zeros((6, 6))
        rotate[:3, :3] = R_IL
        rotate[3:, 3:] = R_IL
        return rotate @ shift @ J_L

    def frame_jacobian(self, xi: Any, frame: str) -> np.ndarray:
        """``J_F`` (6 x nv): maps ``zeta`` to ``[p_dot_IF^I; w_IF^I]`` (eq. 4)."""
        xi = self._xi(xi)
        L, _, p_LF = self._frame(frame)
        kin = self._kinematics(xi)
        return self._frame_jacobian_from(kin.R_IL[L], p_LF, kin.J[L])

    def frame_bias_acceleration(self, xi: Any, zeta: Any, frame: str) -> np.ndarray:
        """``J_dot_F zeta`` (eq. 5): the classical ``[p_ddot^I; w_dot^I]`` when ``zeta_dot = 0``.

        With ``[a; alpha] = J_dot_L zeta`` (link coordinates) and ``V_L = [v; w]``:
            p_ddot^I = R_IL (a + alpha x p + w x (v + w x p)),   w_dot^I = R_IL alpha.
        """
        xi, zeta = self._xi(xi), self._zeta(zeta)
        L, _, p_LF = self._frame(frame)
        kin = self._kinematics(xi)
        V = self._link_velocities(kin, zeta)
        A = self._jacobian_derivative(kin, L, V) @ zeta
        v, w = V[L][:3], V[L][3:]
        a, alpha = A[:3], A[3:]
        R = kin.R_IL[L]
        p_ddot = R @ (a + np.cross(alpha, p_LF) + np.cross(w, v + np.cross(w, p_LF)))
        return np.concatenate([p_ddot, R @ alpha])

    # ----------------------------------------------------------------------------------
    # dynamics, eq. (1b)
    # ----------------------------------------------------------------------------------
    # Each term has a public method (checks the input, computes the kinematics) and a
    # private one that works on given kinematics, so that forward_dynamics computes the
    # link poses and Jacobians once.
    def mass_matrix(self, xi: Any) -> np.ndarray:
        """``M(theta) = sum_L J_L^T M_L J_L``, rigid body plus added mass (eq. 1b)."""
        return self._mass_matrix(self._kinematics(self._xi(xi)))

    def _mass_matrix(self, kin: _Kinematics) -> np.ndarray:
        M = np.zeros((self.nv, self.nv))
        for link, J_L in zip(self._links, kin.J):
            M += J_L.T @ link.M_L @ J_L
        return M

    def coriolis_forces(self, xi: Any, zeta: Any) -> np.ndarray:
        """``C(theta, zeta) zeta = sum_L J_L^T (M_L J_dot_L zeta + crf(V_L) M_L V_L)``.

        The Kirchhoff form: ``crf(V) M V`` covers the rigid-body and the added-mass
        Coriolis-centripetal wrench alike (Kirchhoff's equations; Fossen 2011, Chs. 3 and 6).
        """
        xi, zeta = self._xi(xi), self._zeta(zeta)
        return self._coriolis_forces(self._kinematics(xi), zeta)

    def _coriolis_forces(self, kin: _Kinematics, zeta: np.ndarray) -> np.ndarray:
        V = self._link_velocities(kin, zeta)
        c = np.zeros(self.nv)
        for L, link in enumerate(self._links):
            Jdot_zeta = self._jacobian_derivative(kin, L, V) @ zeta
            c += kin.J[L].T @ (link.M_L @ Jdot_zeta + crf(V[L]) @ link.M_L @ V[L])
        return c

    def coriolis_matrix(self, xi: Any, zeta: Any) -> np.ndarray:
        """A Coriolis matrix with ``C zeta = coriolis_forces`` and ``dM/dt = C + C^T``.

        ``C = sum_L J_L^T (M_L J_dot_L + (crf(V_L) M_L + M_L crm(V_L)) J_L)``. The bracket
        ``crf(V) M + M crm(V)`` is skew-symmetric (``crf = -crm^T``, ``M = M^T``), and
        ``crm(V_L) J_L zeta = crm(V_L) V_L = 0``, so the product with ``zeta`` is unchanged.
        """
        xi, zeta = self._xi(xi), self._zeta(zeta)
        kin = self._kinematics(xi)
        V = self._link_velocities(kin, zeta)
        C = np.zeros((self.nv, self.nv))
        for L, link in enumerate(self._links):
            J_L, M_L = kin.J[L], link.M_L
            Jdot_L = self._jacobian_derivative(kin, L, V)
            skew_part = crf(V[L]) @ M_L + M_L @ crm(V[L])
            C += J_L.T @ (M_L @ Jdot_L + skew_part @ J_L)
        return C

    def _link_damping(self, link: _Link, nu: np.ndarray) -> np.ndarray:
        f = self._damping_form(link.damping, nu)
        for X_FL, d, _ in link.attached:
            # an attached body: its own velocity at its own frame, its wrench moved back
            f = f + X_FL.T @ self._damping_form(d, X_FL @ nu)
        return f

    def _damping_form(self, d: dict | None, nu: np.ndarray) -> np.ndarray:
        if d is None:
            return np.zeros(6)
        if d["kind"] == "slender_cylinder":
            return slender_cylinder_damping(
                nu,
                rho=self._rho,
                **{k: d[k] for k in _SLENDER_KEYS},
                segments=d["segments"],
            )
        return diagonal_damping(nu, d["linear"], d["quadratic"])

    def _link_damping_derivative(self, link: _Link, nu: np.ndarray) -> np.ndarray:
        """``d (link damping wrench) / d nu``: its own form's, plus ``X^T K(X nu) X`` per
        attached body (the congruence of :meth:`_link_damping`)."""
        K = self._damping_form_derivative(link.damping, nu)
        for X_FL, d, _ in link.attached:
            K = K + X_FL.T @ self._damping_form_derivative(d, X_FL @ nu) @ X_FL
        return K

    def _damping_form_derivative(self, d: dict | None, nu: np.ndarray) -> np.ndarray:
        if d is None:
            return np.zeros((6, 6))
        if d["kind"] == "slender_cylinder":
            return slender_cylinder_damping_derivative(
                nu,
                rho=self._rho,
                **{k: d[k] for k in _SLENDER_KEYS},
                segments=d["segments"],
            )
        return diagonal_damping_derivative(nu, d["linear"], d["quadratic"])

    def damping_derivative(self, xi: Any, zeta: Any, current: Any = None) -> np.ndarray:
        """``H = d(D(theta, zeta) zeta)/d zeta = sum_L J_L^T K_L(nu_r,L) J_L`` (nv, nv).

        ``K_L`` is the derivative of the link's damping wrench at its velocity relative to
        the ``current`` (as for :meth:`bias_forces`; the link current depends on ``xi``
        only, so ``d nu_r / d zeta = J_L``). The implicit integrator's ``H``.
        """
        xi, zeta = self._xi(xi), self._zeta(zeta)
        current = self._current(current)
        kin = self._kinematics(xi)
        H = np.zeros((self.nv, self.nv))
        for L, link in enumerate(self._links):
            if link.damping is None and not link.attached:
                continue
            nu = kin.J[L] @ zeta
            if current is not None:
                nu = nu - np.concatenate([kin.R_IL[L].T @ current[0], np.zeros(3)])
            H += kin.J[L].T @ self._link_damping_derivative(link, nu) @ kin.J[L]
        return H

    def damping_forces(self, xi: Any, zeta: Any) -> np.ndarray:
        """``D(theta, zeta) zeta = sum_L J_L^T d_L(V_L)`` (eelume.md, "Damping, per link")."""
        xi, zeta = self._xi(xi), self._zeta(zeta)
        return self._damping_forces(self._kinematics(xi), zeta)

    def _damping_forces(self, kin: _Kinematics, zeta: np.ndarray) -> np.ndarray:
        d = np.zeros(self.nv)
        for link, J_L in zip(self._links, kin.J):
            if link.damping is not None or link.attached:
                d += J_L.T @ self._link_damping(link, J_L @ zeta)
        return d

    def restoring_forces(self, xi: Any) -> np.ndarray:
        """``g(xi) = -sum_L J_L^T ([W; c x W] + [B; r_b x B])`` (eelume.md, "Restoring forces").

        ``W = m R_IL^T g`` at the CoG, ``B = -rho V R_IL^T g`` at the CoB; the minus sign
        because ``g`` stands on the left-hand side of eq. (1b).
        """
        return self._restoring_forces(self._kinematics(self._xi(xi)))

    def _restoring_forces(self, kin: _Kinematics) -> np.ndarray:
        g = np.zeros(self.nv)
        for link, R_IL, J_L in zip(self._links, kin.R_IL, kin.J):
            wrench = gravity_wrench(link.mass, link.com, R_IL, self._gravity)
            wrench = wrench + buoyancy_wrench(link.volume, link.cob, R_IL, self._gravity, self._rho)
            g -= J_L.T @ wrench
        return g

    def bias_forces(self, xi: Any, zeta: Any, current: Any = None) -> np.ndarray:
        """``n = C zeta + D zeta + g`` (eq. 6); in a ``current`` (None, ``v_c`` or
        ``(v_c, a_c)``, inertial), the relative-velocity form of the module docstring."""
        xi, zeta = self._xi(xi), self._zeta(zeta)
        return self._bias_forces(self._kinematics(xi), zeta, self._current(current))

    def _bias_forces(self, kin: _Kinematics, zeta: np.ndarray, current=None) -> np.ndarray:
        if current is not None:
            return self._bias_forces_in_current(kin, zeta, *current)
        return (
            self._coriolis_forces(kin, zeta) + self._damping_forces(kin, zeta) + self._restoring_forces(kin)
        )

    @staticmethod
    def _current(current: Any):
        """``(v_c, a_c)`` from None, ``v_c`` (3,) or ``(v_c, a_c)`` (2, 3)."""
        if current is None:
            return None
        try:
            c = np.asarray(current, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("current: expected v_c (3,) or (v_c, a_c) (2, 3), floats") from None
        if c.shape == (3,):
            c = np.stack([c, np.zeros(3)])
        if c.shape != (2, 3):
            raise ValueError(
                f"current: expected v_c of shape (3,) or (v_c, a_c) of shape (2, 3), got {c.shape}"
            )
        if not np.all(np.isfinite(c)):
            raise ValueError("current: not finite")
        return c[0], c[1]

    def _bias_forces_in_current(self, kin: _Kinematics, zeta, v_c, a_c) -> np.ndarray:
        """Fossen's relative-velocity form (2011, Sec. 10.3), link by link:
        ``J_L^T (M_L J_dot_L zeta + C_RB(V) V + C_A(nu_r) nu_r + d(nu_r) - M_A nu_c_dot - f_FK)``."""
        V = self._link_velocities(kin, zeta)
        n = self._restoring_forces(kin)
        for L, link in enumerate(self._links):
            R = kin.R_IL[L]
            w = V[L][3:]
            nu_c = np.concatenate([R.T @ v_c, np.zeros(3)])
            nu_c_dot = np.concatenate([R.T @ a_c - np.cross(w, R.T @ v_c), np.zeros(3)])
            nu_r = V[L] - nu_c
            M_RB = rigid_body_inertia(link.mass, link.com, link.inertia)
            M_A = link.added_mass
            wrench = (
                link.M_L @ (self._jacobian_derivative(kin, L, V) @ zeta)
                + kirchhoff_coriolis(M_RB, V[L]) @ V[L]
                + kirchhoff_coriolis(M_A, nu_r) @ nu_r
                - M_A @ nu_c_dot
                - froude_krylov_wrench(link.volume, link.cob, R, a_c, self._rho)
            )
            if link.damping is not None or link.attached:
                wrench = wrench + self._link_damping(link, nu_r)
            n += kin.J[L].T @ wrench
        return n

    def forward_dynamics(self, xi: Any, zeta: Any, tau: Any, current: Any = None) -> np.ndarray:
        """``zeta_dot = M^-1 (tau - n)`` (eq. 1b); ``current`` as for :meth:`bias_forces`."""
        xi, zeta, tau = self._xi(xi), self._zeta(zeta), self._zeta(tau, "tau")
        kin = self._kinematics(xi)
        n = self._bias_forces(kin, zeta, self._current(current))
        return np.linalg.solve(self._mass_matrix(kin), tau - n)

    def inverse_dynamics(self, xi: Any, zeta: Any, zeta_dot: Any) -> np.ndarray:
        """``tau = M zeta_dot + n`` (eq. 1b)."""
        xi, zeta = self._xi(xi), self._zeta(zeta)
        zeta_dot = self._zeta(zeta_dot, "zeta_dot")
        kin = self._kinematics(xi)
        return self._mass_matrix(kin) @ zeta_dot + self._bias_forces(kin, zeta)

    def kinetic_energy(self, xi: Any, zeta: Any) -> float:
        """``1/2 zeta^T M zeta`` (body plus added-mass kinetic energy)."""
        xi, zeta = self._xi(xi), self._zeta(zeta)
        return float(0.5 * zeta @ self._mass_matrix(self._kinematics(xi)) @ zeta)

    def thruster_matrix(self, xi: Any) -> np.ndarray:
        """``B(xi)`` (nv x n_thrusters): column j is ``J_L^T [d_j; p_j x d_j]`` (eelume.md)."""
        kin = self._kinematics(self._xi(xi))
        B = np.zeros((self.nv, len(self._thrusters)))
        for j, t in enumerate(self._thrusters):
            wrench = np.concatenate([t.direction, np.cross(t.xyz, t.direction)])
            B[:, j] = kin.J[t.link].T @ wrench
        return B

    def actuation_matrix(self, xi: Any) -> np.ndarray:
        """``A(xi) = [B(xi), S^T]`` (nv x (n_thrusters + n_joints)): ``tau = A u`` for the
        thrusts ``u[:n_thrusters]`` and the joint motor torques ``u[n_thrusters:]``;
        ``S = [0 I_n]`` selects the joint coordinates."""
        B = self.thruster_matrix(xi)
        S = np.hstack([np.zeros((self.n_joints, 6)), np.eye(self.n_joints)])
        return np.hstack([B, S.T])

    @property
    def n_actuators(self) -> int:
        """``n_thrusters + n_joints``, the length of ``u`` in ``tau = A u``."""
        return self.n_thrusters + self.n_joints

    @property
    def actuator_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``: thrust ``f_min``, ``f_max`` (N) per thruster, then
        ``-effort``, ``+effort`` (N m) per joint; ``-inf``/``+inf`` where unlimited."""
        inf = math.inf
        lower = [-inf if t.f_min is None else t.f_min for t in self._thrusters]
        upper = [inf if t.f_max is None else t.f_max for t in self._thrusters]
        for link in self._links[1:]:
            e = inf if link.effort is None else link.effort
            lower.append(-e)
            upper.append(e)
        return np.array(lower), np.array(upper)

    @property
    def actuator_time_constants(self) -> np.ndarray:
        """First-order time constants (s) per actuator; 0 is no lag (joint motors: 0)."""
        T = [0.0 if t.time_constant is None else t.time_constant for t in self._thrusters]
        return np.array(T + [0.0] * self.n_joints)

    # ----------------------------------------------------------------------------------
    # simulation
    # ----------------------------------------------------------------------------------
    def step(
        self, xi: Any, zeta: Any, tau: Any, dt: float, integrator: str = "euler", current: Any = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """One integration step of eq. (1) with ``tau`` held; returns the new ``(xi, zeta)``.

        ``integrator`` is ``"euler"`` (ODE1, the paper's), ``"rk4"``, ``"euler_exp"``,
        ``"implicit"`` or ``"rosenbrock2"``;
        see ``uvms_osc.reference.integrate`` and design.md, "Integration". ``current`` (as
        for :meth:`bias_forces`) is held over the step.
        """
        xi, zeta, tau = self._xi(xi), self._zeta(zeta), self._zeta(tau, "tau")
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise ValueError(f"dt: expected a positive finite number, got {dt!r}")
        dt = float(dt)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt: expected a positive finite number, got {dt!r}")
        try:
            method = integrate.INTEGRATORS[integrator]
        except (KeyError, TypeError):
            raise ValueError(
                f"integrator: expected one of {sorted(integrate.INTEGRATORS)}, got {integrator!r}"
            ) from None
        current = self._current(current)
        if current is None:
            return method(self, xi, zeta, tau, dt)
        return method(self, xi, zeta, tau, dt, current=current)
