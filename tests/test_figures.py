"""The paper's figures from simulations: every point of figs. 10–13 within 1e-3 of the closed form."""

from __future__ import annotations

import dataclasses

import pytest

from heaptransient import Scene
from heaptransient.figures import (
    PAPER_FLUXES, PAPER_WIDTHS, TOLERANCE, FigureCheckError, check_scaling_points, figure_row, make_figures,
    mu_deviation, scaling_deviations, scaling_scenes,
)

MATERIAL = Scene().material


def test_the_figure_sweep_covers_five_widths_with_eight_fluxes_each():
    scenes = scaling_scenes()
    assert len(PAPER_WIDTHS) == 5 and len(PAPER_FLUXES) >= 8
    assert {(s.width, s.drive.flux) for s in scenes} == {(w, q) for w in PAPER_WIDTHS for q in PAPER_FLUXES}


@pytest.fixture(scope="module")
def two_rows():
    """The extremes of the figure sweep: the narrowest channel at the largest flux, the widest at the smallest."""
    return [figure_row(Scene().with_overrides(width=19, flux=89)), figure_row(Scene().with_overrides(width=570, flux=1))]


def test_two_points_lie_on_the_closed_form(two_rows):
    worst = check_scaling_points(two_rows, MATERIAL)
    assert set(worst) == {"fig10_tan_theta", "fig11_v_surf", "fig12_h", "fig13_h_vs_tan"}
    assert max(worst.values()) < TOLERANCE


def test_mu_samples_satisfy_the_friction_law(two_rows):
    assert all(len(r["i_samples"]) >= 8 for r in two_rows)
    assert mu_deviation(two_rows, MATERIAL) < 1e-3


def test_the_check_fails_for_a_point_off_the_curve(two_rows):
    off = dict(two_rows[0], v_surf=two_rows[0]["v_surf"] * (1 + 3 * TOLERANCE))
    assert abs(scaling_deviations(off, MATERIAL)["fig11_v_surf"]) > TOLERANCE
    with pytest.raises(FigureCheckError, match="fig11_v_surf"):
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
