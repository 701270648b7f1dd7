"""Finding and loading scenario scripts (the part of :mod:`heaptransient.scenarios` the CLI needs).

A scenario is one Python file in ``scenarios/`` with a docstring (the physics, the
expected outcome, the run time), a module-level ``SCENE`` and a
``main(**overrides)`` that runs it. ``heaptransient run NAME`` loads
``scenarios/NAME.py`` — from ./scenarios of the current directory, else the
scenarios installed with the package (:func:`find_scenario`) — or any path to
such a file; with no name it runs :data:`DEFAULT_SCENE`.

:mod:`heaptransient.cli.commands` imports this module; :mod:`heaptransient.scenarios`
re-exports it beside the helpers of the scripts (``script`` calls the CLI), so
that the CLI and the scenarios import each other in no cycle.
"""

from __future__ import annotations

import importlib.util
import types
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path

from heaptransient.config.scene import Scene, SceneError

DEFAULT_SCENE = Scene(name="default")
"""A pile at W* = 57 fed at Q* = 31.5 (θ ≈ 25.00°), the paper's glass beads, from rest."""


def parse_overrides(items: Iterable[str]) -> dict[str, str]:
    """``["width=19", "flux=1"]`` -> ``{"width": "19", "flux": "1"}``; a key given twice is an error."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SceneError(f"override {item!r} is not of the form key=value (e.g. width=19)")
        if key in out:
            raise SceneError(f"override {key!r} given twice ({key}={out[key]} and {key}={value}): give it once")
        out[key] = value
    return out


SCENARIO_DIRS = (Path("scenarios"),)
"""Folders of the user's own scenarios, looked up before the installed ones: ./scenarios of the current directory."""

PACKAGED_SCENARIOS = "heaptransient.scenario_scripts"
"""The package the repository's top-level ``scenarios/`` is installed as (pyproject.toml, ``package-dir``)."""


def installed_scenario_dir() -> Path | None:
    """The folder of the scenarios shipped with heaptransient, or None if there is none.

    The installed :data:`PACKAGED_SCENARIOS` (in an editable install, the
    checkout's ``scenarios/``); failing that, when the package is imported from a
    source checkout that was never installed with the current pyproject.toml
    (``PYTHONPATH``, an older editable install), the ``scenarios/`` beside it.
    """
    try:
        from importlib.resources import files

        root = files(PACKAGED_SCENARIOS)
    except ImportError:  # ModuleNotFoundError: not installed with the package
        root = None
    # a zipped install yields a non-filesystem Traversable: its files cannot be
    # exec'd by path (load_module), so it does not count
    if isinstance(root, Path) and root.is_dir():
        return root
    checkout = Path(__file__).resolve().parent.parent
    # pyproject.toml tells a checkout from site-packages, where a "scenarios"
    # folder beside the package would be some other distribution's
    if (checkout / "pyproject.toml").is_file() and (checkout / "scenarios").is_dir():
        return checkout / "scenarios"
    return None


def _scenario_dirs() -> list[Path]:
    """:data:`SCENARIO_DIRS` that exist, then :func:`installed_scenario_dir`, each folder once."""
    seen, out = set(), []
    for d in (*SCENARIO_DIRS, installed_scenario_dir()):
        if d is None or not d.is_dir():
            continue
        key = d.resolve()
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out


RENAMED = {"fig9_profiles": "fig10_profiles"}
"""Old scenario name -> new one, still accepted with a note on stderr (the figures follow the paper's numbering)."""


def find_scenario(spec: str | Path, note: Callable[[str], None] | None = None) -> Path:
    """Path of scenario ``spec``: a path to a file, else a name (``NAME`` or ``NAME.py``).

    Names are looked up in ./scenarios of the current directory (the user's own,
    which win), then in the scenarios installed with the package
    (:func:`installed_scenario_dir`). A name of :data:`RENAMED` that no file has
    is looked up under its new name, said to ``note`` (the CLI prints it on stderr;
    without one it is a :class:`DeprecationWarning`). Raises :class:`SceneError` if none exists.
    """
    path = Path(spec)
    candidates = [path]
    for d in _scenario_dirs() or [Path("scenarios")]:
        candidates += [d / path] + ([d / f"{path}.py"] if path.suffix != ".py" else [])
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    new = RENAMED.get(path.stem) if path.parent == Path(".") else None
    if new is not None:
        message = f"scenario {path.stem!r} is now called {new!r}; running {new!r}"
        if note is None:
            warnings.warn(message, DeprecationWarning, stacklevel=2)
        else:
            note(message)
        return find_scenario(new + path.suffix, note)
    raise SceneError(
        f"scenario {str(spec)!r} not found (looked for {', '.join(map(str, candidates))}); "
        "`heaptransient scenarios` lists the available ones"
    )


def load_module(path: str | Path) -> types.ModuleType:
    """Execute the scenario file ``path`` as a module and return it; SceneError unless it defines a SCENE."""
    spec = importlib.util.spec_from_file_location(f"heaptransient_scenario_{Path(path).stem}", path)
    if spec is None or spec.loader is None:  # not a Python source file name
        raise SceneError(f"scenario file {path}: not a Python file (NAME.py)")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    if not isinstance(getattr(module, "SCENE", None), Scene):
        raise SceneError(f"scenario file {path} defines no SCENE = heaptransient.Scene(...)")
    return module


def load_scene(
    spec: str | None = None, overrides: Iterable[str] = (), note: Callable[[str], None] | None = None
) -> Scene:
    """The scene of scenario ``spec`` (default scene if None) with ``key=value`` overrides applied (``note``: of :func:`find_scenario`)."""
    items = list(overrides)
    if spec is not None and "=" in spec:
        items.insert(0, spec)
        spec = None
    base = DEFAULT_SCENE if spec is None else load_module(find_scenario(spec, note)).SCENE
    return base.with_overrides(**parse_overrides(items))


def list_scenarios() -> list[tuple[str, str, Path]]:
    """``(name, first docstring line, path)`` of every scenario file, read without running it.

    In the order of :func:`find_scenario`'s lookup; a name in ./scenarios hides
    the installed scenario of that name, as it does for ``heaptransient run``.
    """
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
