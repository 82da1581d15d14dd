"""Type stubs of the Rust extension ``uvms_osc._core`` (kept in sync with rust/py/)."""

from collections.abc import Sequence
from os import PathLike
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self

from .actuators import Allocation
from .control.output import CoreControlOutput
from .options import RunOptions
from .simulation import SimulationResult

__all__ = [
    "ModelError",
    "Model",
    "TaskPriorityController",
    "ControlFactors",
    "Simulator",
    "LoopEvaluator",
    "GSTAKernel",
    "PDKernel",
    "ThrusterAllocator",
    "run_batch",
    "DEFAULT_RANK_THRESHOLD",
    "DEFAULT_TRANSITION_WIDTH",
    "SATURATION_TOL",
    "__version__",
]

__version__: str

#: The default rank threshold ``eps_i`` (1e-6): the eigenvalue bound of ``J_i M^-1 N_i J_i^T``
#: (an inverse task inertia) below which a direction counts as uncontrollable. Owned by the
#: core; ``uvms_osc.reference`` uses the same value.
DEFAULT_RANK_THRESHOLD: float
#: The default width of the smooth rank transition's band, ``eps_i .. eps_i (1 + width)`` (1).
DEFAULT_TRANSITION_WIDTH: float
#: The relative allocation residual above which a saturated allocation holds the task laws'
#: integrators (``uvms_osc.simulation.SATURATION_TOL``, the same number).
SATURATION_TOL: float

class ModelError(ValueError):
    """A model description that cannot be built; the message names the field path."""

@final
class Model:
    """A floating-base tree of links with hydrodynamics (seed eq. 1). Immutable once built.

    Pickles and deep-copies through its dict form, ``Model.from_dict(m.to_dict())``.
    """

    @staticmethod
    def from_dict(d: dict[str, Any]) -> Model:
        """Build from the schema dict of docs/api.md (SI units); a bad one raises
        :class:`ModelError` naming the field path (``links[3].inertia: ...``)."""
    @staticmethod
    def from_toml(path: str | PathLike[str]) -> Model:
        """Build from a TOML file with the structure of the schema dict."""
    def to_dict(self) -> dict[str, Any]:
        """The schema dict; ``Model.from_dict(m.to_dict())`` rebuilds the same model."""
    def __reduce__(self) -> tuple[Any, tuple[dict[str, Any]]]: ...
    @classmethod
    def from_urdf(
        cls,
        path: str | PathLike[str],
        hydrodynamics: str | PathLike[str] | dict[str, Any] | None = None,
        base_link: str | None = None,
        *,
        lock_zero_range: bool = True,
        xacro_args: dict[str, Any] | None = None,
        packages: dict[str, str | PathLike[str]] | None = None,
    ) -> Model:
        """Build from a URDF (or xacro) file plus an optional hydrodynamics sidecar (docs/urdf.md)."""
    def to_urdf(self, path: str | PathLike[str], hydrodynamics: str | PathLike[str] | None = None) -> None:
        """Write URDF plus hydrodynamics sidecar; ``from_urdf`` reads them back."""
    @property
    def n_joints(self) -> int:
        """``n``, the number of revolute joints (links but the base)."""
    @property
    def nq(self) -> int:
        """``7 + n``, the length of ``xi = [p (3, m); q (4, unit, scalar first); theta (n, rad)]``."""
    @property
    def nv(self) -> int:
        """``6 + n``, the length of ``zeta = [v (3, m/s); omega (3, rad/s); theta_dot (n, rad/s)]``
        and of ``tau``."""
    @property
    def n_links(self) -> int:
        """``n + 1``, the base and one link per joint."""
    @property
    def link_names(self) -> list[str]:
        """The link names, parents before children; ``link_names[0]`` is the floating base."""
    @property
    def frame_names(self) -> list[str]:
        """Every name ``frame_pose`` and ``frame_jacobian`` accept: the links, then the named
        frames of the schema."""
    @property
    def n_thrusters(self) -> int:
        """The number of thrusters, the columns of ``thruster_matrix``."""
    def mass_matrix(self, xi: ArrayLike) -> NDArray[np.float64]:
        """``M(theta)``, rigid body plus added mass, (nv, nv), kg and kg m^2; ``xi`` (nq,)."""
    def coriolis_forces(self, xi: ArrayLike, zeta: ArrayLike) -> NDArray[np.float64]:
        """``C(theta, zeta) zeta``, rigid body plus added mass, (nv,), N and N m."""
    def damping_forces(self, xi: ArrayLike, zeta: ArrayLike) -> NDArray[np.float64]:
        """``D(theta, zeta) zeta``, linear, quadratic and crossflow damping, (nv,), N and N m."""
    def damping_derivative(
        self, xi: ArrayLike, zeta: ArrayLike, current: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """``H = d(D(theta, zeta) zeta)/d zeta``, (nv, nv), the damping's derivative on the
        velocity relative to the ``current`` (3,) (still water if None); the implicit step's
        linearisation (docs/design.md)."""
    def restoring_forces(self, xi: ArrayLike) -> NDArray[np.float64]:
        """``g(xi)``, gravity and buoyancy, (nv,), N and N m (base frame for the base)."""
    def bias_forces(
        self, xi: ArrayLike, zeta: ArrayLike, current: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """``n = C zeta + D zeta + g`` (eq. 6), (nv,), N and N m. ``current``: None (still
        water), the current's velocity ``v_c`` (3,, m/s) or ``(v_c, a_c)`` (2, 3; m/s, m/s^2),
        inertial frame."""
    def forward_dynamics(
        self, xi: ArrayLike, zeta: ArrayLike, tau: ArrayLike, current: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """``zeta_dot = M^-1 (tau - n)``, (nv,), m/s^2 and rad/s^2; ``tau`` (nv,), N and N m;
        ``current`` as for :meth:`bias_forces`."""
    def inverse_dynamics(self, xi: ArrayLike, zeta: ArrayLike, zeta_dot: ArrayLike) -> NDArray[np.float64]:
        """``tau = M zeta_dot + n``, (nv,), N and N m."""
    def configuration_rate(self, xi: ArrayLike, zeta: ArrayLike) -> NDArray[np.float64]:
        """``xi_dot = J_xi(q) zeta`` (eqs. 1a, 2), (nq,)."""
    def kinetic_energy(self, xi: ArrayLike, zeta: ArrayLike) -> float:
        """``1/2 zeta^T M zeta``, J (added mass included)."""
    def frame_pose(self, xi: ArrayLike, frame: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Inertial position (3,, m) and scalar-first unit quaternion (4,, frame to inertial)
        of ``frame`` (a name of :attr:`frame_names`)."""
    def frame_jacobian(self, xi: ArrayLike, frame: str) -> NDArray[np.float64]:
        """(6, nv): maps ``zeta`` to ``[p_dot^I; w^I]`` (m/s, rad/s) of the frame origin."""
    def frame_bias_acceleration(self, xi: ArrayLike, zeta: ArrayLike, frame: str) -> NDArray[np.float64]:
        """(6,): ``J_dot zeta``, the frame's classical ``[p_ddot^I; w_dot^I]`` (m/s^2, rad/s^2)
        at ``zeta_dot = 0``."""
    def thruster_matrix(self, xi: ArrayLike) -> NDArray[np.float64]:
        """``B(xi)``, (nv, n_thrusters), with ``tau = B u`` for thrusts ``u`` in N."""
    def actuation_matrix(self, xi: ArrayLike) -> NDArray[np.float64]:
        """``A(xi) = [B(xi), S^T]``, (nv, n_thrusters + n_joints): ``tau = A u``."""
    @property
    def actuator_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)`` per actuator (thrusters, then joints); +-inf where unlimited."""
    @property
    def actuator_time_constants(self) -> NDArray[np.float64]:
        """First-order lag per actuator (s); 0 is none (joint motors)."""
    @property
    def n_actuators(self) -> int:
        """``n_thrusters + n_joints``, the length of ``u`` in ``tau = A u``."""
    def step(
        self,
        xi: ArrayLike,
        zeta: ArrayLike,
        tau: ArrayLike,
        dt: float,
        integrator: str = "euler",
        current: ArrayLike | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """One step of ``dt`` seconds under constant ``tau`` (nv,): the new ``(xi, zeta)``.
        ``integrator``: ``"euler"`` (the paper's ODE1), ``"euler_exp"``, ``"rk4"``, ``"implicit"``
        or ``"rosenbrock2"``;
        ``current`` as for :meth:`bias_forces`, held over the step."""

@final
class TaskPriorityController:
    """Eqs. (9)-(18) on an estimated model; tasks whose ``native_spec()`` is not None run
    natively, others are called back. ``rank_threshold=None`` is
    :data:`DEFAULT_RANK_THRESHOLD`. ``rank_transition="smooth"`` blends each eigen-direction
    in over ``eps_i .. eps_i (1 + transition_width_i)`` (C^1). Pickles as
    ``(model_estimate, tasks, rank_thresholds, rank_transition, transition_widths)``."""

    def __new__(
        cls,
        model_estimate: Model,
        tasks: Sequence[Any],
        rank_threshold: float | Sequence[float] | None = None,
        rank_transition: str = "hard",
        transition_width: float | Sequence[float] | None = None,
    ) -> Self: ...
    def __reduce__(self) -> tuple[Any, tuple[Model, list[Any], list[float], str, list[float]]]: ...
    @property
    def tasks(self) -> list[Any]:
        """The tasks, highest priority first."""
    @property
    def model_estimate(self) -> Model:
        """The model the controller believes (eqs. 9-18 are evaluated on it)."""
    @property
    def model(self) -> Model:
        """The same as :attr:`model_estimate`."""
    @property
    def rank_thresholds(self) -> list[float]:
        """``eps_i`` per task: eigenvalues of ``Phi_i = J_i M^-1 N_i J_i^T`` (1/kg or
        1/(kg m^2)) at or below it are uncontrollable directions."""
    @property
    def rank_transition(self) -> str:
        """``"hard"`` (the paper's threshold) or ``"smooth"``."""
    @property
    def transition_widths(self) -> list[float]:
        """Per task, the smooth blend runs from ``eps_i`` to ``eps_i (1 + width_i)``."""
    @property
    def dims(self) -> list[int]:
        """``d_i``, the dimension of each task."""
    def compute(
        self, xi: ArrayLike, zeta: ArrayLike, accelerations: Sequence[ArrayLike]
    ) -> CoreControlOutput:
        """A :class:`~uvms_osc.control.output.ControlOutput` (its subclass
        ``CoreControlOutput``): ``tau`` and ``ranks`` at once, the other fields converted
        from a copy of the factors on first access."""

@final
class ControlFactors:
    """Copies of the factors of one ``compute`` (the stacked ``J^T``, ``M^-1 N_i J_i^T``,
    ``Lambda_i``, the eigen-decompositions of ``Phi_i``, ranks, weights, ``tau_i``), held by a
    ``CoreControlOutput``; each method converts one of its fields. Not constructible from
    Python."""

    def jacobians(self) -> list[NDArray[np.float64]]:
        """The task Jacobians ``J_i``, (d_i, nv) each."""
    def mass_inverse(self) -> NDArray[np.float64]:
        """``M^-1`` of the estimate, (nv, nv)."""
    def task_torques(self) -> list[NDArray[np.float64]]:
        """``tau_i`` (eq. 17), one (nv,) array per task, N and N m."""
    def projectors(self) -> list[NDArray[np.float64]]:
        """``N_i`` (eq. 9), formed from the factors."""
    def task_inertias(self) -> list[NDArray[np.float64]]:
        """``Lambda_i`` (eq. 11), one (d_i, d_i) array per task."""
    def controllable_bases(self) -> list[NDArray[np.float64]]:
        """The first ``m_i`` eigenvectors of ``Phi_i``, one (d_i, m_i) array per task."""
    def eigenvalues(self) -> list[NDArray[np.float64]]:
        """All eigenvalues of ``Phi_i``, decreasing, one (d_i,) array per task."""
    def transition_weights(self) -> list[NDArray[np.float64]]:
        """The weight in [0, 1] of each controllable direction in ``Lambda_i``, one (m_i,)
        array per task (all 1 with the hard threshold)."""

@final
class ThrusterAllocator:
    """``min ||W^(1/2) (A u - tau)||^2 + regularization ||u||^2`` within the actuator limits,
    ``A = model.actuation_matrix(xi)`` (BVLS, allocation-free). ``priority="tasks"``: first
    the tasks' acceleration misses ``||J_i M^-1 (A u - tau)||`` in priority order
    (lexicographic). ``model`` is a core ``Model`` or anything with ``to_dict()``. Pickles as
    ``(model, weights, regularization, priority)``."""

    def __new__(
        cls,
        model: Any,
        weights: float | ArrayLike | None = None,
        regularization: float = 0.0,
        priority: str = "flat",
    ) -> Self: ...
    def __reduce__(self) -> tuple[Any, tuple[Model, list[float], float, str]]: ...
    def allocate(
        self,
        xi: ArrayLike,
        tau: ArrayLike,
        jacobians: Sequence[ArrayLike] | None = None,
        mass_inverse: ArrayLike | None = None,
        limits: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> Allocation:
        """Allocate ``tau`` (nv,, N and N m) at ``xi`` (nq,): an
        :class:`~uvms_osc.actuators.Allocation` with the commands ``u`` (within the limits),
        the realized ``A u``, the residual, which actuators saturated, the cost and the
        solver's iterations. With ``priority="tasks"``, ``jacobians`` (the task Jacobians
        ``J_i``, (d_i, nv) each) and ``mass_inverse`` (``M^-1``, (nv, nv)) set the levels;
        ``limits`` (lower, upper) replace the model's for this call."""
    @property
    def priority(self) -> str:
        """``"flat"`` (one bounded least squares) or ``"tasks"`` (lexicographic by priority)."""
    @property
    def model(self) -> Model:
        """The model whose ``actuation_matrix`` and limits are used."""
    @property
    def weights(self) -> NDArray[np.float64]:
        """``W``'s diagonal, (nv,): the weight of each generalized-force residual."""
    @property
    def regularization(self) -> float:
        """The weight of ``||u||^2`` in the objective, against the residual's (0: none)."""
    @property
    def limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lower, upper)``, each (n_actuators,): N for thrusters, N m for joints."""
    @property
    def n_actuators(self) -> int:
        """The length of ``u``: thrusters, then joint motors."""

@final
class Simulator:
    """The closed loop of ``uvms_osc.simulate``, natively, with preallocated buffers. Laws,
    references and tasks describe themselves through ``native_spec()`` (docs/design.md,
    "The native protocol"); an object without one raises TypeError."""

    def __new__(
        cls,
        plant: Model,
        controller: TaskPriorityController,
        task_laws: Sequence[Any],
        references: Sequence[Any],
        xi0: ArrayLike,
        zeta0: ArrayLike,
        t_final: float | None = None,
        dt: float | None = None,
        integrator: str | None = None,
        current: ArrayLike | dict[str, Any] | Any | None = None,
        allocator: ThrusterAllocator | None = None,
        control_dt: float | None = None,
        record: str | None = None,
        options: RunOptions | None = None,
        faults: Sequence[Any] | None = None,
        tell_allocator: bool | None = None,
        command_stage: str | None = None,
    ) -> Self:
        """``current``: None, a constant velocity (3,), a dict ``{"kind": "constant" |
        "sinusoid", ...}`` or an object with ``native_spec()`` (``uvms_osc.currents``).
        ``allocator``: real actuators between the controller and the plant. ``control_dt``:
        the control period (a multiple of ``dt``; None: ``dt``), ``record``: ``"control"``
        (default) or ``"step"``. ``faults``: ``uvms_osc.ThrusterFault``s (``tell_allocator``:
        the allocator knows them; default True). ``command_stage``: ``"hold"`` (default),
        ``"lag_inverse"`` or ``"lag_allocate"``. ``options``: a ``uvms_osc.RunOptions``; every
        keyword given (not None) overrides its field. Without ``options``, ``t_final`` and
        ``dt`` are required; ``integrator`` defaults to ``"euler"``."""
    def step(self) -> bool:
        """One integration step of ``dt`` (a control update first when one is due); False once
        the run is over."""
    def run(self, n_steps: int | None = None) -> int:
        """Up to ``n_steps`` steps (all remaining if None), the GIL released; the steps taken."""
    def reset(self) -> None:
        """Back to the initial state, laws reset; the recording restarts at row 0."""
    @property
    def k(self) -> int:
        """The steps taken so far."""
    @property
    def n_steps(self) -> int:
        """The steps of the whole run, ``round(t_final / dt)``."""
    @property
    def t(self) -> float:
        """The current time, ``k dt``, s."""
    @property
    def xi(self) -> NDArray[np.float64]:
        """The plant's configuration now, (nq,)."""
    @property
    def zeta(self) -> NDArray[np.float64]:
        """The plant's velocity now, (nv,)."""
    @property
    def status(self) -> str:
        """``"ok"``, or why the run stopped (e.g. ``"non-finite control force at t=38.75"``)."""
    def result(self) -> SimulationResult:
        """The recording so far as a :class:`~uvms_osc.simulation.SimulationResult`."""

def run_batch(simulators: Sequence[Simulator], threads: int | None = None) -> dict[str, Any]:
    """Run every simulator to its horizon on ``threads`` threads (None: all cores; else a
    positive integer, a bad count is a ValueError)."""

# --- LoopEvaluator (rust/py/loop_eval.rs): the per-step native half of uvms_osc.simulate ---
@final
class LoopEvaluator:
    """The built-in references and tasks of one ``uvms_osc.simulate`` run, evaluated in one
    native call per step. A task is native when it and its reference have a native spec
    (the exact-class rule) and fit; ``columns[i]`` are the offsets in ``row`` of task ``i``'s
    ``(reference, value, error, error_rate, feedforward)`` blocks."""

    def __new__(
        cls,
        model: Model,
        tasks: Sequence[Any],
        references: Sequence[Any],
        row: NDArray[np.float64],
        columns: Sequence[tuple[int, int, int, int, int]],
    ) -> Self:
        """Bind ``tasks`` and ``references`` on ``model`` to the recording ``row``."""
    @property
    def native(self) -> list[bool]:
        """Per task, whether ``evaluate`` fills its columns."""
    def evaluate(self, t: float, xi: ArrayLike, zeta: ArrayLike) -> None:
        """Write the native tasks' reference value, value, error, error rate and
        feedforward at ``t`` and ``(xi, zeta)`` into the row."""
    def store(self, offset: int, length: int, values: ArrayLike) -> bool:
        """Copy ``values`` (``length`` floats) into ``row[offset:offset + length]``; True if
        they are all finite."""

# --- GSTAKernel, PDKernel (rust/py/law_kernels.rs): the stacked built-in laws of simulate ---
@final
class PDKernel:
    """The stacked built-in PD laws of one ``uvms_osc.simulate`` run (eq. 23), on the row:
    ``offsets`` are the starts of its ``(error, error_rate, feedforward, acceleration)``
    blocks, ``kp``, ``kd`` one gain per coordinate."""

    def __new__(
        cls,
        row: NDArray[np.float64],
        offsets: tuple[int, int, int, int],
        kp: Sequence[float],
        kd: Sequence[float],
    ) -> Self:
        """Bind the stacked gains to the blocks of ``row``."""
    def command(self) -> None:
        """``a = x_ddot_d - kd e_dot - kp e`` into the row (the native Simulator's PD)."""

@final
class GSTAKernel:
    """The stacked built-in GSTA laws of one ``uvms_osc.simulate`` run (eqs. 24-28), with
    their state in Python arrays: ``offsets`` are the starts in ``row`` of the ``(error,
    error_rate, feedforward, acceleration, sigma, v)`` blocks, ``v_dot`` the stack's array;
    gains and ``eps`` one value per coordinate; per law its task index and dimension."""

    def __new__(
        cls,
        row: NDArray[np.float64],
        offsets: tuple[int, int, int, int, int, int],
        v_dot: NDArray[np.float64],
        A: Sequence[float],
        B: Sequence[float],
        L: Sequence[float],
        Omega: Sequence[float],
        eps: Sequence[float],
        tasks: Sequence[int],
        dims: Sequence[int],
    ) -> Self:
        """Bind the stacked gains and state to the blocks of ``row`` and to ``v_dot``."""
    def command(self) -> None:
        """``sigma``, ``a`` into the row and ``v_dot`` into its array (the native
        Simulator's GSTA command)."""
    def advance(self, dt: float, factors: ControlFactors, held: bool | Sequence[bool]) -> None:
        """``v += dt U_k diag(w) U_k^T v_dot`` per law, with the bases, weights and ranks of
        the Rust controller's ``factors``; ``held``: zero weights (the anti-windup hold), for
        every law or per task of the controller."""
