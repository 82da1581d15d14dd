"""Fixed-step integrators for eq. (1), per design.md, "Integration".

The math lives once, in :mod:`uvms_osc.integrators` (a neutral module that the runtime uses
too); the reference's ``Model.step`` goes through this name map. Each method takes a model
(anything with ``configuration_rate`` and ``forward_dynamics``), the state ``(xi, zeta)``,
the generalized force ``tau`` (held over the step) and ``dt``, and returns the new
``(xi, zeta)`` with the quaternion renormalized. An optional ``current`` (``v_c`` or
``(v_c, a_c)``) is held over the step and passed to ``forward_dynamics``.

:func:`rosenbrock2_step` (``"rosenbrock2"``) is ROS2, the second-order linearly implicit step.
"""

from __future__ import annotations

from ..integrators import (
    METHODS,
    ROS2_GAMMA,
    euler_exp_step,
    euler_step,
    implicit_step,
    normalize_quaternion,
    rk4_step,
    rosenbrock2_step,
)

__all__ = [
    "euler_step",
    "rk4_step",
    "euler_exp_step",
    "implicit_step",
    "rosenbrock2_step",
    "ROS2_GAMMA",
    "normalize_quaternion",
    "INTEGRATORS",
]

#: integrator name -> step function (the reference's historical name for the map).
INTEGRATORS = METHODS
