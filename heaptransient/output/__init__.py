"""Run directories: their files and format, the storage of the states, checkpoints, writing, reading back.

The modules, from the bottom up:

- :mod:`~heaptransient.output.files` — the file names, the run-file format version, the
  checking readers of ``scene.json``, ``summary.json``, ``diagnostics.csv`` and ``.npz``;
- :mod:`~heaptransient.output.storage` — ``states.h5``: the py-pde FileStorage the states
  go to (the only module that touches py-pde's private attributes) and its reader;
- :mod:`~heaptransient.output.layout` and :mod:`~heaptransient.output.netcdf` — ``states.nc``:
  the states and diagnostics self-described (netCDF-4/CF: coordinates t, z, units, the
  scene), its writer and its checking reader;
- :mod:`~heaptransient.output.checkpoint` — ``checkpoint.npz``: one versioned format for
  fixed and fed runs, and the reader of the unversioned ones before it;
- :mod:`~heaptransient.output.writer` — what writes while a run goes: the directory, the
  diagnostics rows, the throttled checkpoints, the summary, the cut before a resume;
- :mod:`~heaptransient.output.rundata` — :class:`RunData` (``.to_xarray()``, ``.to_dataframe()``)
  and :func:`load_run`.

Running a scene into a directory (and drawing its plots) is the driver's,
:mod:`heaptransient.rundirs`: ``run_to_directory``, ``resume_run``, ``RunInterrupted``.

The reader API is exported here (importing it loads neither py-pde nor h5py)::

    from heaptransient.output import load_run
    data = load_run("runs/default-…")  # times, z, u, diagnostics, closed form, summary
    data.to_xarray(), data.to_dataframe()  # the Dataset of states.nc; the diagnostics in pandas
"""

from heaptransient.output.checkpoint import read_checkpoint
from heaptransient.output.files import (
    CHECKPOINT,
    DIAGNOSTICS,
    FORMAT_VERSION,
    PICTURE_FILES,
    RUN_FILES,
    SCENE,
    STATES,
    STATES_NC,
    SUMMARY,
    check_run_dir,
    read_diagnostics,
    read_scene_file,
    read_summary,
)
from heaptransient.output.netcdf import read_states_nc, write_states_nc
from heaptransient.output.rundata import RunData, load_run
from heaptransient.output.storage import open_states, read_states

__all__ = [
    "CHECKPOINT",
    "DIAGNOSTICS",
    "FORMAT_VERSION",
    "PICTURE_FILES",
    "RUN_FILES",
    "SCENE",
    "STATES",
    "STATES_NC",
    "SUMMARY",
    "RunData",
    "check_run_dir",
    "load_run",
    "open_states",
    "read_checkpoint",
    "read_diagnostics",
    "read_scene_file",
    "read_states",
    "read_states_nc",
    "read_summary",
    "write_states_nc",
]

_DRIVER = ("run_to_directory", "resume_run", "RunInterrupted")


def __getattr__(name: str) -> object:
    if name in _DRIVER:  # before the re-layout these were heaptransient.output.<name>
        raise AttributeError(
            f"heaptransient.output.{name} moved to heaptransient.rundirs.{name} (output only reads and writes run files)"
        )
    raise AttributeError(f"module 'heaptransient.output' has no attribute {name!r}")
