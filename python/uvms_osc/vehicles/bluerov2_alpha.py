"""A BlueROV2 Heavy with a 4-joint Reach Alpha 5-class arm, from a URDF and a sidecar.

The geometry and the rigid bodies are in ``data/bluerov2_alpha.urdf``, the hydrodynamics in
``data/bluerov2_alpha.hydro.toml`` (the NOMINAL numbers; ``sidecar(params)`` writes it, a
test holds the shipped file to it). ``spec(params)`` reads both through
``uvms_osc.urdf.parse_urdf`` — the same path a user's own URDF takes — with the
hydrodynamics of ``params``. Frames: body FRD at the vehicle's CoG, world NED, gravity +z
(as the source). Links ``base_link``, ``shoulder``, ``upper_arm``, ``elbow``, ``wrist``;
frames ``end_effector`` (jaw tip), ``gripper``, ``arm_base``, ``foam_port``,
``foam_starboard`` (merged by fixed joints). Joints ``arm_roll``, ``arm_shoulder``,
``arm_elbow``, ``arm_wrist``.

Where each number comes from (V = von Benzon et al. 2022, "An Open-Source Benchmark
Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10:1898, Table A1,
checked against two public re-implementations of the benchmark; K = Kolano et al.'s public
Reach Alpha parameter files (hkolano/PitchPrediction, ``MagicNumAlpha.jl``,
``blue_rov_hardware_fixedjaw.urdf``), the data of Kolano et al. 2022; E = the Eelume's
strip theory (docs/eelume.md); A = our assumption):

- vehicle mass 13.5 kg, volume 0.0134 m^3, CoG at the origin, CoB (0, 0, -0.01) m,
  Ix, Iy, Iz = 0.26, 0.23, 0.37 kg m^2 (V);
- added mass X_udot..N_rdot = 6.36, 7.12, 18.68, 0.189, 0.135, 0.222 (V), positive M_A;
- linear damping 13.7, 0, 33.0, 0, 0.8, 0 and quadratic damping 141, 217, 190, 1.19, 0.47,
  1.5 (V), at the CoG, body axes;
- water density 1000 kg/m^3 and g = 9.82 m/s^2 (V's simulator);
- 8 thrusters (V): horizontal at (+-0.156, +-0.111, 0.085) m, at +-45 deg in the
  horizontal plane; vertical at (+-0.12, +-0.218, 0) m, along -z (up); directions and
  numbering as V's thrust allocation matrix; limits +-40 N (V's thrust curve saturates
  there, as re-implemented; A that it applies as a hard limit);
- arm masses 0.341 (arm base), 0.194, 0.429, 0.115, 0.333 kg and the jaw 0.05 kg (K);
  displaced volumes 0.202, 0.018, 0.203, 0.025, 0.115 L and the jaw 0.02 L (K); CoBs of
  shoulder, upper arm and wrist (K, the wrist's "-0.98" read as -0.098 m, a typo: A); the
  arm base's and elbow's CoB at their CoG (A);
- arm drag (K): quadratic coefficients per link, ``c = [c_x, c_y, c_z] rho`` applied at the
  CoB in K's link frames, re-expressed in ours (x along each link): shoulder (0.3, 0.26,
  0.26), upper arm (0.3, 1.6, 1.6), elbow (0.3, 0.26, 0.26), wrist (0.3, 1.8, 1.8). Our
  schema's diagonal damping acts at the link origin, so the translational coefficients are
  K's and the rotational ones are ``k_i = sum_j c_j |(e_i x r_b)_j|^3``: exact for a pure
  translation and for a pure rotation about an axis through the origin, with the
  translation-rotation couplings of a drag at ``r_b`` dropped (A);
- arm added mass: no published values, so slender-cylinder strip theory (E) on cylinders of
  radius 0.020 m (K's collision radius) and the link lengths, with the Eelume's C_A and
  alpha;
- trim foam: two 0.6 L, 0.12 kg blocks above the bow (A), so the whole is close to neutral.

``PERTURBED`` applies Table-1-like ratios (the seed's Table 1, nominal -> perturbed) to the
hydrodynamics the controller cannot know well, and leaves mass, volume and geometry alone:
added mass x3 (C_A: 1 -> 3; surge x7.5, C_A alpha: 0.2 -> 1.5), linear damping x8 (C_dL:
0.1 -> 0.8; surge x5, beta; roll x7, gamma), quadratic damping x3 (C_d1: 0.2 -> 0.6; roll
x7, C_d4), on the vehicle and on every arm link alike. Table 1 also lowers the crossflow
drag (C_dC: 0.5 -> 0.1). We do not: a plant with a fifth of the drag that the controller
compensates is driven with negative damping, and with Kolano et al.'s large arm drag that
diverges within a second (docs/bluerov2_alpha.md).
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from importlib import resources

import numpy as np

__all__ = [
    "Parameters",
    "NOMINAL",
    "PERTURBED",
    "RHO",
    "GRAVITY",
    "URDF",
    "HYDRODYNAMICS",
    "THRUSTERS",
    "THRUSTER_LIMIT",
    "THETA0",
    "JOINT_NAMES",
    "urdf_path",
    "hydrodynamics_path",
    "sidecar",
    "sidecar_toml",
    "spec",
    "model",
    "reference_model",
    "initial_state",
]

URDF = "bluerov2_alpha.urdf"
HYDRODYNAMICS = "bluerov2_alpha.hydro.toml"

RHO = 1000.0  #: kg/m^3 (V)
GRAVITY = (0.0, 0.0, 9.82)  #: m/s^2, NED (V)

# ---- the vehicle, Table A1 (V) -------------------------------------------------------
VEHICLE_VOLUME = 0.0134  #: m^3
VEHICLE_COB = (0.0, 0.0, -0.01)  #: m, above the CoG (FRD)
VEHICLE_ADDED_MASS = (6.36, 7.12, 18.68, 0.189, 0.135, 0.222)  #: kg, kg m^2
VEHICLE_LINEAR_DAMPING = (13.7, 0.0, 33.0, 0.0, 0.8, 0.0)  #: N s/m, N m s
VEHICLE_QUADRATIC_DAMPING = (141.0, 217.0, 190.0, 1.19, 0.47, 1.5)  #: N s^2/m^2, N m s^2

_S = float(np.sqrt(0.5))
#: (position, direction) in the body frame, V's numbering (1-4 horizontal, 5-8 vertical).
THRUSTERS = (
    ((0.156, 0.111, 0.085), (_S, -_S, 0.0)),
    ((0.156, -0.111, 0.085), (_S, _S, 0.0)),
    ((-0.156, 0.111, 0.085), (-_S, -_S, 0.0)),
    ((-0.156, -0.111, 0.085), (-_S, _S, 0.0)),
    ((0.12, -0.218, 0.0), (0.0, 0.0, -1.0)),
    ((-0.12, -0.218, 0.0), (0.0, 0.0, -1.0)),
    ((0.12, 0.218, 0.0), (0.0, 0.0, -1.0)),
    ((-0.12, 0.218, 0.0), (0.0, 0.0, -1.0)),
)
THRUSTER_LIMIT = 40.0  #: N, each way

# ---- the arm (K, E, A) -----------------------------------------------------------------
ARM_RADIUS = 0.020  #: m (K's collision cylinders)
#: link -> (length along its x [m], volume [L] (K), CoB in the link frame [m], K's drag
#: (c_x, c_y, c_z) in units of rho, or None). arm_base and gripper are welded (fixed joints).
ARM_LINKS = {
    "arm_base": (-0.150, 0.202, (-0.075, -0.006, -0.003), None),
    "shoulder": (0.066, 0.018, (0.032, -0.003, 0.001), (0.3, 0.26, 0.26)),
    "upper_arm": (0.150, 0.203, (0.073, 0.0, -0.002), (0.3, 1.6, 1.6)),
    "elbow": (0.020, 0.025, (0.010, 0.0, 0.0), (0.3, 0.26, 0.26)),
    "wrist": (0.190, 0.115, (0.098, 0.0, 0.0), (0.3, 1.8, 1.8)),
    "gripper": (0.050, 0.020, (0.025, 0.0, 0.0), None),
}
FOAM = {"foam_port": 0.0006, "foam_starboard": 0.0006}  #: m^3 each (A), CoB at the block centre

JOINT_NAMES = ("arm_roll", "arm_shoulder", "arm_elbow", "arm_wrist")
#: Initial arm posture (rad): stowed under the belly, the upper arm pointing down, the
#: forearm folded back at ~90 deg (the jaw tip 0.289 m behind and 0.079 m below the
#: shoulder axis, 0.30 m from it).
THETA0 = np.array([0.0, -1.824, -1.575, 0.0])


@dataclass(frozen=True)
class Parameters:
    """Factors on the nominal hydrodynamics (1 = Table A1 / Kolano / strip theory as is).

    Per degree of freedom ``[u, v, w, p, q, r]`` of each body, applied to the vehicle and to
    every arm link alike.
    """

    added_mass: tuple[float, ...]
    linear_damping: tuple[float, ...]
    quadratic_damping: tuple[float, ...]


NOMINAL = Parameters((1.0,) * 6, (1.0,) * 6, (1.0,) * 6)
PERTURBED = Parameters(
    added_mass=(7.5, 3.0, 3.0, 3.0, 3.0, 3.0),
    linear_damping=(5.0, 8.0, 8.0, 7.0, 8.0, 8.0),
    quadratic_damping=(3.0, 3.0, 3.0, 7.0, 3.0, 3.0),
)


def urdf_path() -> str:
    """Path of the shipped URDF."""
    return str(resources.files(__package__).joinpath("data", URDF))


def hydrodynamics_path() -> str:
    """Path of the shipped sidecar (the NOMINAL hydrodynamics)."""
    return str(resources.files(__package__).joinpath("data", HYDRODYNAMICS))


def _strip_theory(length: float) -> np.ndarray:
    """The Eelume's slender-body added mass (docs/eelume.md, C_A = 1, alpha = 0.2) of a
    cylinder from the link origin to ``length`` along x (negative: along -x)."""
    from .. import eelume

    M_A = eelume.added_mass(abs(length), eelume.NOMINAL, radius=ARM_RADIUS, rho=RHO)
    if length < 0.0:  # mirrored: the first moments change sign
        for i, j in ((1, 5), (5, 1), (2, 4), (4, 2)):
            M_A[i, j] = -M_A[i, j]
    return M_A


def _point_drag_at_origin(c: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """Diagonal quadratic damping at the origin of a drag ``-c |v| v`` at the point ``r_b``:
    translational ``c``; rotational ``k_i = sum_j c_j |(e_i x r_b)_j|^3``.

    Written in scalar IEEE arithmetic (``a * a * a``, a correctly rounded ``math.fsum``), not
    with NumPy's vectorised ``** 3`` and pairwise ``sum``: their SIMD paths differ between CPUs
    (an AMD EPYC and an Intel Xeon wrote different last digits), and the shipped sidecar is
    generated text that must come out the same on any host."""
    c = [float(x) for x in c]
    r = [float(x) for x in r_b]
    k = []
    for i in range(3):
        # (e_i x r)_j is exact: a component of r, negated or zero.
        cross = [0.0, 0.0, 0.0]
        j, l = (i + 1) % 3, (i + 2) % 3
        cross[j], cross[l] = -r[l], r[j]
        k.append(math.fsum(cj * (abs(x) * abs(x) * abs(x)) for cj, x in zip(c, cross)))
    return np.array(c + k)


def sidecar(params: Parameters = NOMINAL) -> dict:
    """The hydrodynamics sidecar (docs/urdf.md) for ``params``, as a dict."""
    am = np.asarray(params.added_mass, dtype=float)
    lin = np.asarray(params.linear_damping, dtype=float)
    quad = np.asarray(params.quadratic_damping, dtype=float)
    scale = np.sqrt(np.outer(am, am))  # a congruence D M_A D: stays positive semi-definite
    links: dict = {
        "base_link": {
            "volume": VEHICLE_VOLUME,
            "cob": list(VEHICLE_COB),
            "added_mass": (np.asarray(VEHICLE_ADDED_MASS) * am).tolist(),
            "damping": {
                "linear": (np.asarray(VEHICLE_LINEAR_DAMPING) * lin).tolist(),
                "quadratic": (np.asarray(VEHICLE_QUADRATIC_DAMPING) * quad).tolist(),
            },
        }
    }
    for name, volume in FOAM.items():
        links[name] = {"volume": volume, "cob": [0.0, 0.0, 0.0]}
    for name, (length, litres, cob, drag) in ARM_LINKS.items():
        entry: dict = {
            "volume": litres * 1e-3,
            "cob": list(cob),
            "added_mass": (_strip_theory(length) * scale).tolist(),
        }
        if drag is not None:
            d = _point_drag_at_origin(np.asarray(drag) * RHO, np.asarray(cob, dtype=float))
            entry["damping"] = {"linear": [0.0] * 6, "quadratic": (d * quad).tolist()}
        links[name] = entry
    return {
        "fluid_density": RHO,
        "gravity": list(GRAVITY),
        "links": links,
        "thrusters": [
            {
                "name": f"T{i + 1}",
                "link": "base_link",
                "xyz": list(p),
                "direction": list(d),
                "limits": [-THRUSTER_LIMIT, THRUSTER_LIMIT],
            }
            for i, (p, d) in enumerate(THRUSTERS)
        ],
    }


def sidecar_toml(params: Parameters = NOMINAL) -> str:
    """``sidecar(params)`` as the TOML text of the shipped file."""
    from ..urdf import _toml_value

    side = sidecar(params)
    if params == NOMINAL:
        header = [
            "# Written by uvms_osc.vehicles.bluerov2_alpha.sidecar_toml(NOMINAL); every number's",
            "# source is in that module's docstring. Per link: at its origin, in its axes.",
        ]
    elif params == PERTURBED:
        header = [
            "# Written by uvms_osc.vehicles.bluerov2_alpha.sidecar_toml(PERTURBED): the plant of the study",
            "# (uvms_osc/studies/data/bluerov2_alpha.toml). Per link: at its origin, in its axes.",
        ]
    else:
        header = [
            "# Written by uvms_osc.vehicles.bluerov2_alpha.sidecar_toml(params) for parameters of the",
            "# caller's. Per link: at its origin, in its axes.",
        ]
    lines = [
        "# Hydrodynamics of the BlueROV2 Heavy + Reach Alpha 5-class arm (docs/urdf.md format).",
        *header,
        f"fluid_density = {_toml_value(side['fluid_density'])}",
        f"gravity = {_toml_value(side['gravity'])}",
        "",
    ]
    for name, entry in side["links"].items():
        lines.append(f"[links.{name}]")
        for key, value in entry.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    for t in side["thrusters"]:
        lines.append("[[thrusters]]")
        for key, value in t.items():
            lines.append(f"{key} = {_toml_value(value)}")
        lines.append("")
    return "\n".join(lines)


def read(params: Parameters = NOMINAL):
    """The ``uvms_osc.urdf.URDFModel`` of the shipped URDF with ``sidecar(params)``."""
    from ..urdf import read_urdf

    return read_urdf(urdf_path(), sidecar(params))


def spec(params: Parameters = NOMINAL) -> dict:
    """The api.md schema dict of the vehicle with the hydrodynamics of ``params``."""
    return read(params).spec


def model(params: Parameters = NOMINAL, backend: str = "core"):
    """The vehicle as ``uvms_osc.Model`` (``"core"``) or ``uvms_osc.reference.Model``."""
    if backend == "core":
        from .._core import Model
    elif backend == "reference":
        from ..reference import Model
    else:
        raise ValueError(f"backend: expected 'core' or 'reference', got {backend!r}")
    return Model.from_dict(spec(params))


def reference_model(params: Parameters = NOMINAL):
    return model(params, backend="reference")


def initial_state() -> tuple[np.ndarray, np.ndarray]:
    """``(xi0, zeta0)``: base at the origin, level, the arm folded (``THETA0``), at rest."""
    xi0 = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], THETA0])
    return xi0, np.zeros(6 + len(THETA0))


if __name__ == "__main__":  # pragma: no cover - regenerates the shipped sidecar
    target = sys.argv[1] if len(sys.argv) > 1 else hydrodynamics_path()
    with open(os.fspath(target), "w", encoding="utf-8") as fh:
        fh.write(sidecar_toml(NOMINAL))
