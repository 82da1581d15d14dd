"""Fuzz targets: model documents (dicts, TOML files, URDF with sidecars or UUV blocks).

Each example starts from a valid document and edits it (``strategies.py``). Both backends
build it in the worker process; each must either build a model that answers and round-trips
through its dict form, or raise ``ModelError`` whose message starts with where the problem
is. The two backends must agree on whether the document is valid.
"""

from __future__ import annotations

from fuzz_oracle import assert_clean, names_doc_path, names_location
from hypothesis import given, note
from strategies import mutated_doc, mutated_study, mutated_toml, mutated_urdf

MODEL_ERROR = ("ModelError",)


def _both(outcome, where, allowed=MODEL_ERROR):
    assert outcome.kind == "ok", f"{outcome.kind.upper()}: {outcome.message}\n{outcome.detail}"
    core, reference = outcome.value
    a = assert_clean(core, allowed, where, "Rust core")
    b = assert_clean(reference, allowed, where, "NumPy reference")
    assert a == b, (
        f"the backends disagree: core {core[0]} {core[1:]}, reference {reference[0]} {reference[1:]}"
    )


def _doc_where(doc):
    """A schema path, or one of the document's own top-level keys (an extra key whose value
    cannot even be converted is named as it is: ``colour: unsupported type``)."""
    keys = [k for k in doc if isinstance(k, str) and k] if isinstance(doc, dict) else []

    def where(message: str) -> bool:
        return names_doc_path(message) or any(message.startswith((f"{k}:", f"{k}[", f"{k}.")) for k in keys)

    where.__doc__ = names_doc_path.__doc__
    return where


@given(doc=mutated_doc())
def test_fuzz_model_dict(worker, doc):
    _both(worker.call("model_dict", doc), _doc_where(doc))


def _toml_where(message: str) -> bool:
    return names_doc_path(message) or names_location(message) and "toml" in message.lower()


@given(data=mutated_toml())
def test_fuzz_model_toml(worker, data):
    note(data.decode("utf-8", "replace"))
    _both(worker.call("model_toml", data), _toml_where)


@given(case=mutated_urdf())
def test_fuzz_model_urdf(worker, case):
    text, sidecar, form = case
    note(text.decode("utf-8", "replace"))
    allowed = ("ModelError", "TypeError")
    if isinstance(sidecar, str) and form == "dict":  # the edit made the sidecar a path
        # open()'s own OSError names the file (no such file, a directory, a name too long:
        # test_urdf_hydro_errors.py); ValueError: a null byte
        allowed += ("OSError", "ValueError")
    _both(worker.call("model_urdf", text, sidecar, form), names_location, allowed)


def _study_where(message: str) -> bool:
    """The message starts with a key path of the study (``tasks[1].frame: ...``), the file
    or "study"."""
    return names_location(message)


@given(case=mutated_study())
def test_fuzz_study_file(worker, case):
    """A study file (issue 16's format): a valid study, or ValueError/TypeError naming the
    key's path (docs/study-file.md)."""
    form, payload = case
    out = worker.call("study_file", form, payload)
    assert_clean(out, ("ValueError", "TypeError"), _study_where, "study file")
