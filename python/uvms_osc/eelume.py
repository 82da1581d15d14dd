"""The Eelume articulated intervention AUV: the seed's simulated vehicle as a model spec.

Where each number comes from:

- **Coefficients** ``C_A, C_d1, C_d4, C_dC, C_dL, alpha, beta, gamma``: the seed's Table 1
  (``NOMINAL`` = the controller's model, ``PERTURBED`` = the simulated plant); eelume.md,
  "The coefficients: the seed's Table 1".
- **Geometry and mass** (9 cylinders of radius 0.085 m, lengths and displaced volumes per
  link, ``m = rho V``, CoB ``(l/2, 0, 0)``, CoG ``(l/2, 0, r/2)``, inertia of the uniform
  solid cylinder about the CoG): eelume.md, "Links, tail to head".
- **Joints** at ``(l_{k-1}, 0, 0)`` in the parent, axis z for odd k and y for even k:
  eelume.md, "Joints".
- **Added mass** by slender-body strip theory, ``k = C_A rho pi r^2``: eelume.md,
  "Added mass, per link".
- **Damping** ``slender_cylinder`` (nonlinear surge/roll/crossflow plus linear part):
  eelume.md, "Damping, per link".
- **End-effector** at ``(0.37, 0, 0)`` on the head: eelume.md, "Frames and units".
- **7 thrusters**, layout ``"open_simulator"`` (the default): the placement of the research
  group's own open simulator of the vehicle, in our link frames (eelume.md, "Thrusters"); it
  can roll the straight vehicle. Layout ``"axial"``: the earlier table of eelume.md, with
  every thruster but the surge pair on the body axis (the straight vehicle cannot roll).
- **Actuator limits** ``ASSUMED_LIMITS``: thrust +-40 N (the order of a common ROV
  thruster), time constant 0.1 s, joint effort +-40 N m. The seed gives none; these are
  assumptions (eelume.md, "Actuators"). Pass ``limits=ActuatorLimits(...)`` to change them,
  or ``limits=None`` for ideal actuators.
- **Initial S-shape** ``THETA0``: the seed's Sec. 5; eelume.md, "Joints".
- Gravity ``[0, 0, 9.81]`` (NED, z down) and water density 1000 kg/m^3: eelume.md.

This module is the one place where the vehicle is written down. Its output is also committed
as data in the package (``uvms_osc/data/``): ``eelume_nominal.toml`` and
``eelume_perturbed.toml`` (``spec(NOMINAL)``, ``spec(PERTURBED)``; readable by
``Model.from_toml``) and ``eelume_initial_state.toml`` (``xi0``, ``zeta0`` of
:func:`initial_state`), which the Rust tests and benches load. Regenerate them after a change
here with ``python -m uvms_osc.eelume --write python/uvms_osc/data``; a test fails while
they differ.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import _core

__all__ = [
    "Parameters",
    "NOMINAL",
    "PERTURBED",
    "RADIUS",
    "RHO",
    "GRAVITY",
    "LINK_NAMES",
    "LENGTHS",
    "VOLUMES",
    "THRUSTERS",
    "THRUSTER_LAYOUTS",
    "ActuatorLimits",
    "ASSUMED_LIMITS",
    "END_EFFECTOR_XYZ",
    "THETA0",
    "spec",
    "model",
    "reference_model",
    "initial_state",
    "added_mass",
    "DATA_FILES",
    "data_file",
    "to_toml",
    "write",
]


@dataclass(frozen=True)
class Parameters:
    """The hydrodynamic coefficients of the seed's Table 1."""

    C_A: float  #: cross-section added-mass coefficient
    C_d1: float  #: nonlinear drag coefficient, surge
    C_d4: float  #: nonlinear drag coefficient, roll
    C_dC: float  #: nonlinear crossflow drag coefficient
    C_dL: float  #: linear cross drag coefficient
    alpha: float  #: added-mass ratio, surge
    beta: float  #: linear drag parameter, surge
    gamma: float  #: linear drag parameter, roll


#: Table 1, "Nominal": the controller's model.
NOMINAL = Parameters(C_A=1.0, C_d1=0.2, C_d4=0.1, C_dC=0.5, C_dL=0.1, alpha=0.2, beta=0.1, gamma=0.1)
#: Table 1, "Perturbed": the simulated plant.
PERTURBED = Parameters(C_A=3.0, C_d1=0.6, C_d4=0.7, C_dC=0.1, C_dL=0.8, alpha=0.5, beta=0.5, gamma=0.7)

RADIUS = 0.085  #: m, every link (eelume.md)
RHO = 1000.0  #: kg/m^3, water
GRAVITY = (0.0, 0.0, 9.81)  #: m/s^2, NED

#: Links tail to head (eelume.md, "Links, tail to head"); link 0 is the base.
LINK_NAMES = (
    "base",
    "coupling_1",
    "double_back",
    "coupling_2",
    "centre",
    "coupling_3",
    "double_front",
    "coupling_4",
    "head",
)
LENGTHS = (0.62, 0.104, 0.584, 0.104, 0.726, 0.104, 0.584, 0.104, 0.37)  #: m
VOLUMES = (0.0143, 0.006, 0.0127, 0.006, 0.0098, 0.006, 0.0127, 0.006, 0.0078)  #: m^3

#: (link index, position in the link frame, direction in the link frame): the layout of the
#: research group's open simulator of the Eelume, in our link frames (eelume.md, "Thrusters").
THRUSTERS = (
    (2, (0.24, 0.0, 0.0), (0.0, -1.0, 0.0)),
    (2, (0.35, 0.0, 0.0), (0.0, 0.0, 1.0)),
    (4, (0.24, 0.0, 0.0), (0.0, -1.0, 0.0)),
    (4, (0.53, 0.0, 0.15), (1.0, 0.0, 0.0)),
    (4, (0.53, 0.0, -0.15), (1.0, 0.0, 0.0)),
    (6, (0.24, 0.0, 0.1), (0.0, 0.0, 1.0)),
    (6, (0.35, 0.0, 0.1), (0.0, -1.0, 0.0)),
)

#: The earlier layout of eelume.md's table: all thrusters but the surge pair on the body axis.
THRUSTERS_AXIAL = (
    (2, (0.237, 0.0, 0.0), (0.0, 0.0, 1.0)),
    (2, (0.347, 0.0, 0.0), (0.0, 1.0, 0.0)),
    (4, (0.278, -0.1, 0.0), (1.0, 0.0, 0.0)),
    (4, (0.278, 0.1, 0.0), (1.0, 0.0, 0.0)),
    (4, (0.488, 0.0, 0.0), (0.0, 0.0, 1.0)),
    (6, (0.237, 0.0, 0.0), (0.0, 1.0, 0.0)),
    (6, (0.347, 0.0, 0.0), (0.0, 0.0, 1.0)),
)

#: The thruster layouts by name; ``"open_simulator"`` is the default.
THRUSTER_LAYOUTS = {"open_simulator": THRUSTERS, "axial": THRUSTERS_AXIAL}


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator limits of the vehicle (the seed gives none; eelume.md, "Actuators")."""

    thrust: float = 40.0  #: N, symmetric, every thruster
    time_constant: float = 0.1  #: s, first-order thruster lag
    joint_effort: float = 40.0  #: N m, symmetric, every joint motor


#: The assumed limits: +-40 N thrust (the order of a common ROV thruster), 0.1 s, +-40 N m.
ASSUMED_LIMITS = ActuatorLimits()

#: The head's front tip, in link 8 (eelume.md, "Frames and units").
END_EFFECTOR_XYZ = (0.37, 0.0, 0.0)

#: The seed's initial S-shape (Sec. 5): the pitch joints bent.
THETA0 = np.array([0.0, np.pi / 3, 0.0, np.pi / 3, 0.0, -np.pi / 3, 0.0, -np.pi / 3])


def added_mass(length: float, params: Parameters = NOMINAL, radius: float = RADIUS, rho: float = RHO):
    """Strip-theory added mass of one link, 6x6, about its tail end (eelume.md).

    With ``k = C_A rho pi r^2`` (1-based indices, ``[u v w p q r]``):
    ``M_A(1,1) = k alpha l``, ``M_A(2,2) = M_A(3,3) = k l``, ``M_A(5,5) = M_A(6,6) = k l^3/3``,
    ``M_A(2,6) = M_A(6,2) = +k l^2/2``, ``M_A(3,5) = M_A(5,3) = -k l^2/2``, no roll term.
    """
    k = params.C_A * rho * np.pi * radius**2
    l = length
    M_A = np.zeros((6, 6))
    M_A[0, 0] = k * params.alpha * l
    M_A[1, 1] = M_A[2, 2] = k * l
    M_A[4, 4] = M_A[5, 5] = k * l**3 / 3.0
    M_A[1, 5] = M_A[5, 1] = k * l**2 / 2.0
    M_A[2, 4] = M_A[4, 2] = -k * l**2 / 2.0
    return M_A


def spec(
    params: Parameters = NOMINAL,
    segments: int = 10,
    thrusters: str = "open_simulator",
    limits: ActuatorLimits | None = ASSUMED_LIMITS,
) -> dict:
    """The api.md schema dict of the Eelume vehicle with the given coefficients.

    ``thrusters`` names the layout (:data:`THRUSTER_LAYOUTS`); ``limits`` sets the thrust and
    joint-effort limits and the thruster time constant (``None``: unlimited, no lag).
    """
    try:
        layout = THRUSTER_LAYOUTS[thrusters]
    except (KeyError, TypeError):
        raise ValueError(
            f"thrusters: expected one of {sorted(THRUSTER_LAYOUTS)}, got {thrusters!r}"
        ) from None
    r = RADIUS
    links = []
    for i, (name, l, V) in enumerate(zip(LINK_NAMES, LENGTHS, VOLUMES)):
        m = RHO * V  # neutrally buoyant
        I_g = m * np.diag([r**2 / 2.0, (3 * r**2 + l**2) / 12.0, (3 * r**2 + l**2) / 12.0])
        joint: dict[str, Any] | None = None
        if i == 0:
            parent = None
        else:
            # Joint k joins link k-1 to link k, at the tail of link k; z (yaw) for odd k,
            # y (pitch) for even k.
            parent = LINK_NAMES[i - 1]
            axis = [0.0, 0.0, 1.0] if i % 2 == 1 else [0.0, 1.0, 0.0]
            joint = {"axis": axis, "xyz": [LENGTHS[i - 1], 0.0, 0.0], "rpy": [0.0, 0.0, 0.0]}
            if limits is not None:
                joint["effort"] = float(limits.joint_effort)
        links.append(
            {
                "name": name,
                "parent": parent,
                "joint": joint,
                "mass": m,
                "com": [l / 2.0, 0.0, r / 2.0],
                "inertia": I_g.tolist(),
                "volume": V,
                "cob": [l / 2.0, 0.0, 0.0],
                "added_mass": added_mass(l, params).tolist(),
                "damping": {
                    "kind": "slender_cylinder",
                    "radius": r,
                    "length": l,
                    "C_d1": params.C_d1,
                    "C_d4": params.C_d4,
                    "C_dC": params.C_dC,
                    "C_dL": params.C_dL,
                    "beta": params.beta,
                    "gamma": params.gamma,
                    "segments": int(segments),
                },
            }
        )
    return {
        "gravity": list(GRAVITY),
        "fluid_density": RHO,
        "links": links,
        "frames": [
            {"name": "end_effector", "link": "head", "xyz": list(END_EFFECTOR_XYZ), "rpy": [0.0, 0.0, 0.0]}
        ],
        "thrusters": [_thruster(LINK_NAMES[i], p, d, limits) for i, p, d in layout],
    }


def _thruster(link: str, xyz, direction, limits: ActuatorLimits | None) -> dict:
    t: dict[str, Any] = {"link": link, "xyz": list(xyz), "direction": list(direction)}
    if limits is not None:
        t.update(
            f_min=-float(limits.thrust), f_max=float(limits.thrust), time_constant=float(limits.time_constant)
        )
    return t


def model(
    params: Parameters = NOMINAL,
    segments: int = 10,
    backend: str = "core",
    thrusters: str = "open_simulator",
    limits: ActuatorLimits | None = ASSUMED_LIMITS,
):
    """The Eelume vehicle as a ``uvms_osc.Model`` (``backend="core"``, the Rust core) or as
    the NumPy ``uvms_osc.reference.Model`` (``backend="reference"``); ``thrusters`` and
    ``limits`` as in :func:`spec`."""
    if backend == "core":
        return _core.Model.from_dict(spec(params, segments, thrusters, limits))
    if backend == "reference":
        from .reference import Model  # the test oracle loads only when asked for

        return Model.from_dict(spec(params, segments, thrusters, limits))
    raise ValueError(f"backend: expected 'core' or 'reference', got {backend!r}")


def reference_model(params: Parameters = NOMINAL, segments: int = 10):
    """The Eelume vehicle as the NumPy reference model."""
    return model(params, segments, backend="reference")


def initial_state() -> tuple[np.ndarray, np.ndarray]:
    """``(xi0, zeta0)``: base at the origin, identity attitude, the S-shape, at rest."""
    xi0 = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], THETA0])
    zeta0 = np.zeros(6 + len(THETA0))
    return xi0, zeta0


#: The committed data files and what each holds (``uvms_osc/data/``).
DATA_FILES = {
    "nominal": "eelume_nominal.toml",
    "perturbed": "eelume_perturbed.toml",
    "initial_state": "eelume_initial_state.toml",
}

_HEADER = (
    "# The Eelume vehicle: {what}.\n"
    "# Generated from uvms_osc/eelume.py by `python -m uvms_osc.eelume --write python/uvms_osc/data`.\n"
    "# Do not edit: change eelume.py and regenerate (a test compares the two).\n\n"
)


def data_file(name: str) -> Path:
    """Path of a committed data file: ``"nominal"``, ``"perturbed"`` or ``"initial_state"``
    (e.g. ``Model.from_toml(eelume.data_file("nominal"))``)."""
    try:
        fname = DATA_FILES[name]
    except KeyError:
        raise KeyError(f"name: expected one of {sorted(DATA_FILES)}, got {name!r}") from None
    return Path(__file__).resolve().parent / "data" / fname


def _without_none(x):
    """TOML has no null: drop the None-valued keys (``parent``/``joint`` of the base), which
    ``from_toml`` reads back as missing, i.e. None."""
    if isinstance(x, dict):
        return {k: _without_none(v) for k, v in x.items() if v is not None}
    if isinstance(x, list):
        return [_without_none(v) for v in x]
    return x


def _documents() -> dict[str, tuple[str, dict]]:
    xi0, zeta0 = initial_state()
    return {
        "nominal": ("the controller's model, Table 1 nominal coefficients", _without_none(spec(NOMINAL))),
        "perturbed": ("the simulated plant, Table 1 perturbed coefficients", _without_none(spec(PERTURBED))),
        "initial_state": (
            "the initial state of Sec. 5 (base at the origin, identity attitude, S-shape, at rest)",
            {"xi0": xi0.tolist(), "zeta0": zeta0.tolist()},
        ),
    }


def _toml_value(x, indent: str = "") -> str:
    """One TOML value: floats in Python's shortest round-trip form (``repr``), so they parse
    back to the same bits; a list of lists as one row per line."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            raise ValueError(f"not finite: {x}")
        return repr(x)
    if isinstance(x, str):
        return json.dumps(x)  # a JSON string is a TOML basic string
    if isinstance(x, (list, tuple)):
        if x and all(isinstance(v, (list, tuple)) for v in x):
            rows = "".join(f"{indent}    {_toml_value(v)},\n" for v in x)
            return f"[\n{rows}{indent}]"
        return "[" + ", ".join(_toml_value(v) for v in x) + "]"
    raise TypeError(f"cannot write {type(x).__name__} as TOML")


def _toml_table(d: dict, name: str = "") -> list[str]:
    """The lines of one TOML table: its plain keys, then its sub-tables and arrays of tables."""
    lines, later = [], []
    for key, value in d.items():
        if not re.fullmatch(r"[A-Za-z0-9_-]+", key):
            raise ValueError(f"{key!r}: not a bare TOML key")
        full = f"{name}.{key}" if name else key
        if isinstance(value, dict):
            later += ["", f"[{full}]", *_toml_table(value, full)]
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                later += ["", f"[[{full}]]", *_toml_table(item, full)]
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    return lines + later


def to_toml(doc: dict) -> str:
    """``doc`` (a schema dict without None values, see :func:`write`) as a TOML document.

    A small emitter for the plain data of these files (tables, arrays of tables, numbers,
    strings, lists); ``tests/python/test_eelume_data.py`` reads its output back with
    ``tomllib`` and compares exactly."""
    return "\n".join(_toml_table(doc)) + "\n"


def write(directory: str | os.PathLike) -> list[Path]:
    """Write the data files of :data:`DATA_FILES` into ``directory`` (created if missing) and
    return their paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, (what, doc) in _documents().items():
        path = out / DATA_FILES[name]
        path.write_text(_HEADER.format(what=what) + to_toml(doc), encoding="utf-8")
        paths.append(path)
    return paths


def _main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m uvms_osc.eelume", description="Write the Eelume vehicle as TOML data files."
    )
    parser.add_argument("--write", metavar="DIR", required=True, help="directory to write the files into")
    args = parser.parse_args(argv)
    for path in write(args.write):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
