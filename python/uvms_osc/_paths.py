"""Key paths in error messages (``tasks[1].frame: ...``): one spelling for every module.

A key that is not a bare TOML key (letters, digits, ``_`` and ``-``) is quoted as a JSON
string, so a key with a space, a dot or a newline cannot make the path unreadable or make the
message start somewhere else (``vehicle."a b": unknown key``); a key that is not a string is
written as its ``repr``.
"""

from __future__ import annotations

import json
import re
from typing import Any

_BARE = re.compile(r"[A-Za-z0-9_-]+")


def key(k: Any) -> str:
    """``k`` as one component of a path."""
    if isinstance(k, str):
        return k if _BARE.fullmatch(k) else json.dumps(k)
    return repr(k)


def key_path(path: str, k: Any) -> str:
    """``path.k``, with ``k`` spelled by :func:`key`."""
    return f"{path}.{key(k)}"
