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
