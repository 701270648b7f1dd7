"""The import rules of docs/architecture.md that are not left to ``lint-imports``.

``lint-imports`` (in .ci/run, contracts in pyproject.toml) checks the layers; these
tests check, with grimp directly, that the modules import each other in no cycle —
imports inside functions count: grimp sees them — and, in a fresh interpreter, that
the CLI and ``heaptransient steady`` load neither py-pde nor numba.
"""

from __future__ import annotations

import ast
import itertools
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import grimp
import pytest

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def _contracts() -> list[dict]:
    return tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]["contracts"]


def _ignored(contract: dict) -> list[tuple[str, str]]:
    """The ``importer -> imported`` pairs a contract of pyproject.toml ignores."""
    pairs = []
    for expression in contract.get("ignore_imports", []):
        importer, _, imported = (s.strip() for s in expression.partition("->"))
        pairs.append((importer, imported))
    return pairs


def _exempt_imports() -> list[tuple[str, str]]:
    """The imports the ``acyclic`` contract of pyproject.toml ignores: cycles left for the re-layout (none, once done)."""
    (acyclic,) = [c for c in _contracts() if c["id"] == "acyclic"]
    return _ignored(acyclic)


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


def _siblings(importer: str, imported: str) -> tuple[str, str]:
    """The two siblings (children of the deepest common parent) that hold ``importer`` and ``imported``."""
    a, b = importer.split("."), imported.split(".")
    common = 0
    while common < min(len(a), len(b)) - 1 and a[common] == b[common]:
        common += 1
    return ".".join(a[: common + 1]), ".".join(b[: common + 1])


def test_exempt_imports_are_the_cycle_left(graph):
    """The exemptions are not decoration: each exempted import closes a cycle of siblings (the other imports it back)."""
    for importer, imported in _exempt_imports():
        mine, theirs = _siblings(importer, imported)
        assert graph.chain_exists(importer=theirs, imported=mine, as_packages=True), (
            f"{importer} -> {imported} closes no cycle of {mine} and {theirs}: "
            "remove it from ignore_imports of the acyclic contract"
        )


@pytest.mark.parametrize("part", ["heaptransient.output", "heaptransient.viz"])
def test_no_exemption_is_left_for_output_or_viz(part):
    """The run-directory files and the driver are split (#13): no contract ignores an import of output or viz."""
    left = [
        f"{contract['id']}: {importer} -> {imported}"
        for contract in _contracts()
        for importer, imported in _ignored(contract)
        if any(name == part or name.startswith(part + ".") for name in (importer, imported))
    ]
    assert not left, "exemptions left:\n" + "\n".join(left)


@pytest.mark.parametrize(
    ("importer", "imported"),
    [
        ("heaptransient.output", "heaptransient.viz"),  # the driver (heaptransient.rundirs) draws the plots
        ("heaptransient.output", "heaptransient.rundirs"),
        ("heaptransient.run", "heaptransient.output"),  # trackers are passed in by the caller
        ("heaptransient.viz", "heaptransient.rundirs"),
    ],
)
def test_layers_below_the_driver_do_not_reach_it(graph, importer, imported):
    """Output imports no visualisation and no driver; running imports no output — inside functions included."""
    assert not graph.chain_exists(importer=importer, imported=imported, as_packages=True), graph.find_shortest_chains(
        importer=importer, imported=imported, as_packages=True
    )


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


PACKAGE = Path(__file__).resolve().parents[1] / "heaptransient"

# the entries that hand the command line to the CLI: ``python -m heaptransient`` and a scenario script
ENTRIES = {"__main__.py": {"sys.exit"}, "scenarios.py": {"sys.argv"}}


def _uses(tree: ast.AST) -> set[str]:
    """What a module does of printing, exiting and reading argv: ``print``, ``exit``, ``sys.exit``, ``sys.argv``."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ("print", "exit", "quit"):
            found.add(node.func.id)
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "sys":
            if node.attr in ("exit", "argv"):
                found.add(f"sys.{node.attr}")
    return found


def test_only_the_cli_prints_reads_argv_or_exits():
    offenders = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] == "cli":
            continue
        uses = _uses(ast.parse(path.read_text())) - ENTRIES.get(str(relative), set())
        if uses:
            offenders[str(relative)] = sorted(uses)
    assert not offenders, f"only heaptransient/cli prints, exits or reads argv: {offenders}"


# py-pde's FileStorage internals that heaptransient's flushed storage overrides
PDE_PRIVATE = {"_file", "_times", "_data", "_data_length", "_is_writing", "_open"}


def test_py_pde_private_attributes_appear_in_one_storage_module():
    users = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        names = {n.attr for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Attribute)}
        if names & PDE_PRIVATE:
            users[str(path.relative_to(PACKAGE))] = sorted(names & PDE_PRIVATE)
    assert set(users) == {"output/storage.py"}, users
