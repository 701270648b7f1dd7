"""Command-line commands for scenarios, run output, animations, sweeps and figures.

``heaptransient run [SCENARIO] [key=value ...] [--out DIR] [--animate] [--all] [--progress] [--json]``
    simulate and write a run directory (default ``runs/<scene>-<timestamp>/``,
    see :mod:`heaptransient.output`); ``--all`` runs every scene of a scenario's ``SCENES``.
``heaptransient scenarios``
    list the scenario files, one line each.
``heaptransient animate RUN_DIR [--out FILE] [--gif] [--fps N] [--frames N]``
    MP4 (or GIF) of a stored run.
``heaptransient sweep [SCENARIO] key=v1,v2 ... [--out table.csv] [--workers N] [--scheduler ADDR]``
    the cartesian product of the values, run in parallel, one CSV table.
``heaptransient figures [--out docs/figures] [--workers N] [--scheduler ADDR]``
    the paper's figures from simulations.

:func:`add_run_options` and :func:`add_parsers` extend the parser of
:mod:`heaptransient.cli`; :data:`HANDLERS` maps the new command names to their
functions. Heavy imports happen inside the handlers.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_run_options(run):
    """Options of ``heaptransient run`` for its output directory."""
    run.add_argument("--out", default=None, metavar="DIR", help="run directory (default: runs/<scene>-<timestamp>/)")
    run.add_argument("--resume", default=None, metavar="RUN_DIR",
                     help="continue an interrupted run from its last stored state (no scenario or overrides)")
    run.add_argument("--animate", action="store_true", help="also write animation.mp4 (GIF without ffmpeg)")
    run.add_argument("--all", action="store_true", help="run every scene in the scenario's SCENES (into DIR/<name>/)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                     help="progress bar on stderr (default: when stderr is a terminal; never with --json)")


def add_parsers(sub):
    """The subcommands scenarios, animate, sweep and figures."""
    sub.add_parser("scenarios", help="list the scenario scripts")

    anim = sub.add_parser("animate", help="animate a stored run (MP4, or GIF without ffmpeg)")
    anim.add_argument("run_dir", help="a directory written by heaptransient run")
    anim.add_argument("--out", default=None, help="output file (default: RUN_DIR/animation.mp4)")
    anim.add_argument("--gif", action="store_true", help="write a GIF with Pillow instead of an MP4")
    anim.add_argument("--fps", type=int, default=20, help="frames per second (default 20)")
    anim.add_argument("--frames", type=int, default=150, help="at most this many frames (default 150)")

    sweep = sub.add_parser("sweep", help="run a parameter sweep in parallel into one CSV table")
    sweep.add_argument("scenario", nargs="?", default=None, help="scenario file or name (default: the default scene)")
    sweep.add_argument("axes", nargs="*", help="key=v1,v2,... (cartesian product), e.g. width=19,57 flux=1,31.5")
    _parallel_options(sweep)
    sweep.add_argument("--out", default=None, help="CSV file (default: the table on stdout)")

    figures = sub.add_parser("figures", help="regenerate the paper's figures from simulations")
    figures.add_argument("--out", default="docs/figures", help="directory for the PNGs (default docs/figures)")
    _parallel_options(figures)
    figures.add_argument("--json", action="store_true", help="print the report as one JSON object")


def _parallel_options(parser):
    parser.add_argument("--workers", type=int, default=None, help="local processes (default: one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address (tcp://host:8786) instead of local processes")


def _usage(message):
    from .cli import UsageError

    return UsageError(message)


# ---------------------------------------------------------------- run
def run_scenes(args):
    """The scenes ``heaptransient run`` was asked for (one, or the scenario's SCENES with --all)."""
    from .scenarios import find_scenario, load_module, load_scene, parse_overrides

    if not args.all:
        return [load_scene(args.scenario, args.overrides)]
    if args.scenario is None or "=" in args.scenario:
        raise _usage("--all needs a scenario file that defines SCENES")
    module = load_module(find_scenario(args.scenario))
    scenes = getattr(module, "SCENES", None)
    if not scenes:
        raise _usage(f"--all: scenario {args.scenario!r} defines no SCENES")
    overrides = parse_overrides(args.overrides)
    return [scene.with_overrides(**overrides) for scene in scenes]


def run_scene(scene, args, out_dir=None):
    """Run one scene into its directory; returns the summary dict (with ``run_dir``)."""
    from .output import run_to_directory

    progress = args.progress if args.progress is not None else sys.stderr.isatty()
    progress = progress and not args.json
    result, run_dir = run_to_directory(scene, out_dir, progress=progress, plots=not args.no_plots,
                                       animate=args.animate)
    summary = result.summary()
    summary["run_dir"] = str(run_dir)
    return summary


def run_out_dir(args, scene, count):
    """``--out`` for one run, ``--out/<scene name>`` when several run."""
    from pathlib import Path

    if args.out is None:
        return None
    return Path(args.out) if count == 1 else Path(args.out) / scene.name


# ----------------------------------------------------------- scenarios
def _scenarios(args):
    from .scenarios import list_scenarios

    entries = list_scenarios()
    if not entries:
        print("no scenario files found (looked in ./scenarios and the package's scenarios/)")
        return 0
    width = max(len(name) for name, _, _ in entries)
    for name, first_line, _ in entries:
        print(f"{name:<{width}}  {first_line}")
    return 0


# ------------------------------------------------------------- animate
def _animate(args):
    from pathlib import Path

    from .animate import animate_run

    if not (Path(args.run_dir) / "states.h5").is_file():
        raise _usage(f"run_dir {args.run_dir!r} holds no states.h5: give a directory written by heaptransient run")
    if args.fps < 1 or args.frames < 2:
        raise _usage("--fps must be ≥ 1 and --frames ≥ 2")
    path = animate_run(args.run_dir, args.out, fps=args.fps, max_frames=args.frames, fmt="gif" if args.gif else "auto")
    print(path)
    return 0


# --------------------------------------------------------------- sweep
def sweep_axes(items):
    """``["width=19,57", "flux=1"]`` -> ``{"width": ["19", "57"], "flux": ["1"]}``."""
    axes = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise _usage(f"sweep axis {item!r} is not of the form key=v1,v2,... (e.g. width=19,57)")
        axes[key.strip()] = [v.strip() for v in values.split(",") if v.strip()]
    return axes


def _sweep(args):
    import io

    from .scenarios import load_scene
    from .sweep import expand, run_sweep, write_csv

    items = list(args.axes)
    spec = args.scenario
    if spec is not None and "=" in spec:
        items.insert(0, spec)
        spec = None
    base = load_scene(spec)
    scenes = expand(base, **sweep_axes(items))  # bad names and values fail here, before any run
    rows = run_sweep(scenes, scheduler=args.scheduler, workers=args.workers)
    if args.out:
        path = write_csv(rows, args.out)
        failed = sum(r["status"] == "failed" for r in rows)
        print(f"wrote {len(rows)} rows to {path}" + (f" ({failed} failed)" if failed else ""))
    else:
        buffer = io.StringIO()
        write_csv(rows, buffer)
        sys.stdout.write(buffer.getvalue())
    return 0 if all(r["status"] != "failed" for r in rows) else 1


# ------------------------------------------------------------- figures
def _figures(args):
    from .figures import make_figures

    report = make_figures(args.out, scheduler=args.scheduler, workers=args.workers)
    if args.json:
        from .output import jsonable

        print(json.dumps(jsonable(report)))
        return 0
    for path in report["paths"]:
        print(path)
    dev = ", ".join(f"{k} {v:.1e}" for k, v in report["max_deviation"].items())
    print(f"{report['runs']} runs, all steady; largest deviation from the closed form: {dev}")
    print(f"done in {report['seconds']:.1f} s")
    return 0


HANDLERS = {"scenarios": _scenarios, "animate": _animate, "sweep": _sweep, "figures": _figures}
"""Subcommand name -> handler(args) returning the exit status."""
