"""The Eelume is written once (``uvms_osc/eelume.py``); its committed output in
``uvms_osc/data/`` (which the Rust tests and benches load) must stay equal to it.

When a test here fails after a change to ``eelume.py``, regenerate the files with
``python -m uvms_osc.eelume --write python/uvms_osc/data``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import uvms_osc
from helpers import assert_same_numbers
from uvms_osc import eelume, reference

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

PARAMS = {"nominal": eelume.NOMINAL, "perturbed": eelume.PERTURBED}


def _read(name: str) -> dict:
    with open(eelume.data_file(name), "rb") as f:
        return tomllib.load(f)


def _drop_none(spec: dict) -> dict:
    """The spec as TOML can hold it: TOML has no null, so the base's ``parent: None`` and
    ``joint: None`` are absent keys (which both backends read as None)."""
    out = dict(spec)
    out["links"] = [{k: v for k, v in link.items() if v is not None} for link in spec["links"]]
    return out


@pytest.mark.parametrize("name", ["nominal", "perturbed"])
def test_committed_model_file_is_eelume_spec(name):
    spec = eelume.spec(PARAMS[name])
    assert spec["links"][0]["parent"] is None and spec["links"][0]["joint"] is None
    # Exact equality: every float parses back to the bits eelume.spec() computed.
    assert _read(name) == _drop_none(spec)


def test_committed_initial_state_file_is_eelume_initial_state():
    xi0, zeta0 = eelume.initial_state()
    doc = _read("initial_state")
    assert set(doc) == {"xi0", "zeta0"}
    assert doc["xi0"] == xi0.tolist() and doc["zeta0"] == zeta0.tolist()
    assert doc["xi0"][7:] == eelume.THETA0.tolist()


def test_write_reproduces_the_committed_files(tmp_path):
    paths = eelume.write(tmp_path / "out")
    assert sorted(p.name for p in paths) == sorted(eelume.DATA_FILES.values())
    for key, fname in eelume.DATA_FILES.items():
        written = (tmp_path / "out" / fname).read_text(encoding="utf-8")
        shipped = eelume.data_file(key).read_text(encoding="utf-8")
        # the same lines up to each value, and the values to a few ulp (any host's SIMD path)
        assert [ln.split("=")[0] for ln in written.splitlines()] == [
            ln.split("=")[0] for ln in shipped.splitlines()
        ], fname
        assert_same_numbers(tomllib.loads(shipped), tomllib.loads(written), fname)


def test_the_write_command(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "uvms_osc.eelume", "--write", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    for fname in eelume.DATA_FILES.values():
        assert (tmp_path / fname).is_file() and fname in proc.stdout
    with open(tmp_path / "eelume_nominal.toml", "rb") as f:
        assert tomllib.load(f) == _drop_none(eelume.spec(eelume.NOMINAL))


def test_the_files_ship_in_the_package():
    package = Path(uvms_osc.__file__).resolve().parent
    for key in eelume.DATA_FILES:
        path = eelume.data_file(key)
        assert path.is_file() and path.parent == package / "data"
    with pytest.raises(KeyError, match="name"):
        eelume.data_file("nope")


def _states(n_joints: int, count: int, seed: int):
    rng = np.random.default_rng(seed)
    xi0, _ = eelume.initial_state()
    yield xi0, np.zeros(6 + n_joints)
    for _ in range(count):
        q = rng.normal(size=4)
        xi = np.concatenate([rng.uniform(-1, 1, 3), q / np.linalg.norm(q), rng.uniform(-1.5, 1.5, n_joints)])
        yield xi, rng.normal(scale=0.5, size=6 + n_joints)


@pytest.mark.parametrize("name", ["nominal", "perturbed"])
@pytest.mark.parametrize(
    "backend, Model",
    [("core", uvms_osc.Model), ("reference", reference.Model)],
    ids=["core", "reference"],
)
def test_model_from_the_file_is_bitwise_eelume_model(name, backend, Model):
    from_file = Model.from_toml(eelume.data_file(name))
    built = eelume.model(PARAMS[name], backend=backend)
    assert from_file.to_dict() == built.to_dict()
    tau = np.linspace(-3.0, 3.0, 14)
    for xi, zeta in _states(8, 4, seed=7):
        assert np.array_equal(from_file.mass_matrix(xi), built.mass_matrix(xi))
        assert np.array_equal(from_file.bias_forces(xi, zeta), built.bias_forces(xi, zeta))
        assert np.array_equal(
            from_file.forward_dynamics(xi, zeta, tau), built.forward_dynamics(xi, zeta, tau)
        )


def test_the_emitter_round_trips_floats_exactly():
    """``to_toml`` writes floats so that a TOML parser reads back the same bits, including
    the awkward ones (0.1 + 0.2, subnormals, huge and tiny magnitudes, -0.0)."""
    rng = np.random.default_rng(3)
    values = [0.1 + 0.2, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, -0.0, 1e22, 1 / 3]
    values += (rng.normal(size=50) * 10.0 ** rng.integers(-300, 300, size=50)).tolist()
    doc = {"x": values, "m": [values[:3], values[3:6]], "t": {"name": 'a "quoted" name', "n": 3, "b": True}}
    back = tomllib.loads(eelume.to_toml(doc))
    assert back == doc
    assert [math.copysign(1.0, v) for v in back["x"]] == [math.copysign(1.0, v) for v in values]
    with pytest.raises(ValueError, match="finite"):
        eelume.to_toml({"x": float("nan")})
