"""The one JSON encoder of heaptransient: what every JSON file and every ``--json`` line goes through.

:func:`jsonable` turns results into plain JSON types (dict keys as strings, tuples as
lists, numpy scalars and arrays unwrapped, paths as strings, NaN as ``None``, ±inf as
``"inf"`` / ``"-inf"``: strict JSON, which any reader takes); :func:`write_json` writes
one file atomically. ``strict=False`` keeps NaN and ±inf as the tokens ``NaN``,
``Infinity``, ``-Infinity`` (JSON5, which Python's :mod:`json` reads back): the
``progress.jsonl`` of :class:`heaptransient.sweep.RunLog` is written so, because a
resumed command must compute with exactly the values the interrupted one stored.
"""

from __future__ import annotations

import json
import math
from pathlib import Path, PurePath
from typing import Any

from heaptransient.tools.paths import atomic_write_text


def jsonable(obj: Any, *, strict: bool = True) -> Any:
    """Plain JSON types: numpy scalars and arrays unwrapped, paths as strings; non-finite floats as
    None / "inf" / "-inf" (``strict=False``: left as they are)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v, strict=strict) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v, strict=strict) for v in obj]
    if hasattr(obj, "ndim") and hasattr(obj, "tolist"):  # numpy arrays and scalars (numpy is not imported here)
        return jsonable(obj.tolist() if obj.ndim else obj.item(), strict=strict)
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, PurePath):
        return str(obj)
    if strict and isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def dumps(obj: Any, *, strict: bool = True, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`jsonable` ``(obj, strict=strict)`` (one line unless ``indent``)."""
    return json.dumps(jsonable(obj, strict=strict), **kwargs)


def write_json(path: str | Path, obj: Any, *, indent: int | None = 2) -> Path:
    """Write :func:`jsonable` ``(obj)`` to ``path`` (ending in a newline) atomically: a reader never sees half a file."""
    path = Path(path)
    atomic_write_text(path, dumps(obj, indent=indent) + "\n")
    return path
