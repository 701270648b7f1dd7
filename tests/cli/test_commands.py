"""``heaptransient run`` directories and ``--all``, ``animate`` outputs (heaptransient.cli.commands).

Nothing is ever overwritten unless asked: every test that is refused checks that
the files already there are byte-for-byte unchanged and that no run started.
"""

from __future__ import annotations

import json

import pytest

from heaptransient.cli import main

QUICK = ["width=19", "flux=1", "cells=40", "t_end=5", "--no-plots"]


def run_cli(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def one_line_error(err, *fragments):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("heaptransient: error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, err)


def snapshot(directory):
    return {p.relative_to(directory): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture
def no_run(monkeypatch):
    """Fail the test if a simulation starts."""
    import heaptransient.rundirs as rundirs

    def forbidden(*args, **kwargs):
        raise AssertionError("a run started although its output was refused")

    monkeypatch.setattr(rundirs, "run_to_directory", forbidden)


# ----------------------------------------------------------------- --out
def test_out_onto_a_finished_run_is_refused_and_kept(capsys, tmp_path, no_run):
    run_dir = tmp_path / "r"
    run_dir.mkdir()
    (run_dir / "scene.json").write_text("{}")
    (run_dir / "summary.json").write_text(json.dumps({"status": "steady"}))
    before = snapshot(run_dir)
    status, out, err = run_cli(capsys, "run", *QUICK, "--out", str(run_dir))
    assert status == 2 and out == ""
    one_line_error(err, f"--out {run_dir}", "not empty", "status steady", "--overwrite")
    assert snapshot(run_dir) == before


def test_out_onto_an_interrupted_run_points_to_resume(capsys, tmp_path, no_run):
    run_dir = tmp_path / "r"
    run_dir.mkdir()
    for name in ("scene.json", "checkpoint.npz", "states.h5"):
        (run_dir / name).write_bytes(b"x")
    (run_dir / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    before = snapshot(run_dir)
    status, _, err = run_cli(capsys, "run", *QUICK, "--out", str(run_dir))
    assert status == 2
    one_line_error(err, "interrupted run", f"heaptransient run --resume {run_dir}")
    assert snapshot(run_dir) == before


def test_out_onto_a_foreign_non_empty_directory_is_refused(capsys, tmp_path, no_run):
    (tmp_path / "thesis.tex").write_text("precious")
    status, _, err = run_cli(capsys, "run", *QUICK, "--out", str(tmp_path))
    assert status == 2
    one_line_error(err, "not empty")
    assert (tmp_path / "thesis.tex").read_text() == "precious"


def test_overwrite_replaces_a_run(capsys, tmp_path):
    run_dir = tmp_path / "r"
    base = [a for a in QUICK if not a.startswith("t_end=")]
    assert run_cli(capsys, "run", *base, "t_end=5", "--out", str(run_dir), "--json")[0] == 0
    status, out, _ = run_cli(capsys, "run", *base, "t_end=6", "--out", str(run_dir), "--overwrite", "--json")
    assert status == 0
    assert json.loads(out)["t_end"] == 6.0
    assert json.loads((run_dir / "summary.json").read_text())["t_end"] == 6.0


def test_unwritable_out_is_refused_before_running(capsys, no_run):
    status, _, err = run_cli(capsys, "run", *QUICK, "--out", "/proc/heaptransient-run")
    assert status == 2
    one_line_error(err, "--out /proc/heaptransient-run", "cannot write")


def test_default_run_root_must_be_writable(capsys, monkeypatch, no_run):
    monkeypatch.chdir("/proc")  # ./runs cannot be made here
    status, _, err = run_cli(capsys, "run", *QUICK)
    assert status == 2
    one_line_error(err, "runs", "cannot write")


def test_options_and_overrides_in_any_order(capsys, tmp_path):
    status, out, _ = run_cli(
        capsys, "run", "--json", "width=19", "--no-plots", "flux=1", "cells=40", "--out", str(tmp_path / "r"), "t_end=5"
    )
    assert status == 0
    s = json.loads(out)
    assert s["width"] == 19.0 and s["solver"]["cells"] == 40 and s["t_end"] == 5.0


# ----------------------------------------------------------------- --all
def test_all_refuses_an_override_of_what_the_scenes_vary(capsys, tmp_path, no_run):
    status, _, err = run_cli(capsys, "run", "fig10_profiles", "width=19", "--all", "--out", str(tmp_path / "o"))
    assert status == 2
    one_line_error(err, "channel.width", "heaptransient run fig10_profiles width=19")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("override", ["angle=24", "flux_m2s=1e-4"])
def test_all_refuses_a_drive_override_when_the_scenes_vary_the_drive(capsys, tmp_path, override, no_run):
    # paper_widths' scenes differ in width and flux: any drive key would make their fluxes equal
    status, _, err = run_cli(capsys, "run", "paper_widths", override, "--all", "--out", str(tmp_path / "o"))
    assert status == 2
    one_line_error(err, "drive.flux")


def test_all_applies_a_shared_override_to_every_scene(capsys, tmp_path):
    out_dir = tmp_path / "o"
    status, out, _ = run_cli(
        capsys, "run", "plane_vs_pile", "--all", "cells=40", "t_end=2", "--no-plots", "--json", "--out", str(out_dir)
    )
    assert status == 0
    summaries = [json.loads(line) for line in out.strip().splitlines()]
    assert len(summaries) == 3
    assert {s["solver"]["cells"] for s in summaries} == {40}
    assert len({s["bottom"] for s in summaries}) == 3  # what the scenes vary is kept
    assert sorted(p.name for p in out_dir.iterdir()) == sorted(s["scene"] for s in summaries)


def test_all_checks_every_directory_before_the_first_run(capsys, tmp_path, no_run):
    taken = tmp_path / "o" / "plane_vs_pile-bottom_above_h"  # the last of the three
    taken.mkdir(parents=True)
    (taken / "x").write_text("x")
    status, _, err = run_cli(capsys, "run", "plane_vs_pile", "--all", "--out", str(tmp_path / "o"))
    assert status == 2
    one_line_error(err, "plane_vs_pile-bottom_above_h", "not empty")
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["plane_vs_pile-bottom_above_h"]


# -------------------------------------------------------------- animate
def test_animate_refuses_to_replace_an_animation(capsys, tmp_path):
    run_dir = tmp_path / "r"
    assert run_cli(capsys, "run", *QUICK, "--out", str(run_dir))[0] == 0
    target = run_dir / "anim.gif"
    target.write_bytes(b"old")
    status, _, err = run_cli(capsys, "animate", str(run_dir), "--gif", "--frames", "3", "--out", str(target))
    assert status == 2
    one_line_error(err, f"--out {target}", "the file exists", "--overwrite")
    assert target.read_bytes() == b"old"
    status, out, _ = run_cli(
        capsys, "animate", str(run_dir), "--gif", "--frames", "3", "--out", str(target), "--overwrite"
    )
    assert status == 0 and target.read_bytes()[:3] == b"GIF"


def test_animate_checks_its_output_before_drawing(capsys, tmp_path, monkeypatch):
    run_dir = tmp_path / "r"
    assert run_cli(capsys, "run", *QUICK, "--out", str(run_dir))[0] == 0
    import heaptransient.viz.animate as animate

    monkeypatch.setattr(animate, "animate_run", lambda *a, **k: pytest.fail("drew frames for an unwritable output"))
    status, _, err = run_cli(capsys, "animate", str(run_dir), "--out", "/proc/heaptransient.mp4")
    assert status == 2
    one_line_error(err, "cannot write in /proc")
