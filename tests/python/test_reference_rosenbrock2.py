"""The NumPy reference's second-order linearly implicit step (ROS2), the prototype that
docs/design.md ("Integration") weighs against ``implicit``: its order and its stability."""

from __future__ import annotations

import numpy as np

from test_implicit import _stiff_link_model
from uvms_osc import _core
from uvms_osc.reference.integrate import implicit_step, rk4_step, rosenbrock2_step

XI0 = np.array([0, 0, 0, 1, 0, 0, 0, 0.3], dtype=float)
ZETA0 = np.array([0.5, 0.2, 0.0, 0.0, 0.0, 0.3, 2.0])
TAU = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5])  # a steady surge push and joint torque


def _run(step, m, dt, t_final):
    xi, zeta = XI0, ZETA0
    for _ in range(int(round(t_final / dt))):
        xi, zeta = step(m, xi, zeta, TAU, dt)
    return xi, zeta


def _errors(step, m, steps, t_final, ref):
    return np.array([np.linalg.norm(_run(step, m, h, t_final)[1] - ref) / np.linalg.norm(ref) for h in steps])


def test_rosenbrock2_is_second_order_where_implicit_is_first():
    # the light link with the Eelume's drag (not the 100x one): the non-stiff regime
    m = _core.Model.from_dict(_stiff_link_model(drag_factor=1.0))
    T = 1.0
    _, z_ref = _run(rk4_step, m, 1e-4, T)
    steps = (0.01, 0.005, 0.0025)
    ros2, imp = _errors(rosenbrock2_step, m, steps, T, z_ref), _errors(implicit_step, m, steps, T, z_ref)
    assert np.all(ros2[:-1] / ros2[1:] > 3.0), ros2  # halving h divides the error by ~4
    assert np.all(np.abs(imp[:-1] / imp[1:] - 2.0) < 0.2), imp  # ... and by 2 for implicit
    assert ros2[0] < imp[0] / 4  # at 10 ms


def test_rosenbrock2_is_stable_on_the_stiff_link_at_10ms():
    m = _core.Model.from_dict(_stiff_link_model())  # added mass 10x, drag 100x the Eelume's
    T = 2.0
    x_ref, z_ref = _run(rk4_step, m, 1e-4, T)
    x, z = _run(rosenbrock2_step, m, 0.01, T)
    assert np.all(np.isfinite(z)) and np.all(np.isfinite(x))
    assert np.linalg.norm(z - z_ref) / np.linalg.norm(z_ref) < 0.01
    assert np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref) < 0.01
    # explicit RK4 at the same step is not (the implicit test shows Euler's divergence)
    xi, zeta = XI0, ZETA0
    for _ in range(200):
        xi, zeta = rk4_step(m, xi, zeta, TAU, 0.01)
        if not np.all(np.isfinite(zeta)) or np.abs(zeta).max() > 1e6:
            break
    else:
        raise AssertionError("RK4 at 10 ms was expected to diverge on this link")
