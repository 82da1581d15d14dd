"""uvms-osc: task-priority operational space control of vehicle-manipulator systems whose
dynamic model is wrong.

The dynamics (seed eq. 1), the controller (eqs. 9-18) and the native closed loop run in the
Rust core (``uvms_osc._core``); tasks, task laws, references, the Python simulation loop,
the paper's diagnostics and the study live in Python. ``uvms_osc.reference`` is the
pure-NumPy twin that the parity tests hold the core to.

The submodules ``eelume``, ``reference``, ``diagnostics``, ``study``, ``plotting``,
``animation``, ``quaternion``, ``integrators``, ``scenarios``, ``urdf``, ``vehicles``,
``currents`` and ``robustness`` are attributes of the package: they are imported on first
use (PEP 562), so ``import uvms_osc`` stays light (no matplotlib).
"""

import importlib as _importlib

from ._core import Model, ModelError, Simulator, TaskPriorityController, ThrusterAllocator
from ._core import __version__ as _core_version
from .actuators import ActuatorLag, Allocation, ThrusterFault
from .batch import simulate_batch
from .control import GSTA, PD, ControlOutput, TaskLaw
from .options import RunOptions
from .simulation import SimulationResult, TaskRecord, simulate
from .tasks import FrameTask, JointTask, PositionTask, Task
from .trajectories import JointReference, MinJerkWaypoints, PoseReference

__version__ = _core_version

__all__ = [
    "Model",
    "ModelError",
    "TaskPriorityController",
    "Simulator",
    "ThrusterAllocator",
    "Allocation",
    "ActuatorLag",
    "ThrusterFault",
    "RunOptions",
    "simulate",
    "simulate_batch",
    "SimulationResult",
    "TaskRecord",
    "Task",
    "FrameTask",
    "PositionTask",
    "JointTask",
    "TaskLaw",
    "PD",
    "GSTA",
    "ControlOutput",
    "PoseReference",
    "JointReference",
    "MinJerkWaypoints",
]

#: Submodules loaded on first attribute access (PEP 562), so that the heavy ones
#: (``plotting`` pulls in matplotlib) cost nothing until used.
_LAZY_SUBMODULES = (
    "animation",
    "currents",
    "diagnostics",
    "eelume",
    "integrators",
    "plotting",
    "quaternion",
    "reference",
    "robustness",
    "scenarios",
    "studies",
    "study",
    "urdf",
    "vehicles",
)


def __getattr__(name: str):
    if name in _LAZY_SUBMODULES:
        module = _importlib.import_module(f".{name}", __name__)
        globals()[name] = module
        return module
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY_SUBMODULES))
