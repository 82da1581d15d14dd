"""The pure-NumPy reference of the uvms-osc model: readable, slow, written beside the seed.

``uvms_osc.reference.Model`` has the constructor, attributes and methods of
``uvms_osc.Model`` (api.md), plus ``coriolis_matrix``, ``body_jacobian`` and ``step``.
Parity tests hold it and the Rust core together.
"""

from .integrate import INTEGRATORS, euler_exp_step, euler_step, rk4_step
from .model import Model, ModelError

__all__ = [
    "Model",
    "ModelError",
    "INTEGRATORS",
    "euler_step",
    "rk4_step",
    "euler_exp_step",
]

from .controller import DEFAULT_RANK_THRESHOLD, TaskPriorityController  # noqa: E402  (control layer)

__all__ += ["TaskPriorityController", "DEFAULT_RANK_THRESHOLD"]
