"""Sea currents for :func:`uvms_osc.simulate` and :class:`uvms_osc.Simulator`.

A current is a uniform, irrotational inertial flow with velocity ``v_c(t)`` (m/s) and
acceleration ``a_c(t) = dv_c/dt`` (m/s²). The plant's damping and added-mass terms act on
the velocity relative to the water, and an accelerating current adds its Froude-Krylov and
added-mass force (``uvms_osc.reference.model``, ``rust/hydro/current.rs``; Fossen 2011,
Sec. 10.3). The controller's model does not know the current.

Each class here is a callable ``t -> (v_c, a_c)`` (what :func:`uvms_osc.simulate` takes)
and has ``native_spec()``, the plain-data dict the native loop evaluates itself.
``simulate`` also takes any callable ``t -> (v_c, a_c)``; ``Simulator`` takes these
objects, their dicts, or a constant velocity. Within a step the current is held at its
value at the step's start, as ``tau`` is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["ConstantCurrent", "SinusoidalCurrent", "current_from_spec"]


def _vec3(x: ArrayLike, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected 3 finite numbers (inertial frame), got {x!r}")
    return a


class ConstantCurrent:
    """``v_c = velocity``, ``a_c = 0``."""

    def __init__(self, velocity: ArrayLike) -> None:
        self.velocity = _vec3(velocity, "velocity")

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(v_c, a_c)`` at time ``t`` (s): the velocity (3,, m/s) and zero acceleration (3,)."""
        return self.velocity.copy(), np.zeros(3)

    def native_spec(self) -> dict[str, Any]:
        """``{"kind": "constant", "velocity": [x, y, z]}`` (m/s, inertial), for the native loop."""
        return {"kind": "constant", "velocity": self.velocity.tolist()}

    def __repr__(self) -> str:
        return f"ConstantCurrent({self.velocity.tolist()})"


class SinusoidalCurrent:
    """``v_c(t) = mean + amplitude sin(2 pi t / period + phase)`` and its derivative
    ``a_c(t) = amplitude (2 pi / period) cos(2 pi t / period + phase)``: a tidal or swell
    component on a mean current."""

    def __init__(self, mean: ArrayLike, amplitude: ArrayLike, period: float, phase: float = 0.0) -> None:
        self.mean = _vec3(mean, "mean")
        self.amplitude = _vec3(amplitude, "amplitude")
        self.period = float(period)
        self.phase = float(phase)
        if not (math.isfinite(self.period) and self.period > 0.0):
            raise ValueError(f"period: expected a positive finite number, got {period!r}")
        if not math.isfinite(self.phase):
            raise ValueError(f"phase: expected a finite number, got {phase!r}")

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(v_c(t), a_c(t))`` at time ``t`` (s): (3,) m/s and (3,) m/s^2, inertial frame."""
        w = 2.0 * math.pi / self.period
        s, c = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        return self.mean + self.amplitude * s, self.amplitude * (w * c)

    def native_spec(self) -> dict[str, Any]:
        """``{"kind": "sinusoid", "mean", "amplitude", "period", "phase"}`` (m/s, s, rad)."""
        return {
            "kind": "sinusoid",
            "mean": self.mean.tolist(),
            "amplitude": self.amplitude.tolist(),
            "period": self.period,
            "phase": self.phase,
        }

    def __repr__(self) -> str:
        return (
            f"SinusoidalCurrent(mean={self.mean.tolist()}, amplitude={self.amplitude.tolist()}, "
            f"period={self.period}, phase={self.phase})"
        )


def current_from_spec(spec: Any) -> Any:
    """A current object from ``native_spec()``'s dict, a constant velocity, or itself."""
    if spec is None or callable(spec):
        return spec
    if isinstance(spec, dict):
        kind = spec.get("kind")
        if kind == "constant":
            return ConstantCurrent(spec["velocity"])
        if kind == "sinusoid":
            return SinusoidalCurrent(spec["mean"], spec["amplitude"], spec["period"], spec.get("phase", 0.0))
        raise ValueError(f"current.kind: expected 'constant' or 'sinusoid', got {kind!r}")
    return ConstantCurrent(spec)
