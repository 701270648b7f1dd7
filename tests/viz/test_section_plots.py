"""The plot of a section run: section.png and the time series, from a Result or the run directory."""

import subprocess
import sys

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.output.rundata import RunData
from heaptransient.viz.plotting import SECTION_FIGURES, full_channel, plot_run

SCENE = Scene().with_overrides(model="section", width=19, angle=24, bottom=10, cells=16, cells_y=8, eps=1e-3, t_end=20)


@pytest.fixture(scope="module")
def data():
    return RunData.from_result(simulate(SCENE))


def test_half_channel_is_mirrored_about_the_centre_line(data):
    faces, y, u = full_channel(data)
    width = SCENE.width
    np.testing.assert_allclose(faces + faces[::-1], width, rtol=0, atol=1e-12)  # symmetric faces, 0 … W
    assert faces[0] == 0.0 and faces[-1] == pytest.approx(width, abs=1e-12) and faces.size == 9
    np.testing.assert_allclose(y + y[::-1], width, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(u, np.concatenate([data.u[-1], data.u[-1][::-1]]))


def test_plot_run_draws_the_section_and_the_time_series(data, tmp_path):
    paths = plot_run(data, tmp_path)
    assert [p.name for p in paths] == [f"{name}.png" for name in SECTION_FIGURES]
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_plot_command_redraws_a_section_run_directory(tmp_path):
    from heaptransient.rundirs import run_to_directory

    _, run_dir = run_to_directory(SCENE, tmp_path / "run", plots=False)
    done = subprocess.run(
        [sys.executable, "-m", "heaptransient", "plot", str(run_dir)], capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
    assert (run_dir / "section.png").is_file() and (run_dir / "timeseries.png").is_file()


def test_the_animation_of_a_section_shows_it_filling_from_rest(data, tmp_path):
    """One frame per stored state picked (here 4, GIF): the first frame at rest, the last one flowing, and differing."""
    from PIL import Image, ImageSequence

    from heaptransient.viz.animate import animate_run

    out = animate_run(data, tmp_path / "section.gif", fmt="gif", max_frames=4, dpi=50)
    assert out.suffix == ".gif" and out.stat().st_size > 5_000
    with Image.open(out) as gif:
        frames = [np.asarray(frame.convert("RGB"), dtype=float) for frame in ImageSequence.Iterator(gif)]
    assert len(frames) == 4
    assert np.abs(frames[-1] - frames[0]).mean() > 1.0  # the heat map and V_surf(y) change from rest to flow


NONLOCAL = SCENE.with_overrides(rheology="nonlocal", eps=1e-7, t_end=200)


@pytest.fixture(scope="module")
def nonlocal_data():
    return RunData.from_result(simulate(NONLOCAL))


def test_the_non_local_section_s_figure_adds_its_fluidity_on_a_log_scale(nonlocal_data):
    """u(y, z), log10 g(y, z), V_surf(y), the profiles: labelled with what they show and in which unit."""
    import matplotlib.pyplot as plt

    from heaptransient.viz.plotting import section_figure

    fig = section_figure(nonlocal_data)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert "log10 g*  (g* = g / √(g/d))" in labels and "u*  (√(gd))" in labels  # the two colour bars
        titles = [ax.get_title() for ax in fig.axes]
        assert any("fluidity log10 g(y, z)" in t for t in titles)
        mesh = next(ax for ax in fig.axes if "fluidity" in ax.get_title()).collections[0]
        _, _, g = full_channel(nonlocal_data, field=nonlocal_data.g)
        np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(g.T.shape), np.log10(np.maximum(g, 1e-12)).T)
        legends = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]
        assert "static depth μ = μs" in legends and "1-D column, local μ(I) law (closed form)" in legends
    finally:
        plt.close(fig)


def test_the_animation_of_a_non_local_section_runs(nonlocal_data, tmp_path):
    from heaptransient.viz.animate import animate_run

    out = animate_run(nonlocal_data, tmp_path / "nl.gif", fmt="gif", max_frames=3, dpi=40)
    assert out.stat().st_size > 3_000
