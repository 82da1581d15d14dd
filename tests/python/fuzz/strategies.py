"""Hypothesis strategies of the fuzz targets: valid documents, then mutated.

- :func:`mutated_doc`: a valid model dict or sidecar (the shipped Eelume and BlueROV2-Alpha
  specs, ``examples/three_link_vehicle.toml``, the error table's ``valid_spec``, random
  models of ``random_models.py``), then 1-3 edits anywhere in the tree: a wrong type, NaN
  or inf, a negative or huge number, a non-SPD or asymmetric matrix, a missing or extra key,
  a duplicated, swapped or renamed entry (duplicate names, parents after children, cycles),
  a list grown many times over (to at most ``MAX_GROWN`` entries), unicode.
- :func:`mutated_toml`: TOML text of such documents, edited as text: numbers swapped for
  ``nan``/``inf``/strings, keys renamed, lines dropped or repeated, bytes that are not UTF-8.
- :func:`mutated_urdf`: URDF text (the BlueROV2-Alpha with its sidecar, a UUV Simulator
  block, random models written by ``urdf_string``), edited as XML: attributes and texts set
  to bad numbers, elements dropped or duplicated, joint types changed, parents and children
  relinked (loops, two roots), plus a mutated sidecar.
- :func:`argument`: a value for an array argument: the valid one, the same values in
  another layout or dtype (still valid), or a wrong shape, dtype, type or value.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import os
import re
import sys
import xml.etree.ElementTree as ET

import numpy as np
from fuzz_worker import Opaque, Strided, Transposed
from hypothesis import strategies as st

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..")


# ======================================================================================
# the valid documents
# ======================================================================================
def _plain(x):
    """Numpy arrays and scalars as lists and floats (so the documents pickle and print)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    return x


@functools.cache
def shipped_docs() -> dict[str, dict]:
    from bad_specs import valid_spec
    from uvms_osc import eelume
    from uvms_osc.vehicles import bluerov2_alpha

    with open(os.path.join(ROOT, "examples", "three_link_vehicle.toml"), "rb") as fh:
        three = tomllib.load(fh)
    return {
        "valid_spec": _plain(valid_spec()),
        "eelume": _plain(eelume.spec()),
        "eelume_perturbed": _plain(eelume.spec(eelume.PERTURBED)),
        "bluerov2_alpha": _plain(bluerov2_alpha.spec()),
        "three_link": _plain(three),
    }


@st.composite
def valid_doc(draw):
    """A valid model dict: a shipped one or a random one (1-12 links, tree or chain)."""
    from random_models import random_model_dict

    docs = shipped_docs()
    name = draw(st.sampled_from([*docs, "random"]))
    if name != "random":
        return docs[name]  # mutated() copies it
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(1, 12))
    tree = draw(st.booleans())
    return random_model_dict(
        np.random.default_rng(seed),
        n,
        tree=tree,
        n_frames=draw(st.integers(0, 3)),
        n_thrusters=draw(st.integers(0, 4)),
    )


# ======================================================================================
# bad values
# ======================================================================================
NAN, INF = math.nan, math.inf
SPECIAL_NUMBERS = [
    NAN,
    INF,
    -INF,
    -1.0,
    0.0,
    -0.0,
    1e308,
    -1e308,
    5e-324,
    1e-300,
    1e30,
    2**63,
    2**64,
    -(2**63) - 1,
]
SPECIAL_STRINGS = ["", "abc", "nan", "inf", "1.0", "base", "ünïcødé", "\x00", "🐟🐟", "a" * 1000, "links[0]"]

scalars = st.one_of(
    st.sampled_from(SPECIAL_NUMBERS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**70), 2**70),
    st.sampled_from(SPECIAL_STRINGS),
    st.text(max_size=12),
    st.sampled_from([None, True, False, [], {}, Opaque()]),
)


def _matrix(n):
    return st.lists(st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n), min_size=n, max_size=n)


bad_values = st.one_of(
    scalars,
    st.lists(scalars, max_size=8),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=8),
    _matrix(3),
    _matrix(6),
    st.dictionaries(st.text(max_size=6), scalars, max_size=3),
)


# ======================================================================================
# tree mutations
# ======================================================================================
def _paths(doc, prefix=()):
    """Every (path, node) of a document, the root first."""
    out = [(prefix, doc)]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*prefix, i))
    return out


def _copy(x):
    """A deep copy of a document of dicts and lists (the leaves are immutable); much faster
    than ``copy.deepcopy``, which dominated the time per example."""
    if isinstance(x, dict):
        return {k: _copy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_copy(v) for v in x]
    return x


@st.composite
def _node(draw, doc):
    """A random ``(path, node)`` of ``doc`` by descent from the root: at each level stop
    with probability 1/8, else go into a random child (O(depth) draws, not O(size))."""
    path, node = (), doc
    while True:
        if isinstance(node, dict):
            kids = list(node.items())
        elif isinstance(node, list):
            kids = list(enumerate(node))
        else:
            kids = []
        if not kids or draw(st.integers(0, 7)) == 0:
            return path, node
        key, node = kids[draw(st.integers(0, len(kids) - 1))]
        path = (*path, key)


def _get(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _set(doc, path, value):
    if not path:
        return value
    _get(doc, path[:-1])[path[-1]] = value
    return doc


def _is_number(x):
    return isinstance(x, int | float) and not isinstance(x, bool)


def _is_matrix(x):
    return (
        isinstance(x, list)
        and len(x) in (3, 6)
        and all(isinstance(r, list) and len(r) == len(x) and all(_is_number(v) for v in r) for r in x)
    )


def _strings(doc):
    return sorted({v for _, v in _paths(doc) if isinstance(v, str)})


#: The longest list a "grow" edit makes. Without a cap, three x40 edits of one list made
#: 64,000 times as many entries (512,000 thrusters): both backends build that in time
#: proportional to its size (about 40 us an entry for the reference), so such an example
#: took over a minute and the worker's hang check fired on a cost that is only linear.
#: 1,000 entries is still far beyond any real vehicle (``test_model_properties.py`` checks
#: a model of 2,000 thrusters by hand).
MAX_GROWN = 1000


@st.composite
def mutation(draw, doc):
    """One edit of ``doc`` (in place where possible); returns the new document."""
    path, node = draw(_node(doc))
    ops = ["replace"]
    if path:
        ops.append("delete")
    if isinstance(node, dict):
        ops.append("extra")
    if _is_number(node):
        ops += ["number", "number"]
    if _is_matrix(node):
        ops += ["matrix", "matrix"]
    if isinstance(node, list) and node:
        ops += ["duplicate", "swap", "truncate"]
        if 2 * len(node) <= MAX_GROWN:
            ops.append("grow")
    if isinstance(node, str):
        ops += ["rename", "rename"]
    op = draw(st.sampled_from(ops))
    if op == "replace":
        # a copy: the strategies' own [] and {} must not be edited by a later mutation
        # (that was external state, and hypothesis said FlakyStrategyDefinition)
        return _set(doc, path, _copy(draw(bad_values)))
    if op == "delete":
        parent = _get(doc, path[:-1])
        del parent[path[-1]]
        return doc
    if op == "extra":
        key = draw(
            st.one_of(st.sampled_from(["colour", "mass", "name", "links", "ü", ""]), st.text(max_size=8))
        )
        node[key] = _copy(draw(bad_values))
        return doc
    if op == "number":
        how = draw(st.sampled_from(["negate", "huge", "tiny", "nan", "inf", "int", "str", "bool"]))
        value = {
            "negate": -node if node else -1.0,
            "huge": node * 1e300 if node else 1e300,
            "tiny": node * 1e-300,
            "nan": NAN,
            "inf": draw(st.sampled_from([INF, -INF])),
            "int": int(node) if math.isfinite(node) else 0,
            "str": str(node),
            "bool": bool(node),
        }[how]
        return _set(doc, path, value)
    if op == "matrix":
        a = np.array(node, dtype=float)
        n = len(a)
        how = draw(st.sampled_from(["not_pd", "asymmetric", "singular", "triangle", "wrong_size", "nan"]))
        i = draw(st.integers(0, n - 1))
        if how == "not_pd":
            a[i, i] = -abs(a[i, i]) - 1.0
        elif how == "asymmetric":
            j = (i + 1) % n
            a[i, j] += 1.0 + abs(a[i, j])
        elif how == "singular":
            a[i, :] = 0.0
            a[:, i] = 0.0
        elif how == "triangle":
            a = np.diag([1.0] * (n - 1) + [3.0 * n])
        elif how == "wrong_size":
            m = draw(st.sampled_from([2, 4, 5, 7]))
            a = np.eye(m)
        else:
            a[i, i] = NAN
        return _set(doc, path, a.tolist())
    if op == "duplicate":
        i = draw(st.integers(0, len(node) - 1))
        node.insert(draw(st.integers(0, len(node))), _copy(node[i]))
        return doc
    if op == "swap":
        i, j = draw(st.integers(0, len(node) - 1)), draw(st.integers(0, len(node) - 1))
        node[i], node[j] = node[j], node[i]
        return doc
    if op == "grow":
        k = draw(st.sampled_from([k for k in (2, 3, 10, 40) if k * len(node) <= MAX_GROWN]))
        return _set(doc, path, [_copy(v) for _ in range(k) for v in node])
    if op == "truncate":
        return _set(doc, path, node[: draw(st.integers(0, len(node) - 1))])
    # rename: another string of the document (cycles, self-parents, duplicates) or a new one
    other = draw(
        st.one_of(st.sampled_from(_strings(doc)), st.sampled_from(SPECIAL_STRINGS), st.text(max_size=8))
    )
    return _set(doc, path, other)


@st.composite
def mutated(draw, base, max_edits=3):
    doc = _copy(base)
    for _ in range(draw(st.integers(1, max_edits))):
        doc = draw(mutation(doc))
    return doc


@st.composite
def mutated_doc(draw):
    """A valid model dict with 1-3 edits, or (rarely) unedited."""
    doc = draw(valid_doc())
    if draw(st.integers(0, 19)) == 0:
        return doc
    return draw(mutated(doc))


# ======================================================================================
# TOML text
# ======================================================================================
TOKENS = [
    "nan",
    "inf",
    "-inf",
    "+nan",
    "-1.0",
    "0",
    "1e999",
    '"x"',
    "true",
    "[]",
    "{}",
    "1_0",
    "0x10",
    "1e308",
    "ü",
]
NUMBER = re.compile(r"(?<![\w.])-?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w.])")
KEY = re.compile(r"^(\s*)([A-Za-z_][\w]*)(\s*=)", re.M)


@st.composite
def edit_text(draw, text: str) -> bytes:
    """1-3 textual edits of ``text``; the result as bytes (it may not be UTF-8)."""
    for _ in range(draw(st.integers(1, 3))):
        op = draw(
            st.sampled_from(["number", "number", "key", "drop_line", "repeat_line", "insert", "cut", "bytes"])
        )
        if op == "number" and NUMBER.search(text):
            spans = [m.span() for m in NUMBER.finditer(text)]
            a, b = draw(st.sampled_from(spans))
            text = text[:a] + draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=4))) + text[b:]
        elif op == "key" and KEY.search(text):
            spans = [m.span(2) for m in KEY.finditer(text)]
            a, b = draw(st.sampled_from(spans))
            text = (
                text[:a]
                + draw(st.sampled_from(["name", "mass", "parent", "links", "colour", "ünï", "kind"]))
                + text[b:]
            )
        elif op in ("drop_line", "repeat_line"):
            lines = text.split("\n")
            i = draw(st.integers(0, len(lines) - 1))
            lines[i : i + 1] = [] if op == "drop_line" else [lines[i], lines[i]]
            text = "\n".join(lines)
        elif op == "insert":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.text(max_size=8)) + text[i:]
        elif op == "cut":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + text[i + draw(st.integers(1, 50)) :]
        elif op == "bytes":
            i = draw(st.integers(0, len(text)))
            return (
                text[:i].encode("utf-8", "surrogatepass")
                + draw(st.sampled_from([b"\xff", b"\xc3", b"\x00", b"\xed\xa0\x80"]))
                + text[i:].encode("utf-8", "surrogatepass")
            )
    return text.encode("utf-8", "surrogatepass")


def toml_text(doc: dict) -> str:
    """Any document TOML can hold (nan and inf included), one top-level key per line, every
    table inline; None-valued keys are left out (TOML has no null)."""

    def value(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, int):
            return str(x)
        if isinstance(x, float):
            return "nan" if math.isnan(x) else "inf" if x == INF else "-inf" if x == -INF else repr(x)
        if isinstance(x, str):
            return json.dumps(x)
        if isinstance(x, list):
            return "[" + ", ".join(value(v) for v in x if v is not None) + "]"
        if isinstance(x, dict):
            return (
                "{" + ", ".join(f"{json.dumps(k)} = {value(v)}" for k, v in x.items() if v is not None) + "}"
            )
        raise TypeError(f"TOML cannot hold {type(x).__name__}")

    return "\n".join(f"{json.dumps(k)} = {value(v)}" for k, v in doc.items() if v is not None) + "\n"


@functools.cache
def shipped_toml() -> dict[str, str]:
    from uvms_osc import eelume

    def read(*parts):
        with open(os.path.join(ROOT, *parts), encoding="utf-8") as fh:
            return fh.read()

    return {
        "eelume_nominal": read("python", "uvms_osc", "data", "eelume_nominal.toml"),
        "three_link": read("examples", "three_link_vehicle.toml"),
        "valid_spec": eelume.to_toml(eelume._without_none(shipped_docs()["valid_spec"])),
    }


@st.composite
def mutated_toml(draw) -> bytes:
    """TOML of a valid document, then edited as text; or the TOML of a mutated document."""
    if draw(st.booleans()):
        return draw(edit_text(draw(st.sampled_from(sorted(shipped_toml().values())))))
    doc = draw(mutated_doc())
    try:
        return toml_text(doc).encode("utf-8", "surrogatepass")
    except (TypeError, AttributeError):  # a value TOML cannot hold (None, an object): edit the text instead
        return draw(edit_text(shipped_toml()["valid_spec"]))


# ======================================================================================
# URDF text and sidecars
# ======================================================================================
@functools.cache
def shipped_urdf() -> dict[str, tuple[str, dict | None]]:
    from test_urdf_hydro_errors import uuv_urdf
    from uvms_osc import urdf
    from uvms_osc.vehicles import bluerov2_alpha

    with open(bluerov2_alpha.urdf_path(), encoding="utf-8") as fh:
        blue = fh.read()
    with open(bluerov2_alpha.hydrodynamics_path(), "rb") as fh:
        blue_hydro = tomllib.load(fh)
    three = shipped_docs()["three_link"]
    return {
        "bluerov2_alpha": (blue, blue_hydro),
        "uuv": (uuv_urdf(), None),
        "three_link": (urdf.urdf_string(three), tomllib.loads(urdf.sidecar_string(three))),
    }


ATTR_VALUES = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e999",
    "",
    "1 2",
    "1 2 3 4",
    "abc",
    "ü",
    "0 0 0",
    "1 0 0",
    "-5 0 0",
]
JOINT_TYPES = ["revolute", "continuous", "fixed", "prismatic", "floating", "planar", "bogus", ""]


@st.composite
def edit_xml(draw, text: str) -> bytes:
    root = ET.fromstring(text)
    for _ in range(draw(st.integers(1, 3))):
        parents = {c: p for p in root.iter() for c in p}
        elems = list(root.iter())
        names = sorted({e.get("name") for e in elems if e.get("name")} | {"nope", ""})
        elem = draw(st.sampled_from(elems))
        op = draw(
            st.sampled_from(
                ["attr", "attr", "drop_attr", "drop", "duplicate", "text", "type", "link", "rename"]
            )
        )
        if op == "attr" and elem.attrib:
            key = draw(st.sampled_from(sorted(elem.attrib)))
            elem.set(key, draw(st.one_of(st.sampled_from(ATTR_VALUES), st.text(max_size=6))))
        elif op == "drop_attr" and elem.attrib:
            del elem.attrib[draw(st.sampled_from(sorted(elem.attrib)))]
        elif op == "drop" and elem in parents:
            parents[elem].remove(elem)
        elif op == "duplicate" and elem in parents:
            parents[elem].append(copy.deepcopy(elem))
        elif op == "text":
            elem.text = draw(st.one_of(st.sampled_from(ATTR_VALUES), st.text(max_size=12)))
        elif op == "type":
            joints = root.findall("joint")
            if joints:
                draw(st.sampled_from(joints)).set("type", draw(st.sampled_from(JOINT_TYPES)))
        elif op == "link":
            ends = [e for j in root.findall("joint") for e in j if e.tag in ("parent", "child")]
            if ends:
                draw(st.sampled_from(ends)).set("link", draw(st.sampled_from(names)))
        elif op == "rename":
            named = [e for e in elems if e.get("name")]
            if named:
                draw(st.sampled_from(named)).set("name", draw(st.sampled_from(names + ["ünï", "a b"])))
    out = ET.tostring(root, encoding="unicode")
    if draw(st.integers(0, 9)) == 0:
        return draw(edit_text(out))
    return out.encode("utf-8", "surrogatepass")


@st.composite
def mutated_urdf(draw):
    """``(urdf bytes, sidecar, form)``: ``form`` is "dict" (the sidecar as a dict), "file"
    (its TOML text, bytes) or "none"."""
    name = draw(st.sampled_from(sorted(shipped_urdf())))
    text, hydro = shipped_urdf()[name]
    what = draw(st.sampled_from(["urdf", "sidecar", "both"]))
    urdf_bytes = draw(edit_xml(text)) if what != "sidecar" or hydro is None else text.encode()
    if hydro is None:
        return urdf_bytes, None, "none"
    side = draw(mutated(hydro)) if what != "urdf" else _copy(hydro)
    if draw(st.booleans()):
        try:
            return urdf_bytes, toml_text(side).encode("utf-8", "surrogatepass"), "file"
        except (TypeError, AttributeError):
            pass
    return urdf_bytes, side, "dict"


# ======================================================================================
# arguments of the public entries
# ======================================================================================
def argument(good, kind: str = "vector"):
    """``(value, changed)`` for an argument whose valid value is ``good``: ``changed`` is
    False for the same numbers in another layout or container (the call must then
    succeed), True for a wrong shape, dtype, type or value."""
    good = np.asarray(good, dtype=float)
    n = good.shape[0] if good.ndim else 0
    same = st.sampled_from(["array", "list", "tuple", "strided", "float32", "fortran", "readonly"]).map(
        lambda how: (_same(good, how), False)
    )
    changed = st.one_of(
        st.integers(0, 3 * n + 3)
        .filter(lambda m: m != n)
        .map(lambda m: (np.resize(good, (m,) + good.shape[1:]), True)),
        st.sampled_from(
            ["0-d", "empty", "row", "column", "huge", "int", "bool", "complex", "object", "str"]
        ).map(lambda how: (_changed(good, how), True)),
        st.tuples(st.integers(0, max(good.size - 1, 0)), st.sampled_from(SPECIAL_NUMBERS[:3] + [1e308])).map(
            lambda iv: (_poke(good, *iv), True)
        ),
        scalars.map(lambda v: (v, True)),
        st.lists(scalars, min_size=max(n, 1), max_size=max(n, 1)).map(lambda v: (v, True)),
    )
    return st.one_of(same, same, changed)


def _same(good, how):
    if how == "list":
        return good.tolist()
    if how == "tuple":
        return tuple(good.tolist()) if good.ndim == 1 else tuple(map(tuple, good.tolist()))
    if how == "strided":
        return Strided(good, 3)
    if how == "float32":
        # float32 rounding of a valid value stays valid (a unit quaternion stays nonzero)
        return good.astype(np.float32)
    if how == "fortran":
        return Transposed(good)
    if how == "readonly":
        a = good.copy()
        a.flags.writeable = False
        return a
    return good.copy()


def _changed(good, how):
    if how == "0-d":
        return np.float64(good.flat[0] if good.size else 1.0)
    if how == "empty":
        return np.empty((0,) + good.shape[1:])
    if how == "row":
        return good[None]
    if how == "column":
        return good[..., None]
    if how == "huge":
        return np.ones(100_000)
    if how == "int":
        return np.round(good).astype(np.int64)
    if how == "bool":
        return good != 0
    if how == "complex":
        return good.astype(complex)
    if how == "object":
        return np.array([Opaque()] * max(len(good), 1), dtype=object)
    return good.astype(str)


def _poke(good, i, v):
    a = good.copy()
    if a.size:
        a.flat[i] = v
    return a


# ======================================================================================
# study files (uvms_osc.studies)
# ======================================================================================
@functools.cache
def shipped_studies() -> dict[str, tuple[str, dict]]:
    """The shipped study files: name -> (text, parsed)."""
    from uvms_osc import studies

    out = {}
    for name in ("eelume", "bluerov2_alpha"):
        with open(studies.shipped(name), encoding="utf-8") as fh:
            text = fh.read()
        out[name] = (text, tomllib.loads(text))
    return out


@st.composite
def mutated_study(draw):
    """``(form, payload)``: ``("dict", a mutated parsed study)`` for ``StudySpec.from_dict``,
    or ``("toml", bytes)`` for ``studies.load`` of a file: the shipped text edited as text, or
    the TOML of a mutated study."""
    name = draw(st.sampled_from(sorted(shipped_studies())))
    text, parsed = shipped_studies()[name]
    form = draw(st.sampled_from(["dict", "toml", "text"]))
    if form == "text":
        return "toml", draw(edit_text(text))
    doc = draw(mutated(parsed))
    if form == "dict":
        return "dict", doc
    try:
        return "toml", toml_text(doc).encode("utf-8", "surrogatepass")
    except (TypeError, AttributeError):
        return "dict", doc
