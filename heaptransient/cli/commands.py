"""Command-line commands for scenarios, run output, animations, sweeps and figures.

``heaptransient run [SCENARIO] [key=value ...] [--out DIR] [--animate] [--all] [--progress] [--json]``
    simulate and write a run directory (default ``runs/<scene>-<overrides>-<timestamp>/``,
    see :mod:`heaptransient.rundirs`); ``--all`` runs every scene of a scenario's ``SCENES``.
``heaptransient scenarios``
    list the scenario files, one line each.
``heaptransient plot RUN_DIR [--out DIR]``
    redraw the plots of a stored run, finished or interrupted.
``heaptransient animate RUN_DIR [--out FILE] [--gif] [--fps N] [--frames N]``
    MP4 (or GIF) of a stored run.
``heaptransient sweep [SCENARIO] key=v1,v2 ... [--out FILE [--overwrite | --resume]] [--profiles FILE.nc] [--workers N] [--scheduler ADDR]``
    the cartesian product of the values, run in parallel, one tidy CSV table (rows
    appended as the runs finish; ``--resume`` runs only the scenes not in it yet);
    ``--profiles`` also the final profiles along the swept axes (netCDF-4).
``heaptransient figures [--out figures] [--overwrite | --resume] [--workers N] [--scheduler ADDR]``
    the paper's figures from simulations (the runs are stored as they finish;
    ``--resume`` continues an interrupted call).

:func:`add_run_options` and :func:`add_parsers` extend the parser of
:mod:`heaptransient.cli`; :data:`HANDLERS` maps the new command names to their
functions. Heavy imports happen inside the handlers.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from heaptransient.config.scene import Scene
    from heaptransient.errors import UsageError
    from heaptransient.run.result import Result


def _note(message: str) -> None:
    """A one-line note to the user on stderr (e.g. a scenario's new name)."""
    print(f"heaptransient: {message}", file=sys.stderr)


def add_run_options(run: argparse.ArgumentParser) -> None:
    """Options of ``heaptransient run`` for its output directory."""
    run.add_argument(
        "--out", default=None, metavar="DIR", help="run directory (default: runs/<scene>-<overrides>-<timestamp>/)"
    )
    run.add_argument(
        "--resume",
        default=None,
        metavar="RUN_DIR",
        help="continue an interrupted run from its last stored state (no scenario or overrides)",
    )
    run.add_argument("--animate", action="store_true", help="also write animation.mp4 (GIF without ffmpeg)")
    run.add_argument("--all", action="store_true", help="run every scene in the scenario's SCENES (into DIR/<name>/)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the run files in a non-empty --out directory (default: refuse)",
    )
    run.add_argument(
        "--max-memory",
        type=float,
        default=None,
        metavar="GB",
        help="memory the run may use, in GB (10^9 bytes), instead of what the machine has available: "
        "lets a run the memory estimate refuses try anyway",
    )
    run.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal; never with --json)",
    )


def add_parsers(sub: argparse._SubParsersAction[Any]) -> None:
    """The subcommands scenarios, plot, animate, sweep and figures."""
    sub.add_parser("scenarios", help="list the scenario scripts")

    plot = sub.add_parser("plot", help="redraw the plots of a stored run (finished or interrupted)")
    plot.add_argument("run_dir", help="a directory written by heaptransient run")
    plot.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="directory for profile.png, timeseries.png, kymograph.png (default: RUN_DIR, replacing its plots)",
    )

    anim = sub.add_parser("animate", help="animate a stored run (MP4, or GIF without ffmpeg)")
    anim.add_argument("run_dir", help="a directory written by heaptransient run")
    anim.add_argument("--out", default=None, help="output file (default: RUN_DIR/animation.mp4)")
    anim.add_argument("--gif", action="store_true", help="write a GIF with Pillow instead of an MP4")
    anim.add_argument("--fps", type=int, default=20, help="frames per second (default 20)")
    anim.add_argument("--frames", type=int, default=150, help="at most this many frames (default 150)")
    anim.add_argument("--overwrite", action="store_true", help="replace an existing animation file (default: refuse)")

    sweep = sub.add_parser("sweep", help="run a parameter sweep in parallel into one tidy CSV table")
    sweep.add_argument("scenario", nargs="?", default=None, help="scenario file or name (default: the default scene)")
    sweep.add_argument("axes", nargs="*", help="key=v1,v2,... (cartesian product), e.g. width=19,57 flux=1,31.5")
    _parallel_options(sweep)
    sweep.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="CSV file, a row appended as each run finishes (default: the table on stdout)",
    )
    sweep.add_argument(
        "--profiles",
        default=None,
        metavar="FILE.nc",
        help="also write the final profiles u(z) and the table along the swept axes as one netCDF-4 file",
    )
    add_keep_options(
        sweep,
        overwrite="replace an existing --out (and --profiles) file (default: refuse)",
        resume="continue the table in --out FILE: run only the scenes that have no row in it yet",
    )

    figures = sub.add_parser("figures", help="regenerate the paper's figures from simulations")
    figures.add_argument(
        "--out",
        default="figures",
        metavar="DIR",
        help="directory for the PNGs (default ./figures; the committed ones in a checkout: "
        "--out docs/figures --overwrite)",
    )
    add_keep_options(
        figures, overwrite="write into a non-empty --out directory, replacing the figures there (default: refuse)"
    )
    _parallel_options(figures)
    figures.add_argument("--json", action="store_true", help="print the report as one JSON object")


def add_keep_options(
    parser: argparse.ArgumentParser,
    *,
    overwrite: str,
    resume: str = "continue an interrupted call: reuse the runs stored in DIR/progress.jsonl",
) -> None:
    """``--overwrite`` or ``--resume`` (not both) for a command whose output is stored run by run."""
    keep = parser.add_mutually_exclusive_group()
    keep.add_argument("--overwrite", action="store_true", help=overwrite)
    keep.add_argument("--resume", action="store_true", help=resume)


def _parallel_options(parser: argparse.ArgumentParser) -> None:
    """--workers and --scheduler of sweep and figures."""
    parser.add_argument(
        "--workers",
        type=_workers,
        default=None,
        metavar="N",
        help="local processes, at least 1 (default: one per core)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler address (tcp://host:8786) instead of local processes",
    )


def _workers(text: str) -> int:
    """A --workers value: a whole number ≥ 1 (0 or less used to mean "one per core" by accident)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number; give N ≥ 1, e.g. --workers 4") from None
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"{value} is less than 1; give N ≥ 1 (or leave --workers out for one process per core)"
        )
    return value


def _usage(message: str) -> UsageError:
    from heaptransient.errors import UsageError

    return UsageError(message)


# ---------------------------------------------------------------- run
def run_scenes(args: argparse.Namespace) -> list[Scene]:
    """The scenes ``heaptransient run`` was asked for (one, or the scenario's SCENES with --all).

    With --all, an override may change what all the scenes share (``cells=400``) but
    not what they differ in: ``fig10_profiles width=19 --all`` would run three copies
    of one scene under three names, so it is refused.
    """
    from heaptransient.config.scene import override_targets, varied_fields
    from heaptransient.scenario_lookup import find_scenario, load_module, load_scene, parse_overrides

    if not args.all:
        return [load_scene(args.scenario, args.overrides, note=_note)]
    if args.scenario is None or "=" in args.scenario:
        raise _usage("--all needs a scenario file that defines SCENES")
    module = load_module(find_scenario(args.scenario, note=_note))
    scenes = getattr(module, "SCENES", None)
    if not scenes:
        raise _usage(f"--all: scenario {args.scenario!r} defines no SCENES")
    overrides = parse_overrides(args.overrides)
    varied = varied_fields(scenes)
    for key in overrides:
        clash = sorted(f"{section}.{name}" for section, name in override_targets(key) & varied)
        if clash:
            raise _usage(
                f"{key}: the scenes of {args.scenario!r} differ in {', '.join(clash)}, so {key}=… would make "
                f"them the same under different names; drop {key}=…, or run one scene without --all "
                f"(heaptransient run {args.scenario} {key}={overrides[key]})"
            )
    return [scene.with_overrides(**overrides) for scene in scenes]


STOP_NOTICE = (
    "heaptransient: stop requested; finishing the current step and saving (press Ctrl-C again to stop at once)"
)


def acknowledge_stop(signum: int) -> None:
    """Say on stderr that a stop (Ctrl-C, SIGTERM) was seen: ``on_stop`` of the runs (called from a thread)."""
    print(STOP_NOTICE, file=sys.stderr, flush=True)


def run_scene(scene: Scene, args: argparse.Namespace, out_dir: Path | None = None) -> tuple[Result, dict[str, Any]]:
    """Run one scene into its directory; returns ``(result, summary)``, the summary with ``run_dir`` and ``si``.

    Fixed and fed scenes alike are written by :func:`heaptransient.rundirs.run_to_directory`.
    """
    from heaptransient.output.writer import override_label
    from heaptransient.rundirs import run_to_directory

    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    given = [*([args.scenario] if args.scenario and "=" in args.scenario else []), *args.overrides]
    result, run_dir = run_to_directory(
        scene,
        out_dir,
        progress=progress and not args.json,
        plots=not args.no_plots,
        animate=args.animate,
        on_stop=acknowledge_stop,
        overwrite=args.overwrite,
        max_memory=max_memory_bytes(args),
        label=override_label(given),
    )
    return result, printed_summary(result, run_dir)


def printed_summary(result: Result, run_dir: str | Path) -> dict[str, Any]:
    """The summary ``run`` prints: ``result.summary()``, its ``run_dir`` and its SI values (``si``)."""
    from heaptransient.theory.si import si_summary

    summary = result.summary()
    summary["run_dir"] = str(run_dir)
    summary["si"] = si_summary(summary, result.scene.material)
    return summary


def max_memory_bytes(args: argparse.Namespace) -> float | None:
    """``--max-memory GB`` in bytes (None: the machine's available memory)."""
    return None if args.max_memory is None else args.max_memory * 1e9


def run_out_dirs(args: argparse.Namespace, scenes: Sequence[Scene]) -> list[Path | None]:
    """The run directory of each scene, checked before any run starts.

    ``--out DIR`` for one run, ``DIR/<scene name>`` for several; None (a new
    ``runs/<scene>-<overrides>-<timestamp>/``) without --out. A directory that holds anything is
    refused unless --overwrite (pointing to --resume when it holds an interrupted run).
    """
    from heaptransient.tools.paths import check_writable_dir, refuse_existing_dir

    if args.out is None:
        check_writable_dir("runs", what="the run directory")
        return [None] * len(scenes)
    out = Path(args.out)
    dirs = [out] if len(scenes) == 1 else [out / scene.name for scene in scenes]
    for d in dirs:
        refuse_existing_dir(d, overwrite=args.overwrite, what="--out", hint=_run_dir_hint(d))
    return [*dirs]


def _run_dir_hint(path: Path) -> str:
    """What an existing run directory holds, for the refusal message."""
    from heaptransient.errors import InputError
    from heaptransient.output.files import read_summary

    if not (path / "scene.json").is_file():
        return ""
    try:
        status = read_summary(path / "summary.json").get("status") if (path / "summary.json").is_file() else None
    except InputError:
        status = None  # a damaged summary: still a run directory
    if (path / "checkpoint.npz").is_file() and status in (None, "interrupted"):
        return f"it holds an interrupted run: continue it with heaptransient run --resume {path}"
    return f"it holds a heaptransient run{'' if status is None else f' (status {status})'}"


# ----------------------------------------------------------- scenarios
def _scenarios(args: argparse.Namespace) -> int:
    from heaptransient.scenario_lookup import list_scenarios

    entries = list_scenarios()
    if not entries:
        print("no scenario files found (looked in ./scenarios and the package's scenarios/)")
        return 0
    width = max(len(name) for name, _, _ in entries)
    for name, first_line, _ in entries:
        print(f"{name:<{width}}  {first_line}")
    return 0


# ---------------------------------------------------------------- plot
def _plot(args: argparse.Namespace) -> int:
    """Redraw a stored run's plots from its files (:func:`heaptransient.output.load_run`); print their paths."""
    from heaptransient.output.rundata import load_run
    from heaptransient.viz.plotting import plot_run

    data = load_run(args.run_dir)  # checks the directory and its files, one line naming a damaged one
    for path in plot_run(data, args.run_dir if args.out is None else args.out):
        print(path)
    return 0


def comparison_figure(spec: str, results: Iterable[Result], out_dir: str | Path) -> list[Any]:
    """The scenario's own figure of all its SCENES' ``results`` (its ``plot(results, out_dir)``); its paths.

    A scenario whose ``plot`` draws one run only (:func:`heaptransient.scenarios.plot_result`)
    has no comparison figure: nothing is drawn (each run has its plots in its directory).
    """
    from heaptransient.scenario_lookup import find_scenario, load_module

    plot = getattr(load_module(find_scenario(spec, note=_note)), "plot", None)
    if plot is None or getattr(plot, "single_run", False):
        return []
    return list(plot(list(results), out_dir) or [])


# ------------------------------------------------------------- animate
def _animate(args: argparse.Namespace) -> int:
    from heaptransient.output.files import check_run_dir
    from heaptransient.tools.paths import refuse_existing_file
    from heaptransient.viz.animate import animate_run, ffmpeg_path

    run_dir = check_run_dir(args.run_dir)  # its files are checked when animate_run reads them
    if args.fps < 1 or args.frames < 2:
        raise _usage("--fps must be ≥ 1 and --frames ≥ 2")
    mp4 = not args.gif and ffmpeg_path() is not None
    out = Path(args.out) if args.out is not None else run_dir / ("animation.mp4" if mp4 else "animation.gif")
    # checked before the frames are drawn; an existing animation is kept unless asked
    refuse_existing_file(out, overwrite=args.overwrite, what="--out" if args.out is not None else "animation")
    path = animate_run(run_dir, out, fps=args.fps, max_frames=args.frames, fmt="gif" if args.gif else "auto")
    print(path)
    return 0


# --------------------------------------------------------------- sweep
def sweep_axes(items: list[str]) -> dict[str, list[str]]:
    """``["width=19,57", "flux=1"]`` -> ``{"width": ["19", "57"], "flux": ["1"]}``.

    A key given twice, or a value given twice within one axis, is refused: the
    last one used to win silently, and two scenes of one name could not be told
    apart in the table (``--resume`` matches rows to scenes by name).
    """
    from heaptransient.errors import InputError

    axes: dict[str, list[str]] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or not text:
            raise InputError(f"sweep axis {item!r} is not of the form key=v1,v2,... (e.g. width=19,57)")
        values = [v.strip() for v in text.split(",") if v.strip()]
        if key in axes:
            joined = ",".join(axes[key] + values)
            raise InputError(f"sweep axis {key!r} given twice: give all values in one, {key}={joined}")
        twice = [v for i, v in enumerate(values) if v in values[:i]]
        if twice:
            raise InputError(f"sweep axis {key!r} repeats the value {twice[0]}: give each value once")
        axes[key] = values
    return axes


def _sweep(args: argparse.Namespace) -> int:
    """Run the sweep (:func:`heaptransient.sweep.sweep`); with --out its CSV is checked first and written row by row."""
    from heaptransient.errors import InputError
    from heaptransient.scenario_lookup import load_scene
    from heaptransient.sweep import RunsInterrupted, sweep

    items = list(args.axes)
    spec = args.scenario
    if spec is not None and "=" in spec:
        items.insert(0, spec)
        spec = None
    base = load_scene(spec, note=_note)
    axes = sweep_axes(items)
    if args.out is None and (args.overwrite or args.resume):
        raise InputError(
            "--overwrite and --resume refer to the table in --out FILE: give --out (without it the table goes to stdout)"
        )
    try:
        result = sweep(
            base,
            axes,
            out=args.out,
            profiles=args.profiles or False,
            overwrite=args.overwrite,
            resume=args.resume,
            scheduler=args.scheduler,
            workers=args.workers,
        )
    except RunsInterrupted as err:
        print(f"heaptransient: {err}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(
            "heaptransient: sweep interrupted; nothing was kept: give --out FILE to store each row "
            "as its run finishes (and --resume to continue)",
            file=sys.stderr,
        )
        return 130
    table = result.table
    failed = int((table["status"] == "failed").sum())
    if args.out is None:
        sys.stdout.write(table.to_csv(index=False))
    else:
        notes = [f"{result.kept} from the earlier run"] if result.kept else []
        notes += [f"{failed} failed"] if failed else []
        print(f"wrote {len(table)} rows to {args.out}" + (f" ({', '.join(notes)})" if notes else ""))
    if args.profiles:
        print(f"wrote the final profiles to {args.profiles}")
    return 0 if not failed else 1


# ------------------------------------------------------------- figures
def _figures(args: argparse.Namespace) -> int:
    """The figures into --out, checked before any run; the runs stored as they finish (--resume)."""
    from heaptransient.figures import make_figures
    from heaptransient.sweep import RunsInterrupted

    try:
        report = make_figures(
            args.out, scheduler=args.scheduler, workers=args.workers, overwrite=args.overwrite, resume=args.resume
        )
    except RunsInterrupted as err:
        print(f"heaptransient: {err}", file=sys.stderr)
        return 130
    if args.json:
        from heaptransient.tools.jsonio import dumps

        print(dumps(report))
        return 0
    for path in report["paths"]:
        print(path)
    dev = ", ".join(f"{k} {v:.1e}" for k, v in report["max_deviation"].items())
    print(f"{report['runs']} runs, all steady; largest deviation from the closed form: {dev}")
    print(f"done in {report['seconds']:.1f} s")
    return 0


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {
    "scenarios": _scenarios,
    "plot": _plot,
    "animate": _animate,
    "sweep": _sweep,
    "figures": _figures,
}
"""Subcommand name -> handler(args) returning the exit status."""
