"""The one table of bad model specs, for both backends (api.md, "Errors").

Each entry is ``(id, mutation, exception, path, detail)``: ``mutation(d)`` edits (or
replaces) a deep copy of :func:`valid_spec` and returns it; building the result must raise
``exception`` (``MODEL_ERROR`` stands for the backend's ``ModelError``, a ``ValueError``)
whose message starts with the field ``path``; ``detail``, if not ``None``, is a regular
expression the message must also contain. ``test_errors_model.py`` runs every entry on the
Rust core and on the NumPy reference.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from random_models import random_model_dict

__all__ = ["MODEL_ERROR", "BAD_SPECS", "RUST_GAPS", "valid_spec", "mutated"]

#: Placeholder for the backend's own ``ModelError`` class.
MODEL_ERROR = "ModelError"


def valid_spec() -> dict:
    """A valid chain of 5 links (slender-cylinder damping, a diagonal one on link 2), 2 extra
    frames, 2 thrusters."""
    d = random_model_dict(
        np.random.default_rng(0), 5, tree=False, damping="slender_cylinder", n_frames=2, n_thrusters=2
    )
    d["links"][2]["damping"] = {"kind": "diagonal", "linear": [1.0] * 6, "quadratic": [2.0] * 6}
    return d


def mutated(mutation) -> dict:
    return mutation(copy.deepcopy(valid_spec()))


def _set(path, value):
    def mutate(d):
        obj = d
        for key in path[:-1]:
            obj = obj[key]
        obj[path[-1]] = value
        return d

    return mutate


def _delete(path):
    def mutate(d):
        obj = d
        for key in path[:-1]:
            obj = obj[key]
        del obj[path[-1]]
        return d

    return mutate


def _parent_after_child(d):
    d["links"][2]["parent"] = "link_3"
    return d


def _diag(**kw):
    return {"kind": "diagonal", "linear": [1.0] * 6, "quadratic": [1.0] * 6, **kw}


NOT_SYMMETRIC = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
NOT_PD = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -0.1]]
NOT_TRIANGLE = [[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 1.0]]
E = MODEL_ERROR

BAD_SPECS = [
    # --- the model as a whole
    ("model-not-dict", lambda d: [1, 2, 3], E, "model", None),
    ("model-none", lambda d: None, E, "model", None),
    ("model-empty", lambda d: {}, E, "links", None),
    ("top-unknown-key", _set(["colour"], "red"), E, "model.colour", "unknown field"),
    # found by the fuzzer (tests/python/fuzz): an empty key read "model.: unknown field"; a
    # key that would not read as one path component is quoted
    ("top-empty-key", _set([""], 1.0), E, 'model."": unknown field', None),
    ("link-key-with-space", _set(["links", 1, "a b"], 1.0), E, 'links[1]."a b": unknown field', None),
    ("damping-key-with-dot", _set(["links", 1, "damping", "C.d"], 1.0), E, 'links[1].damping."C.d"', None),
    # a control character (the fuzzer's "\x1f": Python's isspace, not Rust's is_whitespace)
    ("top-key-control-char", _set(["\x1f"], 1.0), E, 'model."', r"^model\.\"\\u\S*\": unknown field"),
    ("link-key-control-char", _set(["links", 1, "a\x00b"], 1.0), E, 'links[1]."a', "unknown field"),
    ("gravity-short", _set(["gravity"], [0.0, 0.0]), E, "gravity", None),
    ("gravity-nan", _set(["gravity"], [0.0, 0.0, math.nan]), E, "gravity", None),
    ("gravity-string", _set(["gravity"], "down"), E, "gravity", None),
    # found by the fuzzer (tests/python/fuzz): the reference converted numeric strings and
    # booleans inside arrays with numpy, the core rejected them
    ("gravity-string-entry", _set(["gravity"], [0.0, "0.0", 9.81]), E, "gravity", "number"),
    ("com-bool-entry", _set(["links", 1, "com"], [0.0, True, 0.0]), E, "links[1].com", "number"),
    ("fluid-density-negative", _set(["fluid_density"], -1.0), E, "fluid_density", None),
    ("fluid-density-nan", _set(["fluid_density"], float("nan")), E, "fluid_density", None),
    ("fluid-density-string", _set(["fluid_density"], "water"), E, "fluid_density", None),
    # --- the list of links
    ("links-empty", _set(["links"], []), E, "links", None),
    ("links-not-list", _set(["links"], "abc"), E, "links", None),
    ("links-missing", lambda d: {"gravity": d["gravity"]}, E, "links", None),
    ("links-deleted", _delete(["links"]), E, "links", "missing"),
    ("link-not-table", _set(["links", 2], 5), E, "links[2]", None),
    ("link-unknown-key", _set(["links", 1, "colour"], "red"), E, "links[1].colour", "unknown field"),
    # --- names and the tree
    ("name-duplicate", _set(["links", 3, "name"], "link_1"), E, "links[3].name", "duplicate"),
    ("name-duplicate-base", _set(["links", 4, "name"], "base"), E, "links[4].name", "duplicate"),
    ("name-not-string", _set(["links", 1, "name"], 3), E, "links[1].name", None),
    ("name-missing", _delete(["links", 1, "name"]), E, "links[1].name", None),
    ("parent-after-child", _parent_after_child, E, "links[2].parent", None),
    ("parent-later-link", _set(["links", 1, "parent"], "link_2"), E, "links[1].parent", "must come before"),
    ("parent-unknown", _set(["links", 3, "parent"], "nope"), E, "links[3].parent", "unknown link 'nope'"),
    ("parent-missing", _set(["links", 3, "parent"], None), E, "links[3].parent", "first link"),
    ("parent-not-string", _set(["links", 3, "parent"], 1), E, "links[3].parent", None),
    ("parent-int-zero", _set(["links", 1, "parent"], 0), E, "links[1].parent", None),
    ("parent-self", _set(["links", 3, "parent"], "link_3"), E, "links[3].parent", None),
    ("base-has-parent", _set(["links", 0, "parent"], "link_1"), E, "links[0].parent", None),
    ("base-has-joint", _set(["links", 0, "joint"], {"axis": [0.0, 0.0, 1.0]}), E, "links[0].joint", None),
    # --- joints
    ("joint-missing", _set(["links", 2, "joint"], None), E, "links[2].joint", "missing"),
    ("joint-not-table", _set(["links", 2, "joint"], [0.0, 0.0, 1.0]), E, "links[2].joint", None),
    (
        "joint-unknown-key",
        _set(["links", 2, "joint", "origin"], [0.0, 1.0, 0.0]),
        E,
        "links[2].joint.origin",
        "unknown field",
    ),
    (
        "joint-kind-key",
        _set(["links", 1, "joint", "kind"], "prismatic"),
        E,
        "links[1].joint.kind",
        "unknown field",
    ),
    ("axis-not-unit", _set(["links", 2, "joint", "axis"], [1.0, 1.0, 0.0]), E, "links[2].joint.axis", "unit"),
    (
        "axis-long",
        _set(["links", 1, "joint", "axis"], [0.0, 0.0, 2.0]),
        E,
        "links[1].joint.axis",
        "unit vector",
    ),
    ("axis-zero", _set(["links", 2, "joint", "axis"], [0.0, 0.0, 0.0]), E, "links[2].joint.axis", None),
    ("axis-short", _set(["links", 1, "joint", "axis"], [0.0, 1.0]), E, "links[1].joint.axis", None),
    ("axis-missing", _delete(["links", 2, "joint", "axis"]), E, "links[2].joint.axis", "missing"),
    ("joint-xyz-short", _set(["links", 2, "joint", "xyz"], [0.0, 1.0]), E, "links[2].joint.xyz", None),
    (
        "joint-xyz-inf",
        _set(["links", 1, "joint", "xyz"], [0.0, math.inf, 0.0]),
        E,
        "links[1].joint.xyz",
        "finite",
    ),
    ("joint-rpy-short", _set(["links", 3, "joint", "rpy"], [0.0, 0.0]), E, "links[3].joint.rpy", None),
    # --- mass properties
    ("mass-negative", _set(["links", 2, "mass"], -1.0), E, "links[2].mass", None),
    ("mass-zero", _set(["links", 0, "mass"], 0.0), E, "links[0].mass", None),
    ("mass-zero-link", _set(["links", 3, "mass"], 0.0), E, "links[3].mass", "must be positive"),
    ("mass-inf", _set(["links", 2, "mass"], float("inf")), E, "links[2].mass", None),
    ("mass-nan", _set(["links", 3, "mass"], math.nan), E, "links[3].mass", "finite"),
    ("mass-string", _set(["links", 1, "mass"], "heavy"), E, "links[1].mass", None),
    ("mass-bool", _set(["links", 1, "mass"], True), E, "links[1].mass", None),
    # found by the fuzzer (tests/python/fuzz): the reference took integers beyond 64 bits
    # (TOML's range, and the core's), the core refused them
    ("mass-int-too-large", _set(["links", 1, "mass"], 2**64), E, "links[1].mass", "out of range"),
    ("gravity-int-too-large", _set(["gravity"], [0, 0, 2**63]), E, "gravity", "out of range"),
    ("mass-list", _set(["links", 1, "mass"], [1.0]), E, "links[1].mass", None),
    ("mass-missing", _delete(["links", 1, "mass"]), E, "links[1].mass", "missing"),
    ("com-short", _set(["links", 1, "com"], [0.0, 0.0]), E, "links[1].com", None),
    ("com-string", _set(["links", 1, "com"], "abc"), E, "links[1].com", None),
    ("com-missing", _delete(["links", 1, "com"]), E, "links[1].com", None),
    (
        "inertia-not-spd",
        _set(["links", 3, "inertia"], [[-1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        E,
        "links[3].inertia",
        None,
    ),
    ("inertia-not-pd", _set(["links", 3, "inertia"], NOT_PD), E, "links[3].inertia", "positive definite"),
    # found by the fuzzer (TOML): a smallest principal moment of -1.1e-37 next to 9e-5, below
    # what an eigenvalue solver resolves; the reference (LAPACK) saw it negative, the core
    # (nalgebra) positive. Both now refuse a moment under 1e-12 of the largest.
    (
        "inertia-moment-below-resolution",
        _set(
            ["links", 1, "inertia"],
            [
                [3.88e-305, 0, -3.1241964493048125e-21],
                [0, 8.9822e-05, 0],
                [-3.1241964493048125e-21, 0, 8.9822e-05],
            ],
        ),
        E,
        "links[1].inertia",
        "positive definite",
    ),
    # found by the fuzzer (TOML): an entry of 1e308 overflowed when the matrix was made
    # symmetric as (A + A^T) / 2; the reference's eigvalsh then raised LinAlgError, the core
    # built a model whose mass matrix was inf. Now (A / 2 + A^T / 2), and checked as usual.
    (
        "inertia-huge-triangle",
        _set(["links", 1, "inertia"], [[0.5, 0, 0], [0, 1e308, 0], [0, 0, 1.2]]),
        E,
        "links[1].inertia",
        "positive definite",  # 0.5 is under 1e-12 of 1e308 (and the triangle fails too)
    ),
    (
        "inertia-huge-singular",
        _set(["links", 1, "inertia"], [[1e308, 1e308, 0], [1e308, 1e308, 0], [0, 0, 1.0]]),
        E,
        "links[1].inertia",
        "positive definite",
    ),
    (
        "added-mass-huge-indefinite",
        _set(
            ["links", 1, "added_mass"],
            [[1.0, 1e308, 0, 0, 0, 0], [1e308, 1.0, 0, 0, 0, 0]] + np.eye(6)[2:].tolist(),
        ),
        E,
        "links[1].added_mass",
        "semi-definite",
    ),
    (
        "inertia-moment-1e-14-of-the-largest",
        _set(["links", 1, "inertia"], [[1e-14, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        E,
        "links[1].inertia",
        "positive definite",
    ),
    (
        "inertia-singular",
        _set(["links", 3, "inertia"], [[0.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        E,
        "links[3].inertia",
        None,
    ),
    (
        "inertia-triangle",
        _set(["links", 3, "inertia"], [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 3.0]]),
        E,
        "links[3].inertia",
        None,
    ),
    (
        "inertia-triangle-thin",
        _set(["links", 3, "inertia"], NOT_TRIANGLE),
        E,
        "links[3].inertia",
        "principal moments",
    ),
    (
        "inertia-asymmetric",
        _set(["links", 3, "inertia"], [[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        E,
        "links[3].inertia",
        None,
    ),
    (
        "inertia-not-symmetric",
        _set(["links", 3, "inertia"], NOT_SYMMETRIC),
        E,
        "links[3].inertia",
        "not symmetric",
    ),
    ("inertia-shape", _set(["links", 1, "inertia"], [[1.0, 0], [0, 1.0]]), E, "links[1].inertia", None),
    (
        "inertia-nan",
        _set(["links", 1, "inertia"], [[float("nan"), 0, 0], [0, 1.0, 0], [0, 0, 1.0]]),
        E,
        "links[1].inertia",
        None,
    ),
    (
        "inertia-strings",
        _set(["links", 3, "inertia"], [["a", 0, 0], [0, 1, 0], [0, 0, 1]]),
        E,
        "links[3].inertia",
        None,
    ),
    ("inertia-missing", _delete(["links", 3, "inertia"]), E, "links[3].inertia", "missing"),
    ("volume-negative", _set(["links", 1, "volume"], -0.1), E, "links[1].volume", None),
    ("cob-nan", _set(["links", 1, "cob"], [0.0, float("nan"), 0.0]), E, "links[1].cob", None),
    ("cob-short", _set(["links", 3, "cob"], [0.0]), E, "links[3].cob", None),
    # --- added mass
    (
        "added-mass-not-psd",
        _set(["links", 4, "added_mass"], (-np.eye(6)).tolist()),
        E,
        "links[4].added_mass",
        None,
    ),
    (
        "added-mass-negative",
        _set(["links", 3, "added_mass"], (-np.eye(6)).tolist()),
        E,
        "links[3].added_mass",
        "not positive semi-definite",
    ),
    (
        "added-mass-asymmetric",
        _set(["links", 4, "added_mass"], (np.eye(6) + np.triu(np.ones((6, 6)), 1)).tolist()),
        E,
        "links[4].added_mass",
        "not symmetric",
    ),
    (
        "added-mass-shape",
        _set(["links", 4, "added_mass"], np.eye(3).tolist()),
        E,
        "links[4].added_mass",
        None,
    ),
    ("added-mass-5x5", _set(["links", 3, "added_mass"], np.eye(5).tolist()), E, "links[3].added_mass", None),
    # --- damping
    (
        "damping-kind-unknown",
        _set(["links", 1, "damping"], {"kind": "foo"}),
        E,
        "links[1].damping.kind",
        None,
    ),
    (
        "damping-kind-viscous",
        _set(["links", 1, "damping", "kind"], "viscous"),
        E,
        "links[1].damping.kind",
        None,
    ),
    ("damping-kind-missing", _set(["links", 1, "damping"], {"radius": 0.1}), E, "links[1].damping", None),
    ("damping-not-table", _set(["links", 1, "damping"], 3.0), E, "links[1].damping", None),
    ("damping-string", _set(["links", 1, "damping"], "strong"), E, "links[1].damping", None),
    (
        "damping-radius-negative",
        _set(["links", 1, "damping", "radius"], -0.1),
        E,
        "links[1].damping.radius",
        None,
    ),
    (
        "damping-radius-zero",
        _set(["links", 1, "damping", "radius"], 0.0),
        E,
        "links[1].damping.radius",
        "must be positive",
    ),
    ("damping-length-zero", _set(["links", 1, "damping", "length"], 0.0), E, "links[1].damping.length", None),
    (
        "damping-length-inf",
        _set(["links", 1, "damping", "length"], math.inf),
        E,
        "links[1].damping.length",
        None,
    ),
    (
        "damping-coefficient-negative",
        _set(["links", 1, "damping", "C_dC"], -0.5),
        E,
        "links[1].damping.C_dC",
        "must be nonnegative",
    ),
    (
        "damping-coefficient-missing",
        _delete(["links", 1, "damping", "C_d1"]),
        E,
        "links[1].damping.C_d1",
        "missing",
    ),
    ("damping-C_dC-missing", _delete(["links", 1, "damping", "C_dC"]), E, "links[1].damping.C_dC", "missing"),
    (
        "damping-segments-zero",
        _set(["links", 1, "damping", "segments"], 0),
        E,
        "links[1].damping.segments",
        None,
    ),
    (
        "damping-segments-float",
        _set(["links", 1, "damping", "segments"], 2.5),
        E,
        "links[1].damping.segments",
        None,
    ),
    (
        "damping-segments-bool",
        _set(["links", 1, "damping", "segments"], True),
        E,
        "links[1].damping.segments",
        None,
    ),
    (
        "damping-unknown-key",
        _set(["links", 1, "damping", "C_x"], 0.5),
        E,
        "links[1].damping.C_x",
        "unknown field",
    ),
    (
        "damping-diagonal-negative",
        _set(["links", 1, "damping"], _diag(linear=[-1.0, 0, 0, 0, 0, 0])),
        E,
        "links[1].damping.linear",
        None,
    ),
    (
        "damping-diagonal-short",
        _set(["links", 1, "damping"], _diag(quadratic=[1.0] * 5)),
        E,
        "links[1].damping.quadratic",
        None,
    ),
    (
        "damping-linear-short",
        _set(["links", 2, "damping", "linear"], [1.0] * 5),
        E,
        "links[2].damping.linear",
        None,
    ),
    (
        "damping-quadratic-negative",
        _set(["links", 2, "damping", "quadratic"], [-1.0] * 6),
        E,
        "links[2].damping.quadratic",
        None,
    ),
    # --- extra frames
    ("frames-not-list", _set(["frames"], 5), E, "frames", None),
    ("frames-string", _set(["frames"], "end_effector"), E, "frames", None),
    # found by the fuzzer (tests/python/fuzz): the reference read a falsy non-list (0.0,
    # False, "") as "no frames" (``spec.get("frames") or []``), the core rejected it
    ("frames-zero", _set(["frames"], 0.0), E, "frames", None),
    ("frames-empty-string", _set(["frames"], ""), E, "frames", None),
    ("thrusters-false", _set(["thrusters"], False), E, "thrusters", None),
    ("thrusters-empty-dict", _set(["thrusters"], {}), E, "thrusters", None),
    ("frame-link-unknown", _set(["frames", 1, "link"], "nope"), E, "frames[1].link", "unknown link"),
    ("frame-link-missing", _delete(["frames", 1, "link"]), E, "frames[1].link", "missing"),
    ("frame-name-duplicate-link", _set(["frames", 0, "name"], "link_2"), E, "frames[0].name", "duplicate"),
    ("frame-name-duplicate-frame", _set(["frames", 1, "name"], "frame_0"), E, "frames[1].name", "duplicate"),
    # the fuzzer's stored "hang" (a frames list grown x40 three times): found at its first repeat
    ("frames-grown-64000", lambda d: {**d, "frames": d["frames"] * 32_000}, E, "frames[2].name", "duplicate"),
    ("frame-rpy-short", _set(["frames", 0, "rpy"], [0.0]), E, "frames[0].rpy", None),
    ("frame-xyz-short", _set(["frames", 0, "xyz"], [1.0]), E, "frames[0].xyz", None),
    # --- thrusters
    ("thruster-link-unknown", _set(["thrusters", 0, "link"], "nope"), E, "thrusters[0].link", "unknown link"),
    (
        "thruster-direction-not-unit",
        _set(["thrusters", 1, "direction"], [0.0, 0.0, 2.0]),
        E,
        "thrusters[1].direction",
        "unit vector",
    ),
    (
        "thruster-direction-diagonal",
        _set(["thrusters", 0, "direction"], [1.0, 1.0, 0.0]),
        E,
        "thrusters[0].direction",
        "unit vector",
    ),
    ("thruster-xyz-short", _set(["thrusters", 1, "xyz"], [0.0, 1.0]), E, "thrusters[1].xyz", None),
    (
        "thruster-direction-missing",
        _delete(["thrusters", 1, "direction"]),
        E,
        "thrusters[1].direction",
        "missing",
    ),
    ("thruster-name-not-string", _set(["thrusters", 1, "name"], 7), E, "thrusters[1].name", None),
    (
        "thruster-unknown-key",
        _set(["thrusters", 1, "power"], 100.0),
        E,
        "thrusters[1].power",
        "unknown field",
    ),
]

#: Entries the Rust core does not reject yet (a bug to fix in rust/spec.rs, not here):
#: id -> what happens.
RUST_GAPS: dict[str, str] = {}
