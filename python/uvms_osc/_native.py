"""The exact-class rule of the native protocol (``docs/design.md``, "The native protocol").

Tasks, task laws and references describe themselves to the Rust core through
``native_spec()``. A subclass may change what its parent computes, so it is mirrored natively
only if it says so by defining ``native_spec`` itself; otherwise the core calls it back (tasks)
or refuses it with a message pointing to ``uvms_osc.simulate`` (laws, references).
"""

from __future__ import annotations

__all__ = ["mirrored"]


def mirrored(obj: object, cls: type) -> bool:
    """True for ``cls`` itself and for a subclass that defines its own ``native_spec``."""
    return type(obj) is cls or "native_spec" in type(obj).__dict__
