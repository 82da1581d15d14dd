"""One registry of kinds: tasks, task laws, references and currents, from plain data.

Every built-in piece describes itself as a dict with a ``"kind"`` (its ``native_spec()``,
``docs/design.md``, "The native protocol"); :func:`from_spec` is the inverse, so
``from_spec("law", GSTA(A=2.0).native_spec())`` is an equal ``GSTA``. A study file writes the
same dicts (robosuite's ``"type"`` style): ``{ kind = "gsta", A = 1.0, B = 1.0 }``.

A user adds a kind with :func:`register` (``register("law", "my_law", MyLaw)``): the factory
is called with the dict's other entries as keyword arguments. The exact-class rule of the
native protocol is untouched: a registered subclass runs natively only if it defines its own
``native_spec`` (:func:`uvms_osc._native.mirrored`).

Categories (:data:`CATEGORIES`):

- ``"task"``: ``frame`` (:class:`~uvms_osc.FrameTask`), ``position``, ``joint``;
- ``"law"``: ``pd``, ``gsta``;
- ``"reference"``: ``pose``, ``joint``, ``min_jerk_waypoints`` (the native kinds), plus the
  study builders of :mod:`uvms_osc.studies.references` (``hold``, ``waypoints``,
  ``posture``, ``carry_then_reach``), which also need the study's model and state;
- ``"current"``: ``constant``, ``sinusoid``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any

from .._paths import key_path

__all__ = ["CATEGORIES", "register", "registered", "needs_context", "from_spec", "factory", "check_arguments"]

CATEGORIES = ("task", "law", "reference", "current")

_REGISTRY: dict[str, dict[str, Callable[..., Any]]] = {c: {} for c in CATEGORIES}
#: (category, kind) of the factories that take the study's context first
_CONTEXT: set[tuple[str, str]] = set()


def register(
    category: str, kind: str, factory: Callable[..., Any], *, replace: bool = False, context: bool = False
) -> None:
    """Make ``{"kind": kind, ...}`` build ``factory(**rest)`` in ``category``.

    ``context=True``: the factory is a study builder, called as ``factory(ctx, **rest)`` with
    the study's :class:`~uvms_osc.studies.references.Context` (model, initial state, horizon,
    the task and the other references). A name already taken is a ValueError unless
    ``replace``; built-in kinds can be replaced only explicitly.
    """
    if category not in _REGISTRY:
        raise ValueError(f"category: expected one of {CATEGORIES}, got {category!r}")
    if not isinstance(kind, str) or not kind:
        raise TypeError(f"kind: expected a non-empty string, got {kind!r}")
    if not callable(factory):
        raise TypeError(f"factory: expected a callable, got {factory!r}")
    if kind in _REGISTRY[category] and not replace:
        raise ValueError(f"{category} kind {kind!r} is already registered (pass replace=True)")
    _REGISTRY[category][kind] = factory
    if context:
        _CONTEXT.add((category, kind))
    else:
        _CONTEXT.discard((category, kind))


def needs_context(category: str, kind: str) -> bool:
    """True for a study builder (registered with ``context=True``)."""
    return (category, kind) in _CONTEXT


def registered(category: str) -> list[str]:
    """The kinds of ``category``, sorted."""
    if category not in _REGISTRY:
        raise ValueError(f"category: expected one of {CATEGORIES}, got {category!r}")
    return sorted(_REGISTRY[category])


def factory(category: str, kind: Any, path: str = "kind") -> Callable[..., Any]:
    """The factory of ``kind`` in ``category``; an unknown kind is a ValueError naming ``path``."""
    if category not in _REGISTRY:
        raise ValueError(f"category: expected one of {CATEGORIES}, got {category!r}")
    try:
        return _REGISTRY[category][kind]
    except (KeyError, TypeError):
        raise ValueError(
            f"{path}: unknown {category} kind {kind!r} (known: {', '.join(registered(category))})"
        ) from None


def check_arguments(
    fn: Callable[..., Any], args: Mapping[str, Any], path: str, skip: int = 0, also: tuple = ("kind",)
) -> None:
    """Raise ValueError naming ``path.key`` for an argument ``fn`` does not take, or a missing
    required one. ``skip`` leading positional parameters are supplied by the caller."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # builtins without a signature: let the call decide
        return
    params = list(sig.parameters.values())[skip:]
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return
    names = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    for key in args:
        if key not in names:
            known = ", ".join([*also, *sorted(names)])
            raise ValueError(f"{key_path(path, key)}: unknown key (known: {known})")
    for p in params:
        if (
            p.default is p.empty
            and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
            and p.name not in args
        ):
            raise ValueError(f"{path}.{p.name}: required")


def from_spec(category: str, spec: Mapping[str, Any], path: str | None = None, context: Any = None) -> Any:
    """Build a piece of ``category`` from its plain-data dict (the inverse of ``native_spec()``).

    ``path`` names the dict in error messages (default: the category); ``context`` is the
    study context a builder kind needs (:func:`register`).
    """
    path = path or category
    if not isinstance(spec, Mapping):
        raise TypeError(f"{path}: expected a table with a 'kind', got {type(spec).__name__}")
    if "kind" not in spec:
        raise ValueError(f"{path}.kind: required (known: {', '.join(registered(category))})")
    rest = {k: v for k, v in spec.items() if k != "kind"}
    fn = factory(category, spec["kind"], f"{path}.kind")
    ctx = needs_context(category, spec["kind"])
    if ctx and context is None:
        raise ValueError(f"{path}: the {category} kind {spec['kind']!r} is built within a study")
    check_arguments(fn, rest, path, skip=1 if ctx else 0)
    try:
        return fn(context, **rest) if ctx else fn(**rest)
    except (TypeError, ValueError) as e:
        raise type(e)(f"{path}: {e}") from e


# --------------------------------------------------------------------------- built-ins
def _builtins() -> None:
    from ..control.laws import GSTA, PD
    from ..currents import ConstantCurrent, SinusoidalCurrent
    from ..tasks import FrameTask, JointTask, PositionTask
    from ..trajectories import JointReference, MinJerkWaypoints, PoseReference

    def joint_task(n_joints: int | None = None) -> JointTask:
        return JointTask(n_joints)

    def min_jerk_waypoints(times, positions, quaternions=None, rotation_vectors=None) -> MinJerkWaypoints:
        """``MinJerkWaypoints`` from its ``native_spec()``: unit quaternions are kept as given
        (the constructor's normalisation could move their last bit), and the derived
        ``rotation_vectors`` are recomputed from them as the constructor does."""
        import numpy as np

        from .. import quaternion as quat

        w = MinJerkWaypoints(times, positions, quaternions)
        if quaternions is not None:
            q = np.array(quaternions, dtype=float)
            if q.shape == w.quaternions.shape and np.allclose(q, w.quaternions, rtol=0.0, atol=1e-12):
                w.quaternions = q
                w.rotation_vectors = np.array(
                    [quat.log(quat.multiply(q[k + 1], quat.conjugate(q[k]))) for k in range(q.shape[0] - 1)]
                ).reshape(-1, 3)
        return w

    for kind, fn in (("frame", FrameTask), ("position", PositionTask), ("joint", joint_task)):
        register("task", kind, fn)
    register("law", "pd", PD)
    register("law", "gsta", GSTA)
    register("reference", "pose", PoseReference)
    register("reference", "joint", JointReference)
    register("reference", "min_jerk_waypoints", min_jerk_waypoints)
    register("current", "constant", ConstantCurrent)
    register("current", "sinusoid", SinusoidalCurrent)


_builtins()
