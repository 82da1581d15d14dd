"""Bad model specs on both backends: every path of the schema check (api.md, "Errors").

A bad spec raises ``ModelError`` (a ``ValueError``) whose message starts with the field
path, e.g. ``links[3].inertia: ...``. The cases are the one table of ``bad_specs.py``; each
runs on the Rust core and on the NumPy reference (the ``backend`` fixture).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import uvms_osc
from bad_specs import BAD_SPECS, MODEL_ERROR, RUST_GAPS, mutated, valid_spec
from helpers import CLEAN, expect
from uvms_osc import _core
from uvms_osc import reference as ref


def model_error(backend):
    """The ``ModelError`` class a backend raises."""
    return uvms_osc.ModelError if backend is uvms_osc.Model else ref.ModelError


def test_the_valid_spec_builds(backend):
    """So that every failure below comes from its mutation."""
    backend.from_dict(valid_spec())


def test_model_error_is_a_value_error():
    assert issubclass(uvms_osc.ModelError, ValueError) and uvms_osc.ModelError is _core.ModelError
    assert issubclass(ref.ModelError, ValueError)


@pytest.mark.parametrize("case", BAD_SPECS, ids=[c[0] for c in BAD_SPECS])
def test_bad_spec_names_the_field_path(request, backend, case):
    id_, mutation, exception, path, detail = case
    if backend is uvms_osc.Model and id_ in RUST_GAPS:
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"Rust core gap: {RUST_GAPS[id_]}"))
    kind = model_error(backend) if exception == MODEL_ERROR else exception
    e = expect(kind, backend.from_dict, mutated(mutation))
    assert str(e).startswith(path), f"message {str(e)!r} should start with {path!r}"
    if detail is not None:
        assert re.search(detail, str(e)), f"message {str(e)!r} should mention {detail!r}"


# ======================================================================================
# The Rust core's conversion of Python objects and TOML files
# ======================================================================================
@pytest.mark.parametrize(
    "value", [object(), 1 + 2j, {1, 2}, b"abc"], ids=["object", "complex", "set", "bytes"]
)
def test_unsupported_python_type_is_a_model_error(value):
    d = valid_spec()
    d["links"][2]["mass"] = value
    e = expect(CLEAN, uvms_osc.Model.from_dict, d)
    assert isinstance(e, uvms_osc.ModelError) and str(e).startswith("links[2].mass")


def test_unsupported_python_type_is_clean():
    """Whatever its class, the error names the field and is no panic."""
    d = valid_spec()
    d["links"][2]["inertia"] = object()
    expect(CLEAN, uvms_osc.Model.from_dict, d, match=r"links\[2\]\.inertia")


def test_from_toml_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("gravity = [0, 0\nlinks = 3\n")
    expect(uvms_osc.ModelError, uvms_osc.Model.from_toml, bad, match="toml")
    bad.write_text("links = 3\n")
    expect(uvms_osc.ModelError, uvms_osc.Model.from_toml, bad, match="^links")
    bad.write_text(
        '[[links]]\nname = "base"\nmass = -1.0\ncom = [0.0, 0.0, 0.0]\n'
        "inertia = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n"
    )
    expect(uvms_osc.ModelError, uvms_osc.Model.from_toml, bad, match=r"^links\[0\]\.mass")
    with pytest.raises(OSError):
        uvms_osc.Model.from_toml(tmp_path / "missing.toml")
    with pytest.raises(OSError):
        uvms_osc.Model.from_toml(tmp_path)  # a directory
    expect(TypeError, uvms_osc.Model.from_toml, 3)


@pytest.mark.parametrize(
    "text",
    [b"gravity = [0, 0\nlinks = 3\n", b"links = [1, 2,\n", b"x = \xff\n", b"gravity = [\xc3]\n"],
    ids=["unclosed", "unclosed-list", "not-utf8", "cut-utf8"],
)
def test_from_toml_unreadable_document_is_a_model_error(tmp_path, backend, text):
    """Found by the fuzzer (tests/python/fuzz): the reference let tomllib's TOMLDecodeError
    and UnicodeDecodeError through, the core raised OSError for a file that is not UTF-8.
    A file that opens but does not parse is a bad model document: ModelError naming "toml"."""
    bad = tmp_path / "bad.toml"
    bad.write_bytes(text)
    e = expect(model_error(backend), backend.from_toml, bad)
    assert str(e).startswith("toml"), str(e)


@pytest.mark.parametrize(
    "path",
    [
        ["gravity"],
        ["fluid_density"],
        ["links", 1, "volume"],
        ["links", 1, "cob"],
        ["links", 2, "joint", "xyz"],
        ["links", 3, "joint", "rpy"],
        ["links", 1, "damping", "segments"],
        ["frames", 0, "xyz"],
        ["thrusters", 1, "xyz"],
    ],
    ids=lambda p: ".".join(map(str, p)),
)
def test_none_is_a_missing_optional_field(backend, path):
    """Found by the fuzzer (tests/python/fuzz): the core read ``"gravity": None`` as missing
    (its default), as TOML has no null, while the reference raised. Both now agree: None in
    an optional field is its default."""
    missing, none = valid_spec(), valid_spec()
    obj_m, obj_n = missing, none
    for key in path[:-1]:
        obj_m, obj_n = obj_m[key], obj_n[key]
    del obj_m[path[-1]]
    obj_n[path[-1]] = None
    assert backend.from_dict(none).to_dict() == backend.from_dict(missing).to_dict()


@pytest.mark.parametrize("key", ["linear", "quadratic"])
def test_a_missing_diagonal_coefficient_list_is_zeros(backend, key):
    """Found by the fuzzer: the core read a diagonal damping without ``linear`` as zeros while
    the reference called it missing. Both now read it as zeros (api.md), and the damping force
    is that of the explicit zeros."""
    missing, zeros = valid_spec(), valid_spec()
    damping = missing["links"][2]["damping"]
    assert damping["kind"] == "diagonal" and any(v != 0 for v in damping[key])
    del damping[key]
    zeros["links"][2]["damping"][key] = [0.0] * 6
    a, b = backend.from_dict(missing), backend.from_dict(zeros)
    assert a.to_dict() == b.to_dict()
    rng = np.random.default_rng(3)
    xi = np.r_[rng.normal(size=3), 1.0, 0.0, 0.0, 0.0, rng.normal(size=a.nq - 7)]
    zeta = rng.normal(size=a.nv)
    assert np.array_equal(a.damping_forces(xi, zeta), b.damping_forces(xi, zeta))


# ======================================================================================
# The reference fills in the optional fields
# ======================================================================================
def test_optional_fields_have_defaults():
    d = {
        "links": [
            {"name": "base", "mass": 1.0, "com": [0, 0, 0], "inertia": np.eye(3).tolist()},
            {
                "name": "arm",
                "parent": "base",
                "joint": {"axis": [0, 0, 1]},
                "mass": 1.0,
                "com": [0, 0, 0],
                "inertia": np.eye(3).tolist(),
            },
        ]
    }
    model = ref.Model.from_dict(d)
    out = model.to_dict()
    assert out["gravity"] == [0.0, 0.0, 9.81] and out["fluid_density"] == 1000.0
    assert out["links"][1]["joint"] == {"axis": [0.0, 0.0, 1.0], "xyz": [0.0] * 3, "rpy": [0.0] * 3}
    assert out["links"][0]["volume"] == 0.0 and out["links"][0]["added_mass"] == np.zeros((6, 6)).tolist()
    assert "damping" not in out["links"][0]
    assert out["frames"] == [] and out["thrusters"] == []
    assert model.thruster_matrix(np.r_[0, 0, 0, 1, 0, 0, 0, 0.3]).shape == (7, 0)
