"""The study description: :class:`StudySpec`, loaded from a TOML file plus overrides.

Drake's ``LoadScenario`` is the model: :func:`load` reads a file (or a shipped study by
name), deep-merges ``overrides`` over it (a dict, or ``"dotted.key=value"`` strings whose
values are TOML), fills every default from :data:`DEFAULTS` (the one place they live) and
checks everything it can without running: an unknown key is a ValueError naming its path
(``tasks[2].frme: unknown key``), and so is a frame, a task role or a law that does not
exist. ``docs/study-file.md`` is the schema, key by key.

Paths in a file are relative to the file's directory; ``uvms_osc:PATH`` names a file shipped
in the package (``uvms_osc:data/eelume_nominal.toml``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import sys
from collections.abc import Mapping, Sequence
from importlib import resources
from typing import Any

from .._paths import key, key_path
from ..options import RunOptions

__all__ = ["DEFAULTS", "SHIPPED", "StudySpec", "load", "shipped", "resolve_path", "merge"]

#: The shipped studies, by name (files in ``uvms_osc/studies/data/``); ``-`` and ``_`` are
#: the same in a name.
SHIPPED = {"eelume": "eelume.toml", "bluerov2_alpha": "bluerov2_alpha.toml"}

_ANY = object()  # a default that means "required" is spelled REQUIRED
REQUIRED = object()

#: Every default of a study file, by table. ``None`` means "not set" (each key's meaning is in
#: docs/study-file.md). ``tasks`` entries, law tables and reference tables have their own
#: keys (checked against the kind's registered factory), listed in ``_TASK_KEYS``.
DEFAULTS: dict[str, Any] = {
    "name": REQUIRED,
    "description": "",
    "vehicle": {"model": None, "urdf": None, "hydrodynamics": None, "base_link": None, "label": None},
    "plant": {
        "model": None,
        "urdf": None,
        "hydrodynamics": None,
        "base_link": None,
        "family": None,
        "scale": 1.0,
        "seed": 0,
    },
    "initial_state": {
        "position": [0.0, 0.0, 0.0],
        "quaternion": None,
        "rpy": None,
        "joints": None,
        "velocity": None,
    },
    "tasks": REQUIRED,
    "laws": REQUIRED,
    "references": REQUIRED,
    "run": REQUIRED,
    "allocation": {"enabled": False, "regularization": 0.0, "weights": None},
    "metrics": {
        "rank_task": None,
        "t_settle": 5.0,
        "before_drop": 2.0,
        "oscillation_end": None,
        "windows": {},
        "transition_window": 2.0,
    },
    "figures": {"enabled": True, "reach": None, "reach_from": None, "reach_label": None},
    "animation": {"runs": ["pd", "gsta"], "fps": 10, "every_s": 0.5, "box": None, "title": None},
    "summary": {"notes": {}, "actuator_notes": {}},
    "outputs": {"diagnostics_every": 10},
    "robustness": {"families": None, "table1": None},
}
_TASK_KEYS = ("role", "kind", "dim")
_MODEL_KEYS = ("model", "urdf", "hydrodynamics", "base_link")


# The keys the engine writes into summary.json (engine._summary, _actuator_settings) that carry
# data, not prose: a note of the same name would silently replace them.
_ENGINE_SUMMARY_KEYS = {
    "notes": frozenset(
        "description study study_file t_final dt integrator control_dt backend rank_threshold "
        "tasks rank_task windows package_version git_commit runs actuators actuated_comparison "
        "figures animations rank_transition transition_widths transition_comparison".split()
    ),
    "actuator_notes": frozenset(
        "allocation regularization weights thrust_limit_N thruster_time_constant_s "
        "joint_effort_Nm faults tell_allocator".split()
    ),
}


def shipped(name: str) -> str:
    """The path of a shipped study file by name (``eelume``, ``bluerov2-alpha``)."""
    key = name.replace("-", "_")
    if key not in SHIPPED:
        raise ValueError(f"study: unknown shipped study {name!r} (shipped: {', '.join(sorted(SHIPPED))})")
    return str(resources.files(__package__).joinpath("data").joinpath(SHIPPED[key]))


def resolve_path(value: str, base_dir: str | None) -> str:
    """``uvms_osc:PATH`` is kept (a packaged file, :func:`open_path`); a relative path is
    made absolute against ``base_dir``."""
    if value.startswith("uvms_osc:"):
        return value
    if os.path.isabs(value) or base_dir is None:
        return value
    return os.path.normpath(os.path.join(base_dir, value))


def open_path(value: str) -> str:
    """A real file path for a (resolved) study path."""
    if value.startswith("uvms_osc:"):
        rel = value[len("uvms_osc:") :]
        return str(resources.files("uvms_osc").joinpath(*rel.split("/")))
    return value


def merge(base: dict, over: Mapping) -> dict:
    """``over`` deep-merged into a copy of ``base`` (tables merge, anything else replaces)."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _toml_loads(text: str, path: str) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # Python 3.10
        import tomli as tomllib
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from e


def _dotted(override: str) -> dict:
    """``"run.dt=0.005"`` -> ``{"run": {"dt": 0.005}}`` (the value is TOML; a bare word is a
    string). ``tasks[1].frame=x`` indexes a list."""
    if "=" not in override:
        raise ValueError(f"override {override!r}: expected KEY=VALUE")
    key, value = override.split("=", 1)
    key, value = key.strip(), value.strip()
    try:
        parsed = _toml_loads(f"v = {value}", "override")["v"]
    except ValueError:
        parsed = value
    out: Any = parsed
    for part in reversed(key.split(".")):
        if not part:
            raise ValueError(f"override {override!r}: empty key")
        out = {part: out}
    return out


def _apply_override(data: dict, over: Mapping) -> dict:
    """Like :func:`merge`, with ``name[i]`` keys indexing into lists of tables."""
    out = copy.deepcopy(data)
    for k, v in over.items():
        if isinstance(k, str) and "[" in k and k.endswith("]"):
            name, idx = k[:-1].split("[", 1)
            lst = out.get(name)
            if not isinstance(lst, list):
                raise ValueError(f"override {k}: {name} is not a list")
            try:
                i = int(idx)
            except ValueError:
                raise ValueError(f"override {k}: the index is not an integer") from None
            if not -len(lst) <= i < len(lst):
                raise ValueError(f"override {k}: index out of range (the list has {len(lst)} entries)")
            lst[i] = _apply_override(lst[i], v) if isinstance(v, Mapping) else copy.deepcopy(v)
        elif isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _apply_override(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


# ------------------------------------------------------------------------ validation
def _table(value: Any, path: str) -> dict:
    if not isinstance(value, Mapping):
        raise TypeError(f"{path}: expected a table, got {type(value).__name__}")
    return dict(value)


def _fill(value: Any, defaults: dict, path: str) -> dict:
    """``value`` checked against ``defaults``' keys (unknown key: ValueError) and filled."""
    value = _table(value, path)
    for k in value:
        if k not in defaults:
            raise ValueError(f"{key_path(path, k)}: unknown key (known: {', '.join(defaults)})")
    out = copy.deepcopy(defaults)
    out.update(value)
    return out


def _number(value: Any, path: str, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"{path}: expected a number, got {value!r}")
    if math.isnan(value):
        raise ValueError(f"{path}: expected a number, got nan")
    if minimum is not None and not value >= minimum:
        raise ValueError(f"{path}: expected a number >= {minimum}, got {value!r}")
    return float(value)


def _vector(value: Any, path: str, n: int | None = None) -> list[float]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise TypeError(f"{path}: expected a list of numbers, got {value!r}")
    out = [_number(v, f"{path}[{i}]") for i, v in enumerate(value)]
    if n is not None and len(out) != n:
        raise ValueError(f"{path}: expected {n} numbers, got {len(out)}")
    return out


def _string(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{path}: expected a string, got {value!r}")
    return value


_INT64 = (-(2**63), 2**63 - 1)


def _plain_value(value: Any, path: str) -> Any:
    """``value`` as data that both TOML and ``summary.json`` hold: a string, a boolean, an
    integer of 64 bits, a finite float, or an array or a table (string keys) of those; a
    tuple becomes a list. Anything else (None, a date, an object) is a TypeError, a value out
    of range a ValueError, each naming its path (``summary.notes.when[2]``)."""
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        if not _INT64[0] <= value <= _INT64[1]:
            raise ValueError(f"{path}: integer out of range (a 64-bit integer), got {value}")
        return int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{path}: expected a finite number (summary.json is JSON), got {value!r}")
        return float(value)
    if isinstance(value, list | tuple):
        return [_plain_value(v, f"{path}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{path}: expected string keys, got {k!r}")
            out[k] = _plain_value(v, key_path(path, k))
        return out
    raise TypeError(
        f"{path}: expected a string, a number, a boolean, an array or a table "
        f"(what TOML and summary.json both hold), got {type(value).__name__}"
    )


def _model_table(value: Any, path: str, base_dir: str | None, defaults: dict) -> dict:
    t = _fill(value, defaults, path)
    given = [k for k in ("model", "urdf") if t.get(k) is not None]
    if len(given) > 1:
        raise ValueError(f"{path}: give one of model (a model TOML) or urdf, not both")
    if t.get("hydrodynamics") is not None and t.get("urdf") is None:
        raise ValueError(f"{path}.hydrodynamics: only with urdf")
    for k in _MODEL_KEYS[:3]:
        if t.get(k) is not None:
            t[k] = resolve_path(_string(t[k], f"{path}.{k}"), base_dir)
            if not os.path.exists(open_path(t[k])):
                raise ValueError(f"{path}.{k}: no such file {t[k]!r}")
            if os.path.isdir(open_path(t[k])):
                raise ValueError(f"{path}.{k}: {t[k]!r} is a directory, not a file")
    for k in ("base_link", "label"):
        if t.get(k) is not None:
            _string(t[k], f"{path}.{k}")
    return t


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """A study as data: the vehicle, the controller's model and the plant, the initial state,
    the tasks (each with a ``role``), a law set per law name, the references, the run
    options and the outputs. Build one with :func:`load` (or :meth:`from_dict`); every field
    is plain data (:meth:`to_dict` round-trips), so a study travels to worker processes.

    Fields hold the tables of the file with every default filled in (``DEFAULTS``); ``run``
    is a :class:`uvms_osc.RunOptions`. ``source`` is the file it came from (or None).
    """

    name: str
    description: str
    vehicle: dict
    plant: dict
    initial_state: dict
    tasks: tuple
    laws: dict
    references: dict
    run: RunOptions
    allocation: dict
    metrics: dict
    figures: dict
    animation: dict
    summary: dict
    outputs: dict
    source: str | None = None
    robustness: dict = dataclasses.field(default_factory=lambda: copy.deepcopy(DEFAULTS["robustness"]))

    # --- access ------------------------------------------------------------------------
    @property
    def roles(self) -> list[str]:
        """The task roles, in priority order."""
        return [t["role"] for t in self.tasks]

    def task_index(self, role: str) -> int:
        """The index of the task with ``role`` (ValueError if none)."""
        try:
            return self.roles.index(role)
        except ValueError:
            raise ValueError(f"no task with role {role!r} (roles: {', '.join(self.roles)})") from None

    @property
    def rank_task(self) -> int:
        """The index of the task whose rank the study follows (``metrics.rank_task``; by
        default the ``end_effector`` task, else the second task, else the first)."""
        role = self.metrics["rank_task"]
        if role is not None:
            return self.task_index(role)
        if "end_effector" in self.roles:
            return self.roles.index("end_effector")
        return min(1, len(self.tasks) - 1)

    @property
    def law_names(self) -> list[str]:
        """The names of the study's law sets (e.g. ``["pd", "gsta"]``), in file order."""
        return list(self.laws)

    # --- plain data ----------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The study as plain data (what :meth:`from_dict` takes; paths already resolved)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "run":
                v = v.to_dict()
            elif f.name == "tasks":
                v = [dict(t) for t in v]
            elif f.name == "source":
                continue
            out[f.name] = copy.deepcopy(v)
        return out

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        base_dir: str | None = None,
        source: str | None = None,
        check: bool = True,
    ) -> StudySpec:
        """Validate ``data`` (a parsed study file) and fill its defaults; ``check`` also builds
        the controller's model to check the frames the tasks name."""
        spec = _validate(_table(data, "study"), base_dir, source)
        if check:
            from .build import check_against_model

            check_against_model(spec)
        return spec

    def with_overrides(self, overrides: Any) -> StudySpec:
        """A copy with ``overrides`` (as :func:`load`'s) layered over it, checked again."""
        data = self.to_dict()
        for over in _overrides(overrides):
            data = _apply_override(data, over)
        return StudySpec.from_dict(data, None, self.source)


def _overrides(overrides: Any) -> list[Mapping]:
    if overrides is None:
        return []
    if isinstance(overrides, Mapping):
        return [overrides]
    if isinstance(overrides, str):
        return [_dotted(overrides)]
    out = []
    for o in overrides:
        out.extend(_overrides(o))
    return out


def load(path_or_name: str | os.PathLike | StudySpec, overrides: Any = None, check: bool = True) -> StudySpec:
    """The study in a TOML file (or the shipped study of that name: ``eelume``,
    ``bluerov2-alpha``), with ``overrides`` layered over it: a dict (deep-merged; a key
    ``tasks[1]`` indexes the task list), a ``"dotted.key=value"`` string, or a list of
    either, applied in order. A :class:`StudySpec` is taken as is (overrides applied)."""
    if isinstance(path_or_name, StudySpec):
        return path_or_name.with_overrides(overrides) if overrides else path_or_name
    name = os.fspath(path_or_name)
    if os.path.exists(name):
        path = name
    elif name.replace("-", "_") in SHIPPED:
        path = shipped(name)
    elif (registered := _entry_point_study(name)) is not None:
        return load(registered, overrides, check)
    else:
        raise ValueError(
            f"study: {name!r} is neither a file nor a shipped study ({', '.join(sorted(SHIPPED))}) "
            "nor a study registered under the entry-point group uvms_osc.studies"
        )
    with open(path, encoding="utf-8") as fh:
        data = _toml_loads(fh.read(), path)
    for over in _overrides(overrides):
        data = _apply_override(data, over)
    return StudySpec.from_dict(data, os.path.dirname(os.path.abspath(path)), path, check=check)


def _robustness_table(value: Any) -> dict:
    """``[robustness]``: the campaigns' defaults. ``families``: the plant families of
    ``uvms-osc robustness --study`` (default ``["table1"]`` when ``table1`` is set, else
    ``["generic"]``); ``table1``: the study's Table-1-style coefficients, a named set
    (``"eelume"``) or per-DOF perturbed factors (:class:`uvms_osc.robustness.DofFactors`)."""
    t = _fill(value, DEFAULTS["robustness"], "robustness")
    fam = t["families"]
    if fam is not None:
        fam = [fam] if isinstance(fam, str) else fam
        if not isinstance(fam, list) or not all(isinstance(f, str) for f in fam):
            raise TypeError(f"robustness.families: expected a list of family names, got {fam!r}")
        from ..robustness.sampling import FAMILIES

        for i, f in enumerate(fam):
            if f not in FAMILIES:
                raise ValueError(
                    f"robustness.families[{i}]: unknown family {f!r} (known: {', '.join(sorted(FAMILIES))})"
                )
        t["families"] = fam
    if t["table1"] is not None:
        from ..robustness.sampling import table1_family

        table1_family(t["table1"])  # checks it
        if isinstance(t["table1"], Mapping):
            t["table1"] = dict(t["table1"])
    return t


def _entry_point_study(name: str):
    """A study an installed package registers under the entry-point group ``uvms_osc.studies``
    (:mod:`uvms_osc.studies.plugins`), or None."""
    from .plugins import find_study

    return find_study(name)


def _validate(data: dict, base_dir: str | None, source: str | None) -> StudySpec:
    for k in data:
        if k not in DEFAULTS:
            raise ValueError(f"{key(k)}: unknown key (known: {', '.join(DEFAULTS)})")
    for k, v in DEFAULTS.items():
        if v is REQUIRED and k not in data:
            raise ValueError(f"{k}: required")
    name = _string(data["name"], "name")
    description = _string(data.get("description", ""), "description")

    vehicle = _model_table(data.get("vehicle", {}), "vehicle", base_dir, DEFAULTS["vehicle"])
    if vehicle["model"] is None and vehicle["urdf"] is None:
        raise ValueError("vehicle: give model (a model TOML) or urdf (with hydrodynamics)")
    if vehicle["label"] is None:
        vehicle["label"] = name
    plant = _model_table(data.get("plant", {}), "plant", base_dir, DEFAULTS["plant"])
    fam = plant["family"]
    if fam is not None:
        if plant["model"] is not None or plant["urdf"] is not None:
            raise ValueError("plant: give a file (model or urdf) or a family, not both")
        fam = [fam] if isinstance(fam, str) else fam
        if not isinstance(fam, list) or not all(isinstance(f, str) for f in fam):
            raise TypeError(f"plant.family: expected a family name or a list of them, got {fam!r}")
        from ..robustness.sampling import FAMILIES

        for i, f in enumerate(fam):
            if f not in FAMILIES:
                raise ValueError(
                    f"plant.family[{i}]: unknown family {f!r} (known: {', '.join(sorted(FAMILIES))})"
                )
        plant["family"] = fam
    plant["scale"] = _number(plant["scale"], "plant.scale", 0.0)
    if isinstance(plant["seed"], bool) or not isinstance(plant["seed"], int):
        raise TypeError(f"plant.seed: expected an integer, got {plant['seed']!r}")

    init = _fill(data.get("initial_state", {}), DEFAULTS["initial_state"], "initial_state")
    init["position"] = _vector(init["position"], "initial_state.position", 3)
    if init["quaternion"] is not None and init["rpy"] is not None:
        raise ValueError("initial_state: give quaternion or rpy, not both")
    if init["quaternion"] is not None:
        init["quaternion"] = _vector(init["quaternion"], "initial_state.quaternion", 4)
    if init["rpy"] is not None:
        init["rpy"] = _vector(init["rpy"], "initial_state.rpy", 3)
    for k in ("joints", "velocity"):
        if init[k] is not None:
            init[k] = _vector(init[k], f"initial_state.{k}")

    from .registry import factory

    raw_tasks = data["tasks"]
    if not isinstance(raw_tasks, list) or not raw_tasks:
        raise TypeError("tasks: expected a non-empty array of tables ([[tasks]])")
    tasks: list[dict[str, Any]] = []
    for i, t in enumerate(raw_tasks):
        p = f"tasks[{i}]"
        t = _table(t, p)
        for k in ("role", "kind"):
            if k not in t:
                raise ValueError(f"{p}.{k}: required")
        role = _string(t["role"], f"{p}.role")
        if role in [x["role"] for x in tasks]:
            raise ValueError(f"{p}.role: {role!r} is used by another task (roles are unique)")
        fn = factory("task", t["kind"], f"{p}.kind")
        from .registry import check_arguments

        check_arguments(fn, {k: v for k, v in t.items() if k not in _TASK_KEYS}, p, also=_TASK_KEYS)
        if t.get("dim") is not None and (isinstance(t["dim"], bool) or not isinstance(t["dim"], int)):
            raise TypeError(f"{p}.dim: expected an integer, got {t['dim']!r}")
        tasks.append({"dim": None, **t})
    roles = [t["role"] for t in tasks]

    laws = _table(data["laws"], "laws")
    if not laws:
        raise ValueError("laws: expected at least one law set ([laws.pd], ...)")
    for lname, lset in laws.items():
        lpath = key_path("laws", lname)
        lset = _table(lset, lpath)
        for role in lset:
            if role not in roles:
                raise ValueError(
                    f"{key_path(lpath, role)}: no task with this role (roles: {', '.join(roles)})"
                )
        for role in roles:
            if role not in lset:
                raise ValueError(f"{key_path(lpath, role)}: required (a law for every task)")
        for role, law in lset.items():
            p = key_path(lpath, role)
            law = _table(law, p)
            if "kind" not in law:
                raise ValueError(f"{p}.kind: required")
            check_arguments(
                factory("law", law["kind"], f"{p}.kind"), {k: v for k, v in law.items() if k != "kind"}, p
            )
        laws[lname] = lset

    refs = _table(data["references"], "references")
    from .references import check_reference

    for role in refs:
        if role not in roles:
            raise ValueError(
                f"{key_path('references', role)}: no task with this role (roles: {', '.join(roles)})"
            )
    for role in roles:
        if role not in refs:
            raise ValueError(f"references.{role}: required (a reference for every task)")
        check_reference(refs[role], f"references.{role}", roles)
        refs[role] = dict(refs[role])

    run = RunOptions.from_dict(_table(data["run"], "run"), path="run")
    if run.allocator is not None:  # pragma: no cover - from_dict refuses it already
        raise ValueError("run.allocator: use the [allocation] table")

    alloc = _fill(data.get("allocation", {}), DEFAULTS["allocation"], "allocation")
    if not isinstance(alloc["enabled"], bool):
        raise TypeError(f"allocation.enabled: expected true or false, got {alloc['enabled']!r}")
    alloc["regularization"] = _number(alloc["regularization"], "allocation.regularization", 0.0)
    if alloc["weights"] is not None and not isinstance(alloc["weights"], int | float):
        alloc["weights"] = _vector(alloc["weights"], "allocation.weights")

    metrics = _fill(data.get("metrics", {}), DEFAULTS["metrics"], "metrics")
    if metrics["rank_task"] is not None and metrics["rank_task"] not in roles:
        raise ValueError(
            f"metrics.rank_task: no task with role {metrics['rank_task']!r} (roles: {', '.join(roles)})"
        )
    for k in ("t_settle", "before_drop", "transition_window"):
        metrics[k] = _number(metrics[k], f"metrics.{k}", 0.0)
    if metrics["oscillation_end"] is not None:
        metrics["oscillation_end"] = _number(metrics["oscillation_end"], "metrics.oscillation_end")
    windows = _table(metrics["windows"], "metrics.windows")
    for wname, w in windows.items():
        wpath = key_path("metrics.windows", wname)
        w = _vector(w, wpath, 2)
        if not w[0] < w[1]:
            raise ValueError(f"{wpath}: expected [start, end] with start < end, got {w}")
        if wname in ("all", "full_rank") or wname.startswith("m") and wname.endswith("_full"):
            raise ValueError(f"{wpath}: the name is taken by a built-in span")
        windows[wname] = w
    metrics["windows"] = windows

    figures = _fill(data.get("figures", {}), DEFAULTS["figures"], "figures")
    if not isinstance(figures["enabled"], bool):
        raise TypeError(f"figures.enabled: expected true or false, got {figures['enabled']!r}")
    if figures["reach"] is not None:
        figures["reach"] = _number(figures["reach"], "figures.reach", 0.0)
    for k in ("reach_from", "reach_label"):
        if figures[k] is not None:
            _string(figures[k], f"figures.{k}")

    anim = _fill(data.get("animation", {}), DEFAULTS["animation"], "animation")
    if not isinstance(anim["runs"], list) or not all(isinstance(r, str) for r in anim["runs"]):
        raise TypeError(f"animation.runs: expected a list of run names, got {anim['runs']!r}")
    if isinstance(anim["fps"], bool) or not isinstance(anim["fps"], int) or anim["fps"] < 1:
        raise ValueError(f"animation.fps: expected an integer >= 1, got {anim['fps']!r}")
    anim["every_s"] = _number(anim["every_s"], "animation.every_s", 0.0)
    if anim["box"] is not None:
        anim["box"] = _vector(anim["box"], "animation.box", 3)
    if anim["title"] is not None:
        _string(anim["title"], "animation.title")

    summary = _fill(data.get("summary", {}), DEFAULTS["summary"], "summary")
    for k in ("notes", "actuator_notes"):
        summary[k] = _plain_value(_table(summary[k], f"summary.{k}"), f"summary.{k}")
        own = _ENGINE_SUMMARY_KEYS[k] | (set(laws) if k == "notes" else set())  # + runs by law
        for note in summary[k]:
            if note in own:
                raise ValueError(
                    f"{key_path(f'summary.{k}', note)}: would replace the summary's own {note!r} (a note "
                    "may add keys, or reword a '*_definition')"
                )

    outputs = _fill(data.get("outputs", {}), DEFAULTS["outputs"], "outputs")
    d = outputs["diagnostics_every"]
    if isinstance(d, bool) or not isinstance(d, int) or d < 0:
        raise ValueError(f"outputs.diagnostics_every: expected an integer >= 0, got {d!r}")

    return StudySpec(
        name=name,
        description=description,
        vehicle=vehicle,
        plant=plant,
        initial_state=init,
        tasks=tuple(tasks),
        laws=laws,
        references=refs,
        run=run,
        allocation=alloc,
        metrics=metrics,
        figures=figures,
        animation=anim,
        summary=summary,
        outputs=outputs,
        source=source,
        robustness=_robustness_table(data.get("robustness", {})),
    )
