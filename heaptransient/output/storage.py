"""``states.h5``: the py-pde FileStorage a run writes its states to, and its checking reader.

This is the one module that knows py-pde's storage beyond its public API: the
:class:`FlushedFileStorage` of :func:`file_storage` works around py-pde 0.59's private
attributes (``_file``, ``_data_length``, ``_is_writing``) so that the file is closed and
consistent after every state, and :func:`cut_states` removes py-pde's ``data_length``
bookkeeping when a resume cuts the file back. The file holds py-pde's datasets
``times`` (1-D) and ``data`` (a profile per stored time; a section's field u(y, z); a
non-local run's pair (u(z), g(z)), shape (2, N), with the attribute ``fields`` =
``["u", "g"]``) and, as JSON attributes, :func:`storage_info`: the depths ``z`` of the
cells, the closed-form profile and steady state, the scene and the run-file
``format_version``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.files import (
    FORMAT_VERSION,
    NOT_OURS,
    REMAKE,
    check_format_version,
    is_number,
    json_kind,
    require_file,
)
from heaptransient.tools.jsonio import jsonable

if TYPE_CHECKING:
    import h5py

    from heaptransient.config.scene import Scene
    from heaptransient.theory.steady import SteadyState


PAIR_FIELDS = ("u", "g")
"""The fields of each stored state of a non-local run (``rheology=nonlocal``): the attribute ``fields`` of its ``states.h5``."""


def closed_form_record(steady: SteadyState) -> dict[str, Any]:
    """The closed-form steady state as stored with the states (attribute ``closed_form``) and in :class:`RunData`."""
    return {
        "regime": steady.regime,
        "v_surf": steady.v_surf,
        "q": steady.q,
        "h": steady.h,
        "yield_depth": steady.yield_depth,
        "theta_deg": steady.theta_deg,
        "accel_depth": steady.accel_depth,
    }


def closed_form_profile(steady: SteadyState, z: np.ndarray, scene: Scene) -> np.ndarray | None:
    """The steady profile V(z) of ``steady`` at the depths ``z`` (None for a regime without one)."""
    from heaptransient.theory.steady import velocity_profile

    if steady.regime not in ("pile", "plane"):
        return None
    return velocity_profile(z, steady.tan_theta, steady.width, scene.material, steady.bottom)


def storage_info(scene: Scene, centres: np.ndarray, faces: np.ndarray, steady: SteadyState) -> dict[str, Any]:
    """What the HDF5 attributes record besides the states: the depths, the closed form, the scene, the format."""
    return jsonable(
        {
            "z": centres,
            "z_faces": faces,
            "closed_form_u": closed_form_profile(steady, centres, scene),
            "closed_form": closed_form_record(steady),
            "scene": scene.to_dict(),
            "format_version": FORMAT_VERSION,
        }
    )


def file_storage(path: str | Path, info: dict[str, Any], *, append: bool = False) -> Any:
    """A py-pde FileStorage that closes the file after every state.

    ``keep_opened=False`` keeps the HDF5 file consistent between writes (an
    interrupted or killed run leaves a readable file). py-pde 0.59's
    ``end_writing`` then finds the file closed and fails, so it is reopened first.
    A file left by an earlier run is removed: py-pde would otherwise take its
    stored length over and write after it.
    """
    import h5py
    import pde

    class FlushedFileStorage(pde.FileStorage):
        _length = None  # states in the file, kept while it is closed between appends

        def _open(self, mode: Any = "reading", info: dict[str, Any] | None = None) -> None:
            # py-pde re-reads (and JSON-decodes) every attribute on each reopen: half the
            # cost of an append. Between our own appends nothing else changes the file.
            if mode == "appending" and self._file is None and self._length is not None and self._is_writing:
                self._file = h5py.File(self.filename, mode="a")
                self._times, self._data = self._file["times"], self._file["data"]
                self._data_length = self._length
                if info:
                    self.info.update(info)
                return
            super()._open(mode, info)

        def close(self) -> None:
            if self._data_length is not None:
                self._length = self._data_length
            super().close()

        def end_writing(self) -> None:
            if self._is_writing and self._file is None:
                self._open("appending")
            super().end_writing()
            self._length = None

    path = Path(path)
    if append:  # resume: write after the states already there
        return FlushedFileStorage(path, info=info, write_mode="append", keep_opened=False)
    if path.exists():
        path.unlink()
    return FlushedFileStorage(path, info=info, write_mode="truncate_once", keep_opened=False)


class OpenStates(NamedTuple):
    """A checked, open ``states.h5`` (:func:`open_states`)."""

    file: h5py.File
    info: dict  # the attributes, JSON-decoded as py-pde does
    times: np.ndarray  # the stored times, finite and increasing
    length: int  # the number of stored states (py-pde's ``len(storage)``)


class StoredStates(NamedTuple):
    """The states of a ``states.h5`` read into memory (:func:`read_states`)."""

    times: np.ndarray
    u: np.ndarray  # (len(times), cells); a section's (len(times), N_y, N_z), a non-local run's (len(times), 2, N)
    info: dict


@contextmanager
def open_states(path: str | Path, mode: str = "r") -> Iterator[OpenStates]:
    """Open a run's ``states.h5`` with h5py (``mode`` "r", or "a" to change it) after checking it.

    It must be an HDF5 file holding py-pde's datasets ``times`` (1-D, float) and
    ``data`` (2-D, float: a profile per stored time; 3-D for a section's fields or a
    non-local run's pairs, with the attributes that say so), attributes that are JSON
    text, among them a ``format_version`` this heaptransient reads (or none: format
    0), the depths ``z`` of the cells (and ``closed_form_u``, if not null, of as
    many), and finite increasing times — but for the last, which a run killed inside the write
    of a state can leave unwritten: that state is not counted. A missing, empty, truncated, corrupt,
    foreign or newer file raises one :class:`~heaptransient.errors.RunFileError`
    naming it, as does an h5py read or write error while it is open. An intact
    file without states (a run stopped before its first) is valid: ``length`` 0.
    """
    import h5py

    path = Path(path)
    require_file(path, "the run stopped before it stored its first state, or the file was removed")
    size = path.stat().st_size
    if size == 0:
        raise RunFileError(path, f"is empty (0 bytes), not an HDF5 file: the file was cut short; {REMAKE}")
    try:
        f = h5py.File(path, mode)
    except OSError as err:
        raise RunFileError(path, _hdf5_problem(str(err), size)) from None
    try:
        try:
            info, times = _check_states(path, f)
        except RunFileError:
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError) as err:  # h5py reading damaged metadata
            raise RunFileError(path, f"cannot be read ({err}): the HDF5 file is damaged; {REMAKE}") from None
        try:
            yield OpenStates(f, info, times, len(times))
        except OSError as err:  # h5py: a damaged data block, or a write that failed
            raise RunFileError(path, f"cannot be read or written ({err}): the HDF5 file is damaged; {REMAKE}") from None
    finally:
        f.close()


def read_states(path: str | Path) -> StoredStates:
    """The stored times, profiles and attributes of a run's ``states.h5``, checked by :func:`open_states`."""
    with open_states(path) as stored:
        u = np.array(stored.file["data"][: stored.length])
    return StoredStates(stored.times, u, stored.info)


def cut_states(path: str | Path, keep: int) -> None:
    """Keep only the first ``keep`` states of a checked ``states.h5`` (a resume drops what lies past its checkpoint)."""
    with open_states(path, "a") as stored:
        f = stored.file
        for name in ("times", "data"):
            f[name].resize(keep, axis=0)
        # py-pde reads a stored length back on every reopen and would overwrite the last state again and again
        if "data_length" in f.attrs:
            del f.attrs["data_length"]


def stored_length(path: str | Path) -> int:
    """The number of states in ``states.h5`` (0 if it cannot be read: the summary of a stopped run says so)."""
    try:
        import h5py

        with h5py.File(path, "r") as f:
            return int(f["times"].shape[0])
    except (OSError, KeyError):
        return 0


def _hdf5_problem(error: str, size: int) -> str:
    """What h5py's error on opening a file means, for the user."""
    if "truncated file" in error:
        stored = re.search(r"stored_eof = (\d+)", error)
        of = f" of the {stored.group(1)} its header records" if stored else ""
        return f"is truncated ({size} bytes{of}): the file was cut short, or the copy is incomplete; {REMAKE}"
    if "signature" in error:
        return f"is not an HDF5 file (no HDF5 signature): it is corrupt, or another kind of file renamed .h5; {REMAKE}"
    return f"cannot be opened as HDF5 ({error}); if another program has it open, close that, else {REMAKE}"


def _check_states(path: Path, f: h5py.File) -> tuple[dict, np.ndarray]:
    """(attributes, stored times) of an open ``states.h5``; RunFileError if it is not heaptransient's."""
    import h5py

    foreign = f"{NOT_OURS} states.h5; {REMAKE}"
    times, data = f.get("times"), f.get("data")
    if not isinstance(times, h5py.Dataset) or not isinstance(data, h5py.Dataset):
        raise RunFileError(path, f"is an HDF5 file without the datasets 'times' and 'data' of stored states: {foreign}")
    # profiles u(z), a section's fields u(y, z) (attribute model = "section"), a non-local run's
    # pairs (u(z), g(z)) (attribute fields = ["u", "g"]) or both (u(y, z), g(y, z)), checked below
    if (
        times.ndim != 1
        or data.ndim not in (2, 3, 4)
        or times.dtype.kind != "f"
        or data.dtype.kind != "f"
        or 0 in data.shape[1:]
    ):
        raise RunFileError(
            path,
            f"holds 'times' {times.shape} of {times.dtype} and 'data' {data.shape} of "
            f"{data.dtype}, not float profiles at float times: {foreign}",
        )
    info = {}
    for key, value in f.attrs.items():  # py-pde stores every attribute as JSON text
        try:
            info[key] = json.loads(value)
        except (TypeError, ValueError, RecursionError):
            raise RunFileError(path, f"its attribute {key!r} is not JSON text: {foreign}") from None
    check_format_version(path, info.get("format_version"), "states.h5")
    cells = data.shape[-1]
    pairs = data.ndim >= 3 and info.get("fields") is not None
    if pairs:  # a non-local run's pairs (u, g)
        if info["fields"] != list(PAIR_FIELDS) or data.shape[1] != len(PAIR_FIELDS):
            raise RunFileError(
                path,
                f"holds 'data' {data.shape} with the fields {info['fields']!r}, not the pairs "
                f"{list(PAIR_FIELDS)} of a non-local run: {foreign}",
            )
    if data.ndim - pairs == 3:  # fields on the section's (y, z): N_y the second-last axis
        across, count = info.get("y"), data.shape[-2]
        if info.get("model") != "section" or not (
            isinstance(across, list) and len(across) == count and all(is_number(v) for v in across)
        ):
            raise RunFileError(
                path, f"holds 'data' {data.shape} without the {count} positions 'y' of a section: {foreign}"
            )
    elif data.ndim - pairs != 2:
        raise RunFileError(
            path, f"holds 'data' {data.shape}: a 4-D 'data' holds a non-local section's pairs (u, g) only: {foreign}"
        )

    def numbers(value: Any) -> bool:
        return isinstance(value, list) and len(value) == cells and all(is_number(v) for v in value)

    if not numbers(info.get("z")):
        raise RunFileError(path, f"its attribute 'z' is not the {cells} depths of its cells: {foreign}")
    faces = info.get("z_faces")
    if faces is not None and not (
        isinstance(faces, list) and len(faces) == cells + 1 and all(is_number(v) for v in faces)
    ):
        raise RunFileError(path, f"its attribute 'z_faces' is not the {cells + 1} faces of its cells: {foreign}")
    if info.get("closed_form_u") is not None and not numbers(info["closed_form_u"]):
        raise RunFileError(path, f"its attribute 'closed_form_u' is not a profile of {cells} cells: {foreign}")
    for key in ("closed_form", "scene"):
        if key in info and not isinstance(info[key], dict):
            raise RunFileError(
                path, f"its attribute {key!r} is a JSON {json_kind(info[key])}, not an object: {foreign}"
            )
    if not isinstance(info.get("scene", {}).get("name", ""), str):
        raise RunFileError(path, f"the scene name in its attributes is not a string: {foreign}")
    # the plots and animations compute with these (jsonable writes ±inf as "inf" / "-inf")
    for key, value in info.get("closed_form", {}).items():
        if key != "regime" and not (value is None or is_number(value) or value in ("inf", "-inf")):
            raise RunFileError(path, f"its closed form's {key!r} is a JSON {json_kind(value)}, not a number: {foreign}")
    length = min(times.shape[0], data.shape[0])
    if "data_length" in info:  # py-pde's count of the states written
        if not isinstance(info["data_length"], int) or isinstance(info["data_length"], bool) or info["data_length"] < 0:
            raise RunFileError(path, f"its attribute 'data_length' is not a count of states: {foreign}")
        length = min(length, info["data_length"])
    t = np.array(times[:length])
    broken = np.nonzero(~np.isfinite(t) | np.r_[False, np.diff(t) <= 0])[0]
    if broken.size and broken[0] == length - 1:
        # the last state only: a run killed (SIGKILL) inside the write of a state, after the file had
        # grown by it and before its time was written; the states before it were closed with the file
        t = t[:-1]
    elif broken.size:
        raise RunFileError(path, f"its stored times are not finite and increasing: the file is damaged; {REMAKE}")
    return info, t
