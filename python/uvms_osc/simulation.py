"""Closed-loop simulation: task laws -> controller (estimate) -> plant (truth).

One step, as ``docs/design.md`` fixes it:

1. references at ``t``; task errors and rates at the state at the start of the step;
2. ``a_i`` from the laws; ``controller.compute(xi, zeta, [a_i])``;
3. laws ``advance(dt, controllable_bases[i])`` (and the transition weights, if smooth);
4. with an ``allocator`` (real actuators): ``u_command = allocator.allocate(xi, tau).u``;
   the plant's actuators respond with their first-order lag and limits
   (:class:`~uvms_osc.actuators.ActuatorLag`), ``u_actual``; the plant receives
   ``plant.actuation_matrix(xi) @ u_actual``. Without one, it receives ``tau`` (the paper);
5. the plant integrates ``(xi, zeta)`` under that force over ``dt``: ``plant.step(xi, zeta,
   tau, dt, integrator)`` if the plant has one, else :func:`uvms_osc.integrators.step`
   (which calls ``plant.forward_dynamics``).

Task errors are computed with the controller's model (``controller.model`` if it has one,
otherwise the plant): the state ``(xi, zeta)`` is measured, the task coordinates follow
from the kinematics, which the estimate knows exactly.

The per-step work is kept small for the built-in pieces, chosen once per run by the
exact-class rule of the native protocol (``docs/design.md``): on a Rust model, built-in tasks
with built-in references are evaluated in one native call a step
(:class:`uvms_osc._core.LoopEvaluator`, the native ``Simulator``'s own functions), and the
built-in ``PD`` and ``GSTA`` laws run stacked, one native call each a step
(:class:`uvms_osc._core.GSTAKernel`, ``PDKernel``: the native ``Simulator``'s law loops, on
arrays Python owns; their state stays in Python and goes back to each law object). With the
Rust controller the GSTA advance reads the bases, weights and ranks from its output's
factors, so such a run (without actuators) equals the native ``Simulator``'s bit for bit; with any other
controller the stack advances with NumPy, as :meth:`~uvms_osc.control.GSTA.advance` does.
Every other task, reference and law is called through its methods, per task, as step 1-3
say. Every number of a step lives in one preallocated row, copied once into the
recording.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _core, integrators
from ._metadata import git_commit, package_version, run_metadata
from ._native import mirrored
from .control.laws import GSTA, PD, _GSTAStack, _PDStack
from .options import _UNSET, RunOptions, resolve
from .trajectories import evaluate

__all__ = ["simulate", "SimulationResult", "TaskRecord", "package_version", "git_commit"]


@dataclass
class TaskRecord:
    """Time series of one task, one row per simulation step (the state at its start)."""

    name: str
    dim: int
    reference: np.ndarray  # (K, value_dim) desired task coordinates (``task.reference_value``)
    value: np.ndarray  # (K, value_dim) actual task coordinates (``task.value``)
    error: np.ndarray  # (K, dim)
    error_rate: np.ndarray  # (K, dim)
    acceleration: np.ndarray  # (K, dim) the law's a_i
    rank: np.ndarray  # (K,) m_i
    sigma: np.ndarray | None = None  # (K, dim) GSTA sliding variable
    v: np.ndarray | None = None  # (K, dim) GSTA integrator state (before the step's advance)
    diagnostics: dict | None = None  # from uvms_osc.diagnostics.record_diagnostics


@dataclass
class SimulationResult:
    """Arrays over time: ``t`` (K,), ``xi`` (K, nq), ``zeta`` (K, nv), ``tau`` (K, nv).

    Row ``k`` is the state at ``t[k] = k dt`` and the force applied over ``[t_k, t_k + dt]``.
    ``xi_final``/``zeta_final`` is the state after the last step. ``tasks`` holds one
    :class:`TaskRecord` per task. ``status`` is ``"ok"`` or says where the run stopped.

    With actuators (``allocator=...``): ``u_command`` (K, n_actuators) the commands sent to
    the actuators (the allocation itself with the ``"hold"`` command stage), ``u_actual``
    (K, n_actuators) what the lagged, clipped actuators delivered over the step,
    ``allocation_residual`` (K, nv) ``A u - tau`` of the allocation ``u``, ``tau_applied``
    (K, nv) ``A u_actual``, the force the plant received, and ``allocation_miss`` (K, r)
    each task's acceleration miss ``|J_i M^-1 (A u - tau)|`` (native loop, or a Rust
    controller in ``simulate``); all ``None`` without.
    """

    t: np.ndarray
    xi: np.ndarray
    zeta: np.ndarray
    tau: np.ndarray
    tasks: list
    xi_final: np.ndarray
    zeta_final: np.ndarray
    metadata: dict = field(default_factory=dict)
    status: str = "ok"
    u_command: np.ndarray | None = None
    u_actual: np.ndarray | None = None
    allocation_residual: np.ndarray | None = None
    tau_applied: np.ndarray | None = None
    allocation_miss: np.ndarray | None = None

    def task(self, key) -> TaskRecord:
        """A task record by index or by name."""
        if isinstance(key, int):
            return self.tasks[key]
        for rec in self.tasks:
            if rec.name == key:
                return rec
        raise KeyError(f"no task named {key!r}; have {[r.name for r in self.tasks]}")

    # ------------------------------------------------------------------ persistence
    def _arrays(self) -> dict:
        arrays = {
            "t": self.t,
            "xi": self.xi,
            "zeta": self.zeta,
            "tau": self.tau,
            "xi_final": self.xi_final,
            "zeta_final": self.zeta_final,
        }
        for name in _ACTUATOR_ARRAYS:
            a = getattr(self, name)
            if a is not None:
                arrays[name] = a
        for i, rec in enumerate(self.tasks):
            for name in ("reference", "value", "error", "error_rate", "acceleration", "rank", "sigma", "v"):
                a = getattr(rec, name)
                if a is not None:
                    arrays[f"task{i}_{name}"] = a
            for name, a in (rec.diagnostics or {}).items():
                arrays[f"task{i}_diag_{name}"] = a
        return arrays

    def save(self, dir_or_prefix: str) -> dict:
        """Write ``<prefix>.npz`` (arrays), ``<prefix>.json`` (metadata) and ``<prefix>.csv``
        (per task and coordinate: RMS, max |.| and final error).

        If ``dir_or_prefix`` is an existing directory or ends with a path separator, the
        files are ``simulation.*`` inside it. Returns the paths written.
        """
        path = os.fspath(dir_or_prefix)
        if path.endswith(os.sep) or os.path.isdir(path):
            os.makedirs(path, exist_ok=True)
            prefix = os.path.join(path, "simulation")
        else:
            parent = os.path.dirname(path)
            if parent:
                os.makedirs(parent, exist_ok=True)
            prefix = path
        np.savez_compressed(prefix + ".npz", **self._arrays())
        meta = dict(self.metadata)
        meta.update(
            {
                "status": self.status,
                "n_steps": int(self.t.size),
                "tasks": [{"index": i, "name": r.name, "dim": r.dim} for i, r in enumerate(self.tasks)],
            }
        )
        # what the run was made with (run_metadata), else what writes it
        meta.setdefault("package_version", package_version())
        meta.setdefault("git_commit", git_commit())
        with open(prefix + ".json", "w") as f:
            json.dump(_jsonable(meta), f, indent=2, sort_keys=True)
        with open(prefix + ".csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                [
                    "task",
                    "name",
                    "coordinate",
                    "rms_error",
                    "max_abs_error",
                    "final_error",
                    "min_rank",
                    "max_rank",
                ]
            )
            for i, rec in enumerate(self.tasks):
                e = rec.error
                for c in range(rec.dim):
                    col = e[:, c] if e.shape[0] else np.zeros(0)
                    w.writerow(
                        [
                            i,
                            rec.name,
                            c,
                            f"{np.sqrt(np.mean(col**2)):.6e}" if col.size else "nan",
                            f"{np.max(np.abs(col)):.6e}" if col.size else "nan",
                            f"{col[-1]:.6e}" if col.size else "nan",
                            int(rec.rank.min()) if rec.rank.size else -1,
                            int(rec.rank.max()) if rec.rank.size else -1,
                        ]
                    )
        return {"npz": prefix + ".npz", "json": prefix + ".json", "csv": prefix + ".csv"}

    @classmethod
    def load(cls, prefix: str) -> SimulationResult:
        """Read what :meth:`save` wrote (``prefix`` without extension, or its directory)."""
        path = os.fspath(prefix)
        if os.path.isdir(path):
            path = os.path.join(path, "simulation")
        with np.load(path + ".npz") as z:
            data = {k: z[k] for k in z.files}
        with open(path + ".json") as f:
            meta = json.load(f)
        tasks = []
        for info in meta.pop("tasks"):
            i = info["index"]

            def g(name: str, i: int = i) -> Any:
                return data.get(f"task{i}_{name}")

            diag = {k[len(f"task{i}_diag_") :]: v for k, v in data.items() if k.startswith(f"task{i}_diag_")}
            tasks.append(
                TaskRecord(
                    name=info["name"],
                    dim=info["dim"],
                    reference=g("reference"),
                    value=g("value"),
                    error=g("error"),
                    error_rate=g("error_rate"),
                    acceleration=g("acceleration"),
                    rank=g("rank"),
                    sigma=g("sigma"),
                    v=g("v"),
                    diagnostics=diag or None,
                )
            )
        status = meta.pop("status", "ok")
        return cls(
            t=data["t"],
            xi=data["xi"],
            zeta=data["zeta"],
            tau=data["tau"],
            tasks=tasks,
            xi_final=data["xi_final"],
            zeta_final=data["zeta_final"],
            metadata=meta,
            status=status,
            **{name: data.get(name) for name in _ACTUATOR_ARRAYS},
        )


_ACTUATOR_ARRAYS = ("u_command", "u_actual", "allocation_residual", "tau_applied", "allocation_miss")


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return repr(x)


class _Layout:
    """Where every per-step number of :func:`simulate` lives in its row buffer.

    One float row holds the state at the start of the step, ``tau``, and per task the
    error, error rate, acceleration, GSTA ``sigma``/``v``, reference value, value and rank;
    the row is copied whole into the recording once a step (``ROWS[k] = row``), and the
    records are cut out of it at the end. The feedforward ``x_ddot_d`` follows, unrecorded.

    Inside each per-task block the tasks are ordered by law: the built-in GSTA laws first,
    then the built-in PD laws, then every other law, so that each group of built-in laws
    reads and writes one contiguous slice (:class:`~uvms_osc.control.laws._GSTAStack`,
    ``_PDStack``). "Built-in" is the exact-class rule of the native protocol
    (:func:`uvms_osc._native.mirrored`): a subclass that does not define ``native_spec``
    itself may override ``command`` and is called through its methods, and so is a GSTA
    object that several tasks share.
    """

    TASK_BLOCKS = ("error", "error_rate", "acceleration")

    def __init__(self, nq, nv, dims, vdims, laws):
        r = len(dims)
        # A GSTA object shared by several tasks shares one state among them: kept on the
        # methods path, which does exactly that (a shared PD is stateless and stacks fine).
        shared = {id(law) for law in laws if sum(other is law for other in laws) > 1}

        # Stacked only when the law says it is the built-in one: mirrored and a native_spec
        # that is not None (a subclass opting out with ``return None`` keeps its own methods).
        def builtin_law(law, cls):
            return isinstance(law, cls) and mirrored(law, cls) and law.native_spec() is not None

        self.gsta = [i for i in range(r) if builtin_law(laws[i], GSTA) and id(laws[i]) not in shared]
        self.pd = [i for i in range(r) if builtin_law(laws[i], PD)]
        builtin = set(self.gsta) | set(self.pd)
        self.other = [i for i in range(r) if i not in builtin]
        order = self.gsta + self.pd + self.other
        with_state = self.gsta + [
            i for i in self.other if hasattr(laws[i], "sigma") and hasattr(laws[i], "v")
        ]
        self._fields: dict[str, slice] = {}
        self._tasks: list[dict[str, Any]] = [{} for _ in range(r)]
        off = 0

        def put(name, width):
            nonlocal off
            self._fields[name] = slice(off, off + width)
            off += width

        put("xi", nq)
        put("zeta", nv)
        put("tau", nv)
        for name, members, width in (
            *((n, order, dims) for n in self.TASK_BLOCKS),
            ("sigma", with_state, dims),
            ("v", with_state, dims),
            ("reference", range(r), vdims),
            ("value", range(r), vdims),
        ):
            for i in members:
                self._tasks[i][name] = slice(off, off + width[i])
                off += width[i]
        self.rank = off
        put("rank", r)
        self.recorded = off
        for i in order:
            self._tasks[i]["feedforward"] = slice(off, off + dims[i])
            off += dims[i]
        self.width = off
        self.columns = [
            tuple(
                self._tasks[i][n].start for n in ("reference", "value", "error", "error_rate", "feedforward")
            )
            for i in range(r)
        ]

    def field(self, name) -> slice:
        return self._fields[name]

    def task_fields(self, i) -> dict:
        """The recorded slices of task ``i`` (``sigma``/``v`` only if its law has them)."""
        return {n: sl for n, sl in self._tasks[i].items() if n != "feedforward"}

    def block(self, name, members) -> slice:
        """The one contiguous slice of ``name`` that holds the tasks ``members`` (a law group)."""
        return slice(self._tasks[members[0]][name].start, self._tasks[members[-1]][name].stop)

    state_block = block

    def views(self, row) -> dict:
        """Views of ``row``: the whole-loop fields, and per task a list (None where absent)."""
        out = {name: row[sl] for name, sl in self._fields.items()}
        for name in (*self.TASK_BLOCKS, "feedforward", "sigma", "v", "reference", "value"):
            out[name] = [row[t[name]] if name in t else None for t in self._tasks]
        return out


def simulate(
    plant,
    controller,
    task_laws,
    references,
    xi0,
    zeta0,
    t_final=_UNSET,
    dt=_UNSET,
    integrator=_UNSET,
    tasks=None,
    diagnostics=0,
    progress=None,
    current=_UNSET,
    allocator=_UNSET,
    *,
    control_dt=_UNSET,
    record=_UNSET,
    options: RunOptions | None = None,
    faults=_UNSET,
    tell_allocator=_UNSET,
    command_stage=_UNSET,
) -> SimulationResult:
    """Simulate the closed loop for ``round(t_final / dt)`` integration steps.

    Parameters
    ----------
    plant : Model
        The true model (``forward_dynamics``; ``step`` used if present).
    controller : object
        Anything with ``compute(xi, zeta, accelerations) -> ControlOutput``.
    task_laws : sequence of uvms_osc.control.TaskLaw
        One law per task (reset at the start).
    references : sequence
        One trajectory per task: a callable ``t -> reference`` or a constant reference value.
    xi0, zeta0 : array_like, shapes (nq,) and (nv,)
        The initial state.
    t_final, dt : float
        The simulated time and the integration step, s (:class:`uvms_osc.RunOptions`).
    integrator : str
        ``"euler"`` (the paper), ``"rk4"``, ``"euler_exp"``, ``"implicit"`` (linearly
        implicit in the damping, for stiff hydrodynamics; docs/design.md) or
        ``"rosenbrock2"`` (its second-order two-stage form).
    tasks : sequence of tasks, optional
        The task objects (default ``controller.tasks``), used for errors and logs.
    diagnostics : int
        If a positive integer ``k``, record the disturbance decomposition of eqs. (21)-(22)
        every ``k`` steps (:mod:`uvms_osc.diagnostics`).
    progress : callable, optional
        Called as ``progress(step, n_steps)``.
    current : None, array_like (3,), dict or callable
        The sea current the plant moves in (the controller does not know it): None (still
        water), a constant inertial velocity (3,), a dict of
        :func:`uvms_osc.currents.current_from_spec`, or a callable ``t -> (v_c, a_c)``
        (:mod:`uvms_osc.currents`). Evaluated at the start of each step and held over it.
    allocator : uvms_osc.ThrusterAllocator, optional
        On the controller's model: real actuators between the controller and the plant,
        with the plant's actuator lags and limits (step 4 of the module docstring). ``None``
        applies ``tau`` directly. With ``allocator.priority == "tasks"`` the controller must
        be the Rust one (its output carries the task Jacobians and ``M^-1`` the allocation
        needs).
    control_dt : float, optional
        The control period, s, an integer multiple of ``dt`` (None: ``dt``). Steps 1-4 run
        every ``control_dt`` (a GSTA integrator advances by ``control_dt``) and their
        ``tau`` (or thruster command) is held in between; the actuator lag and the plant
        integrate every ``dt``.
    record : str
        ``"control"`` (default) one recorded row per control update, ``"step"`` one per
        integration step (the task numbers, ``tau`` and the command of a step between two
        updates are the last update's; the state and the actuators' output are the step's).
    options : uvms_osc.RunOptions, optional
        The run's settings; every keyword argument given above (``t_final``, ``dt``,
        ``integrator``, ``current``, ``allocator``, ``control_dt``, ``record``, ``faults``,
        ``tell_allocator``, ``command_stage``) overrides its field
        (:func:`uvms_osc.options.resolve`).
    faults : sequence of uvms_osc.ThrusterFault, optional
        Needs an allocator: from each fault's time the plant's thruster is dead, stuck or
        weak. Faults act on the plant, so they are applied at every integration step
        (``dt``).
    tell_allocator : bool
        Whether the allocator solves within the faulted limits (True) or keeps allocating to
        the nominal ones (False); the allocator learns of a fault at the first control
        update at or after it.
    command_stage : str
        What is sent to the lagged actuators, one of
        :data:`uvms_osc.actuators.COMMAND_STAGES` (``"hold"``: the allocation itself). It
        runs at control updates; ``"lag_inverse"`` and ``"lag_allocate"`` invert the lag over
        the hold interval ``control_dt`` (the command held for ``control_dt / dt`` steps of
        the exact discrete lag).

    Returns
    -------
    SimulationResult
        The recorded run.
    """
    opts = resolve(
        options,
        t_final=t_final,
        dt=dt,
        integrator=integrator,
        current=current,
        allocator=allocator,
        control_dt=control_dt,
        record=record,
        faults=faults,
        tell_allocator=tell_allocator,
        command_stage=command_stage,
    )
    opts.check_controller(controller)
    dt, t_final, integrator = opts.dt, opts.t_final, opts.integrator
    current, allocator = opts.current, opts.allocator
    faults, tell_allocator, command_stage = list(opts.faults), opts.tell_allocator, opts.command_stage
    every, control_period = opts.control_every, opts.control_period
    record_steps = opts.record == "step"
    tasks = list(controller.tasks if tasks is None else tasks)
    model = getattr(controller, "model", None)
    if model is None:
        model = plant
    tasks = [t.bind(model) for t in tasks]
    laws = list(task_laws)
    refs = list(references)
    if not (len(tasks) == len(laws) == len(refs)):
        raise ValueError(
            f"{len(tasks)} tasks, {len(laws)} laws and {len(refs)} references: expected equal numbers"
        )
    for law in laws:
        law.reset()

    xi = np.array(xi0, dtype=float)
    zeta = np.array(zeta0, dtype=float)
    nq, nv = xi.size, zeta.size
    K = int(round(t_final / dt))
    n_rows = K if record_steps else -(-K // every)  # rows recorded over the horizon
    row_every = 1 if record_steps else every
    t_arr = np.arange(n_rows) * row_every * dt

    lag = None
    if allocator is None and (faults or command_stage != "hold"):
        raise ValueError("faults and command_stage need actuators (an allocator)")
    if allocator is not None:
        from .actuators import COMMAND_STAGES, ActuatorLag

        na = int(allocator.n_actuators)
        if int(plant.n_actuators) != na:
            raise ValueError(f"allocator: has {na} actuators, the plant {plant.n_actuators}")
        if command_stage not in COMMAND_STAGES:
            raise ValueError(f"command_stage: expected one of {COMMAND_STAGES}, got {command_stage!r}")
        lag = ActuatorLag(plant, dt)
        stage = _CommandStage(allocator, lag, faults, bool(tell_allocator), command_stage, dt, control_period)
        with_levels = isinstance(controller, _core.TaskPriorityController)
        if allocator.priority == "tasks" and not with_levels:
            raise ValueError('allocator: priority="tasks" needs the Rust TaskPriorityController')
        U_CMD, U_ACT = np.empty((n_rows, na)), np.empty((n_rows, na))
        RES, TAU_APP = np.empty((n_rows, nv)), np.empty((n_rows, nv))
        MISS = np.full((n_rows, len(tasks)), np.nan)
        miss = MISS[0] if n_rows else None  # the last control update's misses (held rows repeat them)

    ref0 = [evaluate(r, 0.0) for r in refs]
    dims = [int(task.dim) for task in tasks]
    vdims = [np.asarray(task.reference_value(r0)).size for task, r0 in zip(tasks, ref0)]
    lay = _Layout(nq, nv, dims, vdims, laws)
    row = np.zeros(lay.width)  # the current step; row k of ROWS once complete
    ROWS = np.empty((n_rows, lay.recorded))
    views = lay.views(row)
    ev = None
    native = [False] * len(tasks)
    if isinstance(model, _core.Model):
        ev = _core.LoopEvaluator(model, tasks, refs, row, lay.columns)
        native = ev.native
    python_tasks = [i for i in range(len(tasks)) if not native[i]]
    gsta = pd = None
    if lay.gsta:
        g = lay.gsta
        gsta = _GSTAStack(
            [laws[i] for i in g],
            [dims[i] for i in g],
            g,
            row,
            [lay.block(name, g).start for name in ("error", "error_rate", "feedforward", "acceleration")]
            + [lay.state_block(name, g).start for name in ("sigma", "v")],
        )
    if lay.pd:
        p = lay.pd
        pd = _PDStack(
            [laws[i] for i in p],
            [dims[i] for i in p],
            row,
            [lay.block(name, p).start for name in ("error", "error_rate", "feedforward", "acceleration")],
        )
    user_laws = [(i, laws[i]) for i in lay.other]  # called through their methods, per task
    e_v, ed_v, ff_v, acc_v = (views[name] for name in ("error", "error_rate", "feedforward", "acceleration"))
    ref_v, val_v, sig_v, v_v = (views[name] for name in ("reference", "value", "sigma", "v"))
    # The Rust controller copies its arguments, so it can take views of the row; any other
    # controller gets fresh arrays every step.
    shared = isinstance(controller, _core.TaskPriorityController)
    # The stacked laws' arithmetic runs natively; the GSTA advance reads the bases, weights
    # and ranks from the Rust controller's factors, any other controller's output in Python.
    gsta_command = None if gsta is None else gsta.command
    pd_command = None if pd is None else pd.command
    gsta_native_advance = gsta.advance_native if gsta is not None and shared else None
    need_bases = bool(user_laws) or (gsta is not None and gsta_native_advance is None)
    rank_v = views["rank"]
    ranks_in_row = None  # the ranks the row holds (they change rarely: written when they do)
    recorded = row[: lay.recorded]
    if ev is not None:
        store = ev.store
    else:

        def store(offset, length, values):
            row[offset : offset + length] = values
            return bool(np.isfinite(row[offset : offset + length]).all())

    c_xi, c_zeta, c_tau = (lay.field(name).start for name in ("xi", "zeta", "tau"))
    store(c_xi, nq, xi)
    store(c_zeta, nv, zeta)

    diag_steps, diag_rows = [], []
    if diagnostics:
        from .diagnostics import decompose

    if current is not None:
        from .currents import current_from_spec

        current = current_from_spec(current)
    plant_step = getattr(plant, "step", None)
    fresh_arrays = isinstance(plant, _core.Model)  # its step returns new float64 arrays
    smooth = getattr(controller, "rank_transition", "hard") == "smooth"
    status = "ok"
    k_done = 0
    r = 0  # rows recorded so far
    n_updates = 0  # control updates made so far
    for k in range(K):
        t = k * dt
        if lag is not None:
            stage.apply_faults(t)  # faults act on the plant: every integration step
        control = k % every == 0
        if not control:
            # between two control updates: tau (or the command) and the task rows are held
            if record_steps:
                ROWS[r] = recorded
        else:
            if ev is not None:
                ev.evaluate(t, xi, zeta)
            for i in python_tasks:
                task = tasks[i]
                ref = evaluate(refs[i], t)
                e_v[i][:] = task.error(model, xi, ref)
                ed_v[i][:] = task.error_rate(model, xi, zeta, ref)
                ff_v[i][:] = task.reference_acceleration(ref)
                ref_v[i][:] = task.reference_value(ref)
                val_v[i][:] = task.value(model, xi)
            if gsta_command is not None:
                gsta_command()
            if pd_command is not None:
                pd_command()
            for i, law in user_laws:
                acc_v[i][:] = law.command(t, e_v[i].copy(), ed_v[i].copy(), ff_v[i].copy())
                if sig_v[i] is not None:
                    sig_v[i][:] = law.sigma
                    v_v[i][:] = law.v
            accelerations = acc_v if shared else [a.copy() for a in acc_v]
            out = controller.compute(xi, zeta, accelerations)
            tau = np.asarray(out.tau, dtype=float)
            finite = store(c_tau, nv, tau)
            ranks = out.ranks
            if not shared or ranks != ranks_in_row:  # the Rust controller's is a fresh list
                rank_v[:] = ranks_in_row = ranks
            ROWS[r] = recorded  # the state, tau and every task's numbers at the start of the step
            held = False
            if lag is not None and finite:
                if with_levels:
                    f = out._factors
                    alloc = stage.allocate(xi, tau, f.jacobians(), f.mass_inverse())
                    miss = np.sqrt(alloc.level_costs[: len(tasks)])
                else:
                    alloc = stage.allocate(xi, tau, None, None)
                held = saturated_allocation(alloc, tau)
                command = stage.command(alloc.u)  # held until the next control update
            held_tasks: bool | list[bool] = held
            if held and lag is not None and allocator.priority == "tasks":
                # the prioritized allocation says which tasks it missed: hold only those
                held_tasks = [task_missed(alloc, out._factors, i, tau) for i in range(len(tasks))]
            if need_bases:
                bases = out.controllable_bases
                weights = out.transition_weights if smooth else None
            if gsta_native_advance is not None:
                gsta_native_advance(control_period, out._factors, held_tasks)
            elif gsta is not None:
                gsta.advance(control_period, bases, weights, out.ranks if held else None)
            for i, law in user_laws:
                # anti-windup: the actuators could not deliver tau (to this task), hold the integrators
                if held_tasks if isinstance(held_tasks, bool) else held_tasks[i]:
                    law.advance(control_period, bases[i], np.zeros(out.ranks[i]))
                elif weights is None:
                    law.advance(control_period, bases[i])
                else:  # the frozen-integrator rule follows the smooth transition's weights
                    law.advance(control_period, bases[i], weights[i])
            if diagnostics and n_updates % int(diagnostics) == 0:
                diag_steps.append(k)
                acc = [a.copy() for a in acc_v]
                diag_rows.append(decompose(plant, controller, xi, zeta, acc, output=out, tasks=tasks))
            n_updates += 1
        recorded_here = control or record_steps
        if recorded_here:
            r += 1
        k_done = k + 1
        if control and not finite:
            status = f"non-finite control force at t={t:.4f}"
            break
        tau_plant = tau
        if lag is not None:
            u_actual = lag.update(command)
            tau_plant = np.asarray(plant.actuation_matrix(xi), dtype=float) @ u_actual
            if recorded_here:
                U_CMD[r - 1], U_ACT[r - 1], RES[r - 1], TAU_APP[r - 1] = (
                    command,
                    u_actual,
                    alloc.residual,
                    tau_plant,
                )
                MISS[r - 1] = miss
        flow = None if current is None else np.array(current(t), dtype=float)
        if plant_step is not None:
            if flow is None:
                xi, zeta = plant_step(xi, zeta, tau_plant, dt, integrator)
            else:
                xi, zeta = plant_step(xi, zeta, tau_plant, dt, integrator, current=flow)
            if not fresh_arrays:
                xi, zeta = np.asarray(xi, dtype=float), np.asarray(zeta, dtype=float)
        else:
            xi, zeta = integrators.step(plant, xi, zeta, tau_plant, dt, integrator, current=flow)
        if not (store(c_xi, nq, xi) & store(c_zeta, nv, zeta)):
            status = f"non-finite state after t={t:.4f}"
            break
        if progress is not None:
            progress(k + 1, K)
    if gsta is not None and k_done:
        gsta.finish(out.controllable_bases if gsta_native_advance is not None else None)

    actuator_arrays = {}
    if lag is not None:
        actuator_arrays = dict(u_command=U_CMD, u_actual=U_ACT, allocation_residual=RES, tau_applied=TAU_APP)
        if with_levels:
            actuator_arrays["allocation_miss"] = MISS
    if r < n_rows:  # truncated run
        t_arr = t_arr[:r]
        actuator_arrays = {name: a[:r] for name, a in actuator_arrays.items()}
    rows = ROWS[:r]
    XI, ZETA, TAU = (np.ascontiguousarray(rows[:, lay.field(name)]) for name in ("xi", "zeta", "tau"))
    recs = []
    for i, task in enumerate(tasks):
        col = {name: np.ascontiguousarray(rows[:, sl]) for name, sl in lay.task_fields(i).items()}
        recs.append(
            TaskRecord(
                name=getattr(task, "name", type(task).__name__),
                dim=task.dim,
                reference=col["reference"],
                value=col["value"],
                error=col["error"],
                error_rate=col["error_rate"],
                acceleration=col["acceleration"],
                rank=rows[:, lay.rank + i].astype(np.int64),
                sigma=col.get("sigma"),
                v=col.get("v"),
            )
        )
    if diag_rows:
        from .diagnostics import stack_decompositions

        for i, rec in enumerate(recs):
            rec.diagnostics = stack_decompositions([row[i] for row in diag_rows], np.array(diag_steps) * dt)

    metadata = run_metadata(
        dt=dt,
        t_final=t_final,
        integrator=integrator,
        control_dt=control_period,
        record=opts.record,
        plant_integration="plant.step" if plant_step is not None else "uvms_osc.integrators",
        laws=laws,
        tasks=tasks,
        controller=controller,
        plant=plant,
        current=None
        if current is None
        else (current.native_spec() if hasattr(current, "native_spec") else repr(current)),
        allocator=allocator,
        faults=faults,
        tell_allocator=tell_allocator,
        command_stage=command_stage,
    )
    return SimulationResult(
        t=t_arr,
        xi=XI,
        zeta=ZETA,
        tau=TAU,
        tasks=recs,
        xi_final=xi,
        zeta_final=zeta,
        metadata=metadata,
        status=status,
        **actuator_arrays,
    )


class _CommandStage:
    """The actuation part of a step in ``simulate``, as rust/sim/simulator.rs's ``Actuation``:
    the faults (plant limits; the allocator's known limits if told), the allocation bounds
    (the lag-reachable thrust with ``"lag_allocate"``), and the command sent to the lag."""

    def __init__(self, allocator, lag, faults, tell, stage, dt, hold):
        from .actuators import ActuatorLag

        lower, upper = (np.asarray(x, dtype=float) for x in allocator.limits)
        self.allocator, self.lag, self.faults, self.tell, self.stage, self.dt = (
            allocator,
            lag,
            faults,
            tell,
            stage,
            dt,
        )
        for i, f in enumerate(faults):
            if not 0 <= f.thruster < int(allocator.model.n_thrusters):
                raise ValueError(f"faults[{i}].thruster: {f.thruster} is not a thruster index")
            lo, hi = lag.lower[f.thruster], lag.upper[f.thruster]
            if f.kind == "stuck" and not lo <= f.value <= hi:
                raise ValueError(
                    f"faults[{i}].value: a stuck thrust must lie within the limits "
                    f"[{lo}, {hi}], got {f.value}"
                )
        self.lower0, self.upper0 = lower, upper
        self.plant_lower0, self.plant_upper0 = lag.lower.copy(), lag.upper.copy()
        self.known = (lower.copy(), upper.copy())
        # The controller's copy of the lag over the hold interval: the command is held for
        # hold / dt steps of the exact discrete lag, whose gain over them is
        # 1 - exp(-hold / T) (the one-step gain when hold == dt).
        est = ActuatorLag(allocator.model, hold)
        self.gain = est.gain
        self.u_est = est.u.copy()
        self.n_active = 0

    def apply_faults(self, t):
        """Faults whose time has come change the plant's limits (the lag's clip) and, if the
        allocator is told, the limits it knows (read at the next allocation)."""
        if self.faults:
            from .actuators import faulted_limits

            n_active = sum(t >= f.t - 1e-9 * self.dt for f in self.faults)
            if n_active != self.n_active:
                self.n_active = n_active
                lo, hi, _ = faulted_limits(self.faults, t, self.dt, self.plant_lower0, self.plant_upper0)
                self.lag.lower, self.lag.upper = lo, hi
                if self.tell:
                    self.known = (lo.copy(), hi.copy())

    def allocate(self, xi, tau, jacobians, mass_inverse):
        lo, hi = self.known
        self.u_est = np.minimum(np.maximum(self.u_est, lo), hi)
        if self.stage == "lag_allocate":
            g, u = self.gain, self.u_est
            rate = g < 1.0
            blo = np.where(rate, np.maximum(u + g * (lo - u), lo), lo)
            bhi = np.where(rate, np.minimum(u + g * (hi - u), hi), hi)
        else:
            blo, bhi = lo, hi
        if jacobians is None:
            return self.allocator.allocate(xi, tau, limits=(blo, bhi))
        return self.allocator.allocate(
            xi, tau, jacobians=jacobians, mass_inverse=mass_inverse, limits=(blo, bhi)
        )

    def command(self, u):
        lo, hi = self.known
        g, est = self.gain, self.u_est
        if self.stage == "hold":
            c = np.asarray(u, dtype=float)
        else:
            inv = est + (u - est) / g
            c = np.where(g >= 1.0, u, np.minimum(np.maximum(inv, lo), hi))
        nxt = np.where(g >= 1.0, c, est + g * (c - est))
        self.u_est = np.minimum(np.maximum(nxt, lo), hi)
        return c


#: Relative size of the allocation residual above which a saturated allocation holds the
#: task laws' integrators (``|A u - tau|_inf > SATURATION_TOL max(1, |tau|_inf)``): the one
#: constant of the Rust core (``rust/sim/simulator.rs``), which the native loop uses too.
SATURATION_TOL: float = _core.SATURATION_TOL


def task_missed(alloc, factors, i, tau) -> bool:
    """Task ``i``'s acceleration miss ``|J_i M^-1 (A u - tau)|`` exceeds
    ``SATURATION_TOL max(1, |J_i M^-1 tau|)`` (rust/actuators/allocator.rs ``task_missed``):
    a prioritized allocation holds the integrators of these tasks only."""
    J = factors.jacobians()[i]
    demand = float(np.linalg.norm(J @ (factors.mass_inverse() @ tau)))
    return bool(alloc.level_costs[i] > SATURATION_TOL**2 * max(1.0, demand) ** 2)


def saturated_allocation(alloc, tau) -> bool:
    """The allocation hit a limit and could not realize ``tau``: the anti-windup condition.

    On such a step the loop advances every task law with zero weights, so a GSTA integrator
    holds its value (conditional integration, the classic anti-windup for integrators behind
    a saturating actuator; Astrom and Hagglund, "Advanced PID Control", 2006, sec. 3.5).
    """
    scale = max(1.0, float(np.max(np.abs(tau))))
    return bool(np.any(alloc.saturated)) and float(np.max(np.abs(alloc.residual))) > SATURATION_TOL * scale
