"""The paper's figures from simulations: every point of figs. 10–13 within 1e-3 of the closed form."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from heaptransient import Scene, figures
from heaptransient.cli import main
from heaptransient.errors import OutputExistsError
from heaptransient.figures import (
    PAPER_FLUXES,
    PAPER_WIDTHS,
    TOLERANCE,
    FigureCheckError,
    check_scaling_points,
    figure_row,
    make_figures,
    mu_deviation,
    scaling_deviations,
    scaling_scenes,
)
from heaptransient.viz import paper_figures

MATERIAL = Scene().material


def test_the_figure_sweep_covers_five_widths_with_eight_fluxes_each():
    scenes = scaling_scenes()
    assert len(PAPER_WIDTHS) == 5 and len(PAPER_FLUXES) >= 8
    assert {(s.width, s.drive.flux) for s in scenes} == {(w, q) for w in PAPER_WIDTHS for q in PAPER_FLUXES}


@pytest.fixture(scope="module")
def two_rows():
    """The extremes of the figure sweep: the narrowest channel at the largest flux, the widest at the smallest."""
    return [
        figure_row(Scene().with_overrides(width=19, flux=89)),
        figure_row(Scene().with_overrides(width=570, flux=1)),
    ]


def test_two_points_lie_on_the_closed_form(two_rows):
    worst = check_scaling_points(two_rows, MATERIAL)
    assert set(worst) == {"fig11_tan_theta", "fig12_v_surf", "fig13_h", "fig14_h_vs_tan"}
    assert max(worst.values()) < TOLERANCE


def test_mu_samples_satisfy_the_friction_law(two_rows):
    assert all(len(r["i_samples"]) >= 8 for r in two_rows)
    assert mu_deviation(two_rows, MATERIAL) < 1e-3


def test_the_check_fails_for_a_point_off_the_curve(two_rows):
    off = dict(two_rows[0], v_surf=two_rows[0]["v_surf"] * (1 + 3 * TOLERANCE))
    assert abs(scaling_deviations(off, MATERIAL)["fig12_v_surf"]) > TOLERANCE
    with pytest.raises(FigureCheckError, match="fig12_v_surf"):
        check_scaling_points([off], MATERIAL)
    with pytest.raises(FigureCheckError, match="steady"):
        check_scaling_points([dict(two_rows[1], status="unfinished")], MATERIAL)
    # a different material moves the curve: the check is not vacuous
    other = dataclasses.replace(MATERIAL, mu_w=MATERIAL.mu_w * 1.01)
    with pytest.raises(FigureCheckError):
        check_scaling_points(two_rows, other)


@pytest.mark.slow
def test_all_figures_regenerate_within_tolerance_and_time(tmp_path):
    report = make_figures(tmp_path)
    assert report["runs"] >= 43
    assert max(report["max_deviation"].values()) < TOLERANCE
    assert report["seconds"] < 300
    for path in report["paths"]:
        assert tmp_path.joinpath(path.split("/")[-1]).stat().st_size > 5000


# ------------------------------------------------- nothing lost, nothing overwritten
FIGS = ("fig8", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15", "fig16")


@pytest.fixture
def small(monkeypatch):
    """The figure command on 3 of its scaling scenes (fig. 10's) and its 3 transition scenes, real runs.

    The drawing is replaced by a recorder (the slow test draws): ``drawn`` maps each figure
    to the rows it was given; ``ran`` lists the scenes simulated.
    """
    monkeypatch.setattr(
        figures,
        "scaling_scenes",
        lambda: [s for s in scaling_scenes() if s.width in figures.FIG10_WIDTHS and s.drive.flux == figures.FIG10_FLUX],
    )
    drawn, ran = {}, []

    def recorder(name):
        def draw(rows, path, *material):
            drawn[name] = rows
            path.write_bytes(b"png")
            return path

        return draw

    for name in FIGS:
        monkeypatch.setattr(paper_figures, name, recorder(name))
    real = figures.figure_row

    def counting(scene, *args):
        ran.append(scene.name)
        return real(scene, *args)

    monkeypatch.setattr(figures, "figure_row", counting)
    return drawn, ran


def _same_rows(a, b, timing=("wall_time_s",)):
    assert [r["scene"] for r in a] == [r["scene"] for r in b]
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for k in x:
            if k in timing:
                continue
            if isinstance(x[k], np.ndarray):
                assert isinstance(y[k], np.ndarray) and np.array_equal(x[k], y[k]), (x["scene"], k)
            else:
                assert x[k] == y[k], (x["scene"], k)


@pytest.mark.parametrize("out", ["/proc/heaptransient-test/figures", "plain-file/figures"])
def test_figures_refuses_an_unwritable_out_before_any_run(out, tmp_path, monkeypatch, capsys, small):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "plain-file").write_text("x")
    assert main(["figures", "--out", out, "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out {out}" in err
    assert small[1] == []


@pytest.mark.parametrize("workers", ["0", "-1"])
def test_figures_refuses_workers_below_one(workers, tmp_path, capsys, small):
    assert main(["figures", "--out", str(tmp_path / "f"), "--workers", workers]) == 2
    assert "--workers" in capsys.readouterr().err and small[1] == []


def test_figures_refuses_a_non_empty_out_unless_overwrite(tmp_path, capsys, small):
    drawn, ran = small
    old = tmp_path / "fig08_mu_of_I.png"
    old.write_bytes(b"the committed figure")
    assert main(["figures", "--out", str(tmp_path), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err and "--resume" not in err
    assert old.read_bytes() == b"the committed figure" and ran == []
    # --resume has nothing to continue here: refused too, the figure is not replaced
    assert main(["figures", "--out", str(tmp_path), "--workers", "1", "--resume"]) == 2
    assert "holds no interrupted" in capsys.readouterr().err and ran == []
    other = tmp_path / "notes.txt"
    other.write_text("mine")
    assert main(["figures", "--out", str(tmp_path), "--workers", "1", "--overwrite"]) == 0
    assert old.read_bytes() == b"png" and other.read_text() == "mine"  # its figures replaced, nothing else
    assert not (tmp_path / "progress.jsonl").exists()  # removed once the figures are written


def test_interrupted_figures_resume_and_draw_what_an_uninterrupted_call_draws(tmp_path, monkeypatch, capsys, small):
    drawn, ran = small
    make_figures(tmp_path / "reference", workers=1)
    reference = dict(drawn)
    names = list(ran)
    assert len(names) == 6
    drawn.clear()
    ran.clear()

    counting = figures.figure_row

    def stop_at_third(scene, *args):
        if len(ran) == 2:
            ran.append(scene.name)
            raise KeyboardInterrupt
        return counting(scene, *args)

    monkeypatch.setattr(figures, "figure_row", stop_at_third)
    out = tmp_path / "out"
    assert main(["figures", "--out", str(out), "--workers", "1"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "2 of 6" in err and "--resume" in err
    log = out / "progress.jsonl"
    lines = log.read_text().splitlines()
    assert [json.loads(line)["key"] for line in lines[1:]] == names[:2]  # stored as they finished
    assert drawn == {}

    # a plain second call does not overwrite the partial result; it says how to continue it
    assert main(["figures", "--out", str(out), "--workers", "1"]) == 2
    assert "2 finished runs" in capsys.readouterr().err
    with pytest.raises(OutputExistsError, match="--resume"):
        make_figures(out, workers=1)

    monkeypatch.setattr(figures, "figure_row", counting)
    ran.clear()
    assert main(["figures", "--out", str(out), "--workers", "1", "--resume", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert ran == names[2:]  # only the runs not stored
    assert report["runs"] == 6 and not log.exists()
    assert drawn.keys() == reference.keys()
    for name in FIGS:
        _same_rows(drawn[name], reference[name])
    stored = [json.loads(line)["value"] for line in lines[1:]]
    assert [r["wall_time_s"] for r in drawn["fig10"][:2]] == [r["wall_time_s"] for r in stored]  # reused, not rerun
