"""Scenario scripts (scenarios/*.py): each is listed, loads, and runs green from the command line.

Every file in scenarios/ is picked up automatically (a new scene — e.g. the fed
heaps — is tested without editing this file). The command-line runs are real
subprocesses, as a user types them; the slow ones are marked.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.scenarios import find_scenario, list_scenarios, load_module

ROOT = Path(__file__).resolve().parent.parent
FILES = sorted(p for p in (ROOT / "scenarios").glob("*.py") if not p.stem.startswith("_"))
NAMES = [p.stem for p in FILES]

# Expected status of each scenario and a short t_end for the fast command-line run
# (None: the scene's own t_end, run in the slow set). Unknown new files run slow only.
EXPECTED = {
    "default_pile": "steady",
    "paper_widths": "steady",
    "fig10_profiles": "steady",
    "relaxation_from_rest": "steady",
    "arrest_below_theta_s": "arrested",
    "acceleration_above_theta_2": "accelerating",
    "plane_vs_pile": "steady",
    "fed_heap": "steady",
    "fed_step": "steady",
    "fed_plane_to_pile": "steady",
    "fed_above_q_max": "accelerating",
    "section_surface_velocity": "steady",
    "section_vmax": "steady",
    "section_thickness": "steady",
    "section_narrow_channel": "steady",
    "section_rough_walls": "steady",
    "nonlocal_heap": "steady",
    "nonlocal_incline": "steady",
    "nonlocal_threshold": "steady",
    "nonlocal_section": "steady",
}
FAST = {"default_pile", "arrest_below_theta_s", "plane_vs_pile"}

# The cross-channel section is not the column: its closed-form values are the 2-D correction's
# reference, not its truth. What is true of every steady section is the energy budget (gravity
# power = bulk + wall dissipation, the issue's 1e-6); of a narrow channel, W/h ≤ 0.1, the column's
# V_surf and q to 1e-3, the correction falling as (W/h)² (scenarios/section_narrow_channel.py).
SECTION_ENERGY_TOL = 1e-6
SECTION_COLUMN_LIMIT = {"section_narrow_channel": ("v_surf", "q")}
NARROW = 0.1
"""W/h (the column's h) up to which a section scenario of SECTION_COLUMN_LIMIT is the column to 1e-3."""


def check_steady_values(name, summary):
    """A steady scenario's values against what is true of them: the column's closed form, or the section's and the
    non-local column's energy budget (their "errors" are their correction to the closed form, not errors)."""
    if summary.get("rheology", {}).get("law", "local") == "nonlocal":
        energy = summary["energy"]
        assert abs(energy["dissipation"] / energy["gravity_power"] - 1) < SECTION_ENERGY_TOL, energy
        return
    if summary.get("model") != "section":
        for key in ("v_surf", "q", "h", "profile"):
            assert abs(summary["errors"][key]) < 1e-3, (key, summary["errors"])
        return
    energy = summary["energy"]
    assert abs(energy["dissipation"] / energy["gravity_power"] - 1) < SECTION_ENERGY_TOL, energy
    if summary["width"] <= NARROW * summary["closed_form"]["h"]:
        for key in SECTION_COLUMN_LIMIT.get(name, ()):
            assert abs(summary["errors"][key]) < 1e-3, (key, summary["errors"])


def test_the_issue_scenarios_exist():
    assert set(EXPECTED) <= set(NAMES)


@pytest.mark.parametrize("path", FILES, ids=NAMES)
def test_scenario_file_shape(path):
    """Docstring with physics, expected outcome and run time; SCENE named after the file; main()."""
    doc = ast.get_docstring(ast.parse(path.read_text()))
    assert doc, path
    assert "Expected" in doc and "Run time" in doc
    module = load_module(path)
    assert isinstance(module.SCENE, Scene)
    assert module.SCENE.name == path.stem
    assert callable(module.main)
    for scene in getattr(module, "SCENES", []):
        assert isinstance(scene, Scene)
    assert len({s.name for s in getattr(module, "SCENES", [])}) == len(getattr(module, "SCENES", []))
    assert find_scenario(path.stem).resolve() == path.resolve()


def test_scenarios_command_lists_every_file_with_its_first_docstring_line(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out.splitlines()
    listed = {line.split()[0]: line for line in out}
    assert set(listed) == set(NAMES)
    for name, first, _ in list_scenarios():
        assert first and first in listed[name]


def test_main_returns_the_result_with_overrides():
    module = load_module(ROOT / "scenarios" / "default_pile.py")
    result = module.main(width=19, flux=1, cells=80)
    assert result.status == "steady"
    assert result.scene.width == 19 and result.scene.numerics.cells == 80
    assert abs(result.errors()["q"]) < 1e-3


def test_the_narrow_channel_reduces_to_the_column():
    """W* = 5 between walls with μw = 0.005 (h/W = 17): uniform across and the column's V_surf and q to 1e-3.

    The section's 2-D correction falls as (W/h)² (3e-4 here, the docstring of
    scenarios/section_narrow_channel.py); the coarse grid keeps the test fast (≈ 2 s).
    """
    module = load_module(ROOT / "scenarios" / "section_narrow_channel.py")
    result = module.main(cells=40, cells_y=8)
    summary = result.summary()
    assert summary["model"] == "section" and summary["status"] == "steady"
    check_steady_values("section_narrow_channel", summary)
    assert 0 <= 1 - summary["v_wall"] / summary["v_surf"] < 1e-4  # the wall slides at the centre line's speed


def _cli(args, tmp_path, *, script=True):
    cmd = [sys.executable, *args] if script else [sys.executable, "-m", "heaptransient.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=ROOT)


def _check(proc, name, run_dir):
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["status"] == EXPECTED.get(name, summary["status"]), summary
    assert summary["status"] in ("steady", "arrested", "accelerating")
    assert (run_dir / "states.h5").is_file() and (run_dir / "summary.json").is_file()
    return summary


@pytest.mark.parametrize("name", sorted(FAST))
def test_fast_scenarios_run_green_as_python_scripts(name, tmp_path):
    proc = _cli([f"scenarios/{name}.py", "cells=100", "--out", str(tmp_path / name), "--json", "--no-plots"], tmp_path)
    summary = _check(proc, name, tmp_path / name)
    assert summary["solver"]["cells"] == 100


def test_a_scenario_runs_by_name_through_heaptransient_run(tmp_path):
    proc = _cli(
        ["run", "plane_vs_pile", "bottom=20", "cells=80", "--out", str(tmp_path / "r"), "--json", "--no-plots"],
        tmp_path,
        script=False,
    )
    summary = _check(proc, "plane_vs_pile", tmp_path / "r")
    assert summary["bottom"] == 20.0 and summary["regime"] == "plane"


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_every_scenario_runs_green_through_heaptransient_run(name, tmp_path):
    proc = _cli(["run", f"scenarios/{name}.py", "--out", str(tmp_path / name), "--json"], tmp_path, script=False)
    summary = _check(proc, name, tmp_path / name)
    if summary["status"] == "steady":
        check_steady_values(name, summary)
    plot = "section.png" if summary.get("model") == "section" else "profile.png"
    assert (tmp_path / name / plot).is_file()


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in NAMES if hasattr(load_module(ROOT / "scenarios" / f"{n}.py"), "SCENES")])
def test_all_scenes_of_a_scenario(name, tmp_path):
    module = load_module(ROOT / "scenarios" / f"{name}.py")
    if len(module.SCENES) > 5:
        pytest.skip("large SCENES lists are covered by the figure tests")
    proc = _cli(["run", name, "--all", "--out", str(tmp_path), "--json", "--no-plots"], tmp_path, script=False)
    assert proc.returncode == 0, proc.stderr
    summaries = [json.loads(line) for line in proc.stdout.strip().splitlines()]
    assert [s["scene"] for s in summaries] == [s.name for s in module.SCENES]
    assert all(s["status"] == EXPECTED[name] for s in summaries)
    for s in summaries:
        if s["status"] == "steady":
            check_steady_values(name, s)
    for key in SECTION_COLUMN_LIMIT.get(name, ()):  # the section's distance to the column ∝ (W/h)²
        narrowness = np.log([s["width"] / s["closed_form"]["h"] for s in summaries])
        order = np.polyfit(narrowness, np.log([abs(s["errors"][key]) for s in summaries]), 1)[0]
        assert 1.8 < order < 2.3, (key, order)
    for s in module.SCENES:
        assert (tmp_path / s.name / "states.h5").is_file()


def test_the_old_name_fig9_profiles_finds_fig10_profiles_and_says_so(tmp_path, monkeypatch, capsys):
    """The paper numbers that figure 10: the old name still runs it, with one line on stderr naming the new one."""
    from heaptransient import scenario_lookup

    monkeypatch.chdir(tmp_path)  # no ./scenarios here: the installed ones, which are this checkout's
    monkeypatch.setattr(scenario_lookup, "installed_scenario_dir", lambda: ROOT / "scenarios")
    assert not (ROOT / "scenarios" / "fig9_profiles.py").exists()
    with pytest.warns(DeprecationWarning, match="'fig9_profiles' is now called 'fig10_profiles'"):
        assert find_scenario("fig9_profiles") == ROOT / "scenarios" / "fig10_profiles.py"
    notes = []
    assert find_scenario("fig9_profiles.py", note=notes.append) == ROOT / "scenarios" / "fig10_profiles.py"
    assert notes == ["scenario 'fig9_profiles' is now called 'fig10_profiles'; running 'fig10_profiles'"]
    assert capsys.readouterr().err == ""  # below the CLI nothing prints

    out = tmp_path / "r"
    assert main(["run", "fig9_profiles", "cells=40", "t_end=2", "--json", "--no-plots", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out.splitlines()[-1])["scene"] == "fig10_profiles"
    assert [line for line in captured.err.splitlines() if "fig9_profiles" in line] == [
        "heaptransient: scenario 'fig9_profiles' is now called 'fig10_profiles'; running 'fig10_profiles'"
    ]

    # a user's own file of the old name is theirs: found, with no note
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "fig9_profiles.py").write_text(
        'from heaptransient import Scene\nSCENE = Scene(name="x")\n'
    )
    assert find_scenario("fig9_profiles").resolve() == (tmp_path / "scenarios" / "fig9_profiles.py").resolve()
    assert capsys.readouterr().err == ""
