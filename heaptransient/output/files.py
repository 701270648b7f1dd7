"""The files of a run directory: their names, their format version, and one checking reader per kind.

A run directory (written by :func:`heaptransient.rundirs.run_to_directory`) holds::

    RUN_DIR/
      scene.json        the scene (Scene.to_dict()) and the format_version, written before the run starts
      states.h5         py-pde FileStorage: every stored u at its time t* (heaptransient.output.storage)
      states.nc         the same states and the diagnostics, netCDF-4/CF with coordinates t, z and units
                        (heaptransient.output.netcdf; written when the run ends or is interrupted)
      diagnostics.csv   one row per stored time: t and the diagnostics of the run's kind
      summary.json      Result.summary(), the scene and the format_version (status "interrupted" if stopped)
      checkpoint.npz    what --resume continues from (heaptransient.output.checkpoint)
      profile.png  timeseries.png  kymograph.png  animation.mp4 (or .gif)

Every file carries the run-file :data:`FORMAT_VERSION` (``format_version`` in the JSON
files and in the checkpoint, an attribute of ``states.h5``, ``heaptransient_format_version``
in ``states.nc``); a file without one was
written before versions existed (format 0, heaptransient up to the re-layout 622578a)
and is read as such. A file of a newer format is refused with one line naming it and
saying to upgrade heaptransient (:func:`check_format_version`).

Every file a command reads goes through one reader per kind: :func:`read_scene_file`,
:func:`read_summary`, :func:`read_diagnostics`, :func:`read_npz` (under the checkpoints),
:func:`heaptransient.output.storage.open_states` for ``states.h5`` and
:func:`heaptransient.output.netcdf.read_states_nc` for ``states.nc``. Each raises one
:class:`~heaptransient.errors.RunFileError` that starts with the file's path and says
what is wrong and how to fix it — never a traceback from h5py, numpy or json, never an
invitation to unpickle.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import zipfile
import zlib
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.errors import InputError, RunFileError

if TYPE_CHECKING:
    from heaptransient.config.scene import Scene

STATES = "states.h5"
STATES_NC = "states.nc"
DIAGNOSTICS = "diagnostics.csv"
SUMMARY = "summary.json"
SCENE = "scene.json"
CHECKPOINT = "checkpoint.npz"

RUN_FILES = (SCENE, STATES, DIAGNOSTICS, SUMMARY, CHECKPOINT, STATES_NC)
"""The files of a run directory (besides the plots and animation)."""

PICTURE_FILES = ("profile.png", "timeseries.png", "kymograph.png", "animation.mp4", "animation.gif")
"""The plots and animation a run may add to its directory (beside :data:`RUN_FILES`)."""

FORMAT_VERSION = 1
"""The run-file format this heaptransient writes; it reads this one and every older one (0: unversioned)."""

# what the messages about damaged run files say; the fix is the same for every file
REMAKE = "delete the run directory and run the scene again"
NOT_OURS = "it is damaged, or not a heaptransient"
UPGRADE = "upgrade heaptransient (pip install --upgrade heaptransient) to read it"

_SUMMARY_FIX = (
    f"if the run was interrupted, delete {SUMMARY} and resume it (heaptransient run --resume RUN_DIR); else {REMAKE}"
)
_SCENE_FIX = f"restore it (the scene is also in {SUMMARY} as scene_fields), or {REMAKE}"


def check_format_version(path: Path, version: Any, what: str) -> int:
    """The run-file format of ``path`` (``version`` as stored there; None: absent, format 0).

    A version newer than :data:`FORMAT_VERSION` raises one
    :class:`~heaptransient.errors.RunFileError` naming the file and saying to upgrade
    heaptransient; one that is not a whole number ≥ 1 says the ``what`` is damaged.
    """
    if version is None:
        return 0
    if isinstance(version, np.ndarray) and version.ndim == 0:  # the entry of a checkpoint
        version = version.item()
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise RunFileError(path, f"its format_version {version!r} is not a format number: {NOT_OURS} {what}; {REMAKE}")
    if version > FORMAT_VERSION:
        raise RunFileError(
            path,
            f"was written by a newer heaptransient (run-file format {version}; this one reads "
            f"formats up to {FORMAT_VERSION}): {UPGRADE}",
        )
    return version


def check_run_dir(run_dir: str | Path, what: str = "a heaptransient run directory") -> Path:
    """``run_dir`` as a Path if it is a directory holding at least one of :data:`RUN_FILES`.

    Otherwise one :class:`~heaptransient.errors.RunFileError` says that there is no
    such directory, or that it is not ``what``.
    """
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise RunFileError(run_dir, f"no such directory; give {what}")
    if not run_dir.is_dir():
        raise RunFileError(run_dir, f"is not a directory; give {what}")
    if not any((run_dir / name).exists() for name in RUN_FILES):
        raise RunFileError(
            run_dir, f"holds none of the files a run writes ({', '.join(RUN_FILES)}): this is not {what}"
        )
    return run_dir


def require_file(path: Path, why: str) -> None:
    """RunFileError unless ``path`` is a file: "missing: ``why``" (what the absence means)."""
    if path.is_file():
        return
    if path.exists():
        raise RunFileError(path, f"is not a regular file; {REMAKE}")
    raise RunFileError(path, f"missing: {why}")


def read_text(path: Path, what: str, fix: str) -> str:
    """The UTF-8 text of ``path`` (a ``what``); RunFileError, ending with ``fix``, if it is missing, empty or not text."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise RunFileError(path, f"cannot be read ({err.strerror or err})") from None
    if not raw:
        raise RunFileError(path, f"is empty (0 bytes): the file was cut short; {fix}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = "\0"
    if "\0" in text:
        raise RunFileError(path, f"is not text (binary data): {NOT_OURS} {what}; {fix}")
    return text


def is_number(value: Any) -> bool:
    """A JSON number (bool is not one)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_JSON_KINDS = {dict: "object", list: "array", str: "string", bool: "boolean", int: "number", float: "number"}


def json_kind(value: Any) -> str:
    """The JSON name of ``value``'s type (object, array, string, number, boolean, null), for messages."""
    return "null" if value is None else _JSON_KINDS.get(type(value), type(value).__name__)


def read_json_object(path: str | Path, what: str, fix: str = REMAKE) -> dict:
    """The JSON object in ``path`` (a ``what``, e.g. "scene"); one RunFileError naming the file otherwise.

    Missing, empty, not UTF-8 text, not JSON (e.g. truncated), or JSON that is not
    an object: each message says so and ends with ``fix``.
    """
    path = Path(path)
    text = read_text(path, what, fix)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise RunFileError(
            path,
            f"is not valid JSON ({err.msg}: line {err.lineno}, column {err.colno}): it is truncated or corrupt; {fix}",
        ) from None
    except RecursionError:
        raise RunFileError(path, f"is not valid JSON (nested too deeply): it is corrupt; {fix}") from None
    if not isinstance(data, dict):
        raise RunFileError(
            path,
            f"holds a JSON {json_kind(data)} where the object of a {what} was expected: {NOT_OURS} {what}; {fix}",
        )
    return data


def read_scene_file(path: str | Path) -> Scene:
    """The :class:`~heaptransient.config.scene.Scene` of a run's ``scene.json``.

    The file must hold a JSON object of a format this heaptransient reads
    (:func:`check_format_version`) whose sections (material, channel, drive, bottom,
    numerics, run) are objects, ``feed`` an object or null, ``name`` a string, and
    which :meth:`Scene.from_dict` accepts; otherwise one
    :class:`~heaptransient.errors.RunFileError` names the file — wrapping the
    :class:`~heaptransient.config.scene.SceneError` of an invalid field.
    """
    from heaptransient.config.scene import Scene

    path = Path(path)
    require_file(path, "a run writes it before it starts, so this is no complete heaptransient run directory")
    data = read_json_object(path, "scene", _SCENE_FIX)
    check_format_version(path, data.pop("format_version", None), "scene")
    known = {f.name for f in dataclasses.fields(Scene)}  # unknown names: Scene.from_dict lists the valid ones
    for key, value in data.items():
        ok = {"name": isinstance(value, str), "feed": value is None or isinstance(value, dict)}.get(
            key, isinstance(value, dict)
        )
        if key in known and not ok:
            want = {"name": "a string", "feed": "an object or null"}.get(key, "an object (a section of fields)")
            raise RunFileError(
                path,
                f"is not a valid scene: {key!r} is a JSON {json_kind(value)}, where {want} was expected; {_SCENE_FIX}",
            )
    try:
        return Scene.from_dict(data)
    except (InputError, TypeError) as err:  # SceneError is an InputError; TypeError: a field of the wrong kind
        raise RunFileError(path, f"is not a valid scene: {err}; {_SCENE_FIX}") from None


def read_summary(path: str | Path) -> dict:
    """The ``summary.json`` of a run: a JSON object of a format this heaptransient reads, whose ``status`` is a string and whose times are numbers.

    Otherwise one :class:`~heaptransient.errors.RunFileError` names the file.
    """
    path = Path(path)
    require_file(path, "a run writes it when it ends or is interrupted")
    summary = read_json_object(path, "run summary", _SUMMARY_FIX)
    check_format_version(path, summary.get("format_version"), "run summary")
    if "status" in summary and not isinstance(summary["status"], str):
        raise RunFileError(
            path,
            f"its status is a JSON {json_kind(summary['status'])}, not a string: {NOT_OURS} "
            f"run summary; {_SUMMARY_FIX}",
        )
    for key in ("t_steady", "t_arrest", "t_accel", "t_reached"):
        if summary.get(key) is not None and not is_number(summary[key]):
            raise RunFileError(
                path,
                f"its {key} is a JSON {json_kind(summary[key])}, not a number: {NOT_OURS} run summary; {_SUMMARY_FIX}",
            )
    return summary


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_diagnostics(path: str | Path, required: tuple[str, ...] | list[str] = ()) -> dict[str, np.ndarray]:
    """The diagnostics CSV as a dict of float arrays keyed by column (empty if the file is absent).

    Each row is written whole and flushed, so a last line without its line end is
    a write cut short (a kill, a full disk) and is dropped. Anything else that is
    not the table heaptransient writes raises one
    :class:`~heaptransient.errors.RunFileError` naming the file: an empty file, one
    that is not UTF-8 text, a first line that is not a header starting with ``t``,
    a header without the ``required`` columns, a row with another number of fields
    or a value that is not a number, times that are not finite and increasing.
    """
    path = Path(path)
    if not path.is_file():
        return {}
    text = read_text(path, "diagnostics table", REMAKE)
    complete = text[: text.rfind("\n") + 1]
    try:
        rows = list(csv.reader(io.StringIO(complete, newline="")))
    except csv.Error as err:
        raise RunFileError(path, f"is not a CSV table ({err}): {NOT_OURS} diagnostics table; {REMAKE}") from None
    if not rows or not rows[0]:
        raise RunFileError(path, f"has no header line: the file was cut short; {REMAKE}")
    header = rows[0]
    if header[0] != "t" or not all(header) or len(set(header)) != len(header):
        raise RunFileError(
            path,
            f"its first line {','.join(header)[:60]!r} is not the header of a diagnostics table "
            f"(t,v_surf,q,…): {NOT_OURS} diagnostics table; {REMAKE}",
        )
    missing = [name for name in required if name not in header]
    if missing:
        raise RunFileError(path, f"has no column {', '.join(missing)}: {NOT_OURS} diagnostics table; {REMAKE}")
    body = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue  # a blank line
        if len(row) != len(header):
            raise RunFileError(
                path,
                f"line {line} has {len(row)} fields where the header has {len(header)}: the file is damaged; {REMAKE}",
            )
        body.append(row)
    try:
        data = np.array(body, dtype=float).reshape(len(body), len(header))
    except ValueError:
        line, value = next(((k, v) for k, row in enumerate(body, start=2) for v in row if not _is_float(v)), (0, "?"))
        raise RunFileError(
            path, f"line {line}: {value[:40]!r} is not a number: the file is damaged; {REMAKE}"
        ) from None
    t = data[:, 0]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise RunFileError(path, f"its times t are not finite and increasing: the file is damaged; {REMAKE}")
    return {name: data[:, i] for i, name in enumerate(header)}


_NPZ_KINDS = {"scalar": "a number", "vector": "a 1-D array of numbers", "text": "a text"}


def read_npz(path: str | Path, layout: Mapping[str, str], what: str = "checkpoint") -> dict[str, np.ndarray]:
    """The arrays of a ``.npz`` file heaptransient wrote, checked against ``layout``; never unpickled.

    ``layout`` maps each array's name to its kind: ``"scalar"`` (a 0-d real number),
    ``"vector"`` (a 1-D real array), ``"text"`` (a 0-d string); a trailing ``"?"`` marks
    an array that may be absent; ``what`` names the file in messages ("checkpoint").
    Arrays not in the layout are ignored. A file that
    is missing, empty, truncated, corrupt, not an ``.npz``, holds object (pickled)
    arrays or misses a required array raises one :class:`RunFileError` naming it —
    with ``allow_pickle=False`` always, and never numpy's advice to load the file
    unsafely (a checkpoint never holds Python objects, so there is nothing to trust).
    """
    path = Path(path)
    require_file(path, "a run writes it at its first stored time")
    if path.stat().st_size == 0:
        raise RunFileError(path, f"is empty (0 bytes): the file was cut short; {REMAKE}")
    try:
        archive = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error):
        # numpy's own message would suggest allow_pickle=True: never pass it on
        raise RunFileError(
            path,
            f"is not a NumPy .npz archive: it is truncated or corrupt, or another kind of file renamed .npz; {REMAKE}",
        ) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise RunFileError(path, f"is a single NumPy array (.npy), not an .npz archive: {NOT_OURS} {what}; {REMAKE}")
    arrays = {}
    with archive:
        for name in archive.files:
            if name not in layout:
                continue
            try:
                value = archive[name]
            except ValueError as err:
                if "bject" in str(err):
                    raise RunFileError(
                        path,
                        f"array {name!r} holds Python objects (pickled data), which heaptransient "
                        f"never writes and will not load: {NOT_OURS} {what}; {REMAKE}",
                    ) from None
                raise RunFileError(
                    path, f"array {name!r} cannot be read: the archive is truncated or corrupt; {REMAKE}"
                ) from None
            except (OSError, EOFError, zipfile.BadZipFile, zlib.error):
                raise RunFileError(
                    path, f"array {name!r} cannot be read: the archive is truncated or corrupt; {REMAKE}"
                ) from None
            arrays[name] = np.array(value) if isinstance(value, np.ndarray) else value
    for spec_name, spec in layout.items():
        kind, optional = spec.rstrip("?"), spec.endswith("?")
        if spec_name not in arrays:
            if optional:
                continue
            raise RunFileError(path, f"has no array {spec_name!r}: {NOT_OURS} {what}; {REMAKE}")
        value = arrays[spec_name]
        fits = isinstance(value, np.ndarray) and (
            (kind == "scalar" and value.ndim == 0 and value.dtype.kind in "iuf")
            or (kind == "vector" and value.ndim == 1 and value.dtype.kind in "iuf")
            or (kind == "text" and value.ndim == 0 and value.dtype.kind == "U")
        )
        if not fits:
            found = (
                f"a {value.dtype} array of shape {value.shape}"
                if isinstance(value, np.ndarray)
                else "raw bytes, not a NumPy array"
            )
            raise RunFileError(
                path,
                f"array {spec_name!r} is {found} where {_NPZ_KINDS[kind]} was expected: {NOT_OURS} {what}; {REMAKE}",
            )
    return arrays


def save_npz_atomically(path: str | Path, **arrays: Any) -> None:
    """``np.savez`` to a temporary file, then a rename: a kill leaves the old file or the new, never half of one."""
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)
