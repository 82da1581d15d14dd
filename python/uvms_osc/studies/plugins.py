"""User studies and kinds from installed packages: the entry-point group ``uvms_osc.studies``.

A package registers a study under a name in its ``pyproject.toml``::

    [project.entry-points."uvms_osc.studies"]
    my_rov = "my_lab.uvms:study"

The object an entry point names is a study file path (str or path-like), a study as plain
data (a dict, as a parsed study file), a :class:`~uvms_osc.studies.StudySpec`, or a callable
that returns one of these. A callable is the place to register the package's own kinds
(``uvms_osc.studies.register("law", "my_law", MyLaw)``), explicitly rather than as a side
effect of an import.

Every process that builds a study from plain data, a robustness campaign's Dask workers
included (on a ``LocalCluster`` or on ``tcp://`` workers of other machines), calls
:func:`load_all` first, so the kinds of every installed plug-in are registered there too:
install the package on every worker machine, as ``uvms-osc`` itself.
"""

from __future__ import annotations

import logging
import os
import threading
from typing import Any

__all__ = ["GROUP", "entry_points", "find_study", "load_all"]

#: The entry-point group.
GROUP = "uvms_osc.studies"

_loaded: dict[str, Any] = {}
_lock = threading.Lock()


def entry_points() -> dict:
    """The installed entry points of :data:`GROUP`, by name."""
    from importlib.metadata import entry_points as eps

    return {ep.name: ep for ep in eps(group=GROUP)}


def _resolve(name: str, ep) -> Any:
    with _lock:
        if name not in _loaded:
            obj = ep.load()
            _loaded[name] = obj() if callable(obj) and not isinstance(obj, type) else obj
        return _loaded[name]


def find_study(name: str):
    """The study registered as ``name`` (a path, plain data or a ``StudySpec``, what
    ``uvms_osc.studies.load`` takes; a dict becomes a ``StudySpec``), or None if no
    installed package registers that name. ``-`` and ``_`` are the same in a name."""
    from .spec import StudySpec

    eps = entry_points()
    key = next((n for n in eps if n.replace("-", "_") == name.replace("-", "_")), None)
    if key is None:
        return None
    try:
        obj = _resolve(key, eps[key])
    except Exception as exc:
        raise ValueError(
            f"study {name!r}: the entry point {eps[key].value!r} ({GROUP}) failed: {exc}"
        ) from exc
    if isinstance(obj, StudySpec):
        return obj
    if isinstance(obj, dict):
        return StudySpec.from_dict(obj)
    if isinstance(obj, str | os.PathLike):
        return os.fspath(obj)
    raise TypeError(
        f"study {name!r}: the entry point {eps[key].value!r} gave a {type(obj).__name__}; "
        "expected a study file path, a dict or a StudySpec (or a callable returning one)"
    )


def load_all() -> list[str]:
    """Load every installed entry point of :data:`GROUP` once in this process (which
    registers the kinds their callables register). A broken plug-in is logged, not fatal:
    the study that needs its kinds then fails with the unknown kind's name. Returns the
    names loaded."""
    names = []
    for name, ep in entry_points().items():
        try:
            _resolve(name, ep)
            names.append(name)
        except Exception as exc:  # noqa: BLE001 - reported; the study names what is missing
            logging.getLogger(__name__).warning("plug-in %r (%s) failed to load: %s", name, ep.value, exc)
    return names
