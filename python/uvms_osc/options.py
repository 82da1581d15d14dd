"""One record of a closed loop's run settings, shared by every loop (MuJoCo's ``mjOption``).

:class:`RunOptions` holds what a run needs beyond the plant, the controller, the laws, the
references and the initial state: the horizon and step, the integrator, the control period,
what is recorded, the sea current, the actuators between the controller and the plant, and
the rank settings of a controller that a loop builds itself. :func:`uvms_osc.simulate`, the
native :class:`uvms_osc.Simulator`, :func:`uvms_osc.simulate_batch`, the study engine and the
robustness campaigns' chunks all take one; their older keyword arguments keep working and are
layered over it (:func:`resolve`).

Every default of a run lives here, once. The record is immutable (``replace`` makes a
changed copy), validated when built, and converts to and from plain data (``to_dict``,
``from_dict``) for study files and for campaign workers in other processes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from ._paths import key_path

__all__ = ["RunOptions", "RECORDS", "resolve"]

#: What a loop records: ``"control"`` one row per control update (every ``control_dt``), or
#: ``"step"`` one row per integration step (every ``dt``). With ``control_dt == dt`` the two
#: are the same.
RECORDS = ("control", "step")

#: The relative slack allowed in ``control_dt / dt`` being an integer (the ratio of two
#: decimal step sizes is rarely an exact binary integer: 0.01 / 0.002 = 4.999999999999999).
_RATIO_SLACK = 1e-9


@dataclasses.dataclass(frozen=True)
class RunOptions:
    """The run settings of one closed loop.

    Attributes
    ----------
    dt : float
        The integration step of the plant, in s (> 0).
    t_final : float
        The horizon, in s (>= 0). A loop takes :attr:`n_steps` ``= round(t_final / dt)``
        integration steps.
    integrator : str
        The plant's integrator, one of :data:`uvms_osc.integrators.INTEGRATORS`
        (``"euler"``, the paper's explicit Euler, by default).
    control_dt : float or None
        The control period, in s: the controller, the task laws (a GSTA integrator advances by
        ``control_dt``) and the allocation run every ``control_dt``, and their output is held
        (zero-order hold) over the integration steps in between. An integer multiple of
        ``dt``; None means ``dt`` (one control update per integration step, the paper's loop).
    record : str
        ``"control"`` (default): one recorded sample per control update; ``"step"``: one per
        integration step (:data:`RECORDS`).
    current : None, array (3,), dict or object
        The sea current the plant moves in, as ``simulate``'s ``current=`` (None: still
        water; :mod:`uvms_osc.currents`). The controller does not know it.
    allocator : uvms_osc.ThrusterAllocator or None
        Real actuators between the controller and the plant (None: ``tau`` is applied as is).
        Its ``priority`` (``"flat"`` or ``"tasks"``) is the allocation's.
    faults : tuple of uvms_osc.ThrusterFault
        Thruster faults on the plant (dead, stuck or weak from a time on); needs an allocator.
        A sequence (or dicts of ``ThrusterFault`` fields) is converted to a tuple. They act
        on the plant at every integration step (``dt``), between control updates too.
    tell_allocator : bool
        Whether the allocator solves within the faulted limits from each fault's time (True)
        or keeps allocating to the nominal ones (False); with a control period it sees a
        fault at the first control update at or after it.
    command_stage : str
        What is sent to the lagged actuators given the allocation,
        :data:`uvms_osc.actuators.COMMAND_STAGES`: ``"hold"`` (the allocation itself, the
        default), ``"lag_inverse"`` or ``"lag_allocate"`` (lag-aware). It runs at control
        updates; the lag-aware stages invert the lag over the hold interval (the command
        held for ``control_dt / dt`` steps of the exact discrete lag).
    rank_threshold : float, sequence of float, or None
        For a loop that builds its own controller (the study engine, a ``simulate_batch``
        dict): the eigenvalue threshold(s) ``eps_i`` of eq. (12), in the task's inverse
        inertia units (1/kg, 1/(kg m^2)); None is the controller's default.
    rank_transition : str or None
        ``"hard"`` or ``"smooth"`` for a controller the loop builds; None is ``"hard"``.
    transition_width : float, sequence of float, or None
        The smooth transition's relative band widths; None is the controller's default.

    Notes
    -----
    A loop handed a ready controller checks the three rank fields against it when they are
    set (:meth:`check_controller`): a run never silently uses other rank settings than the
    ones it was asked for.
    """

    dt: float
    t_final: float
    integrator: str = "euler"
    control_dt: float | None = None
    record: str = "control"
    current: Any = None
    allocator: Any = None
    faults: tuple[Any, ...] = ()
    tell_allocator: bool = True
    command_stage: str = "hold"
    rank_threshold: float | tuple[float, ...] | None = None
    rank_transition: str | None = None
    transition_width: float | tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        from .integrators import INTEGRATORS

        for name in ("dt", "t_final"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError(f"RunOptions.{name}: expected a number of seconds, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not (math.isfinite(self.dt) and self.dt > 0.0):
            raise ValueError(f"RunOptions.dt: expected a finite step > 0 s, got {self.dt!r}")
        if not (math.isfinite(self.t_final) and self.t_final >= 0.0):
            raise ValueError(f"RunOptions.t_final: expected a finite horizon >= 0 s, got {self.t_final!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"RunOptions.integrator: expected one of {INTEGRATORS}, got {self.integrator!r}")
        if self.control_dt is not None:
            c = self.control_dt
            if isinstance(c, bool) or not isinstance(c, int | float):
                raise TypeError(f"RunOptions.control_dt: expected a number of seconds or None, got {c!r}")
            c = float(c)
            if not (math.isfinite(c) and c > 0.0):
                raise ValueError(f"RunOptions.control_dt: expected a finite period > 0 s, got {c!r}")
            ratio = c / self.dt
            k = round(ratio)
            if k < 1 or abs(ratio - k) > _RATIO_SLACK * ratio:
                raise ValueError(
                    f"RunOptions.control_dt: expected an integer multiple of dt = {self.dt!r} s, "
                    f"got {c!r} s ({ratio:.6g} steps)"
                )
            object.__setattr__(self, "control_dt", c)
        from .actuators import COMMAND_STAGES, ThrusterFault

        faults = self.faults
        if faults is None:
            faults = ()
        if isinstance(faults, ThrusterFault | Mapping) or not hasattr(faults, "__iter__"):
            raise TypeError(f"RunOptions.faults: expected a sequence of ThrusterFault, got {faults!r}")
        converted = []
        for i, f in enumerate(faults):
            if isinstance(f, Mapping):
                try:
                    f = ThrusterFault(**dict(f))
                except TypeError as e:
                    raise TypeError(f"RunOptions.faults[{i}]: {e}") from e
            if not isinstance(f, ThrusterFault):
                raise TypeError(f"RunOptions.faults[{i}]: expected a ThrusterFault, got {f!r}")
            converted.append(f)
        object.__setattr__(self, "faults", tuple(converted))
        if not isinstance(self.tell_allocator, bool):
            raise TypeError(f"RunOptions.tell_allocator: expected a bool, got {self.tell_allocator!r}")
        if self.command_stage not in COMMAND_STAGES:
            raise ValueError(
                f"RunOptions.command_stage: expected one of {COMMAND_STAGES}, got {self.command_stage!r}"
            )
        if self.record not in RECORDS:
            raise ValueError(f"RunOptions.record: expected one of {RECORDS}, got {self.record!r}")
        if self.rank_transition not in (None, "hard", "smooth"):
            raise ValueError(
                f"RunOptions.rank_transition: expected 'hard', 'smooth' or None, got {self.rank_transition!r}"
            )
        for name in ("rank_threshold", "transition_width"):
            value = getattr(self, name)
            if value is None or isinstance(value, int | float) and not isinstance(value, bool):
                continue
            try:
                object.__setattr__(self, name, tuple(float(v) for v in value))
            except (TypeError, ValueError) as e:
                raise TypeError(
                    f"RunOptions.{name}: expected a number, a sequence of numbers or None, got {value!r}"
                ) from e

    # --- derived ---------------------------------------------------------------------------
    @property
    def n_steps(self) -> int:
        """The number of integration steps, ``round(t_final / dt)``."""
        return int(round(self.t_final / self.dt))

    @property
    def control_every(self) -> int:
        """Integration steps per control update: ``round(control_dt / dt)``, 1 without one."""
        return 1 if self.control_dt is None else int(round(self.control_dt / self.dt))

    @property
    def control_period(self) -> float:
        """The control period in s: ``control_dt``, or ``dt`` when it is None."""
        return self.dt if self.control_dt is None else self.control_dt

    def replace(self, **changes: Any) -> RunOptions:
        """A copy with ``changes`` applied (validated); an unknown name is a TypeError."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise TypeError(f"RunOptions has no field {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    def controller_settings(self) -> dict[str, Any]:
        """The keyword arguments of ``TaskPriorityController`` for a loop that builds one:
        ``rank_threshold`` (None: the default), ``rank_transition``, ``transition_width``."""
        return {
            "rank_threshold": _listify(self.rank_threshold),
            "rank_transition": self.rank_transition or "hard",
            "transition_width": _listify(self.transition_width),
        }

    def check_controller(self, controller: Any) -> None:
        """Raise ValueError if a rank field set here disagrees with ``controller``'s own."""
        import numpy as np

        if self.rank_transition is not None:
            have = getattr(controller, "rank_transition", "hard")
            if have != self.rank_transition:
                raise ValueError(
                    f"RunOptions.rank_transition is {self.rank_transition!r}, "
                    f"but the controller's is {have!r}"
                )
        for name, attr in (("rank_threshold", "rank_thresholds"), ("transition_width", "transition_widths")):
            want = getattr(self, name)
            have = getattr(controller, attr, None)
            if want is None or have is None:
                continue
            if name == "transition_width" and getattr(controller, "rank_transition", "hard") == "hard":
                continue  # a hard transition has no width: nothing to disagree with
            want_arr = np.broadcast_to(np.asarray(want, dtype=float), np.shape(have))
            if not np.array_equal(want_arr, np.asarray(have, dtype=float)):
                raise ValueError(
                    f"RunOptions.{name} is {want!r}, but the controller's {attr} are {list(have)!r}"
                )

    # --- plain data ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The record as plain data (for a study file or a worker process). ``allocator``
        and an object ``current`` are not plain data: a set one is a TypeError (the study
        engine describes them by their settings instead)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "allocator":
                if value is not None:
                    raise TypeError("RunOptions.to_dict: an allocator object is not plain data")
                continue
            if f.name == "current" and value is not None:
                value = _plain_current(value)
            if f.name == "faults":
                value = [fault.native_spec() for fault in value]
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], path: str = "options") -> RunOptions:
        """The inverse of :meth:`to_dict`; an unknown key is a ValueError naming ``path.key``."""
        if not isinstance(data, Mapping):
            raise TypeError(f"{path}: expected a table of run options, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)} - {"allocator"}
        unknown = sorted(set(data) - names, key=str)
        if unknown:
            raise ValueError(
                f"{key_path(path, unknown[0])}: unknown run option (known: {', '.join(sorted(names))})"
            )
        missing = [k for k in ("dt", "t_final") if k not in data]
        if missing:
            raise ValueError(f"{path}.{missing[0]}: required")
        try:
            return cls(**dict(data))
        except (TypeError, ValueError) as e:
            raise type(e)(f"{path}: {e}") from e


_UNSET: Any = object()


def resolve(options: RunOptions | None = None, **legacy: Any) -> RunOptions:
    """The run options of a loop called with ``options`` and/or its older keyword arguments.

    ``legacy`` holds the keyword arguments a caller passed explicitly (a value of
    :data:`_UNSET`, or a missing name, means "not given"); each one given overrides the same
    field of ``options``, so falsy values (``dt=0`` is an error, ``t_final=0`` a run of no
    steps) are honoured, never replaced by a default. Without ``options``, ``dt`` and
    ``t_final`` must be given.
    """
    given = {k: v for k, v in legacy.items() if v is not _UNSET}
    if options is None:
        missing = [k for k in ("t_final", "dt") if k not in given]
        if missing:
            raise TypeError(f"missing {' and '.join(missing)} (or options=RunOptions(...))")
        return RunOptions(**given)
    if not isinstance(options, RunOptions):
        raise TypeError(f"options: expected a uvms_osc.RunOptions, got {type(options).__name__}")
    return options.replace(**given) if given else options


def _listify(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _plain_current(current: Any) -> Any:
    import numpy as np

    if isinstance(current, Mapping):
        return dict(current)
    spec = getattr(current, "native_spec", None)
    if callable(spec):
        return dict(spec())
    if callable(current):
        raise TypeError("RunOptions.to_dict: a callable current is not plain data")
    return np.asarray(current, dtype=float).tolist()
