"""From a :class:`~uvms_osc.studies.StudySpec` to the objects of a run: models, initial
state, tasks, laws and references (:class:`Scenario`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import quaternion as quat
from .registry import from_spec
from .spec import StudySpec, _toml_loads, open_path

__all__ = ["Scenario", "model_dict", "estimate_model", "plant_model", "initial_state", "tasks", "scenario"]


@dataclass
class Scenario:
    """Everything a run needs except the plant, the controller and the laws' objects: the
    tasks, references, initial state, horizon, step and rank threshold; :meth:`laws` builds a
    fresh law set by name."""

    tasks: list
    references: list
    xi0: np.ndarray
    zeta0: np.ndarray
    t_final: float
    dt: float
    rank_threshold: Any
    waypoints: dict = field(default_factory=dict)
    law_sets: dict = field(default_factory=dict)
    roles: list = field(default_factory=list)

    def laws(self, kind: str) -> list:
        """Fresh task laws of the law set ``kind`` (``"pd"``, ``"gsta"``, ...), in task order."""
        if kind not in self.law_sets:
            raise ValueError(f"kind: expected one of {sorted(self.law_sets)}, got {kind!r}")
        lset = self.law_sets[kind]
        return [from_spec("law", lset[r], f"laws.{kind}.{r}") for r in self.roles]


def model_dict(table: dict, path: str) -> dict:
    """The api.md schema dict of a ``[vehicle]`` or ``[plant]`` table (a model TOML, or a
    URDF with its hydrodynamics)."""
    if table.get("model") is not None:
        with open(open_path(table["model"]), encoding="utf-8") as fh:
            return _toml_loads(fh.read(), table["model"])
    if table.get("urdf") is not None:
        from ..urdf import read_urdf

        hydro = table.get("hydrodynamics")
        return read_urdf(
            open_path(table["urdf"]), None if hydro is None else open_path(hydro), table.get("base_link")
        ).spec
    raise ValueError(f"{path}: no model (give model or urdf)")


def _model(d: dict, backend: str, path: str):
    if backend == "reference":
        from ..reference import Model  # the NumPy oracle, loaded for this choice only
    else:
        from .._core import Model
    try:
        return Model.from_dict(d)
    except (ValueError, TypeError, KeyError) as e:
        raise ValueError(f"{path}: {e}") from e


def estimate_model(spec: StudySpec, backend: str = "rust"):
    """The controller's model (the ``[vehicle]``)."""
    return _model(model_dict(spec.vehicle, "vehicle"), backend, "vehicle")


def plant_model(spec: StudySpec, estimate_dict: dict | None = None, backend: str = "rust"):
    """``(plant, current)``: the plant of the study's non-perfect runs and the sea current its
    family drew (None if it drew none). Without a plant file or family, the plant is the
    estimate (perfect model)."""
    p = spec.plant
    if p.get("model") is not None or p.get("urdf") is not None:
        return _model(model_dict(p, "plant"), backend, "plant"), None
    d = estimate_dict if estimate_dict is not None else model_dict(spec.vehicle, "vehicle")
    if p.get("family"):
        from ..robustness.sampling import sample_plant, study_family

        try:
            families = [study_family(f, spec, d) for f in p["family"]]  # table1: the study's own
            sample = sample_plant(d, families, p["scale"], p["seed"])
        except (ValueError, TypeError) as e:
            raise ValueError(f"plant.family: {e}") from e
        return _model(sample.spec, backend, "plant"), sample.current
    return _model(d, backend, "plant"), None


def initial_state(spec: StudySpec, model) -> tuple[np.ndarray, np.ndarray]:
    """``(xi0, zeta0)`` of the study on ``model``."""
    s = spec.initial_state
    if s["quaternion"] is not None:
        q = np.asarray(s["quaternion"], dtype=float)
    elif s["rpy"] is not None:
        q = quat.from_rpy(np.asarray(s["rpy"], dtype=float))
    else:
        q = np.array([1.0, 0.0, 0.0, 0.0])
    n = int(model.n_joints)
    joints = np.zeros(n) if s["joints"] is None else np.asarray(s["joints"], dtype=float)
    if joints.size != n:
        raise ValueError(f"initial_state.joints: the vehicle has {n} joints, got {joints.size} angles")
    xi0 = np.concatenate([np.asarray(s["position"], dtype=float), q, joints])
    zeta0 = np.zeros(6 + n) if s["velocity"] is None else np.asarray(s["velocity"], dtype=float)
    if zeta0.size != 6 + n:
        raise ValueError(f"initial_state.velocity: expected {6 + n} numbers (6 + joints), got {zeta0.size}")
    return xi0, zeta0


def tasks(spec: StudySpec, model=None) -> list:
    """The task objects, in priority order (bound to ``model`` when given, to size them)."""
    out = []
    for i, t in enumerate(spec.tasks):
        args = {k: v for k, v in t.items() if k not in ("role", "dim")}
        task = from_spec("task", args, f"tasks[{i}]")
        if model is not None:
            try:
                task.bind(model)
            except ValueError as e:
                raise ValueError(f"tasks[{i}]: {e}") from e
            if t.get("dim") is not None and int(task.dim) != t["dim"]:
                raise ValueError(
                    f"tasks[{i}].dim: the {t['kind']} task has dimension {task.dim}, not {t['dim']}"
                )
        out.append(task)
    return out


def scenario(spec: StudySpec, model) -> Scenario:
    """The study's :class:`Scenario` on the controller's ``model`` (either backend), which
    supplies the initial frame poses of the references."""
    from .references import build_references

    xi0, zeta0 = initial_state(spec, model)
    task_objs = tasks(spec, model)
    refs = build_references(spec, model, xi0)
    return Scenario(
        tasks=task_objs,
        references=refs,
        xi0=xi0,
        zeta0=zeta0,
        t_final=spec.run.t_final,
        dt=spec.run.dt,
        rank_threshold=spec.run.rank_threshold,
        waypoints={r: ref.to_dict() for r, ref in zip(spec.roles, refs) if hasattr(ref, "to_dict")},
        law_sets=spec.laws,
        roles=spec.roles,
    )


def check_against_model(spec: StudySpec) -> None:
    """The checks that need the vehicle: frames named by tasks and figures exist, the initial
    state fits, task dimensions match, vector gains fit their task, and every reference builds."""
    model = estimate_model(spec)
    frames = set(model.frame_names) | set(model.link_names)
    for i, t in enumerate(spec.tasks):
        if "frame" in t and t["frame"] not in frames:
            raise ValueError(
                f"tasks[{i}].frame: no frame {t['frame']!r} in the vehicle "
                f"(frames: {', '.join(sorted(frames))})"
            )
    rf = spec.figures.get("reach_from")
    if rf is not None and rf not in frames:
        raise ValueError(f"figures.reach_from: no frame {rf!r} in the vehicle")
    xi0, _ = initial_state(spec, model)
    objs = tasks(spec, model)
    dims = {t["role"]: int(o.dim) for t, o in zip(spec.tasks, objs)}
    for lname, lset in spec.laws.items():
        for role, law in lset.items():
            for k, v in law.items():
                if isinstance(v, list) and k != "v0" and len(v) != dims[role]:
                    raise ValueError(
                        f"laws.{lname}.{role}.{k}: has {len(v)} entries, "
                        f"the {role} task has dimension {dims[role]}"
                    )
            from_spec("law", law, f"laws.{lname}.{role}")
    from .references import build_references

    build_references(spec, model, xi0)
