"""The property every fuzz target checks (issue 19): a valid result, or a documented
exception whose message says where; never a panic, a ``SystemError``, a crash or a hang.

- :func:`assert_clean` judges one outcome: ``("ok", value)``, ``("raised", mro_names,
  message)`` (from ``fuzz_cases``) or a worker :class:`~fuzz_worker.Outcome`.
- ``where`` is a predicate on the message: :func:`names_doc_path` for model documents,
  :func:`names_any` for arguments.
"""

from __future__ import annotations

import re

from fuzz_worker import Outcome

#: Never acceptable, whatever the input: a Rust panic (pyo3's PanicException), a panic caught
#: by the bindings (RuntimeError "internal error in the uvms_osc core"), a broken C-API call.
FORBIDDEN = ("PanicException", "SystemError", "MemoryError", "RecursionError")

#: The top-level keys of the model schema; "model" is the document itself.
DOC_ROOTS = ("model", "gravity", "fluid_density", "links", "frames", "thrusters")
_DOC_PATH = re.compile(r"^(" + "|".join(DOC_ROOTS) + r')(\[\d+\]|\."(?:[^"\\]|\\.)*"|\.[^\s:]+|\b)*: \S')


def names_doc_path(message: str) -> bool:
    """The message starts with a schema path and a colon: ``links[3].inertia: ...``."""
    return bool(_DOC_PATH.match(message))


def names_location(message: str) -> bool:
    """The message starts with a location (no spaces-only prefix) and a colon."""
    return bool(re.match(r"^[^\n]{1,400}?: \S", message))


def names_any(*names: str):
    def where(message: str) -> bool:
        return any(re.search(rf"(?<![\w]){re.escape(n)}(?![\w])", message) for n in names)

    where.__doc__ = f"names one of {names}"
    return where


def _as_tuple(outcome):
    if isinstance(outcome, Outcome):
        if outcome.kind == "ok":
            return ("ok", outcome.value)
        if outcome.kind == "raised":
            return ("raised", outcome.names, outcome.message, outcome.detail)
        raise AssertionError(f"{outcome.kind.upper()}: {outcome.message}")
    return outcome


def assert_clean(outcome, allowed=("ValueError", "TypeError", "KeyError"), where=None, what: str = ""):
    """Pass on success, or on an exception of an ``allowed`` class whose message satisfies
    ``where``; return ``"ok"`` or ``"raised"``."""
    t = _as_tuple(outcome)
    if t[0] == "ok":
        return "ok"
    names, message = t[1], t[2]
    detail = t[3] if len(t) > 3 else ""
    label = f"{what}: " if what else ""
    bad = [n for n in FORBIDDEN if n in names]
    assert not bad, f"{label}{names[0]} surfaced: {message}\n{detail}"
    assert not ("RuntimeError" in names and "internal error" in message), f"{label}a caught panic: {message}"
    assert any(a in names for a in allowed), f"{label}{names[0]} is not one of {allowed}: {message}\n{detail}"
    if where is not None:
        says = f"{label}the message does not say where ({where.__doc__}): {message!r}\n{detail}"
        assert where(message), says
    return "raised"
