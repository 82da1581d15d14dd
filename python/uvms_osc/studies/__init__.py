"""Experiments as data: a study file (:class:`StudySpec`) and one engine for any vehicle.

- :func:`load` ``(path_or_name, overrides=...)``: a study file (or a shipped study by name,
  :data:`SHIPPED`), with overrides layered over it; errors name the key's path;
- :func:`run` ``(spec, runs=..., out=...)``: the study's runs, ``summary.json``, run files and
  figures (:mod:`uvms_osc.studies.engine`; metrics in :mod:`uvms_osc.studies.metrics`);
- :func:`from_spec` / :func:`register`: the one registry of task, law, reference and current
  kinds, the inverse of ``native_spec()`` (:mod:`uvms_osc.studies.registry`).

``docs/study-file.md`` is the file's schema.
"""

from . import references as _references  # noqa: F401  (registers the study reference builders)
from .build import Scenario, scenario
from .engine import default_runs, parse_run, run, run_case, run_names
from .registry import CATEGORIES, from_spec, register, registered
from .spec import DEFAULTS, SHIPPED, StudySpec, load, shipped

__all__ = [
    "StudySpec",
    "load",
    "shipped",
    "SHIPPED",
    "DEFAULTS",
    "run",
    "run_case",
    "run_names",
    "default_runs",
    "parse_run",
    "Scenario",
    "scenario",
    "from_spec",
    "register",
    "registered",
    "CATEGORIES",
]
