"""Bad arguments to the methods of ``uvms_osc.Model`` (Rust) and ``uvms_osc.reference.Model``:
shapes, non-finite numbers, zero quaternions, unknown frames and links, ``dt`` and the
integrator name (api.md, "Errors": ``ValueError`` naming the argument and the expected
shape, ``KeyError`` for an unknown frame, never a crash). After a failing call the Rust
model answers bitwise like a fresh one ("nothing is lost").
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from bad_specs import valid_spec
from helpers import CLEAN, expect
from uvms_osc import _core, eelume
from uvms_osc import reference as ref


# ======================================================================================
# The Rust core
# ======================================================================================
@pytest.fixture(scope="module")
def eel():
    m = eelume.model()
    xi, zeta = eelume.initial_state()
    return m, xi, zeta + 0.1


# method -> its arguments at a valid state, as names
METHODS = {
    "mass_matrix": ("xi",),
    "coriolis_forces": ("xi", "zeta"),
    "damping_forces": ("xi", "zeta"),
    "restoring_forces": ("xi",),
    "bias_forces": ("xi", "zeta"),
    "forward_dynamics": ("xi", "zeta", "tau"),
    "inverse_dynamics": ("xi", "zeta", "zeta_dot"),
    "configuration_rate": ("xi", "zeta"),
    "kinetic_energy": ("xi", "zeta"),
    "frame_pose": ("xi", "frame"),
    "frame_jacobian": ("xi", "frame"),
    "frame_bias_acceleration": ("xi", "zeta", "frame"),
    "thruster_matrix": ("xi",),
    "step": ("xi", "zeta", "tau", "dt"),
}
ARRAY_ARGS = [(meth, arg) for meth, args in METHODS.items() for arg in args if arg not in ("frame", "dt")]


def _args(m, xi0, zeta0, **override):
    values = {
        "xi": xi0,
        "zeta": zeta0,
        "tau": np.ones(m.nv),
        "zeta_dot": np.ones(m.nv),
        "frame": "end_effector",
        "dt": 0.01,
    }
    values.update(override)
    return values


def _call(m, meth, values):
    return getattr(m, meth)(*[values[a] for a in METHODS[meth]])


def _assert_same(a, b):
    """Bitwise equality of two method outputs (an array, a float or a tuple of arrays)."""
    a = list(a) if isinstance(a, tuple) else [a]
    b = list(b) if isinstance(b, tuple) else [b]
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def _bad_arrays(n):
    """(label, value, regex the message must match) for an argument of shape (n,)."""
    nan, inf = np.ones(n), np.ones(n)
    nan[n // 2] = np.nan
    inf[-1] = -np.inf
    return [
        ("short", np.ones(n - 1), rf"\({n},\)"),
        ("long", np.ones(n + 1), rf"\({n},\)"),
        ("2-d", np.ones((1, n)), rf"\({n},\)"),
        ("column", np.ones((n, 1)), rf"\({n},\)"),
        ("scalar", 1.0, rf"\({n},\)"),
        ("empty", [], rf"\({n},\)"),
        ("none", None, rf"\({n},\)"),
        ("string", "abc", rf"\({n},\)"),
        ("strings", ["a"] * n, rf"\({n},\)"),
        ("ragged", [[1.0], [1.0, 2.0]], None),
        ("objects", np.array([object()] * n), rf"\({n},\)"),
        ("nan", nan, "finite"),
        ("inf", inf, "finite"),
        # found by the fuzzer (tests/python/fuzz): a complex array was cast to float64 with
        # only a ComplexWarning, its imaginary part silently dropped
        ("complex", np.full(n, 1.0 + 0.5j), "complex"),
        ("complex-scalar", np.complex128(1.0), rf"\({n},\)"),
    ]


@pytest.mark.parametrize("meth,arg", ARRAY_ARGS, ids=[f"{m}-{a}" for m, a in ARRAY_ARGS])
def test_bad_array_arguments(eel, meth, arg):
    m, xi, zeta = eel
    n = m.nq if arg == "xi" else m.nv
    good = _call(m, meth, _args(m, xi, zeta))
    for label, value, pattern in _bad_arrays(n):
        e = expect(ValueError, _call, m, meth, _args(m, xi, zeta, **{arg: value}))
        assert str(e).startswith(arg), f"{label}: message {str(e)!r} does not name {arg!r}"
        if pattern is not None:
            assert re.search(pattern, str(e)), f"{label}: {str(e)!r} lacks the expected shape"
    # nothing is lost: the same call, now right, gives the same answer as before
    _assert_same(_call(m, meth, _args(m, xi, zeta)), good)


def test_array_like_arguments_are_accepted(eel):
    m, xi, zeta = eel
    M = m.mass_matrix(xi)
    np.testing.assert_array_equal(m.mass_matrix(list(xi)), M)
    np.testing.assert_array_equal(m.mass_matrix(tuple(xi)), M)
    np.testing.assert_array_equal(m.mass_matrix(np.repeat(xi, 2)[::2]), M)  # not contiguous
    xi_int = np.array([0, 0, 0, 1, 0, 0, 0] + [0] * 8)
    np.testing.assert_array_equal(m.mass_matrix(xi_int), m.mass_matrix(xi_int.astype(float)))
    np.testing.assert_array_equal(
        m.mass_matrix(xi.astype(np.float32)), m.mass_matrix(xi.astype(np.float32).astype(float))
    )


@pytest.mark.parametrize("meth", ["frame_pose", "frame_jacobian", "frame_bias_acceleration"])
def test_unknown_frame(eel, meth):
    m, xi, zeta = eel
    good = _call(m, meth, _args(m, xi, zeta))
    for frame in ("nope", "", "End_Effector", "base "):
        e = expect(KeyError, _call, m, meth, _args(m, xi, zeta, frame=frame))
        assert "frame" in str(e) and "end_effector" in str(e)  # names the known frames
    for frame in (None, 3, b"base", ["base"]):
        expect(TypeError, _call, m, meth, _args(m, xi, zeta, frame=frame), match="frame")
    _assert_same(_call(m, meth, _args(m, xi, zeta)), good)


def test_step_arguments(eel):
    m, xi, zeta = eel
    tau = np.ones(m.nv)
    good = m.step(xi, zeta, tau, 0.01, "rk4")
    for dt in (0.0, -0.01, float("nan"), float("inf"), -float("inf")):
        expect(ValueError, m.step, xi, zeta, tau, dt, match="dt")
    for dt in ("0.01", None, [0.01]):
        expect(TypeError, m.step, xi, zeta, tau, dt)
    for integrator in ("foo", "", "RK4", "euler "):
        expect(ValueError, m.step, xi, zeta, tau, 0.01, integrator, match="integrator")
    expect(TypeError, m.step, xi, zeta, tau, 0.01, None)
    after = m.step(xi, zeta, tau, 0.01, "rk4")
    np.testing.assert_array_equal(after[0], good[0])
    np.testing.assert_array_equal(after[1], good[1])


def test_wrong_call_signatures(eel):
    m, xi, zeta = eel
    expect(TypeError, m.mass_matrix)
    expect(TypeError, m.mass_matrix, xi, xi)
    expect(TypeError, m.bias_forces, xi)
    expect(TypeError, m.frame_pose, xi)
    expect(TypeError, m.mass_matrix, q=xi)
    expect(TypeError, _core.Model.from_dict)
    expect((AttributeError, TypeError), setattr, m, "nv", 3)


@pytest.mark.parametrize("meth", ["mass_matrix", "bias_forces", "frame_pose", "configuration_rate", "step"])
def test_zero_quaternion_raises(eel, meth):
    """Any nonzero quaternion is normalised on use; a zero one has no attitude."""
    m, xi, zeta = eel
    good = _call(m, meth, _args(m, xi, zeta))
    xi0 = xi.copy()
    xi0[3:7] = 0.0
    expect(ValueError, _call, m, meth, _args(m, xi0, zeta), match="^xi.*quaternion")
    _assert_same(_call(m, meth, _args(m, xi, zeta)), good)


def test_extreme_finite_inputs_do_not_panic(eel):
    """Finite but absurd numbers give a number (maybe inf/nan) or a clean error, no panic."""
    m, xi, zeta = eel
    big = zeta + 1e200
    far = xi.copy()
    far[7:] = 1e300
    huge_q = xi.copy()
    huge_q[3:7] = [1e300, 1e300, 0.0, 0.0]
    tiny_q = xi.copy()
    tiny_q[3:7] = [1e-300, 0.0, 0.0, 0.0]
    calls = [
        (m.forward_dynamics, (xi, big, big)),
        (m.bias_forces, (xi, big)),
        (m.step, (xi, big, big, 0.1, "rk4")),
        (m.step, (xi, zeta, big, 1e300, "euler_exp")),
        (m.mass_matrix, (far,)),
        (m.frame_pose, (huge_q, "head")),
        (m.frame_pose, (tiny_q, "head")),
        (m.forward_dynamics, (far, zeta, zeta)),
        (m.kinetic_energy, (xi, big)),
    ]
    for fn, args in calls:
        try:
            fn(*args)
        except BaseException as e:  # noqa: BLE001
            assert isinstance(e, ValueError), f"{fn.__name__}: {type(e).__name__}: {e}"
    # nothing is lost
    fresh = eelume.model()
    np.testing.assert_array_equal(m.forward_dynamics(xi, zeta, zeta), fresh.forward_dynamics(xi, zeta, zeta))
    np.testing.assert_array_equal(m.frame_jacobian(xi, "head"), fresh.frame_jacobian(xi, "head"))


def test_model_usable_after_a_storm_of_bad_calls(eel):
    m = eelume.model()
    _, xi, zeta = eel
    rng = np.random.default_rng(0)
    junk = [
        None,
        "x",
        [],
        [[1.0]],
        np.zeros((2, 2)),
        object(),
        {},
        np.full(15, np.nan),
        np.ones(14),
        np.ones(15),
        3,
        -1.0,
    ]
    for _ in range(300):
        meth = list(METHODS)[rng.integers(len(METHODS))]
        args = [junk[rng.integers(len(junk))] for _ in METHODS[meth]]
        try:
            getattr(m, meth)(*args)
        except BaseException as e:  # noqa: BLE001
            assert isinstance(e, CLEAN), f"{meth}{tuple(map(type, args))}: {type(e).__name__}: {e}"
    fresh = eelume.model()
    tau = np.ones(14)
    for meth in METHODS:
        _assert_same(
            _call(m, meth, _args(m, xi, zeta, tau=tau)), _call(fresh, meth, _args(fresh, xi, zeta, tau=tau))
        )


# ======================================================================================
# The NumPy reference (also covers its own methods, ``coriolis_matrix`` and ``body_jacobian``)
# ======================================================================================
@pytest.fixture(scope="module")
def model():
    return ref.Model.from_dict(valid_spec())


@pytest.fixture(scope="module")
def state(model):
    xi = np.zeros(model.nq)
    xi[3] = 1.0
    return xi, np.zeros(model.nv)


BAD_VECTORS = {
    "wrong length": lambda n: np.zeros(n + 1),
    "two-dimensional": lambda n: np.zeros((n, 1)),
    "scalar": lambda n: 0.0,
    "nan": lambda n: np.full(n, np.nan),
    "inf": lambda n: np.r_[np.inf, np.zeros(n - 1)],
    "strings": lambda n: ["a"] * n,
    "None": lambda n: None,
    "complex": lambda n: np.full(n, 1.0 + 0.5j),  # found by the fuzzer: was cast, imaginary part lost
}


@pytest.mark.parametrize("bad", BAD_VECTORS, ids=list(BAD_VECTORS))
def test_reference_bad_xi(model, state, bad):
    _, zeta = state
    xi = BAD_VECTORS[bad](model.nq)
    calls = [
        lambda: model.mass_matrix(xi),
        lambda: model.coriolis_forces(xi, zeta),
        lambda: model.coriolis_matrix(xi, zeta),
        lambda: model.damping_forces(xi, zeta),
        lambda: model.restoring_forces(xi),
        lambda: model.bias_forces(xi, zeta),
        lambda: model.forward_dynamics(xi, zeta, zeta),
        lambda: model.inverse_dynamics(xi, zeta, zeta),
        lambda: model.configuration_rate(xi, zeta),
        lambda: model.kinetic_energy(xi, zeta),
        lambda: model.frame_pose(xi, "base"),
        lambda: model.frame_jacobian(xi, "base"),
        lambda: model.frame_bias_acceleration(xi, zeta, "base"),
        lambda: model.thruster_matrix(xi),
        lambda: model.body_jacobian(xi, "base"),
        lambda: model.step(xi, zeta, zeta, 0.01),
    ]
    for call in calls:
        with pytest.raises(ValueError, match=rf"^xi: .*\({model.nq},\)"):
            call()


@pytest.mark.parametrize("bad", BAD_VECTORS, ids=list(BAD_VECTORS))
def test_reference_bad_velocity_like(model, state, bad):
    xi, zeta = state
    v = BAD_VECTORS[bad](model.nv)
    shape = rf"\({model.nv},\)"
    for name, call in [
        ("zeta", lambda: model.coriolis_forces(xi, v)),
        ("zeta", lambda: model.damping_forces(xi, v)),
        ("zeta", lambda: model.bias_forces(xi, v)),
        ("zeta", lambda: model.configuration_rate(xi, v)),
        ("zeta", lambda: model.kinetic_energy(xi, v)),
        ("zeta", lambda: model.frame_bias_acceleration(xi, v, "base")),
        ("zeta", lambda: model.forward_dynamics(xi, v, zeta)),
        ("tau", lambda: model.forward_dynamics(xi, zeta, v)),
        ("zeta_dot", lambda: model.inverse_dynamics(xi, zeta, v)),
        ("zeta", lambda: model.step(xi, v, zeta, 0.01)),
        ("tau", lambda: model.step(xi, zeta, v, 0.01)),
    ]:
        with pytest.raises(ValueError, match=rf"^{name}: .*{shape}"):
            call()


def test_reference_zero_quaternion(model, state):
    xi, _ = state
    xi = xi.copy()
    xi[3:7] = 0.0
    with pytest.raises(ValueError, match="xi: the quaternion"):
        model.mass_matrix(xi)


def test_reference_unknown_frame(model, state):
    xi, zeta = state
    for frame, error in (("nowhere", KeyError), ("", KeyError), (3, TypeError), (None, TypeError)):
        with pytest.raises(error, match="frame"):
            model.frame_pose(xi, frame)
        with pytest.raises(error, match="frame"):
            model.frame_jacobian(xi, frame)
        with pytest.raises(error, match="frame"):
            model.frame_bias_acceleration(xi, zeta, frame)


def test_reference_unknown_link(model, state):
    xi, _ = state
    for link in ("nowhere", "frame_0", 17, -1, True):
        with pytest.raises(KeyError, match="link"):
            model.body_jacobian(xi, link)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf, "0.01", None])
def test_reference_bad_dt(model, state, dt):
    xi, zeta = state
    with pytest.raises(ValueError, match="dt"):
        model.step(xi, zeta, zeta, dt)


@pytest.mark.parametrize("integrator", ["ode45", "", None, 4])
def test_reference_bad_integrator(model, state, integrator):
    xi, zeta = state
    with pytest.raises(ValueError, match="integrator"):
        model.step(xi, zeta, zeta, 0.01, integrator=integrator)


def test_reference_inputs_are_not_modified(model):
    rng = np.random.default_rng(1)
    xi = np.r_[rng.normal(size=3), 2.0, 0.0, 0.0, 0.0, rng.normal(size=model.n_joints)]
    zeta = rng.normal(size=model.nv)
    xi0, zeta0 = xi.copy(), zeta.copy()
    model.step(xi, zeta, zeta, 0.01, integrator="rk4")
    model.frame_pose(xi, "base")
    np.testing.assert_array_equal(xi, xi0)
    np.testing.assert_array_equal(zeta, zeta0)


def test_reference_lists_are_accepted(model, state):
    xi, zeta = state
    np.testing.assert_array_equal(model.mass_matrix(list(xi)), model.mass_matrix(xi))
