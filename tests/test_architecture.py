"""The import rules of docs/architecture.md that are not left to ``lint-imports``.

``lint-imports`` (in .ci/run, contracts in pyproject.toml) checks the layers; these
tests check, with grimp directly, that the modules import each other in no cycle —
imports inside functions count: grimp sees them — and, in a fresh interpreter, that
the CLI and ``heaptransient steady`` load neither py-pde nor numba.
"""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp
import pytest

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def _exempt_imports() -> list[tuple[str, str]]:
    """The imports the ``acyclic`` contract of pyproject.toml ignores: the cycle left for the re-layout."""
    contracts = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]["contracts"]
    (acyclic,) = [c for c in contracts if c["id"] == "acyclic"]
    pairs = []
    for expression in acyclic.get("ignore_imports", []):
        importer, _, imported = (s.strip() for s in expression.partition("->"))
        pairs.append((importer, imported))
    return pairs


@pytest.fixture
def graph():
    """A fresh graph per test (test_no_import_cycles removes imports from its own)."""
    # as pyproject.toml: imports under `if TYPE_CHECKING:` never run
    return grimp.build_graph("heaptransient", exclude_type_checking_imports=True)


def _cycle_pairs(graph) -> list[tuple[str, str]]:
    modules = sorted(m for m in graph.modules if m.startswith("heaptransient"))
    return [
        (a, b)
        for a, b in itertools.combinations(modules, 2)
        if graph.chain_exists(importer=a, imported=b) and graph.chain_exists(importer=b, imported=a)
    ]


def test_no_import_cycles(graph):
    """No module imports itself through a chain, apart from the named imports pyproject.toml exempts."""
    for importer, imported in _exempt_imports():
        graph.remove_import(importer=importer, imported=imported)
    pairs = _cycle_pairs(graph)
    assert not pairs, "import cycles (each pair imports each other through a chain):\n" + "\n".join(
        f"  {a} <-> {b}" for a, b in pairs
    )


def test_exempt_imports_still_exist(graph):
    """An exempted import that is gone (the re-layout broke that cycle) must leave the exemption list."""
    for importer, imported in _exempt_imports():
        assert graph.direct_import_exists(importer=importer, imported=imported), (
            f"{importer} no longer imports {imported}: remove it from ignore_imports of the acyclic contract"
        )


def test_exempt_imports_are_the_cycle_left(graph):
    """The exemptions are not decoration: with them, output and fed_output, animate, fed_checkpoint form a cycle."""
    pairs = {frozenset(pair) for pair in _cycle_pairs(graph)}
    assert frozenset(("heaptransient.output.fed_rundir", "heaptransient.output.rundir")) in pairs
    assert frozenset(("heaptransient.viz.animate", "heaptransient.output.rundir")) in pairs


def test_cli_and_steady_load_neither_pde_nor_numba():
    code = (
        "import io, json, sys, contextlib\n"
        "import heaptransient.cli\n"
        "after_import = sorted(m for m in ('pde', 'numba') if m in sys.modules)\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    rc = heaptransient.cli.main(['steady'])\n"
        "print(json.dumps({'rc': rc, 'after_import': after_import,\n"
        "                  'after_steady': sorted(m for m in ('pde', 'numba') if m in sys.modules)}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["rc"] in (0, None)
    assert report["after_import"] == [], "import heaptransient.cli loaded " + ", ".join(report["after_import"])
    assert report["after_steady"] == [], "heaptransient steady loaded " + ", ".join(report["after_steady"])
