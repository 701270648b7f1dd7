"""The one CSV writer of heaptransient: a table of dict rows.

Every table (``heaptransient sweep``, the benchmark's ``runs.csv`` / ``targets.csv``)
has the same format: a header line of the columns, one line per row, the values as
the :mod:`csv` module writes them (``str``: floats round-trip), ``None`` and missing
values empty, a row's keys beyond the columns dropped, ``\\r\\n`` line ends.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from heaptransient.tools.paths import atomic_write_text


def cells(row: Mapping[str, Any], columns: Sequence[str]) -> list:
    """The CSV cells of ``row`` (None as empty); keys beyond ``columns`` are dropped."""
    return ["" if row.get(k) is None else row.get(k) for k in columns]


def csv_text(rows: Iterable[Mapping[str, Any]], columns: Sequence[str], *, header: bool = True) -> str:
    """The table as text: the header (unless ``header=False``), then one line per row."""
    buffer = io.StringIO(newline="")
    writer = csv.writer(buffer)
    if header:
        writer.writerow(columns)
    for row in rows:
        writer.writerow(cells(row, columns))
    return buffer.getvalue()


def write_table(rows: Iterable[Mapping[str, Any]], path: Any, columns: Sequence[str]) -> Any:
    """Write ``rows`` with ``columns`` to an open text file, or to a path atomically (its folder made); returns it."""
    text = csv_text(rows, columns)
    if hasattr(path, "write"):
        path.write(text)
        return path
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)  # a reader never sees half a table, nor an interrupted write
    return path
