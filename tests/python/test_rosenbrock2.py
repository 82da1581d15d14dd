"""The second-order linearly implicit step (``integrator="rosenbrock2"``, ROS2; docs/design.md
"Integration"), in the Rust core and the NumPy reference:

- on a damped translation, where ``implicit``'s Jacobian is exact, one step is ROS2's
  stability matrix ``y+ = y + h (3/2 k_1 + 1/2 k_2)`` of the linear system (written out here
  on the 2 x 2 system), and the velocity follows ``R(z) = (1 - (1 + sqrt 2) z) / (1 - gamma z)^2``:
  in ``(0, 1]`` for every ``z <= 0`` and ``-> 0`` as ``z -> -inf`` (L-stable);
- second order against RK4 at a tiny step on a random tree (in still water and in a
  current), where ``implicit`` is first order;
- the stiff link of test_implicit.py: finite at 10 ms and within 1 % of RK4 at 0.1 ms.
"""

from __future__ import annotations

import numpy as np
import pytest

from random_models import random_model_dict, random_state
from test_implicit import _run, _stiff_link_model
from uvms_osc import _core
from uvms_osc import reference as ref

GAMMA = 1.0 + 1.0 / np.sqrt(2.0)
BACKENDS = {"rust": _core.Model.from_dict, "reference": ref.Model.from_dict}


def _damped_body(mass, added, linear):
    """One neutrally buoyant body (centre of buoyancy at the centre of mass) with surge added
    mass ``added`` and linear surge damping ``linear`` only: in pure surge its equations of
    motion are ``x' = u``, ``(mass + added) u' = -linear u``."""
    return {
        "gravity": [0.0, 0.0, 9.81],
        "fluid_density": 1000.0,
        "links": [
            {
                "name": "base",
                "parent": None,
                "joint": None,
                "mass": mass,
                "com": [0.0, 0.0, 0.0],
                "inertia": np.diag([0.5, 0.6, 0.7]).tolist(),
                "volume": mass / 1000.0,
                "cob": [0.0, 0.0, 0.0],
                "added_mass": np.diag([added, 1.0, 1.0, 0.1, 0.1, 0.1]).tolist(),
                "damping": {"kind": "diagonal", "linear": [linear, 1, 1, 1, 1, 1], "quadratic": [0.0] * 6},
            }
        ],
        "frames": [],
        "thrusters": [],
    }


@pytest.mark.parametrize("backend", sorted(BACKENDS))
@pytest.mark.parametrize("z", [-0.1, -1.0, -10.0, -1e4])
def test_a_damped_translation_steps_by_ros2s_stability_matrix(backend, z):
    mass, added, h = 10.0, 5.0, 0.01
    lam = -z / h  # u' = -lam u
    m = BACKENDS[backend](_damped_body(mass, added, lam * (mass + added)))
    # heading 30 degrees about z: the surge moves the base along (cos 30, sin 30, 0)
    c, s = np.cos(np.pi / 12), np.sin(np.pi / 12)
    xi = np.array([1.0, -2.0, 0.5, c, 0.0, 0.0, s])
    u0 = 0.8
    zeta = np.array([u0, 0, 0, 0, 0, 0], dtype=float)
    x1, z1 = m.step(xi, zeta, np.zeros(6), h, "rosenbrock2")
    # ROS2 on y = (x, u), y' = J y, J exact: W k1 = J y, W k2 = J (y + h k1) - 2 k1.
    J = np.array([[0.0, 1.0], [0.0, -lam]])
    W = np.eye(2) - GAMMA * h * J
    y = np.array([0.0, u0])
    k1 = np.linalg.solve(W, J @ y)
    k2 = np.linalg.solve(W, J @ (y + h * k1) - 2.0 * k1)
    x_new, u_new = y + h * (1.5 * k1 + 0.5 * k2)
    R = (1.0 - (1.0 + np.sqrt(2.0)) * z) / (1.0 - GAMMA * z) ** 2
    assert 0.0 < R <= 1.0
    assert abs(u_new - R * u0) <= 1e-14
    assert abs(z1[0] - u_new) <= 1e-13, (z1[0], u_new)
    assert np.abs(z1[1:]).max() <= 1e-15
    heading = np.array([np.cos(np.pi / 6), np.sin(np.pi / 6), 0.0])
    np.testing.assert_allclose(x1[0:3], xi[0:3] + x_new * heading, rtol=0, atol=1e-13)
    np.testing.assert_allclose(x1[3:7], xi[3:7], rtol=0, atol=1e-15)
    if z == -1e4:  # L-stability: the stiff mode is gone in one step
        assert abs(z1[0]) < 3e-4 * u0
    # implicit's factor 1 / (1 - z) beside it, on the same model
    _, zi = m.step(xi, zeta, np.zeros(6), h, "implicit")
    assert abs(zi[0] - u0 / (1.0 - z)) <= 1e-13


def _errors(m, integrator, steps, t_final, xi0, zeta0, tau, current, ref_state):
    out = []
    for h in steps:
        xi, zeta = xi0, zeta0
        for _ in range(int(round(t_final / h))):
            xi, zeta = m.step(xi, zeta, tau, h, integrator, current=current)
        out.append(max(np.abs(xi - ref_state[0]).max(), np.abs(zeta - ref_state[1]).max()))
    return np.array(out)


@pytest.mark.parametrize("current", [None, np.array([0.3, -0.2, 0.1])], ids=["still", "current"])
def test_rosenbrock2_is_second_order_where_implicit_is_first(current):
    rng = np.random.default_rng(5)
    m = _core.Model.from_dict(random_model_dict(rng, 5, damping="mixed"))
    xi0, zeta0 = random_state(rng, 4, speed=1.0)
    tau = rng.normal(size=m.nv)
    T = 0.2
    ref_state = (xi0, zeta0)
    for _ in range(2000):  # RK4 at 0.1 ms: its error (~h^4) is far below the ones measured
        ref_state = m.step(*ref_state, tau, 1e-4, "rk4", current=current)
    steps = (0.004, 0.002, 0.001)
    ros2 = _errors(m, "rosenbrock2", steps, T, xi0, zeta0, tau, current, ref_state)
    imp = _errors(m, "implicit", steps, T, xi0, zeta0, tau, current, ref_state)
    order_ros2, order_imp = np.log2(ros2[:-1] / ros2[1:]), np.log2(imp[:-1] / imp[1:])
    assert np.all(order_ros2 > 1.7) and np.all(order_ros2 < 2.3), order_ros2
    assert np.all(np.abs(order_imp - 1.0) < 0.1), order_imp
    assert ros2[0] < imp[0] / 10


def test_rosenbrock2_is_stable_on_the_stiff_link_at_10ms():
    m = _core.Model.from_dict(_stiff_link_model())  # added mass 10x, drag 100x the Eelume's
    xi = np.array([0, 0, 0, 1, 0, 0, 0, 0.3], dtype=float)
    zeta = np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.3, 2.0])
    tau = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5])  # a steady surge push and joint torque
    T = 2.0
    x_ref, z_ref, ok = _run(m, "rk4", 1e-4, T, xi, zeta, tau)
    assert ok
    x, z, ok = _run(m, "rosenbrock2", 0.01, T, xi, zeta, tau)
    assert ok, "rosenbrock2 at 10 ms went non-finite"
    assert np.linalg.norm(z - z_ref) / np.linalg.norm(z_ref) < 0.01
    assert np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref) < 0.01
    # explicit RK4 at the same step is not (test_implicit shows explicit Euler's divergence)
    _, _, ok = _run(m, "rk4", 0.01, T, xi, zeta, tau)
    assert not ok, "RK4 at 10 ms was expected to diverge on this link"


def test_every_entry_point_takes_the_name():
    from uvms_osc import RunOptions
    from uvms_osc.cli import _parser
    from uvms_osc.integrators import INTEGRATORS

    assert "rosenbrock2" in INTEGRATORS and "rosenbrock2" in ref.integrate.INTEGRATORS
    assert RunOptions(dt=0.01, t_final=0.0, integrator="rosenbrock2").integrator == "rosenbrock2"
    for argv in (
        ["reproduce", "--out", "x", "--integrator", "rosenbrock2"],
        ["new-study", "--urdf", "x.urdf", "--out", "x.toml", "--integrator", "rosenbrock2"],
    ):
        assert _parser().parse_args(argv).integrator == "rosenbrock2"
    with pytest.raises(ValueError, match="rosenbrock2"):  # the Rust core names it among the choices
        _core.Model.from_dict(_damped_body(1.0, 1.0, 1.0)).step(
            np.r_[0, 0, 0, 1, 0, 0, 0.0], np.zeros(6), np.zeros(6), 0.01, "ros2"
        )
    # a study file's [run] integrator, the native loop and simulate_batch
    from uvms_osc import studies

    spec = studies.load(
        "bluerov2-alpha",
        {"run": {"integrator": "rosenbrock2", "dt": 0.01, "control_dt": 0.01, "t_final": 0.05}},
    )
    res = studies.run_case(spec, "pd", diagnostics_every=0)
    assert res.status == "ok" and res.metadata["integrator"] == "rosenbrock2"
