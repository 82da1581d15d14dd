"""Rigidly attached hydrodynamic bodies (api.md, ``links[i].attached``): each one's damping at
its own frame, with its own velocity, moved back to the link.

- Against a hand computation: ``X^T d(X nu)`` with ``X`` written here.
- Against the same body on a revolute joint held still (zero angle, zero rate): the base
  rows of its generalized damping force must be the attached body's.
- Rust against the NumPy reference, with and without a current.
- URDF: a damped child welded by a fixed or locked joint becomes an attached body, exactly,
  and survives ``to_urdf``/``from_urdf``.
"""

from __future__ import annotations

import numpy as np
import pytest

import uvms_osc
from pin_bridge import rpy_matrix as rpy_test
from uvms_osc import reference, urdf

BODY = {"mass": 2.0, "com": [0.0, 0.0, 0.0], "inertia": np.diag([0.1, 0.2, 0.3]).tolist()}
DIAG = {
    "kind": "diagonal",
    "linear": [1.0, 2.0, 3.0, 0.4, 0.5, 0.6],
    "quadratic": [10.0, 20.0, 30.0, 4.0, 5.0, 6.0],
}
SLENDER = {
    "kind": "slender_cylinder",
    "radius": 0.08,
    "length": 0.6,
    "C_d1": 0.2,
    "C_d4": 0.1,
    "C_dC": 1.1,
    "C_dL": 0.05,
    "beta": 0.1,
    "gamma": 0.2,
    "segments": 10,
}
XYZ = [0.9, -0.2, 0.4]
RPY = [0.3, -0.5, 1.1]


def S(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def spec(damping, attached=True):
    base = dict(BODY, name="base", parent=None, joint=None, damping=DIAG)
    if attached:
        base["attached"] = [{"name": "fin", "xyz": XYZ, "rpy": RPY, "damping": damping}]
        return {"links": [base]}
    fin = dict(
        BODY, name="fin", parent="base", joint={"axis": [0, 0, 1], "xyz": XYZ, "rpy": RPY}, damping=damping
    )
    return {"links": [base, fin]}


def _state(rng):
    q = rng.normal(size=4)
    xi = np.concatenate([rng.normal(size=3), q / np.linalg.norm(q)])
    return xi, rng.normal(size=6)


def test_attached_diagonal_is_x_transpose_d_of_x_nu():
    model = reference.Model.from_dict(spec(DIAG))
    R, p = rpy_test(RPY), np.array(XYZ)
    X = np.block([[R.T, -R.T @ S(p)], [np.zeros((3, 3)), R.T]])
    lin, quad = np.array(DIAG["linear"]), np.array(DIAG["quadratic"])
    rng = np.random.default_rng(0)
    for _ in range(5):
        xi, nu = _state(rng)
        v = X @ nu
        expected = lin * nu + quad * np.abs(nu) * nu + X.T @ (lin * v + quad * np.abs(v) * v)
        assert np.allclose(model.damping_forces(xi, nu), expected, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("damping", [DIAG, SLENDER], ids=["diagonal", "slender"])
def test_attached_equals_a_revolute_child_held_still(backend, damping):
    one = backend.from_dict(spec(damping))
    two = backend.from_dict(spec(damping, attached=False))
    rng = np.random.default_rng(1)
    for _ in range(5):
        xi, nu = _state(rng)
        d1 = one.damping_forces(xi, nu)
        d2 = two.damping_forces(np.concatenate([xi, [0.0]]), np.concatenate([nu, [0.0]]))[:6]
        assert np.allclose(d1, d2, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("damping", [DIAG, SLENDER], ids=["diagonal", "slender"])
def test_rust_matches_the_reference_with_attached_bodies(damping):
    s = spec(damping)
    s["links"][0]["attached"].append({"xyz": [-0.3, 0.1, 0.0], "rpy": [0.0, 0.2, 0.0], "damping": DIAG})
    rust, ref = uvms_osc.Model.from_dict(s), reference.Model.from_dict(s)
    rng = np.random.default_rng(2)
    current = np.array([0.3, -0.1, 0.05])
    for _ in range(5):
        xi, nu = _state(rng)
        scale = max(1.0, float(np.max(np.abs(ref.damping_forces(xi, nu)))))
        assert np.max(np.abs(rust.damping_forces(xi, nu) - ref.damping_forces(xi, nu))) < 1e-12 * scale
        b_rust, b_ref = rust.bias_forces(xi, nu, current=current), ref.bias_forces(xi, nu, current=current)
        assert np.max(np.abs(b_rust - b_ref)) < 1e-12 * max(1.0, float(np.max(np.abs(b_ref))))
    # to_dict keeps them (and so pickling does)
    assert len(rust.to_dict()["links"][0]["attached"]) == 2
    assert uvms_osc.Model.from_dict(rust.to_dict()).damping_forces(xi, nu) == pytest.approx(
        rust.damping_forces(xi, nu), rel=0, abs=0
    )


def test_attached_body_errors_name_where(backend):
    s = spec(DIAG)
    s["links"][0]["attached"][0]["damping"] = {"kind": "diagonal", "linear": [-1, 0, 0, 0, 0, 0]}
    with pytest.raises(uvms_osc.ModelError, match=r"links\[0\]\.attached\[0\]\.damping"):
        backend.from_dict(s)
    s = spec(DIAG)
    s["links"][0]["attached"][0]["colour"] = "red"
    with pytest.raises(uvms_osc.ModelError, match=r"attached\[0\]"):
        backend.from_dict(s)


WELD = """<robot name="t">
  <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.2" izz="0.3"/></inertial></link>
  <link name="fin"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.2" izz="0.3"/></inertial></link>
  <joint name="weld" type="{kind}"><parent link="base"/><child link="fin"/>
    <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="0 0 1"/>{limit}</joint>
</robot>"""


@pytest.mark.parametrize("kind", ["fixed", "locked"])
def test_welded_damping_is_exact_and_round_trips(backend, kind, tmp_path):
    text = WELD.format(
        kind="revolute" if kind == "locked" else "fixed",
        xyz=" ".join(map(repr, XYZ)),
        rpy=" ".join(map(repr, RPY)),
        limit='<limit lower="0" upper="0" effort="0" velocity="0"/>' if kind == "locked" else "",
    )
    side = {
        "links": {
            "base": {"damping": {"linear": DIAG["linear"], "quadratic": DIAG["quadratic"]}},
            "fin": {"damping": SLENDER},
        }
    }
    path = tmp_path / "w.urdf"
    path.write_text(text)
    parsed = urdf.read_urdf(path, side)
    assert parsed.spec["links"][0]["attached"][0]["name"] == "fin"
    welded = backend.from_urdf(path, side)
    moving = backend.from_dict(spec(SLENDER, attached=False))
    rng = np.random.default_rng(4)
    xi, nu = _state(rng)
    d_w = welded.damping_forces(xi, nu)
    d_m = moving.damping_forces(np.concatenate([xi, [0.0]]), np.concatenate([nu, [0.0]]))[:6]
    assert np.allclose(d_w, d_m, rtol=1e-12, atol=1e-12)
    welded.to_urdf(tmp_path / "out.urdf", hydrodynamics=tmp_path / "out.hydro.toml")
    back = backend.from_urdf(tmp_path / "out.urdf", hydrodynamics=tmp_path / "out.hydro.toml")
    assert np.allclose(back.damping_forces(xi, nu), d_w, rtol=1e-12, atol=1e-12)
