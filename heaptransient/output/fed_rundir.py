"""Run directories of fed scenes, in the layout of :mod:`heaptransient.output.rundir`.

``heaptransient run feed=Q …`` lands here (:func:`run_fed_to_directory`, through :func:`heaptransient.cli.commands.run_scene`)::

    RUN_DIR/
      scene.json        the scene, written before the run
      states.h5         py-pde FileStorage: u on fixed depths z (the output grid of
                        :func:`heaptransient.column.fed_setup.output_grid`; zero below the
                        bottom of a thinner layer), attributes as heaptransient.output.rundir
      diagnostics.csv   one row per stored time, flushed as it goes: t and
                        heaptransient.run.fed_simulation.FIELDS (θ, H, q, mass balance …)
      summary.json      FedResult.summary() (with mass_error and the nucleation)
      checkpoint.npz    the loop's state at a stored time (heaptransient.output.fed_checkpoint):
                        ``heaptransient run --resume RUN_DIR`` continues from it
      profile.png  timeseries.png  kymograph.png

:func:`load_run` and ``heaptransient animate`` read these directories like any other.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from heaptransient.errors import InputError, RunFileError
from heaptransient.output.rundir import (
    CHECKPOINT,
    DIAGNOSTICS,
    REMAKE,
    SCENE,
    STATES,
    RunData,
    Throttle,
    check_resumable,
    clear_run_files,
    file_storage,
    finish_run,
    interrupted_outside_loop,
    new_run_dir,
    read_diagnostics,
    read_scene_file,
    truncate_run,
)
from heaptransient.tools import interrupt
from heaptransient.tools.jsonio import jsonable, write_json


def _closed_form(target):
    return {
        "regime": target.regime,
        "v_surf": target.v_surf,
        "q": target.q,
        "h": target.h,
        "yield_depth": target.yield_depth,
        "theta_deg": target.theta_deg,
        "accel_depth": target.accel_depth,
    }


def storage_info(scene, out_grid, target, profile):
    """HDF5 attributes: the output depths, the closed form the feed leads to, the scene."""
    return jsonable(
        {
            "z": out_grid.centres,
            "z_faces": out_grid.faces,
            "closed_form_u": profile,
            "closed_form": _closed_form(target),
            "scene": scene.to_dict(),
        }
    )


def _target_profile(scene, target, z):
    from heaptransient.theory.steady import velocity_profile

    if target.regime not in ("pile", "plane"):
        return None
    return velocity_profile(z, target.tan_theta, target.width, scene.material, target.bottom)


def run_data(result):
    """The :class:`heaptransient.output.rundir.RunData` of a :class:`~heaptransient.run.fed_result.FedResult`."""
    profile = result.closed_form_profile()
    return RunData(
        name=result.scene.name,
        times=np.asarray(result.times),
        z=np.asarray(result.z),
        u=np.asarray(result.u),
        diagnostics={k: np.asarray(v) for k, v in result.diagnostics.items()},
        closed_form_u=None if profile is None else np.asarray(profile),
        closed_form=jsonable(_closed_form(result.closed_form)),
        summary=jsonable(result.summary()),
        scene=jsonable(result.scene.to_dict()),
    )


def run_fed_to_directory(
    scene,
    out_dir=None,
    *,
    progress=False,
    plots=True,
    animate=False,
    root="runs",
    max_memory: float | None = None,
    on_stop: Callable[[int], None] | None = None,
    overwrite: bool = False,
):
    """Run the fed ``scene`` and write its directory (module docstring); returns ``(result, run_dir)``.

    As :func:`heaptransient.output.rundir.run_to_directory`: first
    :func:`heaptransient.run.resources.check_fits` (memory, ``max_memory`` bytes to
    override; disk at the run directory), before anything is allocated or
    written; ``on_stop(signum)`` acknowledges the first Ctrl-C / SIGTERM, from the
    setup on. Raises :class:`~heaptransient.output.rundir.RunInterrupted` after writing the
    partial summary when stopped; :func:`resume_fed_run` continues it.
    """
    from heaptransient.run.fed_simulation import FIELDS, prepare
    from heaptransient.run.resources import check_fits

    run_dir = new_run_dir(scene, out_dir, root, overwrite=overwrite)  # refused if in use, unless overwrite
    check_fits(scene, run_dir, max_memory=max_memory, plots=plots, animate=animate)  # prepare() allocates per cell
    with interrupt.graceful(on_stop):  # a stop during the setup ends the run at its first step
        prepared = prepare(scene)  # fails on a bad scene before any file is made
        _, eq, out_grid = prepared
        run_dir.mkdir(parents=True, exist_ok=True)
        clear_run_files(run_dir)
        write_json(run_dir / SCENE, scene.to_dict())
        info = storage_info(scene, out_grid, eq.target, _target_profile(scene, eq.target, out_grid.centres))
        storage = file_storage(run_dir / STATES, info)  # closed after every state: a kill loses nothing
        with (run_dir / DIAGNOSTICS).open("w", newline="") as fh:
            csv.writer(fh).writerow(["t", *FIELDS])
        return _execute(
            scene, prepared, run_dir, storage, progress=progress, plots=plots, animate=animate, on_stop=on_stop
        )


def resume_fed_run(
    run_dir: str | Path,
    *,
    progress: bool = False,
    plots: bool = True,
    animate: bool = False,
    on_stop: Callable[[int], None] | None = None,
) -> tuple[Any, Path]:
    """Continue the interrupted fed run in ``run_dir`` from its checkpoint; returns ``(result, run_dir)``.

    As :func:`heaptransient.output.rundir.resume_run`: what was written after the checkpoint
    is dropped, and the run goes on from the checkpoint's state, phase, events and
    step state, writing into the same files — it ends as the uninterrupted run.
    Every file is read and checked first, as there: a damaged or foreign one raises
    one :class:`~heaptransient.errors.RunFileError` naming it, and nothing is changed.
    A directory whose scene has no feed is resumed by
    :func:`~heaptransient.output.rundir.resume_run`.
    """
    from heaptransient.output import fed_checkpoint
    from heaptransient.output.rundir import resume_run
    from heaptransient.run.fed_simulation import FIELDS, prepare

    run_dir = check_resumable(run_dir)
    scene = read_scene_file(run_dir / SCENE)
    if scene.feed is None:
        return resume_run(run_dir, progress=progress, plots=plots, animate=animate, on_stop=on_stop)
    try:
        prepared = prepare(scene)
    except InputError as err:  # a scene.json that passed Scene.from_dict but cannot be run
        raise RunFileError(run_dir / SCENE, f"holds a scene that cannot be run: {err}") from None
    _, eq, out_grid = prepared
    resume = fed_checkpoint.read(run_dir / CHECKPOINT)
    # the state vector y = (u on the grid, surface, outflux): of the scene's size in every phase
    size = eq.cells + np.asarray(eq.extra).size
    arrays = [resume["y"], resume["plane_y"]]
    if resume["solver_state"] is not None:
        arrays += [resume["solver_state"]["y"], resume["solver_state"]["f"]]
    if any(a is not None and a.size != size for a in arrays):
        raise RunFileError(
            run_dir / CHECKPOINT,
            f"holds states of another size than the {size} values of the scene "
            f"in {SCENE}: the files are of different runs; {REMAKE}",
        )
    resume["history"] = truncate_run(run_dir, resume["t"], FIELDS, cells=out_grid.cells)
    info = storage_info(scene, out_grid, eq.target, _target_profile(scene, eq.target, out_grid.centres))
    storage = file_storage(run_dir / STATES, info, append=True)
    return _execute(
        scene,
        prepared,
        run_dir,
        storage,
        progress=progress,
        plots=plots,
        animate=animate,
        resume=resume,
        on_stop=on_stop,
    )


def _execute(
    scene,
    prepared,
    run_dir,
    storage,
    *,
    progress,
    plots,
    animate,
    resume=None,
    on_stop: Callable[[int], None] | None = None,
):
    """Run with the CSV rows and the checkpoint written at every stored time; then summary, plots, animation.

    ``on_stop(signum)`` acknowledges the first Ctrl-C / SIGTERM; the run then stops at
    a step boundary, which ``simulate_fed`` checkpoints when it lies after the last
    stored state (the summary's ``t_reached`` is then that boundary).
    """
    from functools import partial

    from heaptransient.output import fed_checkpoint
    from heaptransient.run.fed_simulation import FIELDS, simulate_fed

    with (run_dir / DIAGNOSTICS).open("a", newline="") as fh:
        writer = csv.writer(fh)

        def on_record(t, values):
            writer.writerow([repr(float(t)), *(repr(float(values.get(k, np.nan))) for k in FIELDS)])
            fh.flush()

        checkpoints = Throttle(partial(fed_checkpoint.write, run_dir / CHECKPOINT))
        offered = [0.0]  # the time of the latest checkpoint: where --resume goes on from

        def checkpoint(snapshot):
            offered[0] = max(offered[0], float(snapshot["t"]))
            checkpoints.offer(snapshot)

        try:
            with interrupt.graceful(on_stop):  # Ctrl-C / SIGTERM stop the run between two steps
                result = simulate_fed(
                    scene,
                    storage=storage,
                    on_record=on_record,
                    prepared=prepared,
                    progress=progress,
                    resume=resume,
                    checkpoint=checkpoint,
                )
        except KeyboardInterrupt:  # outside py-pde's loop (its controller catches the ones inside)
            checkpoints.flush()
            storage.close()
            rows = read_diagnostics(run_dir / DIAGNOSTICS).get("t", [])
            raise interrupted_outside_loop(run_dir, scene, float(rows[-1]) if len(rows) else 0.0) from None
        checkpoints.flush()
    storage.close()
    t_reached = float(result.times[-1]) if len(result.times) else 0.0
    if result.status == "interrupted":
        t_reached = max(t_reached, offered[0])
    return finish_run(result, run_dir, run_data, t_reached=t_reached, plots=plots, animate=animate)
