"""Perturbed plants around a nominal model, drawn from a seed, always reproducibly.

A *family* turns a nominal schema dict (api.md) into a perturbed one, at a ``scale`` of the
model error, from its own random stream. Five are built in (:data:`FAMILIES`):

- :class:`Table1` (``"table1"``, the Eelume): each coefficient ``c`` of the seed's Table 1
  gets ``c_nom * (c_pert / c_nom) ** (scale * u)``, ``u ~ U(-1, 1)`` drawn per coefficient.
  ``scale = 0`` is the perfect model, ``scale = 1`` spans Table 1's ratios either way, and
  the paper's plant is the corner ``u = 1`` at ``scale = 1``.
- :class:`Restoring` (``"restoring"``, any vehicle): each link's displaced volume times
  ``1 + 0.03 scale u_V`` and its CoG moved by ``0.010 m * scale * u`` in x and in z (the
  shift of weight and balance when Eelume's modules are reconfigured; defaults, override
  ``volume_fraction`` and ``cog_shift``).
- :class:`Current` (``"current"``, any vehicle): a constant inertial sea current of speed
  ``U ~ U(0, 0.3 m/s * scale)`` in a uniformly random horizontal direction. The plant feels
  it (``Simulator(current=...)``); the controller's model does not know it.
- :class:`SpecPerturbation` (``"generic"``, any vehicle): per link, the added mass, the
  damping, the volume, the CoG vector and the mass (with the inertia) are each multiplied by
  ``r ** (scale * u)``, with a ratio ``r`` per quantity (defaults 3, 3, 1.03, 1.1 and 1.05).
- :class:`ThrusterFaultFamily` (``"thruster_fault"``, a vehicle with thrusters): one random
  thruster fails at a random time, weakened by ``scale`` (dead at ``scale >= 1``); the fault
  goes to ``PlantSample.faults`` for a loop with actuators.

Reproducibility: case ``c`` of a campaign with seed ``s`` has the seed
:func:`case_seed` ``(s, c)``; each family draws from a stream spawned from that seed and
the family's name (:func:`family_rng`), so adding a family never changes another's draws.
The draws ``u`` do not depend on the scale (common random numbers): case ``c`` is the same
random direction of model error at every scale, only stretched, so the curves against the
scale are smooth and their differences are not sampling noise.
"""

from __future__ import annotations

import copy
import zlib
from dataclasses import dataclass, field, fields
from typing import ClassVar

import numpy as np

from .. import eelume

__all__ = [
    "TABLE1_COEFFICIENTS",
    "Table1",
    "Restoring",
    "Current",
    "SpecPerturbation",
    "ThrusterFaultFamily",
    "DofFactors",
    "COEFFICIENT_SETS",
    "table1_family",
    "study_family",
    "FAMILIES",
    "PlantSample",
    "case_seed",
    "family_rng",
    "resolve_family",
    "sample_plant",
]

#: The coefficients of the seed's Table 1, in the order they are drawn.
TABLE1_COEFFICIENTS = tuple(f.name for f in fields(eelume.Parameters))


def case_seed(seed: int, case: int) -> int:
    """The seed of case ``case`` of a campaign seeded with ``seed`` (a 63-bit integer)."""
    state = np.random.SeedSequence(int(seed), spawn_key=(int(case),)).generate_state(1, np.uint64)
    return int(state[0] >> np.uint64(1))


def family_rng(seed: int, name: str) -> np.random.Generator:
    """The random stream of family ``name`` for the case whose seed is ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(zlib.crc32(name.encode()),)))


def _factor(ratio: float, scale: float, u: float) -> float:
    """``ratio ** (scale * u)``: 1 at ``scale = 0``, ``ratio ** +-1`` at the corners of scale 1."""
    return float(ratio) ** (float(scale) * float(u))


@dataclass
class PlantSample:
    """One perturbed plant: its schema dict, its sea current (None or an inertial 3-vector,
    m/s) and the sampled factors (flat ``name -> float``, the table's extra columns)."""

    spec: dict
    current: list | None = None
    factors: dict = field(default_factory=dict)
    #: ``uvms_osc.ThrusterFault``s of the case (family ``"thruster_fault"``), for the loops'
    #: ``faults=`` (with actuators).
    faults: list = field(default_factory=list)


@dataclass(frozen=True)
class Table1:
    """The seed's Table 1 coefficients, log-uniformly between ``nominal`` and ``perturbed``.

    Replaces each link's ``added_mass`` and ``damping`` with those of
    :func:`uvms_osc.eelume.spec` at the sampled coefficients, so it needs an Eelume spec
    (the same link names). Factors: the sampled coefficients, under their Table 1 names.
    """

    nominal: eelume.Parameters = eelume.NOMINAL
    perturbed: eelume.Parameters = eelume.PERTURBED
    segments: int = 10
    name: ClassVar[str] = "table1"

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Perturb ``sample`` in place at ``scale`` (0: unchanged), drawing from ``rng`` (this
        family's own stream of the case), and record the drawn factors in ``sample.factors``.
        """
        links = sample.spec["links"]
        names = [link["name"] for link in links]
        if tuple(names) != eelume.LINK_NAMES:
            raise ValueError(
                f"family 'table1': needs the Eelume's links {list(eelume.LINK_NAMES)}, got {names}; "
                "use the 'generic' family for another vehicle"
            )
        u = rng.uniform(-1.0, 1.0, size=len(TABLE1_COEFFICIENTS))
        values = {}
        for k, c in enumerate(TABLE1_COEFFICIENTS):
            nom, pert = getattr(self.nominal, c), getattr(self.perturbed, c)
            values[c] = nom * _factor(pert / nom, scale, u[k])
        hydro = eelume.spec(eelume.Parameters(**values), self.segments)["links"]
        for link, h in zip(links, hydro):
            link["added_mass"] = h["added_mass"]
            link["damping"] = h["damping"]
        sample.factors.update(values)


@dataclass(frozen=True)
class Restoring:
    """Per link: volume times ``1 + volume_fraction * scale * u_V``, CoG moved by
    ``cog_shift * scale * u`` (m) in x and in z; ``u ~ U(-1, 1)`` per link and quantity.

    Factors ``<link>_volume_factor``, ``<link>_cog_dx``, ``<link>_cog_dz``.
    """

    volume_fraction: float = 0.03
    cog_shift: float = 0.010
    name: ClassVar[str] = "restoring"

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Perturb ``sample`` in place at ``scale`` (0: unchanged), drawing from ``rng`` (this
        family's own stream of the case), and record the drawn factors in ``sample.factors``.
        """
        for link in sample.spec["links"]:
            u_v, u_x, u_z = rng.uniform(-1.0, 1.0, size=3)
            f_v = 1.0 + self.volume_fraction * scale * u_v
            dx, dz = self.cog_shift * scale * u_x, self.cog_shift * scale * u_z
            link["volume"] = float(link.get("volume", 0.0)) * f_v
            com = [float(x) for x in link["com"]]
            link["com"] = [com[0] + dx, com[1], com[2] + dz]
            n = link["name"]
            sample.factors.update({f"{n}_volume_factor": f_v, f"{n}_cog_dx": dx, f"{n}_cog_dz": dz})


@dataclass(frozen=True)
class Current:
    """A constant inertial current, speed ``U = max_speed * scale * u``, ``u ~ U(0, 1)``,
    heading ``psi ~ U(0, 2 pi)`` in the horizontal (x, y) plane: ``v_c = U (cos psi,
    sin psi, 0)``. Factors ``current_speed``, ``current_heading``, ``current_x``,
    ``current_y``. Several current families add up."""

    max_speed: float = 0.3
    name: ClassVar[str] = "current"

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Perturb ``sample`` in place at ``scale`` (0: unchanged), drawing from ``rng`` (this
        family's own stream of the case), and record the drawn factors in ``sample.factors``.
        """
        u, psi = rng.uniform(0.0, 1.0), rng.uniform(0.0, 2.0 * np.pi)
        speed = self.max_speed * scale * u
        v_c = [speed * float(np.cos(psi)), speed * float(np.sin(psi)), 0.0]
        if sample.current is not None:
            v_c = [a + b for a, b in zip(sample.current, v_c)]
        sample.current = v_c
        sample.factors.update(
            {"current_speed": speed, "current_heading": float(psi), "current_x": v_c[0], "current_y": v_c[1]}
        )


@dataclass(frozen=True)
class SpecPerturbation:
    """Any vehicle: per link, added mass, damping, volume, the CoG vector and the mass each
    times ``r ** (scale * u)``, ``u ~ U(-1, 1)`` per link and quantity, with a ratio ``r``
    per quantity.

    The defaults say how well each is typically known: added mass and damping within a
    factor 3 either way at scale 1 (they come from strip theory, empirical formulas or a
    tow tank, and Table 1's ratios are of that size), displaced volume within 3 % and the
    CoG within 10 % of its offset and the mass within 5 % (weighed and balanced on the bench;
    payload, flooded volumes and trim weights are what is left). The mass factor multiplies the link's
    inertia too (the same shape, denser or lighter), so the rigid body stays physical;
    mass and volume are drawn apart, so the weight-buoyancy balance is perturbed as well.

    Damping: a ``slender_cylinder`` link has its four drag coefficients (``C_d1, C_d4, C_dC,
    C_dL``) scaled, which scales its whole damping wrench; a ``diagonal`` link has both
    vectors scaled. Factors ``<link>_added_mass_factor``, ``<link>_damping_factor``,
    ``<link>_volume_factor``, ``<link>_com_factor``, ``<link>_mass_factor``. (The mass
    factors are drawn after every link's other four, so adding them left those draws as
    they were.) ``mass=1`` leaves masses and inertias untouched.
    """

    added_mass: float = 3.0
    damping: float = 3.0
    volume: float = 1.03
    com: float = 1.1
    mass: float = 1.05
    name: ClassVar[str] = "generic"

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Perturb ``sample`` in place at ``scale`` (0: unchanged), drawing from ``rng`` (this
        family's own stream of the case), and record the drawn factors in ``sample.factors``.
        """
        for link in sample.spec["links"]:
            u = rng.uniform(-1.0, 1.0, size=4)
            f_a, f_d, f_v, f_c = (
                _factor(r, scale, x)
                for r, x in zip((self.added_mass, self.damping, self.volume, self.com), u)
            )
            if link.get("added_mass") is not None:
                link["added_mass"] = (np.asarray(link["added_mass"], dtype=float) * f_a).tolist()
            d = link.get("damping")
            if d is not None:
                d = dict(d)
                if d.get("kind") == "slender_cylinder":
                    for key in ("C_d1", "C_d4", "C_dC", "C_dL"):
                        d[key] = float(d[key]) * f_d
                elif d.get("kind") == "diagonal":
                    for key in ("linear", "quadratic"):
                        d[key] = (np.asarray(d[key], dtype=float) * f_d).tolist()
                link["damping"] = d
            link["volume"] = float(link.get("volume", 0.0)) * f_v
            link["com"] = [float(x) * f_c for x in link["com"]]
            n = link["name"]
            sample.factors.update(
                {
                    f"{n}_added_mass_factor": f_a,
                    f"{n}_damping_factor": f_d,
                    f"{n}_volume_factor": f_v,
                    f"{n}_com_factor": f_c,
                }
            )
        for link in sample.spec["links"]:
            f_m = _factor(self.mass, scale, rng.uniform(-1.0, 1.0))
            link["mass"] = float(link["mass"]) * f_m
            if link.get("inertia") is not None:
                link["inertia"] = (np.asarray(link["inertia"], dtype=float) * f_m).tolist()
            sample.factors[f"{link['name']}_mass_factor"] = f_m


#: The degrees of freedom of a body, in the order of a 6-vector ``[u, v, w, p, q, r]``.
DOFS = ("u", "v", "w", "p", "q", "r")
#: The quantities a :class:`DofFactors` family can scale, per degree of freedom.
DOF_QUANTITIES = ("added_mass", "linear_damping", "quadratic_damping")


def _six_factors(v, path: str) -> np.ndarray:
    """One number or six (``[u, v, w, p, q, r]``) as a 6-vector; anything else (a string, a
    boolean, a nested or ragged list, another length) is an error naming ``path``."""

    def number(x, where):
        if isinstance(x, bool) or not isinstance(x, int | float | np.integer | np.floating):
            raise TypeError(f"{where}: expected a number, got {x!r}")
        return float(x)

    if isinstance(v, np.ndarray) and v.ndim == 0:
        v = v.item()
    if isinstance(v, list | tuple | np.ndarray):
        vals = [number(x, f"{path}[{i}]") for i, x in enumerate(v)]
        if len(vals) not in (1, 6):
            raise ValueError(f"{path}: expected one factor or six ([u, v, w, p, q, r]), got {len(vals)}")
        return np.broadcast_to(np.asarray(vals), (6,))
    return np.full(6, number(v, path))


@dataclass(frozen=True)
class DofFactors:
    """Table-1-style coefficients of any vehicle: per quantity and degree of freedom, a factor
    on every link's value, drawn as Table 1's are, ``c = p ** (scale * u)``, ``u ~ U(-1, 1)``
    per coefficient (nominal 1, ``p`` the perturbed factor: the study's ``[robustness]
    table1``). At ``scale = 1`` and ``u = 1`` the plant is the nominal model with every factor
    at ``p``: for the BlueROV2-Alpha, its ``PERTURBED`` parameters.

    ``factors`` maps ``added_mass``, ``linear_damping``, ``quadratic_damping`` to six
    perturbed factors (``[u, v, w, p, q, r]``) or one for all six. A 6-vector added mass is
    multiplied entry by entry, a 6x6 one by the congruence ``D M_A D``, ``D =
    diag(sqrt(c))`` (it stays positive semi-definite); a ``diagonal`` damping's ``linear`` and
    ``quadratic`` vectors entry by entry. The factors act on the model's links, after a
    URDF's fixed joints are merged: a merged link's matrix is scaled as a whole, which differs
    in its couplings (and slightly on its diagonal) from scaling each part before the merge.
    A ``slender_cylinder`` damping has no per-DOF
    coefficients: an error naming the link. Factors: ``<quantity>_<dof>`` (e.g.
    ``added_mass_u``), the sampled coefficients.
    """

    factors: tuple = ()
    name: ClassVar[str] = "table1"

    def __post_init__(self):
        items = dict(self.factors).items() if not isinstance(self.factors, tuple) else self.factors
        norm = []
        for q, v in items:
            if q not in DOF_QUANTITIES:
                raise ValueError(f"table1.{q}: unknown quantity (known: {', '.join(DOF_QUANTITIES)})")
            vec = _six_factors(v, f"table1.{q}")
            if not np.all(np.isfinite(vec)) or np.any(vec <= 0.0):
                raise ValueError(f"table1.{q}: expected positive finite factors, got {v!r}")
            norm.append((q, tuple(float(x) for x in vec)))
        if not norm:
            raise ValueError("table1: expected factors for some of " + ", ".join(DOF_QUANTITIES))
        object.__setattr__(self, "factors", tuple(norm))

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Scale each named quantity of ``sample`` per degree of freedom by
        ``factor ** (scale u)``, ``u`` uniform in [-1, 1] drawn from ``rng`` (``_factor``)."""
        c = {}
        for q, pert in self.factors:
            u = rng.uniform(-1.0, 1.0, size=6)
            c[q] = np.array([_factor(p, scale, x) for p, x in zip(pert, u)])
            sample.factors.update({f"{q}_{d}": float(v) for d, v in zip(DOFS, c[q])})
        for link in sample.spec["links"]:
            if "added_mass" in c and link.get("added_mass") is not None:
                a = np.asarray(link["added_mass"], dtype=float)
                f = c["added_mass"]
                link["added_mass"] = (a * f if a.ndim == 1 else a * np.sqrt(np.outer(f, f))).tolist()
            d = link.get("damping")
            if d is None or not ({"linear_damping", "quadratic_damping"} & set(c)):
                continue
            if d.get("kind") != "diagonal":
                raise ValueError(
                    f"family 'table1': link {link['name']!r} has {d.get('kind')!r} damping, which has no "
                    "per-DOF coefficients"
                )
            d = dict(d)
            for key, q in (("linear", "linear_damping"), ("quadratic", "quadratic_damping")):
                if q in c:
                    d[key] = (np.asarray(d[key], dtype=float) * c[q]).tolist()
            link["damping"] = d


#: Table-1-style coefficient sets by the name a study's ``[robustness] table1`` may give.
COEFFICIENT_SETS = {"eelume": Table1()}


def table1_family(setting):
    """The ``table1`` family of a study's ``[robustness] table1``: a name in
    :data:`COEFFICIENT_SETS` (``"eelume"``), or a table of per-DOF perturbed factors
    (:class:`DofFactors`)."""
    if isinstance(setting, str):
        try:
            return COEFFICIENT_SETS[setting]
        except KeyError:
            raise ValueError(
                f"robustness.table1: unknown coefficient set {setting!r} "
                f"(known: {', '.join(COEFFICIENT_SETS)}); or give per-DOF factors, "
                "e.g. { added_mass = 3.0, quadratic_damping = [...] }"
            ) from None
    if isinstance(setting, dict):
        return DofFactors(tuple(setting.items()))
    raise TypeError(f"robustness.table1: expected a coefficient-set name or a table, got {setting!r}")


def _is_eelume(spec: dict) -> bool:
    return tuple(link.get("name") for link in spec.get("links", [])) == eelume.LINK_NAMES


def study_family(family, study, nominal_spec: dict):
    """A family of a study (a :class:`~uvms_osc.studies.StudySpec`): ``"table1"`` is the
    study's own Table-1-style coefficients (``[robustness] table1``, :func:`table1_family`),
    the seed's Table 1 on an Eelume without them, and an error on another vehicle; any other
    name or object as :func:`resolve_family`."""
    if family == "table1":
        setting = (getattr(study, "robustness", None) or {}).get("table1")
        if setting is not None:
            return table1_family(setting)
        if not _is_eelume(nominal_spec):
            raise ValueError(
                f"family 'table1': study {getattr(study, 'name', '?')!r} names no Table-1-style "
                "coefficients ([robustness] table1 in its file); use the 'generic' family for this vehicle"
            )
    return resolve_family(family)


@dataclass(frozen=True)
class ThrusterFaultFamily:
    """One thruster fails (needs actuators in the run): thruster ``j ~ U{0..n_thrusters-1}``
    at ``t ~ U(t_min, t_max)``; ``scale`` is the severity, the thruster keeps a fraction
    ``1 - scale`` of its limits (``"weak"``), and at ``scale >= 1`` it is dead. ``scale = 0``
    adds no fault. The draws do not depend on the scale (the same thruster and time at every
    scale). Factors ``fault_thruster``, ``fault_time``, ``fault_severity``."""

    t_min: float = 10.0
    t_max: float = 50.0
    name: ClassVar[str] = "thruster_fault"

    def apply(self, sample: PlantSample, rng: np.random.Generator, scale: float) -> None:
        """Draw which thruster fails and when (uniform in ``[t_min, t_max]`` s) from ``rng``;
        ``scale`` is the severity: >= 1 a dead thruster, in (0, 1) a weak one at ``1 - scale``
        of its limits, <= 0 no fault (the draws are still recorded in ``sample.factors``)."""
        from ..actuators import ThrusterFault

        n = len(sample.spec.get("thrusters") or [])
        if n == 0:
            raise ValueError("family 'thruster_fault': the vehicle has no thrusters")
        j = int(rng.integers(n))
        t = float(rng.uniform(self.t_min, self.t_max))
        severity = float(min(max(scale, 0.0), 1.0))
        sample.factors.update({"fault_thruster": float(j), "fault_time": t, "fault_severity": severity})
        if severity <= 0.0:
            return
        if severity >= 1.0:
            sample.faults.append(ThrusterFault(j, t, "dead"))
        else:
            sample.faults.append(ThrusterFault(j, t, "weak", 1.0 - severity))


#: The built-in families, by the names the command line takes.
FAMILIES = {
    "table1": Table1(),
    "restoring": Restoring(),
    "current": Current(),
    "generic": SpecPerturbation(),
    "thruster_fault": ThrusterFaultFamily(),
}


def resolve_family(family):
    """A family object from a name in :data:`FAMILIES`, or the object itself (anything with
    a ``name`` and ``apply(sample, rng, scale)``)."""
    if isinstance(family, str):
        try:
            return FAMILIES[family]
        except KeyError:
            raise ValueError(f"family: unknown {family!r}; expected one of {sorted(FAMILIES)}") from None
    if not (hasattr(family, "apply") and isinstance(getattr(family, "name", None), str)):
        raise TypeError(f"family: expected a name or an object with .name and .apply(), got {family!r}")
    return family


def sample_plant(nominal_spec: dict, families, scale: float, seed: int) -> PlantSample:
    """The perturbed plant of the case with seed ``seed`` at ``scale``: each family, in
    order, perturbs a deep copy of ``nominal_spec`` from its own stream."""
    scale = float(scale)
    if not (np.isfinite(scale) and scale >= 0.0):
        raise ValueError(f"scale: expected a finite number >= 0, got {scale!r}")
    sample = PlantSample(spec=copy.deepcopy(nominal_spec))
    for family in families:
        fam = resolve_family(family)
        fam.apply(sample, family_rng(seed, fam.name), scale)
    return sample
