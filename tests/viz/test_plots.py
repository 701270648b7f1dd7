"""Each plot kind renders, without a warning, for steady, arrested, accelerating, fed and interrupted runs.

And says what it shows: the scene in the title, the events marked where they happened,
reference curves only where the theory has them, an arrested profile visible off the
axis, the fed θ(t) against the closed-form θ(Q). Drawn from the stored runs
(``load_run``), as ``heaptransient plot RUN_DIR`` draws them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from run_kinds import RUN_KINDS

from heaptransient.cli import main
from heaptransient.output import load_run
from heaptransient.viz.plotting import FIGURES, MAKERS, _pyplot

pytestmark = pytest.mark.filterwarnings("error")  # a warning fails the test (pytest -W error for these)


def _texts(fig):
    """Every title, axis label and legend entry of ``fig``."""
    out = []
    for ax in fig.axes:
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        legend = ax.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
    return out


@pytest.mark.parametrize("kind", RUN_KINDS)
@pytest.mark.parametrize("figure", FIGURES)
def test_each_plot_renders_for_each_kind_of_run(run_dirs, kind, figure, tmp_path):
    data = load_run(run_dirs[kind])
    fig = MAKERS[figure](data)
    fig.savefig(tmp_path / f"{figure}.png", dpi=50)
    texts = " | ".join(_texts(fig))
    _pyplot().close(fig)
    assert data.name in texts and f"({data.status})" in texts
    assert ("no side walls" if kind == "no_walls" else "W* = ") in texts
    assert "Q* = " in texts or "angle " in texts or "Q_in* = " in texts
    assert "θ = " in texts
    if figure != "profile":
        assert "t*  (time / √(d/g))" in texts
        event = {"steady": "steady at t*", "arrested": "arrested at t*", "accelerating": "accelerating at t*"}
        want = event.get(data.status, "interrupted at t*" if kind == "interrupted" else None)
        if want is not None:
            assert want in texts
    if kind == "accelerating":  # no steady state: no closed-form h, the unbalanced layer and the bound instead
        assert "closed-form" not in texts and "closed form" not in texts
        assert ("unbalanced layer" in texts) if figure == "profile" else True
        assert ("bound: slope cos θ (tan θ − μ2)" in texts) if figure == "timeseries" else True


@pytest.mark.parametrize("kind", RUN_KINDS)
def test_the_animation_renders_for_each_kind_of_run_with_its_units_and_scene(run_dirs, kind, tmp_path, monkeypatch):
    from heaptransient.viz import animate

    titles = []
    original = animate._blit_frames

    def frames(fig, *args):  # read the figure's texts as it is drawn
        titles.extend(_texts(fig))
        yield from original(fig, *args)

    monkeypatch.setattr(animate, "_blit_frames", frames)
    path = animate.animate_run(run_dirs[kind], tmp_path / "a.gif", fmt="gif", max_frames=4, dpi=40)
    assert path.stat().st_size > 0
    texts = " | ".join(titles)
    assert "u*  (velocity / √(gd))" in texts and "z*  (depth / d)" in texts and "t*  (time / √(d/g))" in texts
    assert ("no side walls" if kind == "no_walls" else "W* = ") in texts
    if kind == "nonlocal":  # its fluidity and its creep tail beside the velocity
        assert "g*  (fluidity / √(g/d))" in texts and "u*  (log scale: the creep tail)" in texts


def test_the_profiles_are_coloured_by_time_with_a_colour_bar_and_the_final_one_in_black(run_dirs):
    data = load_run(run_dirs["steady"])
    fig = MAKERS["profile"](data)
    ax, bar = fig.axes
    assert "t*" in bar.get_ylabel()
    lines = [line for line in ax.get_lines() if len(line.get_xdata()) == len(data.z)]
    colours = {str(line.get_color()) for line in lines}
    assert len(colours) >= 5  # the earlier profiles differ in colour
    final = [line for line in lines if str(line.get_label()).startswith("final")]
    assert len(final) == 1 and final[0].get_color() == "k" and final[0].get_linewidth() > 2
    np.testing.assert_array_equal(final[0].get_xdata(), data.u[-1])
    _pyplot().close(fig)


def test_an_arrested_profile_is_drawn_off_the_axis(run_dirs):
    data = load_run(run_dirs["arrested"])
    assert data.status == "arrested" and np.max(np.abs(data.u[-1])) < 1e-3 * np.max(data.u)
    fig = MAKERS["profile"](data)
    left, right = fig.axes[0].get_xlim()
    assert left < -0.02 * right  # u = 0 lies inside the frame, not on its edge
    _pyplot().close(fig)


def test_the_fed_theta_panel_draws_the_closed_form_theta_of_the_feed(run_dirs):
    import math

    from heaptransient.config.scene import Scene
    from heaptransient.theory.steady import angle_from_flux

    data = load_run(run_dirs["fed"])
    fig = MAKERS["timeseries"](data)
    (theta_ax,) = [ax for ax in fig.axes if ax.get_ylabel() == "θ (deg)"]
    (reference,) = [line for line in theta_ax.get_lines() if "closed-form θ" in str(line.get_label())]
    material = Scene.from_dict(data.scene).material
    final = math.degrees(math.atan(angle_from_flux(31.5, 57.0, material)))
    start = math.degrees(math.atan(angle_from_flux(20.0, 57.0, material)))
    y = np.asarray(reference.get_ydata())
    assert y[0] == pytest.approx(start, abs=1e-9) and y[-1] == pytest.approx(final, abs=1e-9)
    _pyplot().close(fig)


@pytest.mark.parametrize("kind", ["interrupted", "fed"])
def test_heaptransient_plot_redraws_a_stored_run(run_dirs, kind, tmp_path, capsys):
    assert main(["plot", str(run_dirs[kind]), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / f"{name}.png") for name in FIGURES]
    assert all((tmp_path / f"{name}.png").stat().st_size > 0 for name in FIGURES)


def test_heaptransient_plot_names_a_directory_that_is_no_run(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path) in err[0]


@pytest.mark.parametrize(
    "scenario, figure", [("plane_vs_pile", "fig16_plane_vs_pile.png"), ("fig10_profiles", "fig10_profiles.png")]
)
def test_run_all_draws_the_scenario_s_comparison_figure(tmp_path, capsys, scenario, figure):
    out = tmp_path / "all"
    assert main(["run", scenario, "--all", "cells=40", "t_end=2", "--json", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert len([json.loads(line) for line in captured.out.splitlines()]) == 3
    assert (out / figure).stat().st_size > 0
    assert str(out / figure) in captured.err


def test_run_all_of_a_scenario_without_a_comparison_figure_draws_none(tmp_path):
    from heaptransient.cli import commands

    assert commands.comparison_figure("default_pile", [], tmp_path) == []


def test_a_non_local_profile_plot_shows_u_on_linear_and_log_axes_and_g_beside_the_local_law(run_dirs):
    """The local law's references, computed here: V(z) stored with the run, μ g_loc = √P (μ − μs)/b (linear variant)."""
    import math

    from heaptransient.config.scene import Scene

    data = load_run(run_dirs["nonlocal"])
    fig = MAKERS["profile"](data)
    ax_u, ax_log, ax_g, bar = fig.axes
    assert ax_log.get_xscale() == "log" and ax_u.get_xscale() == "linear" and "t*" in bar.get_ylabel()

    def line(ax, label):
        (found,) = [ln for ln in ax.get_lines() if str(ln.get_label()).startswith(label)]
        return np.asarray(found.get_xdata(), dtype=float)

    np.testing.assert_array_equal(line(ax_u, "non-local, final"), data.u[-1])
    np.testing.assert_array_equal(line(ax_u, "local law's closed form"), data.closed_form_u)
    tail = line(ax_log, "non-local u(z)")
    below = data.z > 1.5 * data.diagnostics["h"][-1]  # the creep tail: the local law has no velocity there
    assert np.all(np.isnan(line(ax_log, "local law V(z)")[below])) and np.all(tail[below] > 0)
    np.testing.assert_array_equal(line(ax_g, "non-local g(z), final"), data.g[-1])
    m = Scene.from_dict(data.scene).material
    tan = math.tan(math.radians(24.0))
    mu = tan - m.mu_w * data.z / 19.0
    p = m.phi * math.cos(math.radians(24.0)) * data.z
    b = (m.mu_2 - m.mu_s) / m.i0
    expected = np.where(mu > m.mu_s, np.sqrt(p) * (mu - m.mu_s) / b / mu, 0.0)
    np.testing.assert_allclose(line(ax_g, "local law g_loc"), expected, rtol=1e-12, atol=1e-15)
    _pyplot().close(fig)
