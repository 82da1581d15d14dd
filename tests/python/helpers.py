"""Shared test helpers: the one array comparison of the test suite.

``assert_close(actual, desired, tol)`` passes when ``max |actual - desired| <= tol * scale``
with ``scale = max(1, max|desired| / unit)``: quantities up to ``unit`` in magnitude are
compared absolutely at ``tol``, larger ones relative to their size. On failure the message
says where the arrays differ (the worst index, both values, how many entries are off).
"""

from __future__ import annotations

import numpy as np

from uvms_osc.tasks import Task

__all__ = ["assert_close", "assert_same_numbers", "CLEAN", "expect", "run_isolated", "Scripted"]


def assert_close(actual, desired, tol: float, *, unit: float = 1.0, what: str = "") -> None:
    """Assert ``actual`` equals ``desired`` to ``tol`` (absolute up to ``unit``, then relative)."""
    a = np.asarray(actual, dtype=float)
    d = np.asarray(desired, dtype=float)
    label = f"{what}: " if what else ""
    assert a.shape == d.shape, f"{label}shape {a.shape} != expected {d.shape}"
    if d.size == 0:
        return
    bound = tol * max(1.0, float(np.max(np.abs(d))) / unit)
    diff = np.abs(a - d)
    bad = ~(diff <= bound)  # NaN counts as a difference
    if not bad.any():
        return
    worst = np.unravel_index(int(np.argmax(np.where(np.isnan(diff), np.inf, diff))), d.shape)
    where = "" if d.ndim == 0 else f" at index {tuple(int(i) for i in worst)}"
    raise AssertionError(
        f"{label}{int(bad.sum())} of {d.size} entries differ by more than {bound:.3e};"
        f" worst{where}: got {float(a[worst])!r}, expected {float(d[worst])!r} (|diff| {diff[worst]:.3e})"
    )


def assert_same_numbers(shipped, generated, path: str = "", ulps: int = 4) -> None:
    """Assert two parsed documents (dicts, lists, numbers, strings) have the same structure
    and every number within ``ulps`` units in the last place.

    For generated data compared against a committed file: the file was written on one CPU, and
    NumPy's SIMD kernels may round the last digit differently on another, so such a test
    compares parsed numbers, never the text. ``path`` names the first entry that differs."""
    if isinstance(shipped, dict):
        assert isinstance(generated, dict) and shipped.keys() == generated.keys(), path
        for key in shipped:
            assert_same_numbers(shipped[key], generated[key], f"{path}.{key}", ulps)
    elif isinstance(shipped, list):
        assert isinstance(generated, list) and len(shipped) == len(generated), path
        for i, (x, y) in enumerate(zip(shipped, generated)):
            assert_same_numbers(x, y, f"{path}[{i}]", ulps)
    elif isinstance(shipped, float | int) and not isinstance(shipped, bool):
        x, y = float(shipped), float(generated)
        assert abs(x - y) <= ulps * np.spacing(max(abs(x), abs(y))), (path, x, y)
    else:
        assert shipped == generated, path


#: The exception classes a bad argument may raise (never a Rust panic).
CLEAN = (ValueError, KeyError, TypeError)


def expect(kinds, fn, *args, match=None, **kwargs):
    """Call ``fn``; it must raise one of ``kinds`` (never a pyo3 PanicException or a
    RuntimeError from a caught panic) with a message matching ``match``."""
    import re

    try:
        fn(*args, **kwargs)
    except BaseException as e:  # noqa: BLE001 - a PanicException derives from BaseException
        assert type(e).__name__ != "PanicException", f"Rust panic surfaced: {e}"
        assert isinstance(e, kinds), f"expected {kinds}, got {type(e).__name__}: {e}"
        if match is not None:
            assert re.search(match, str(e)), f"message {str(e)!r} does not match {match!r}"
        return e
    raise AssertionError(f"{getattr(fn, '__name__', fn)} raised nothing")


def run_isolated(code: str):
    """Run ``code`` in a fresh interpreter; it must print "start" before the risky call (so a
    broken setup is an error, not the expected failure)."""
    import subprocess
    import sys
    import textwrap

    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120
    )
    if not proc.stdout.startswith("start"):
        raise RuntimeError(f"the isolated setup failed: {proc.stderr.strip()[-500:]}")
    return proc


class Scripted(Task):
    """A user task whose Jacobian / bias acceleration answers are set by the test."""

    dim = 1

    def __init__(self):
        self.J = None
        self.b = None
        self.fail = False

    def jacobian(self, model, xi):
        if self.fail:
            raise RuntimeError("user task failed")
        if self.J is not None:
            return self.J
        return np.asarray(model.frame_jacobian(xi, "base"))[2:3]

    def bias_acceleration(self, model, xi, zeta):
        if self.b is not None:
            return self.b
        return np.asarray(model.frame_bias_acceleration(xi, zeta, "base"))[2:3]
