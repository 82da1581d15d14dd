"""The Rust core (``uvms_osc._core.Model``) against the NumPy reference
(``uvms_osc.reference.Model``): every api.md method, on random models and on the Eelume.

The two are written differently (recursive algorithms in Rust, per-link body Jacobians in
the reference), so agreement to 1e-10 is a real check of both. Quantities of order 1..100
are compared absolutely at 1e-10; larger ones relative to their magnitude (the scale is
``max(1, max|ref| / 100)``).
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest

from helpers import assert_close
from random_models import random_model_dict, random_state
from uvms_osc import _core, eelume
from uvms_osc import reference as ref

TOL = 1e-10
INTEGRATORS = ("euler", "rk4", "euler_exp", "implicit", "rosenbrock2")


#: The one assert_close, at the parity scale: absolute up to magnitude 100, then relative.
close = functools.partial(assert_close, tol=TOL, unit=100.0)


def assert_same_attitude(q_ours, q_ref, tol=TOL, what=""):
    q_ours, q_ref = np.asarray(q_ours), np.asarray(q_ref)
    assert q_ours.shape == (4,)
    assert abs(np.linalg.norm(q_ours) - 1.0) < 1e-12, f"{what}: not a unit quaternion"
    err = min(np.max(np.abs(q_ours - q_ref)), np.max(np.abs(q_ours + q_ref)))
    assert err <= tol, f"{what}: quaternions differ by {err:.3e} (up to sign)"


# --------------------------------------------------------------------------------------
# the models
# --------------------------------------------------------------------------------------
# (id, n_links, random_model_dict keyword arguments)
RANDOM_CASES = [
    ("base-only", 1, dict(damping="diagonal")),
    ("chain2-slender", 2, dict(tree=False, damping="slender_cylinder")),
    ("chain4-diag", 4, dict(tree=False, damping="diagonal")),
    ("tree5-mixed", 5, dict(damping="mixed")),
    ("tree6-rigid", 6, dict(added_mass=False, damping="none", buoyancy=False)),
    ("tree6-noadded", 6, dict(added_mass=False, damping="slender_cylinder")),
    ("tree7-nobuoy", 7, dict(buoyancy=False, damping="mixed", n_frames=3)),
    ("dfs8-mixed", 8, dict(dfs=True, damping="mixed")),
    ("tree9-diag", 9, dict(damping="diagonal", n_thrusters=0)),
    ("chain10-slender", 10, dict(tree=False, damping="slender_cylinder", n_frames=1)),
    ("tree10-mixed", 10, dict(damping="mixed", n_thrusters=5)),
    ("tree12-zero-g", 12, dict(damping="mixed", gravity=(0.0, 0.0, 0.0), fluid_density=500.0)),
]
N_STATES = 3


def random_case(seed, n_links, kwargs):
    rng = np.random.default_rng(4242 + seed)
    d = random_model_dict(rng, n_links, **kwargs)
    states = [random_state(rng, n_links - 1, speed=1.0) for _ in range(N_STATES)]
    taus = [rng.normal(size=n_links + 5) * 10.0 for _ in range(N_STATES)]
    return d, states, taus


def eelume_case(params, seed):
    rng = np.random.default_rng(seed)
    d = eelume.spec(params)
    xi0, zeta0 = eelume.initial_state()
    states = [(xi0, zeta0 + 0.3 * rng.normal(size=14))]
    for _ in range(N_STATES - 1):
        xi, zeta = random_state(rng, 8, speed=0.5)
        xi[7:] = eelume.THETA0 + 0.4 * rng.normal(size=8)
        states.append((xi, zeta))
    taus = [rng.normal(size=14) * 20.0 for _ in range(N_STATES)]
    return d, states, taus


CASE_IDS = [c[0] for c in RANDOM_CASES] + ["eelume-nominal", "eelume-perturbed"]


@pytest.fixture(scope="module", params=CASE_IDS)
def case(request):
    name = request.param
    if name == "eelume-nominal":
        d, states, taus = eelume_case(eelume.NOMINAL, 7)
    elif name == "eelume-perturbed":
        d, states, taus = eelume_case(eelume.PERTURBED, 8)
    else:
        seed = CASE_IDS.index(name)
        _, n_links, kwargs = RANDOM_CASES[seed]
        d, states, taus = random_case(seed, n_links, kwargs)
    return _core.Model.from_dict(d), ref.Model.from_dict(d), d, states, taus


# --------------------------------------------------------------------------------------
# attributes
# --------------------------------------------------------------------------------------
def test_attributes(case):
    ours, theirs, d, _, _ = case
    n = len(d["links"]) - 1
    assert ours.n_joints == theirs.n_joints == n
    assert ours.nq == theirs.nq == 7 + n
    assert ours.nv == theirs.nv == 6 + n
    assert list(ours.link_names) == theirs.link_names == [link["name"] for link in d["links"]]
    assert list(ours.frame_names) == theirs.frame_names
    assert list(ours.frame_names) == theirs.link_names + [f["name"] for f in d.get("frames", [])]
    assert ours.n_thrusters == theirs.n_thrusters == len(d.get("thrusters", []))
    assert isinstance(ours.n_joints, int) and isinstance(ours.nv, int)


# --------------------------------------------------------------------------------------
# dynamics
# --------------------------------------------------------------------------------------
def test_mass_matrix(case):
    ours, theirs, _, states, _ = case
    for xi, _ in states:
        M = ours.mass_matrix(xi)
        assert M.shape == (ours.nv, ours.nv) and M.dtype == np.float64
        close(M, theirs.mass_matrix(xi), what="M")
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * max(1.0, np.abs(M).max()))


@pytest.mark.parametrize("method", ["coriolis_forces", "damping_forces", "bias_forces", "configuration_rate"])
def test_velocity_terms(case, method):
    ours, theirs, _, states, _ = case
    for xi, zeta in states:
        got = getattr(ours, method)(xi, zeta)
        want = getattr(theirs, method)(xi, zeta)
        assert got.dtype == np.float64
        close(got, want, what=method)


def test_restoring_forces(case):
    ours, theirs, _, states, _ = case
    for xi, _ in states:
        close(ours.restoring_forces(xi), theirs.restoring_forces(xi), what="g")


def test_forward_and_inverse_dynamics(case):
    ours, theirs, _, states, taus = case
    for (xi, zeta), tau in zip(states, taus):
        zd = ours.forward_dynamics(xi, zeta, tau)
        close(zd, theirs.forward_dynamics(xi, zeta, tau), what="forward_dynamics")
        close(
            ours.inverse_dynamics(xi, zeta, tau),
            theirs.inverse_dynamics(xi, zeta, tau),
            what="inverse_dynamics",
        )
        # the two are inverses of each other
        close(ours.inverse_dynamics(xi, zeta, zd), tau, tol=1e-10, what="ID(FD(tau))")


def test_kinetic_energy(case):
    ours, theirs, _, states, _ = case
    for xi, zeta in states:
        T = ours.kinetic_energy(xi, zeta)
        assert isinstance(T, float)
        close(T, theirs.kinetic_energy(xi, zeta), what="kinetic_energy")


def test_thruster_matrix(case):
    ours, theirs, _, states, _ = case
    for xi, _ in states:
        B = ours.thruster_matrix(xi)
        assert B.shape == (ours.nv, ours.n_thrusters)
        close(B, theirs.thruster_matrix(xi), what="B")


# --------------------------------------------------------------------------------------
# frames
# --------------------------------------------------------------------------------------
def test_frame_pose(case):
    ours, theirs, _, states, _ = case
    for xi, _ in states:
        for f in theirs.frame_names:
            p, q = ours.frame_pose(xi, f)
            p_ref, q_ref = theirs.frame_pose(xi, f)
            assert p.shape == (3,)
            close(p, p_ref, what=f"frame_pose({f}).p")
            assert_same_attitude(q, q_ref, what=f"frame_pose({f}).q")


def test_frame_jacobian(case):
    ours, theirs, _, states, _ = case
    for xi, _ in states:
        for f in theirs.frame_names:
            J = ours.frame_jacobian(xi, f)
            assert J.shape == (6, ours.nv)
            close(J, theirs.frame_jacobian(xi, f), what=f"frame_jacobian({f})")


def test_frame_bias_acceleration(case):
    ours, theirs, _, states, _ = case
    for xi, zeta in states:
        for f in theirs.frame_names:
            a = ours.frame_bias_acceleration(xi, zeta, f)
            assert a.shape == (6,)
            close(a, theirs.frame_bias_acceleration(xi, zeta, f), what=f"frame_bias_acceleration({f})")


def test_non_unit_quaternion_is_normalized_like_the_reference(case):
    """Both backends evaluate every function of ``xi`` at ``q / |q|``."""
    ours, theirs, _, states, taus = case
    xi, zeta = states[0]
    xi = xi.copy()
    xi[3:7] *= 1.7
    close(ours.mass_matrix(xi), theirs.mass_matrix(xi), what="M(2 q)")
    close(ours.bias_forces(xi, zeta), theirs.bias_forces(xi, zeta), what="n(2 q)")
    close(ours.configuration_rate(xi, zeta), theirs.configuration_rate(xi, zeta), what="xi_dot(2 q)")
    f = theirs.frame_names[-1]
    p, q = ours.frame_pose(xi, f)
    p_ref, q_ref = theirs.frame_pose(xi, f)
    close(p, p_ref, what="p(2 q)")
    assert_same_attitude(q, q_ref, what="q(2 q)")


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_step_with_non_unit_quaternion(integrator):
    """``step`` from ``(p, 1.7 q, theta)`` is the step from the normalized state."""
    ours, theirs = eelume.model(), eelume.reference_model()
    xi, zeta = eelume.initial_state()
    zeta = zeta + 0.3
    tau = np.linspace(-5.0, 5.0, 14)
    unit = xi.copy()
    xi = xi.copy()
    xi[3:7] *= 1.7
    x1, z1 = ours.step(xi, zeta, tau, 0.01, integrator)
    x2, z2 = theirs.step(xi, zeta, tau, 0.01, integrator)
    x3, z3 = ours.step(unit, zeta, tau, 0.01, integrator)
    close(x2, x3, what="reference(1.7 q) vs ours(q)")  # the reference normalizes first
    close(x1, x2, what=f"step({integrator}).xi")
    close(z1, z2, what=f"step({integrator}).zeta")


# --------------------------------------------------------------------------------------
# integration
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_step(case, integrator):
    ours, theirs, _, states, taus = case
    for (xi, zeta), tau in zip(states, taus):
        x1, z1 = ours.step(xi, zeta, tau, 0.01, integrator)
        x2, z2 = theirs.step(xi, zeta, tau, 0.01, integrator)
        assert x1.shape == (ours.nq,) and z1.shape == (ours.nv,)
        close(x1, x2, what=f"{integrator}: xi")
        close(z1, z2, what=f"{integrator}: zeta")
        assert abs(np.linalg.norm(x1[3:7]) - 1.0) < 1e-14
    # a few chained steps, and the default integrator is euler
    xi, zeta = states[0]
    a, b = (xi, zeta), (xi, zeta)
    for _ in range(5):
        a = ours.step(*a, taus[0], 0.005, integrator)
        b = theirs.step(*b, taus[0], 0.005, integrator)
    close(a[0], b[0], what=f"{integrator} x5: xi")
    close(a[1], b[1], what=f"{integrator} x5: zeta")
    e1, e2 = ours.step(xi, zeta, taus[0], 0.01), ours.step(xi, zeta, taus[0], 0.01, "euler")
    assert np.array_equal(e1[0], e2[0]) and np.array_equal(e1[1], e2[1])


# --------------------------------------------------------------------------------------
# to_dict, from_dict, from_toml
# --------------------------------------------------------------------------------------
def _all_outputs(m, states, taus):
    """Every method's output at every state, as a flat list of arrays."""
    out = []
    for (xi, zeta), tau in zip(states, taus):
        out += [
            m.mass_matrix(xi),
            m.coriolis_forces(xi, zeta),
            m.damping_forces(xi, zeta),
            m.restoring_forces(xi),
            m.bias_forces(xi, zeta),
            m.forward_dynamics(xi, zeta, tau),
            m.inverse_dynamics(xi, zeta, tau),
            m.configuration_rate(xi, zeta),
            np.array([m.kinetic_energy(xi, zeta)]),
            m.thruster_matrix(xi),
        ]
        for f in m.frame_names:
            out += [*m.frame_pose(xi, f), m.frame_jacobian(xi, f), m.frame_bias_acceleration(xi, zeta, f)]
        for integrator in INTEGRATORS:
            out += list(m.step(xi, zeta, tau, 0.01, integrator))
    return out


def _assert_identical(m1, m2, states, taus):
    a, b = _all_outputs(m1, states, taus), _all_outputs(m2, states, taus)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def _canonical(d):
    """A model dict as plain JSON data, with the optional added mass written out (the Rust
    core's to_dict omits an added mass that was not given, the reference writes zeros)."""
    d = json.loads(json.dumps(d))
    for link in d["links"]:
        if link.get("added_mass") is None:
            link["added_mass"] = [[0.0] * 6 for _ in range(6)]
    return d


def _normalized(d):
    """What the reference's to_dict makes of a model dict."""
    return _canonical(ref.Model.from_dict(d).to_dict())


def test_to_dict_round_trip(case):
    ours, theirs, d, states, taus = case
    out = ours.to_dict()
    json.dumps(out)  # plain Python objects only
    assert _canonical(out) == _canonical(theirs.to_dict()) == _normalized(d) == _canonical(d)
    again = _core.Model.from_dict(out)
    assert again.to_dict() == out
    _assert_identical(ours, again, states[:1], taus[:1])


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        assert math.isfinite(v)
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string for plain ASCII names
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))


def _toml_table(header, table):
    """``[header]`` / ``[[header]]`` with the scalar keys first, then the sub-tables."""
    lines = [header]
    subtables = []
    for key, value in table.items():
        if value is None:
            continue  # TOML has no None: the base omits parent and joint
        if isinstance(value, dict):
            subtables.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    name = header.strip("[]")
    for key, value in subtables:
        lines += _toml_table(f"[{name}.{key}]", value)
    return lines


def write_toml(d, path):
    lines = [f"gravity = {_toml_value(d['gravity'])}", f"fluid_density = {_toml_value(d['fluid_density'])}"]
    for key in ("frames", "thrusters"):
        if not d.get(key):
            lines.append(f"{key} = []")
    for key in ("links", "frames", "thrusters"):
        for table in d.get(key) or []:
            lines.append("")
            lines += _toml_table(f"[[{key}]]", table)
    path.write_text("\n".join(lines) + "\n")


def _without_none(x):
    if isinstance(x, dict):
        return {k: _without_none(v) for k, v in x.items() if v is not None}
    if isinstance(x, list):
        return [_without_none(v) for v in x]
    return x


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_from_toml(tmp_path, seed):
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: the tomli backport, a dependency there
        import tomli as tomllib
    n_links = (3, 6, 9)[seed]
    d, states, taus = random_case(100 + seed, n_links, dict(damping="mixed", tree=seed != 1))
    path = tmp_path / "model.toml"
    write_toml(d, path)
    with open(path, "rb") as fh:
        assert tomllib.load(fh) == _without_none(d)  # the writer is right
    from_toml = _core.Model.from_toml(path)
    from_toml_str = _core.Model.from_toml(str(path))
    from_dict = _core.Model.from_dict(d)
    assert from_toml.to_dict() == from_dict.to_dict()
    assert _canonical(from_toml.to_dict()) == _normalized(d)
    assert from_toml_str.to_dict() == from_dict.to_dict()
    _assert_identical(from_toml, from_dict, states[:1], taus[:1])
    # and the reference reads the same file into the same model
    theirs = ref.Model.from_toml(path)
    xi, zeta = states[0]
    close(from_toml.bias_forces(xi, zeta), theirs.bias_forces(xi, zeta), what="toml n")
    close(from_toml.mass_matrix(xi), theirs.mass_matrix(xi), what="toml M")


def test_from_toml_eelume(tmp_path):
    d = eelume.spec(eelume.PERTURBED)
    path = tmp_path / "eelume.toml"
    write_toml(d, path)
    m = _core.Model.from_toml(path)
    assert m.to_dict() == _core.Model.from_dict(d).to_dict()
    xi, zeta = eelume.initial_state()
    assert np.array_equal(
        m.bias_forces(xi, zeta + 0.1), eelume.model(eelume.PERTURBED).bias_forces(xi, zeta + 0.1)
    )


@pytest.mark.parametrize("params", [eelume.NOMINAL, eelume.PERTURBED], ids=["nominal", "perturbed"])
def test_eelume_spec_equals_what_the_reference_builds(params):
    d = eelume.spec(params)
    ours, theirs = eelume.model(params), eelume.reference_model(params)
    assert isinstance(ours, _core.Model) and isinstance(theirs, ref.Model)
    assert ours.to_dict() == theirs.to_dict() == _normalized(d) == _canonical(d)
    assert _core.Model.from_dict(d).to_dict() == ours.to_dict()
    assert list(ours.frame_names) == list(eelume.LINK_NAMES) + ["end_effector"]
    assert ours.n_thrusters == 7 and ours.n_joints == 8
    xi, zeta = eelume.initial_state()
    close(ours.mass_matrix(xi), theirs.mass_matrix(xi), what="M(THETA0)")
    close(ours.restoring_forces(xi), theirs.restoring_forces(xi), what="g(THETA0)")
