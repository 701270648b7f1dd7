"""The paper's figures drawn from figure rows (heaptransient.viz.paper_figures): every figure from real rows."""

from __future__ import annotations

import pytest

from heaptransient import Scene, figures
from heaptransient.viz import paper_figures

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rows():
    """fig. 10's three scaling runs and fig. 16's three transition runs (real, short: a few seconds)."""
    scaling = [
        figures.figure_row(s)
        for s in figures.scaling_scenes()
        if s.width in figures.FIG10_WIDTHS and s.drive.flux == figures.FIG10_FLUX
    ]
    return scaling, [figures.figure_row(s) for s in figures.transition_scenes()]


def test_every_figure_is_drawn_as_a_png_at_its_path(rows, tmp_path):
    scaling, transition = rows
    paths = figures.draw_figures(tmp_path, scaling, scaling, transition, Scene().material)
    assert [p.name for p in paths] == [
        "fig08_mu_of_I.png",
        "fig10_profiles.png",
        "fig11_tan_theta.png",
        "fig12_surface_velocity.png",
        "fig13_thickness.png",
        "fig14_thickness_vs_slope.png",
        "fig15_hstop.png",
        "fig16_plane_vs_pile.png",
    ]
    for path in paths:
        assert path.read_bytes().startswith(PNG) and path.stat().st_size > 5000


def test_the_drawing_reads_its_settings_from_its_arguments(rows, tmp_path):
    """fig. 15's plane threshold follows ``l0_over_d``; fig. 10's title its ``flux`` (no constant of figures.py)."""
    scaling, _ = rows
    material = Scene().material
    one = paper_figures.fig15(scaling, tmp_path / "a.png", material, 1.65).read_bytes()
    other = paper_figures.fig15(scaling, tmp_path / "b.png", material, 3.0).read_bytes()
    assert one != other
    same = paper_figures.fig15(scaling, tmp_path / "c.png", material, 1.65).read_bytes()
    assert same == one  # deterministic: a difference above is the argument's
