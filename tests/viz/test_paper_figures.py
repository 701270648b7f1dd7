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


def test_the_non_local_figures_are_drawn_from_their_rows(tmp_path):
    """The three figures of docs/nonlocal.md from rows of the shapes the scenarios make (closed forms, no run)."""
    import numpy as np

    from heaptransient.theory.fluidity import FP_L0, FluidityLaw, forterre_pouliquen_hstop, heap_threshold
    from heaptransient.theory.fluidity import stopping_thickness as h_stop
    from heaptransient.theory.steady import velocity_profile

    m = Scene().material
    law = FluidityLaw.from_material(m)
    z = np.linspace(0.05, 40.0, 200)
    u = velocity_profile(z, 0.4663, 57.0, m)
    creep = u + 1e-3 * np.exp(-z / 3.0)
    path = paper_figures.nonlocal_profiles(
        [{"label": "local", "z": z, "u": u}, {"label": "nonlocal", "z": z, "u": creep, "u_cf": u}],
        tmp_path / "p.png",
        "profiles",
    )
    theta = np.linspace(21.0, 30.0, 50)
    tan = np.tan(np.radians(theta))
    curves = {
        "model": (theta, np.array([h_stop(t, law) for t in tan])),
        "fit": (theta, forterre_pouliquen_hstop(tan, m)),
    }
    points = [{"theta_deg": 25.0, "h": 2.5, "status": "arrested"}, {"theta_deg": 25.0, "h": 2.7, "status": "steady"}]
    hstop = paper_figures.nonlocal_hstop(curves, points, tmp_path / "h.png", m)
    rows = []
    for w in (19.0, 570.0):
        th = heap_threshold(w, law, m.mu_w)
        rows.append({"width": w, "tan_theta_airy": th.tan_theta_c, "h_c_airy": th.onset_depth})
    rows[0].update(tan_theta_run=rows[0]["tan_theta_airy"], h_c_run=rows[0]["h_c_airy"])
    threshold = paper_figures.nonlocal_threshold(rows, tmp_path / "t.png", m, FP_L0)
    for p in (path, hstop, threshold):
        assert p.read_bytes().startswith(PNG) and p.stat().st_size > 5000
