"""A worker process for the fuzz targets, so that a crash or a hang is a finding, not the end
of the run.

Each example runs one *case* (a function of ``fuzz_cases``) in a long-lived child process
(spawned once per session, respawned after it dies). The parent sends ``(case, args)``
pickled through a pipe and waits at most ``timeout`` seconds for the answer:

- ``Outcome("ok", value)``: the case returned ``value`` (a small summary);
- ``Outcome("raised", ...)``: it raised; ``names`` are the exception's class and its bases
  (so ``ModelError`` carries ``ValueError``), ``message`` is ``str(e)``;
- ``Outcome("crashed", ...)``: the child died (a segfault, an abort, ``os._exit``);
- ``Outcome("hung", ...)``: no answer within ``timeout``; the child is killed.

A crash or a hang is therefore reported against the input that caused it, and Hypothesis
shrinks it like any other failure. Arguments that pickling would normalise (a strided view
becomes contiguous; ``object()`` does not pickle) travel as the markers :class:`Strided`,
:class:`Transposed` and :class:`Opaque`, which :func:`materialize` turns into the real thing
in the child.
"""

from __future__ import annotations

import multiprocessing
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Outcome", "Worker", "Strided", "Transposed", "Opaque", "materialize"]


@dataclass(frozen=True)
class Strided:
    """``np.repeat(values, step, axis=0)[::step]``: equal values, not contiguous."""

    values: Any
    step: int = 2


@dataclass(frozen=True)
class Transposed:
    """``np.asarray(values).T.copy().T``: a Fortran-ordered (column-major) array."""

    values: Any


@dataclass(frozen=True)
class Opaque:
    """``object()`` in the child: a value of a type nothing accepts."""

    label: str = "object"


def materialize(x: Any) -> Any:
    """Turn the markers inside ``x`` (lists, tuples and dicts are walked) into real values."""
    if isinstance(x, Strided):
        a = np.asarray(materialize(x.values))
        return np.repeat(a, x.step, axis=0)[:: x.step] if a.ndim else a
    if isinstance(x, Transposed):
        a = np.asarray(materialize(x.values))
        return np.asfortranarray(a)
    if isinstance(x, Opaque):
        return object()
    if isinstance(x, list):
        return [materialize(v) for v in x]
    if isinstance(x, tuple):
        return tuple(materialize(v) for v in x)
    if isinstance(x, dict):
        return {k: materialize(v) for k, v in x.items()}
    return x


@dataclass
class Outcome:
    kind: str  # "ok" | "raised" | "crashed" | "hung"
    value: Any = None
    names: list[str] = field(default_factory=list)
    message: str = ""
    detail: str = ""

    def raised(self, *names: str) -> bool:
        return self.kind == "raised" and any(n in self.names for n in names)


def _serve(conn) -> None:  # pragma: no cover - runs in the child
    import warnings

    import fuzz_cases

    # A cast that silently drops data is a finding too: complex to float64 warns only.
    warnings.filterwarnings("error", category=getattr(np, "exceptions", np).ComplexWarning)

    while True:
        try:
            case, args = conn.recv()
        except EOFError:
            return
        try:
            value = getattr(fuzz_cases, case)(*materialize(args))
            answer = Outcome("ok", value)
        except BaseException as e:  # noqa: BLE001 - a PanicException derives from BaseException
            answer = Outcome(
                "raised",
                names=[c.__name__ for c in type(e).__mro__],
                message=str(e),
                detail="".join(traceback.format_exception(type(e), e, e.__traceback__))[-3000:],
            )
        try:
            conn.send(answer)
        except Exception as e:  # an unpicklable summary is the case's bug, not the core's
            conn.send(Outcome("raised", names=["PicklingError"], message=str(e)))


class Worker:
    """The parent's handle on the child; :meth:`call` runs one case."""

    def __init__(self, timeout: float = 60.0, progress: str | None = None):
        self.timeout = timeout
        self.progress = progress  # a file that holds the count of calls, every 200
        self._ctx = multiprocessing.get_context("spawn")
        self._proc = None
        self._conn = None
        self.calls = 0

    def _start(self) -> None:
        parent, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_serve, args=(child,), daemon=True)
        self._proc.start()
        child.close()
        self._conn = parent

    def close(self) -> None:
        if self._proc is not None:
            self._conn.close()
            self._proc.join(timeout=5)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        self._proc = self._conn = None

    def call(self, case: str, *args: Any, timeout: float | None = None) -> Outcome:
        if self._proc is None or not self._proc.is_alive():
            self._start()
        self.calls += 1
        if self.progress and self.calls % 200 == 0:
            with open(self.progress, "w") as fh:
                fh.write(f"{self.calls}\n")
        self._conn.send((case, args))
        wait = self.timeout if timeout is None else timeout
        try:
            ready = self._conn.poll(wait)
        except (EOFError, OSError):
            ready = True
        if not ready:
            self._proc.kill()
            self._proc.join()
            self._proc = None
            return Outcome("hung", message=f"{case}: no answer within {wait} s")
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            self._proc.join(timeout=5)
            code = self._proc.exitcode
            self._proc = None
            return Outcome("crashed", message=f"{case}: the worker died (exit code {code})")
