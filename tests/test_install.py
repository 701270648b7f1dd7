"""Installing heaptransient: compiled kernels cached outside the package, scenarios shipped, clean uninstall.

The failure these guard against (issue #12): numba's default cache, the
``__pycache__`` beside each module, is not in pip's record, so after
``pip install . && heaptransient run`` an uninstall left
``site-packages/heaptransient/`` behind, which then shadowed an editable install
as an empty namespace package (``cannot import name 'Scene' ... (unknown
location)``); and a regular install had no scenarios. The cheap tests run the
cache part in subprocesses (numba picks the cache directory at import); the slow
one replays the README's install sequence in a fresh virtual environment.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

import heaptransient
from heaptransient import scenarios

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = Path(heaptransient.__file__).resolve().parent
SCENARIO_FILES = sorted(p.name for p in (ROOT / "scenarios").glob("*.py") if not p.stem.startswith("_"))

# Compiles one small kernel and the stock right-hand side (which pulls in the column's
# assembler and the compiled effects), then reports where every kernel's cache lives.
PROBE = r"""
import json, numba, numpy as np
from heaptransient import Scene
from heaptransient.column import assembler, stock_rhs
from heaptransient.column.effects import stress
from heaptransient.solvers import newton
from heaptransient.tools import compiled
newton.falsi_point(0.0, -1.0, 1.0, 1.0)
eq = stock_rhs.StockHeapFlowPDE(Scene().with_overrides(cells=4))
eq.compiled_rate(np.linspace(1.0, 0.0, 4))
dispatchers = [getattr(newton, name) for name in dir(newton) if hasattr(getattr(newton, name), "stats")]
dispatchers += [stock_rhs.heap_rate, assembler.assemble_column, stress.face_stress]
print(json.dumps({
    "cache_dir": None if compiled.CACHE_DIR is None else str(compiled.CACHE_DIR),
    "paths": {d.__name__: d.stats.cache_path for d in dispatchers},
    "numba_cache_dir": numba.config.CACHE_DIR,
}))
"""


def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HEAPTRANSIENT_CACHE_DIR", "NUMBA_CACHE_DIR")}
    env.update(extra)
    return env


def _probe(env: dict[str, str], code: str = PROBE, cwd: Path | None = None) -> dict:
    proc = subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _numba_files(folder: Path) -> dict[Path, int]:
    """numba cache files under ``folder`` with their modification times (a rewrite changes it)."""
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*.nb[ic]")}


def test_kernels_cache_where_the_env_var_says_and_nothing_in_the_package(tmp_path):
    before = _numba_files(PACKAGE)
    cache = tmp_path / "cache"
    info = _probe(_clean_env(HEAPTRANSIENT_CACHE_DIR=str(cache)), cwd=tmp_path)
    assert Path(info["cache_dir"]) == cache
    assert info["paths"], "no compiled kernels found"
    for name, path in info["paths"].items():
        assert path is not None and Path(path).parent == cache, (name, path)
    written = {p.name for p in cache.rglob("*.nbi")}
    for stem in ("newton.falsi_point", "assembler.assemble_column", "stress.face_stress", "stock_rhs.heap_rate"):
        assert any(name.startswith(stem + "-") for name in written), (stem, written)
    assert any(cache.rglob("*.nbc"))
    # numba's global setting is back to the process's own (none here) for other users of numba
    assert info["numba_cache_dir"] == ""
    assert _numba_files(PACKAGE) == before, "numba wrote cache files inside the package"


def test_cache_dir_order_numba_setting_then_xdg(tmp_path):
    code = (
        "import json, numba; from heaptransient.tools import compiled; "
        "print(json.dumps({'cache_dir': str(compiled.CACHE_DIR), 'numba_cache_dir': numba.config.CACHE_DIR}))"
    )
    info = _probe(_clean_env(NUMBA_CACHE_DIR=str(tmp_path / "nb")), code)
    assert info == {"cache_dir": str(tmp_path / "nb"), "numba_cache_dir": str(tmp_path / "nb")}
    info = _probe(_clean_env(XDG_CACHE_HOME=str(tmp_path / "xdg")), code)
    assert Path(info["cache_dir"]) == tmp_path / "xdg" / "heaptransient" / "numba"
    info = _probe(_clean_env(HEAPTRANSIENT_CACHE_DIR=str(tmp_path / "ht"), NUMBA_CACHE_DIR=str(tmp_path / "nb")), code)
    assert info["cache_dir"] == str(tmp_path / "ht") and info["numba_cache_dir"] == str(tmp_path / "nb")


def test_unwritable_cache_dir_still_compiles_and_never_writes_beside_the_source(tmp_path):
    """A set but unusable dir warns and is skipped; one that fails at decoration time means no disk cache."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    module = tmp_path / "user_module.py"
    module.write_text("def add_one(x):\n    return x + 1\n")
    code = f"""
import json, sys, warnings
from pathlib import Path
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from heaptransient.tools import compiled
sys.path.insert(0, {str(tmp_path)!r})
import user_module
compiled.CACHE_DIR = Path({str(blocker / "sub")!r})  # became unusable after it was chosen
f = compiled.cached_njit(user_module.add_one)
print(json.dumps({{"cache_dir": str(compiled.CACHE_DIR), "value": f(1), "path": f.stats.cache_path,
                   "warnings": [str(w.message) for w in caught]}}))
"""
    info = _probe(_clean_env(HEAPTRANSIENT_CACHE_DIR=str(blocker / "sub"), XDG_CACHE_HOME=str(tmp_path / "xdg")), code)
    assert any("HEAPTRANSIENT_CACHE_DIR" in w for w in info["warnings"])
    assert info["value"] == 2 and info["path"] is None
    assert not list((tmp_path).glob("__pycache__/*.nb[ic]")), "numba fell back to the in-tree __pycache__"


def test_kernel_cache_in_this_process_is_outside_the_package():
    from heaptransient.solvers import newton
    from heaptransient.tools.compiled import CACHE_DIR

    assert CACHE_DIR is None or PACKAGE not in (CACHE_DIR.resolve(), *CACHE_DIR.resolve().parents)
    path = newton.newton.stats.cache_path
    assert path is None or Path(path).parent == CACHE_DIR


# ------------------------------------------------------------------ scenarios
def test_pyproject_ships_the_scenarios_as_the_package_the_lookup_uses():
    setup = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert scenarios.PACKAGED_SCENARIOS in setup["packages"]
    assert setup["package-dir"][scenarios.PACKAGED_SCENARIOS] == "scenarios"
    assert (ROOT / "scenarios" / "__init__.py").is_file()


def test_scenarios_are_found_from_another_directory_through_the_installed_package(tmp_path, monkeypatch):
    from importlib.resources import files

    monkeypatch.chdir(tmp_path)
    try:
        packaged = files(scenarios.PACKAGED_SCENARIOS)
    except ImportError:
        pytest.fail(
            f"{scenarios.PACKAGED_SCENARIOS} is not importable: heaptransient was installed with an older "
            'pyproject.toml; run python3 -m pip install -e ".[test]" again'
        )
    assert scenarios.installed_scenario_dir() == packaged
    found = scenarios.find_scenario("fig10_profiles")
    assert found.parent == packaged and found.read_bytes() == (ROOT / "scenarios" / "fig10_profiles.py").read_bytes()
    assert sorted(path.name for _, _, path in scenarios.list_scenarios()) == SCENARIO_FILES
    assert scenarios.load_module(found).SCENE.name == "fig10_profiles"


def test_a_users_own_scenarios_come_first_and_add_to_the_installed_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scenarios").mkdir()
    own = '"""My fig 10."""\nfrom heaptransient import Scene\nSCENE = Scene(name="fig10_profiles")\n'
    (tmp_path / "scenarios" / "fig10_profiles.py").write_text(own)
    (tmp_path / "scenarios" / "mine.py").write_text(own.replace("fig10_profiles", "mine"))
    assert scenarios.find_scenario("fig10_profiles").resolve() == (tmp_path / "scenarios" / "fig10_profiles.py")
    entries = {name: (first, path) for name, first, path in scenarios.list_scenarios()}
    assert entries["fig10_profiles"][0] == "My fig 10."
    assert "mine" in entries and "default_pile" in entries
    # an explicit path wins over any name
    assert (
        scenarios.find_scenario(str(ROOT / "scenarios" / "default_pile.py")) == ROOT / "scenarios" / "default_pile.py"
    )


def test_unknown_scenario_says_how_to_list_them(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(heaptransient.SceneError, match="heaptransient scenarios"):
        scenarios.find_scenario("no_such_scenario")


# ------------------------------------------------- the README, in a fresh venv
def _package_files(site: Path) -> list[Path]:
    """Everything of heaptransient's in ``site`` (package, metadata, editable hooks)."""
    return sorted(p for p in site.iterdir() if "heaptransient" in p.name.lower())


@pytest.mark.slow
def test_readme_install_sequence_in_a_fresh_venv(tmp_path):
    """install . + run, then install -e, switch back, uninstall, reinstall: imports, scenarios, nothing left.

    A copy of the checkout is installed (pip builds in the source tree; the copy
    keeps the developer's build/ and egg-info out of it). The cache goes to
    XDG_CACHE_HOME in tmp_path: the default location logic, without touching ~/.cache.
    """
    start = time.perf_counter()
    venv = tmp_path / "venv"
    made = subprocess.run([sys.executable, "-m", "venv", str(venv)], capture_output=True, text=True)
    if made.returncode != 0 or not (venv / "bin" / "python").exists():
        pytest.skip(f"cannot create a virtual environment here: {made.stderr.strip()[-300:]}")
    python = venv / "bin" / "python"
    site = Path(
        subprocess.check_output(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )

    src = tmp_path / "src"
    shutil.copytree(
        ROOT,
        src,
        ignore=shutil.ignore_patterns(
            ".git", "runs", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", ".hypothesis", "results"
        ),
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    cache_home = tmp_path / "xdg"
    env = _clean_env(
        XDG_CACHE_HOME=str(cache_home),
        VIRTUAL_ENV=str(venv),
        PATH=f"{venv / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}",
    )
    env.pop("PYTHONPATH", None)
    env.pop("PYTHONHOME", None)
    log = []

    def sh(*args, cwd=src, timeout=900):
        t0 = time.perf_counter()
        proc = subprocess.run([str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        log.append(f"{time.perf_counter() - t0:6.1f} s  {' '.join(map(str, args))}")
        assert proc.returncode == 0, f"{args} in {cwd}:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
        return proc.stdout

    ht = venv / "bin" / "heaptransient"
    quick = ["--no-plots", "cells=50"]

    # README: python3 -m pip install . && heaptransient run
    sh(python, "-m", "pip", "install", ".")
    sh(ht, "run", "--out", tmp_path / "r-default", *quick, "t_end=5")
    assert not list((site / "heaptransient").rglob("*.nb[ic]")), "numba cached into site-packages"
    assert list((cache_home / "heaptransient" / "numba").rglob("*.nbi"))
    # a regular install ships the scenarios: found from any directory
    assert "fig10_profiles" in sh(ht, "scenarios", cwd=elsewhere)
    sh(ht, "run", "fig10_profiles", "--out", tmp_path / "r-fig10-regular", *quick, cwd=elsewhere)

    # README: python3 -m pip install -e ".[test]"
    sh(python, "-m", "pip", "install", "-e", ".[test]")
    assert not (site / "heaptransient").exists(), "the regular install left site-packages/heaptransient behind"
    assert "heaptransient.config.scene" in sh(
        python, "-c", "from heaptransient import Scene; print(Scene)", cwd=elsewhere
    )
    assert "fig10_profiles" in sh(ht, "scenarios", cwd=elsewhere)
    sh(ht, "run", "fig10_profiles", "--out", tmp_path / "r-fig10-editable", *quick, cwd=elsewhere)
    sh(
        python, "scenarios/fig10_profiles.py", "--out", tmp_path / "r-fig10-script", *quick
    )  # as a script, in the checkout

    # back to a regular install, then uninstall: nothing of the package stays
    sh(python, "-m", "pip", "install", ".")
    assert "heaptransient.config.scene" in sh(
        python, "-c", "from heaptransient import Scene; print(Scene)", cwd=elsewhere
    )
    sh(ht, "run", "--out", tmp_path / "r-default-2", *quick, "t_end=5")
    sh(python, "-m", "pip", "uninstall", "-y", "heaptransient")
    assert _package_files(site) == []
    assert not ht.exists()

    # and an editable install over that, uninstalled too
    sh(python, "-m", "pip", "install", "-e", ".[test]")
    sh(ht, "run", "fig10_profiles", "--out", tmp_path / "r-fig10-editable-2", *quick, cwd=elsewhere)
    sh(python, "-m", "pip", "uninstall", "-y", "heaptransient")
    assert _package_files(site) == []
    print("\n".join([*log, f"{time.perf_counter() - start:6.1f} s  total"]))


def test_every_subpackage_is_installed():
    """pyproject.toml lists the packages (package-dir maps the scenarios): a folder missing there is missing after `pip install .`."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "heaptransient").rglob("__init__.py")} | {
        "heaptransient.scenario_scripts"
    }
    assert listed == found
