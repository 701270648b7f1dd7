"""The bad-input table: every ordinary mistake tried on the command line, and what it must get.

Shared by ``tests/test_bad_input_table.py`` (which asserts each row) and
``docs/scripts/make_robustness_table.py`` (which prints the table of
``docs/robustness.md`` from the same rows, with the messages they really give).

Each :class:`Case` is a command line run in a fresh working directory, after an
optional set-up that leaves files there (a finished run, an interrupted one, a
damaged file, a file of the user's). It must end with the exit status given, never
with a traceback; with exit 2 its stderr is one line naming the field, option or
file (the fragments); and no file that was there before may change.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from unittest import mock

QUICK = ("width=19", "flux=1", "cells=40", "t_end=5", "--no-plots")


@dataclass(frozen=True)
class Case:
    what: str
    argv: tuple[str, ...]
    status: int = 2
    says: tuple[str, ...] = ()
    setup: str | None = None  # a key of SETUPS
    group: str = "scene fields and options"
    extra: dict = field(default_factory=dict)


# ------------------------------------------------------------------ set-ups
_TEMPLATES: dict[str, Path] = {}


def _template(kind: str, root: Path) -> Path:
    """A finished or an interrupted small run, made once per process and copied."""
    if kind not in _TEMPLATES:
        from heaptransient.config.scene import Scene
        from heaptransient.output.writer import CsvDiagnostics
        from heaptransient.rundirs import RunInterrupted, run_to_directory
        from heaptransient.tools import interrupt

        out = root / f"template-{kind}"
        scene = Scene().with_overrides(cells=40, t_end=20 if kind == "interrupted" else 5, width=19, flux=1)
        if kind == "finished":
            run_to_directory(scene, out, plots=False)
        else:
            original, count = CsvDiagnostics.handle, [0]

            def counted(self, *args, **kwargs):
                original(self, *args, **kwargs)
                count[0] += 1
                if count[0] == 10:
                    interrupt.requested = True

            with mock.patch.object(CsvDiagnostics, "handle", counted), contextlib.suppress(RunInterrupted):
                run_to_directory(scene, out, plots=False)
        _TEMPLATES[kind] = out
    return _TEMPLATES[kind]


def _copy_run(kind: str, cwd: Path, templates: Path, name: str = "r") -> Path:
    target = cwd / name
    shutil.copytree(_template(kind, templates), target)
    return target


def _damage(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "garbage":
        path.write_bytes(b"\x00this is not what it claims to be\xff" * 20)
    elif how == "pickled":  # an .npz whose arrays are pickled Python objects
        import numpy as np

        np.savez(path.with_suffix(".tmp.npz"), t=np.array([object()], dtype=object), u=np.zeros(3))
        path.with_suffix(".tmp.npz").replace(path)
    elif how == "foreign-json":
        path.write_text(json.dumps(["not", "a", "scene"]))
    else:
        raise ValueError(how)


def prepare(case: Case, cwd: Path, templates: Path) -> None:
    """Lay out what ``case.setup`` names inside ``cwd``."""
    kind = case.setup
    if kind is None:
        return
    if kind in ("finished", "interrupted"):
        _copy_run(kind, cwd, templates)
    elif kind == "user-files":
        (cwd / "r").mkdir()
        (cwd / "r" / "notes.txt").write_text("a user's own file")
    elif kind == "table":
        (cwd / "table.csv").write_text("a user's own table\n")
    elif kind.startswith("damaged:"):
        _, run_kind, name, how = kind.split(":")
        run_dir = _copy_run(run_kind, cwd, templates)
        _damage(run_dir / name, how)
    elif kind == "file-as-dir":
        (cwd / "f").write_text("x")
    else:
        raise ValueError(kind)


# ------------------------------------------------------------------ the cases
FILES = "run files read back"
OUT = "output locations"
REGIME = "regimes without a steady state"
RULES = "command-line rules"
LIMITS = "resource limits"

CASES: list[Case] = [
    # scene fields
    Case("misspelt field", ("run", "widht=19"), says=("'widht'", "Did you mean 'width'")),
    Case("not a number", ("run", "cells=abc"), says=("cells", "must be a number")),
    Case("NaN", ("steady", "--angle", "nan"), says=("--angle", "nan")),
    Case("negative width", ("run", "width=-1"), says=("channel.width", "≥ 1")),
    Case("angle and flux together", ("run", "flux=1", "angle=25"), says=("drive.angle", "drive.flux")),
    Case("no walls and no bottom", ("run", "width=none"), says=("bottom.depth", "rigid bottom")),
    Case("grid shallower than the layer", ("run", "grid_depth=10"), says=("numerics.depth = 10", "grid_depth=")),
    Case(
        "section without side walls",
        ("run", "model=section", "width=none", "bottom=20"),
        says=("channel.width", "width="),
    ),
    Case(
        "section too coarse for the wall layer",
        ("run", "model=section", "width=570", "flux=1", "cells_y=8"),
        says=("numerics.cells_y = 8", "wall layer", "cells_y ≥ 30"),
    ),  # fmt: skip
    Case("section with a feed", ("run", "model=section", "feed=31.5"), says=("feed = 31.5", "feed=none")),
    Case(
        "section with exact yield",
        ("run", "model=section", "regularisation=exact"),
        says=("numerics.regularisation", "regularised stress"),
    ),  # fmt: skip
    Case("no-slip walls on the column", ("run", "wall=noslip"), says=("channel.wall = 'noslip'", "model=section")),
    Case(
        "no-slip walls on a fed heap",
        ("run", "wall=noslip", "feed=31.5"),
        says=("channel.wall = 'noslip'", "fed heap has Coulomb walls only", "wall=coulomb", "feed=none"),
    ),
    Case(
        "no-slip section with a feed",
        ("run", "model=section", "wall=noslip", "feed=31.5"),
        says=("feed = 31.5", "fixed surface", "feed=none"),
    ),
    Case(
        "section with no width and no bottom",
        ("run", "model=section", "width=none"),
        says=("channel.width = None", "side walls", "width="),
    ),
    Case(
        "section just above θs, too coarse for its thin wall layer",
        ("run", "model=section", "width=19", "angle=21"),
        says=("numerics.cells_y = 24", "wall layer", "cells_y ≥ 92"),
    ),
    Case(
        "no-slip section too coarse for the wall layer",
        ("run", "model=section", "wall=noslip", "width=570", "flux=1", "cells_y=8"),
        says=("numerics.cells_y = 8", "wall layer", "cells_y ≥ 30"),
    ),
    Case(
        "odd cells_y on the half channel", ("run", "model=section", "cells_y=9"), says=("numerics.cells_y = 9", "even")
    ),
    Case(
        "non-local: negative A",
        ("run", "rheology=nonlocal", "nonlocal_a=-1", "--out", "r"),
        says=("rheology.a = -1.0", "≥ 0"),
    ),  # fmt: skip
    Case("non-local: t0 = 0", ("run", "rheology=nonlocal", "t0=0", "--out", "r"), says=("rheology.t0 = 0.0", "> 0")),
    Case(
        "non-local with exact yield",
        ("run", "rheology=nonlocal", "regularisation=exact", "--out", "r"),
        says=("numerics.regularisation = 'exact'", "regularisation=sqrt"),
    ),  # fmt: skip
    Case(
        "non-local section: unknown fluidity wall condition",
        ("run", "rheology=nonlocal", "model=section", "fluidity_wall=robin", "--out", "r"),
        says=("rheology.wall = 'robin'", "'neumann', 'dirichlet'"),
    ),  # fmt: skip
    Case(
        "non-local with a feed",
        ("run", "rheology=nonlocal", "feed=31.5", "--out", "r"),
        says=("feed = 31.5", "feed=none"),
    ),  # fmt: skip
    Case("unknown scenario", ("run", "no_such_scenario"), says=("no_such_scenario", "not found")),
    Case(
        "exact yield on a fed heap",
        ("run", "feed=31.5", "regularisation=exact", "--out", "r"),
        says=("numerics.regularisation", "moving surface"),
    ),
    Case("unsafe scene name", ("run", "name=../../etc/x"), says=("name = '../../etc/x'", "safe file name")),
    # regimes
    Case(
        "steady flux above Q_max",
        ("steady", "--width", "57", "--flux", "1e9"),
        status=0,
        says=("exceeds the largest steady flux Q_max",),
        group=REGIME,
    ),
    Case("steady angle above θ2", ("steady", "--angle", "40"), status=0, says=("above θ2",), group=REGIME),
    Case("steady angle below θs", ("steady", "--angle", "20"), status=0, says=("not above θs",), group=REGIME),
    Case("run flux above Q_max", ("run", "flux=1e12"), says=("flux = 1e+12 exceeds", "Q_max", "feed="), group=REGIME),
    Case(
        "run below θs from rest",
        ("run", "angle=20", "--no-plots", "--json", "--out", "r"),
        status=0,
        says=('"status": "arrested"', '"t_arrest": 0.0'),
        group=REGIME,
    ),
    # CLI rules
    Case(
        "inf width for run",
        ("run", "width=inf", "bottom=10", "angle=24", "cells=40", "t_end=1", "--no-plots", "--json", "--out", "r"),
        status=0,
        says=('"width": null',),
        group=RULES,
    ),
    Case(
        "options before overrides",
        ("run", "--json", "--out", "r", *QUICK),
        status=0,
        says=('"cells": 40',),
        group=RULES,
    ),
    Case("repeated override", ("run", "width=19", "width=57"), says=("'width' given twice",), group=RULES),
    Case("repeated sweep axis", ("sweep", "width=19", "width=57"), says=("'width' given twice",), group=RULES),
    Case("no workers", ("sweep", "width=19", "--workers", "0"), says=("--workers", "0"), group=RULES),
    Case(
        "profiles of a section sweep",
        ("sweep", "model=section", "width=19,57", "--out", "t.csv", "--profiles", "p.nc"),
        says=("--profiles", "u(y, z)", "drop --profiles"),
        group=RULES,
    ),
    Case(
        "--all with an override of what the scenes vary",
        ("run", "fig10_profiles", "width=19", "--all"),
        says=("channel.width", "heaptransient run fig10_profiles width=19"),
        group=RULES,
    ),
    Case(
        "--resume with overrides",
        ("run", "--resume", "r", "width=19"),
        says=("--resume",),
        setup="interrupted",
        group=RULES,
    ),
    # outputs
    Case(
        "--out onto a finished run",
        ("run", *QUICK, "--out", "r"),
        says=("--out r", "not empty", "--overwrite"),
        setup="finished",
        group=OUT,
    ),
    Case(
        "--out onto an interrupted run",
        ("run", *QUICK, "--out", "r"),
        says=("interrupted run", "heaptransient run --resume r"),
        setup="interrupted",
        group=OUT,
    ),
    Case(
        "--out onto a user's directory",
        ("run", *QUICK, "--out", "r"),
        says=("not empty",),
        setup="user-files",
        group=OUT,
    ),
    Case(
        "run --out unwritable",
        ("run", *QUICK, "--out", "/proc/heaptransient"),
        says=("cannot write in /proc",),
        group=OUT,
    ),
    Case(
        "run --out under a file", ("run", *QUICK, "--out", "f/r"), says=("f is a file",), setup="file-as-dir", group=OUT
    ),
    Case(
        "sweep --out unwritable",
        ("sweep", "width=19,57", "--out", "/proc/t.csv"),
        says=("cannot write in /proc",),
        group=OUT,
    ),
    Case(
        "sweep --out onto a file",
        ("sweep", "width=19,57", "--out", "table.csv"),
        says=("table.csv", "exists", "--overwrite"),
        setup="table",
        group=OUT,
    ),
    Case("figures --out unwritable", ("figures", "--out", "/proc/figs"), says=("cannot write in /proc",), group=OUT),
    Case("bench --out unwritable", ("bench", "--out", "/proc/bench"), says=("cannot write in /proc",), group=OUT),
    Case(
        "animate --out unwritable",
        ("animate", "r", "--out", "/proc/a.mp4"),
        says=("cannot write in /proc",),
        setup="finished",
        group=OUT,
    ),
    Case("animate a directory that is no run", ("animate", "."), says=("states.h5",), group=OUT),
    # resources
    Case("10⁹ cells", ("run", "cells=1e9"), says=("cells = 1000000000", "memory", "--max-memory"), group=LIMITS),
    Case("10⁹ cells, fed", ("run", "feed=31.5", "cells=1e9"), says=("cells = 1000000000", "memory"), group=LIMITS),
    Case(
        "10⁸ cells in a section",
        ("run", "model=section", "cells=1e5", "cells_y=2000"),
        says=("cells_y = 2000", "memory"),
        group=LIMITS,
    ),  # fmt: skip
    Case("a state every 1e-6", ("run", "t_store=1e-6"), says=("t_store", "t_end"), group=LIMITS),
    Case(
        "--max-memory not positive", ("run", "--max-memory", "0"), says=("max_memory = 0", "--max-memory"), group=LIMITS
    ),
]

for _name, _hows, _run in (
    ("states.h5", ("empty", "truncated", "garbage"), "interrupted"),
    ("checkpoint.npz", ("empty", "truncated", "garbage", "pickled"), "interrupted"),
    ("scene.json", ("empty", "truncated", "foreign-json"), "interrupted"),
    ("diagnostics.csv", ("truncated", "garbage"), "interrupted"),
):
    for _how in _hows:
        CASES.append(
            Case(
                f"--resume, {_name} {_how}",
                ("run", "--resume", "r"),
                says=(_name,),
                setup=f"damaged:{_run}:{_name}:{_how}",
                group=FILES,
            )
        )
for _name, _how in (
    ("states.h5", "truncated"),
    ("states.h5", "garbage"),
    ("diagnostics.csv", "garbage"),
    ("summary.json", "truncated"),
):
    CASES.append(
        Case(
            f"animate, {_name} {_how}",
            ("animate", "r", "--gif", "--frames", "3"),
            says=(_name,),
            setup=f"damaged:finished:{_name}:{_how}",
            group=FILES,
        )
    )
CASES.append(
    Case(
        "--resume of a finished run",
        ("run", "--resume", "r"),
        says=("nothing to resume",),
        setup="finished",
        group=FILES,
    )
)


# ------------------------------------------------------------------ running
def snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def run_case(case: Case, cwd: Path, templates: Path) -> tuple[int, str, str, list[str]]:
    """Exit status, stdout, stderr of the case run in-process in ``cwd``, and the files it changed."""
    from heaptransient.cli import main

    prepare(case, cwd, templates)
    before = snapshot(cwd)
    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(list(case.argv))
    finally:
        os.chdir(old)
    after = snapshot(cwd)
    changed = sorted(k for k in before if after.get(k) != before[k])
    return status, out.getvalue(), err.getvalue(), changed
