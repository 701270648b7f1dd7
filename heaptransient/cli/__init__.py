"""The ``heaptransient`` command line.

``heaptransient run [SCENARIO] [key=value ...] [--out DIR] [--animate] [--json]``
    simulate a scene (default: a pile at W* = 57 fed at Q* = 31.5, from rest), write
    its run directory (:mod:`heaptransient.rundirs`) and print its summary.
``heaptransient scenarios | plot | animate | sweep | figures``
    see :mod:`heaptransient.cli.commands`.
``heaptransient steady --width W (--flux Q | --angle DEG) [--bottom Z] [--json]``
    print the paper's closed-form steady state.
``heaptransient bench [--out DIR] [--overwrite | --resume] [--json]``
    the quick mode of the work–precision benchmark (``benchmarks/work_precision.py``):
    a few small runs of heaptransient and py-pde side by side, CSV + JSON into DIR.

Bad input ends with a one-line message on stderr and exit status 2, no traceback.
Imports are lazy so that ``steady`` does not pay for py-pde.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping
from typing import Any, NoReturn

from heaptransient.cli import commands
from heaptransient.errors import UsageError
from heaptransient.tools.jsonio import dumps


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


class _Parser(argparse.ArgumentParser):
    subcommands: Mapping[str, argparse.ArgumentParser]  # the top parser's: name -> parser (build_parser)

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def build_parser() -> _Parser:
    from heaptransient import __version__
    from heaptransient.cli.scene_help import scene_fields_help
    from heaptransient.config.scene import Channel, Drive

    parser = _Parser(prog="heaptransient", description="Transient granular heap flows between side walls.")
    parser.add_argument("--version", action="version", version=f"heaptransient {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser(
        "run",
        help="simulate a scene in time",
        epilog=scene_fields_help(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    run.add_argument("scenario", nargs="?", default=None, help="scenario file or name (default: the default scene)")
    run.add_argument("overrides", nargs="*", help="scene fields as key=value (e.g. width=19 flux=1)")
    run.add_argument("--json", action="store_true", help="print one JSON summary object")
    commands.add_run_options(run)

    steady = sub.add_parser("steady", help="closed-form steady state of the paper")
    steady.add_argument(
        "--width",
        default=Channel().width,  # text is parsed and checked by the scene, as run's width=… (none and inf: no walls)
        help="channel width W* = W/d (none or inf: no side walls; default %(default)g)",
    )
    group = steady.add_mutually_exclusive_group()
    group.add_argument(
        "--flux", type=_float, help=f"flux per unit width Q* in d√(gd) (default {Drive().flux:g} unless --angle)"
    )
    group.add_argument("--angle", type=_float, help="surface angle in degrees (default: the angle of --flux)")
    steady.add_argument(
        "--bottom",
        default=None,  # as run's bottom=… (none and inf: no bottom)
        help="depth z_b* of a rigid bottom (default none: a semi-infinite pile)",
    )
    steady.add_argument("--json", action="store_true", help="print one JSON object")

    bench = sub.add_parser("bench", help="quick work-precision benchmark against py-pde's stock solvers")
    bench.add_argument(
        "--out",
        default="benchmarks/results/quick",
        metavar="DIR",
        help="directory for runs.csv, targets.csv, summary.json (default benchmarks/results/quick)",
    )
    bench.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    commands.add_keep_options(
        bench, overwrite="write into a non-empty --out directory, replacing its results (default: refuse)"
    )
    commands.add_parsers(sub)  # scenarios, animate, sweep, figures
    parser.subcommands = sub.choices  # name -> parser, for parse_args
    return parser


def _steady(args: argparse.Namespace) -> int:
    from heaptransient.config.scene import Scene

    overrides = {"width": args.width, "bottom": args.bottom}
    if args.angle is not None:
        overrides["angle"] = args.angle
    elif args.flux is not None:  # else the scene's default flux
        overrides["flux"] = args.flux
    scene = Scene().with_overrides(**overrides)
    state = scene.steady()
    out = state.to_dict(scene.material)
    out["q"] = state.q
    if args.json:
        print(dumps(out))
        return 0
    w = "no side walls" if state.width is None else f"W* = {state.width:g}"
    print(f"regime        {state.regime}  ({w}{'' if state.bottom is None else f', bottom z_b* = {state.bottom:g}'})")
    if state.regime == "accelerating" and args.angle is None:
        # no angle carries the flux: the heap steepens past θ2 (the printed θ would be meaningless)
        print(f"Q*            {state.q:.6g}")
        print(f"theta         beyond θ2 = {state.theta_deg:.6f} deg: no steady state")
        print(f"why           {state.reason}")
        return 0
    print(f"theta         {state.theta_deg:.6f} deg")
    if state.regime == "accelerating":
        print(f"unbalanced surface layer depth {state.accel_depth:.6g}: no steady state")
        print(f"why           {state.reason}")
        return 0
    print(f"h*            {state.h:.6g}   (yield depth {state.yield_depth:.6g})")
    print(f"V_surf*       {state.v_surf:.6g}")
    print(f"Q*            {state.q:.6g}")
    if state.width is not None:
        print(f"Q*/W*^(5/2)   {state.scaled_flux:.6g}")
    if state.regime == "arrested":
        print(f"why           {state.reason}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from heaptransient.rundirs import RunInterrupted

    if args.resume is not None:
        if args.scenario is not None or args.overrides or args.all:
            raise UsageError("--resume RUN_DIR continues a run as it was: give no scenario or overrides")
        return _resume(args)
    scenes = commands.run_scenes(args)
    out_dirs = commands.run_out_dirs(args, scenes)  # every directory checked before the first run
    results = []
    for scene, out_dir in zip(scenes, out_dirs):
        # each run writes its directory (heaptransient.rundirs.run_to_directory, fixed and fed scenes alike)
        try:
            result, summary = commands.run_scene(scene, args, out_dir)
        except RunInterrupted as err:
            print(f"heaptransient: {err}", file=sys.stderr)
            return 130
        results.append(result)
        _report(summary, args)
    if args.all and not args.no_plots:  # the scenario's own figure of all its scenes, beside their directories
        for path in commands.comparison_figure(args.scenario, results, args.out or "runs"):
            print(f"figure        {path}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _report(summary: dict[str, Any], args: argparse.Namespace) -> None:
    """Print a run's summary: one JSON object with --json, else the human-readable lines."""
    if args.json:
        print(dumps(summary))
    else:
        _print_summary(summary)
        print(f"output        {summary['run_dir']}")


def _bench(args: argparse.Namespace) -> int:
    from heaptransient import bench
    from heaptransient.sweep import RunsInterrupted

    try:  # --out is checked before the first run; each finished run is stored at once
        summary = bench.quick(
            args.out, log=(lambda msg: None) if args.json else print, overwrite=args.overwrite, resume=args.resume
        )
    except RunsInterrupted as err:
        print(f"heaptransient: {err}", file=sys.stderr)
        return 130
    if args.json:
        print(dumps(summary))
        return 0
    speedup = summary["stepping_speedup_1e-3"]
    print(f"wrote {args.out}/runs.csv, targets.csv, summary.json in {summary['wall_s']:.1f} s")
    if speedup is not None:
        print(f"stepping time to V_surf within 1e-3: heaptransient {speedup:.3g}x faster than py-pde's fastest here")
    return 0


def _resume(args: argparse.Namespace) -> int:
    import sys as _sys

    from heaptransient.rundirs import RunInterrupted, resume_run

    progress = args.progress if args.progress is not None else _sys.stderr.isatty()
    try:
        result, run_dir = resume_run(
            args.resume,
            progress=progress and not args.json,
            plots=not args.no_plots,
            animate=args.animate,
            on_stop=commands.acknowledge_stop,
        )
    except RunInterrupted as err:
        print(f"heaptransient: {err}", file=sys.stderr)
        return 130
    _report(commands.printed_summary(result, run_dir), args)
    return 0


def _print_summary(s: dict[str, Any]) -> None:
    """The human-readable summary: each dimensional value followed by its SI value (``s["si"]``)."""
    cf, err, si = s["closed_form"], s["errors"], s.get("si", {})

    section = s.get("model") == "section"  # its "errors" are the 2-D correction to the column's closed form
    rheology = s.get("rheology") or {}
    nonlocal_law = rheology.get("law") == "nonlocal"  # its "errors" are the non-local correction to the local law's

    def rel(key: str) -> str:
        ref = cf.get("h_velocity" if section and key == "h" else key)  # a section's h: the same velocity criterion
        if section and err.get(key) is None and s.get("wall") == "noslip" and isinstance(ref, (int, float)):
            return f"  (1-D column with smooth Coulomb walls {ref:.6g}, for scale)"
        if err.get(key) is None:
            return ""
        if section:
            return f"  (1-D column {ref:.6g}, section/column − 1 = {err[key]:+.2e})"
        if nonlocal_law:
            return f"  (local law {cf[key]:.6g}, non-local/local − 1 = {err[key]:+.2e})"
        return f"  (closed form {cf[key]:.6g}, rel. error {err[key]:+.2e})"

    def in_si(key: str, unit: str, scale: float = 1.0) -> str:
        value = si.get(key)
        return "" if value is None else f" ({value * scale:.4g} {unit})"

    print(f"scene         {s['scene']}   regime {s['regime']}")
    when = {"steady": "t_steady", "arrested": "t_arrest", "accelerating": "t_accel"}.get(s["status"])
    at = "" if when is None or s[when] is None else f" at t* = {s[when]:.6g}{in_si(when + '_s', 's')}"
    print(f"status        {s['status']}{at}   (t_end reached {s['t_end']:.6g}{in_si('t_end_s', 's')})")
    print(f"theta         {s['theta_deg']:.6f} deg" + (f"   ({s['theta_source']})" if section or nonlocal_law else ""))
    if nonlocal_law:
        print(
            f"rheology      non-local fluidity ({rheology['variant']}), A = {rheology['a']:g}, t0 = {rheology['t0']:g}; "
            f"fluidity at the surface {rheology['surface']}, at the bottom {rheology['bottom']}"
        )
    centre = " on the centre line" if section else ""
    print(f"V_surf*       {s['v_surf']:.6g}{in_si('v_surf_m_per_s', 'm/s')}{rel('v_surf')}{centre}")
    print(f"q*            {s['q']:.6g}{in_si('q_m2_per_s', 'm²/s')}{rel('q')}{' width-averaged' if section else ''}")
    print(
        f"h*            {s['h']:.6g}{in_si('h_m', 'mm', 1e3)}{rel('h')}{centre}{' (flowing depth)' if section else ''}"
    )
    if nonlocal_law:
        _print_nonlocal(s, in_si)
    if section:
        print(
            f"wall          V_surf* {s['v_wall']:.6g}{in_si('v_wall_m_per_s', 'm/s')}, "
            f"h* {s['h_wall']:.6g}{in_si('h_wall_m', 'mm', 1e3)}; "
            f"{s['wall']} walls take {s['energy']['wall_share']:.3g} of the dissipation"
        )
        if nonlocal_law:  # the same criterion μ = μs: the depth below which the non-local layer creeps
            print(f"static depth  h* {s['h_yield']:.6g} centre, {s['h_yield_wall']:.6g} wall (μ = |τ|/P = μs)")
        else:
            print(
                f"yield surface h* {s['h_yield']:.6g} centre, {s['h_yield_wall']:.6g} wall (|τ| = μs P, drifts with eps)"
            )
    if si:
        flow = si.get("mass_flow_kg_per_s")
        print(
            f"SI            d = {si['grain_diameter_m'] * 1e3:.4g} mm, g = {si['gravity_m_per_s2']:.4g} m/s², "
            f"ρs = {si['grain_density_kg_per_m3']:.4g} kg/m³"
            + ("" if flow is None else f"; mass flow ρs φ Q W = {flow:.4g} kg/s")
        )
    if "mass_error" in s:  # a fed scene (heaptransient.run.fed_simulation)
        print(
            f"fed           Q_in {s['feed']['q_in_final']:.6g}, H* at the column {s['feed']['surface']:.6g}, "
            f"mass error {s['mass_error']:.2e}, closed-form θ {cf['theta_deg']:.6f} deg"
        )
        if s.get("nucleation"):
            nuc = s["nucleation"]
            print(
                f"nucleation    static layer at t* = {nuc['t']:.6g}, Q_in = {nuc['q']:.6g} "
                f"(Q(θ_b, W) = {nuc['q_threshold']:.6g})"
            )
    sv = s["solver"]
    print(
        f"solver        {sv['method']}: {sv['steps']} steps, {sv['rejected']} rejected, "
        f"{sv['mean_newton_per_step']:.2f} Newton iterations/step, {s['wall_time_s']:.3f} s"
    )
    for note in s["notes"]:
        print(f"note          {note}")


def _print_nonlocal(s: dict[str, Any], in_si: Any) -> None:
    """The lines of a non-local run: its surface shear rate and creep length (0 and none in the local law), its thresholds."""
    creep = s["creep_length"]
    print(
        f"γ̇(0)*         {s['surface_shear_rate']:.6g}{in_si('surface_shear_rate_per_s', '1/s')}"
        "  (local law 0: the surface shear rate)"
    )
    tail = "none (nothing creeps there)" if creep is None else f"{creep:.6g}{in_si('creep_length_m', 'mm', 1e3)}"
    print(f"creep length  {tail}  (5 d below h; local law: no creep)")
    th = s.get("thresholds") or {}
    if th.get("h_stop") is not None:
        print(
            f"threshold     h_stop* = {th['h_stop']:.6g} (the model's), {th['h_stop_measured_fit']:.6g} (measured fit)"
        )
    elif th.get("h_c") is not None:
        whose = " of the fluidity column at this width" if s.get("model") == "section" else ""
        print(
            f"threshold     θ_c = {th['theta_c_deg']:.4f} deg, h_c* = {th['h_c']:.6g}{whose} "
            f"(on the h_stop line: {th['theta_on_h_stop_line_deg']:.4f} deg, {th['h_on_h_stop_line']:.6g})"
        )


def parse_args(argv: list[str]) -> argparse.Namespace:
    """The command and its arguments, with options and ``key=value`` overrides in any order.

    Each subcommand's parser reads its arguments with ``parse_intermixed_args``, so
    ``run --json width=19`` and ``run width=19 --json`` mean the same.
    """
    parser = build_parser()
    if not argv or argv[0].startswith("-"):
        return parser.parse_args(argv)  # --help, --version, or a missing command
    command = argv[0]
    if command not in parser.subcommands:
        return parser.parse_args(argv)  # argparse's message lists the commands
    args = parser.subcommands[command].parse_intermixed_args(argv[1:])
    args.command = command
    return args


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0 success; 1 a run that could not go on (the message says what to change); 2 bad
    input (one line naming the field, option or file); 3 an internal error (a bug:
    the traceback is printed); 130 interrupted.
    """
    from heaptransient.errors import InputError

    argv = sys.argv[1:] if argv is None else argv
    if not argv:  # a bare `heaptransient`: what it can do
        build_parser().print_help()
        return 0
    try:
        args = parse_args(argv)
        if args.command == "steady":
            return _steady(args)
        if args.command == "bench":
            return _bench(args)
        if args.command in commands.HANDLERS:
            return commands.HANDLERS[args.command](args)
        return _run(args)
    except InputError as err:  # UsageError, SceneError, RunFileError, …
        print(f"heaptransient: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("heaptransient: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (| head): nothing left to say
        _silence_stdout()
        return 141
    except Exception as err:  # noqa: BLE001 — sorted into "cannot go on" and "a bug"
        if _is_run_failure(err):
            print(f"heaptransient: run failed: {err}", file=sys.stderr)
            return 1
        import traceback

        traceback.print_exc()
        print(
            "heaptransient: internal error (a bug, not your input): please report it with the traceback above",
            file=sys.stderr,
        )
        return 3


def _is_run_failure(err: Exception) -> bool:
    """A solver that could not go on, or a figure check that failed: their messages say what to change.

    Looked up in ``sys.modules`` so that this module imports neither py-pde nor the figures.
    """
    kinds = [
        getattr(sys.modules.get(module), name, None)
        for module, name in (("pde.solvers.base", "ConvergenceError"), ("heaptransient.figures", "FigureCheckError"))
    ]
    return any(kind is not None and isinstance(err, kind) for kind in kinds)


def _silence_stdout() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
