"""Finding and loading scenario scripts.

A scenario is one Python file in ``scenarios/`` with a docstring (the physics, the
expected outcome, the run time), a module-level ``SCENE`` and a
``main(**overrides)`` that runs it. ``heaptransient run NAME`` loads
``scenarios/NAME.py`` (or any path to such a file); with no name it runs
:data:`DEFAULT_SCENE`.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from .scene import Scene, SceneError

DEFAULT_SCENE = Scene(name="default")
"""A pile at W* = 57 fed at Q* = 31.5 (θ ≈ 25.00°), the paper's glass beads, from rest."""


def parse_overrides(items):
    """``["width=19", "flux=1"]`` -> ``{"width": "19", "flux": "1"}``."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SceneError(f"override {item!r} is not of the form key=value (e.g. width=19)")
        out[key.strip()] = value
    return out


SCENARIO_DIRS = (Path("scenarios"), Path(__file__).resolve().parent.parent / "scenarios")
"""Where scenario names are looked up: ./scenarios, then the scenarios/ beside the package (a source checkout)."""


def _scenario_dirs():
    seen, out = set(), []
    for d in SCENARIO_DIRS:
        key = d.resolve()
        if key not in seen and d.is_dir():
            seen.add(key)
            out.append(d)
    return out


def find_scenario(spec):
    """Path of scenario ``spec``: a file path, or a name in :data:`SCENARIO_DIRS`."""
    path = Path(spec)
    candidates = [path]
    for d in _scenario_dirs() or [Path("scenarios")]:
        candidates += [d / path, d / f"{spec}.py"]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise SceneError(f"scenario {spec!r} not found (looked for {', '.join(map(str, candidates))})")


def load_module(path):
    spec = importlib.util.spec_from_file_location(f"heaptransient_scenario_{Path(path).stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not isinstance(getattr(module, "SCENE", None), Scene):
        raise SceneError(f"scenario file {path} defines no SCENE = heaptransient.Scene(...)")
    return module


def load_scene(spec=None, overrides=()):
    """The scene of scenario ``spec`` (default scene if None) with ``key=value`` overrides applied."""
    items = list(overrides)
    if spec is not None and "=" in spec:
        items.insert(0, spec)
        spec = None
    base = DEFAULT_SCENE if spec is None else load_module(find_scenario(spec)).SCENE
    return base.with_overrides(**parse_overrides(items))


def list_scenarios():
    """``(name, first docstring line, path)`` of every scenario file, read without running it."""
    import ast

    entries, names = [], set()
    for d in _scenario_dirs():
        for path in sorted(d.glob("*.py")):
            if path.stem.startswith("_") or path.stem in names:
                continue
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
            names.add(path.stem)
            entries.append((path.stem, (doc.strip().splitlines() or [""])[0], path))
    return entries


# ------------------------------------------------ pieces shared by the scripts
def plot_result(result, out_dir):
    """profile.png, timeseries.png, kymograph.png of one Result into ``out_dir`` (a scenario's ``plot``).

    A fed run's time series add θ(t) and H(t).
    """
    from .plotting import plot_run

    if result.scene.feed is not None:
        from .fed_output import run_data

        return plot_run(run_data(result), out_dir)
    from .output import RunData

    return plot_run(RunData.from_result(result), out_dir)


def plot_panel(results, out_dir, figure, filename):
    """The paper panel ``figure`` (from :mod:`heaptransient.figures`) of several Results, or one Result's plots."""
    from . import figures

    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [figure([figures.row_from_result(r) for r in results], out_dir / filename)]


def script(path, argv=None):
    """``python scenarios/NAME.py key=value …`` does what ``heaptransient run NAME key=value …`` does."""
    import sys

    from . import cli

    return cli.main(["run", str(path), *(sys.argv[1:] if argv is None else argv)])
