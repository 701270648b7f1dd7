"""Animations read the stored run and write a non-empty MP4 (ffmpeg of imageio-ffmpeg) or GIF."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.animate import animate_run, ffmpeg_path, frame_indices
from heaptransient.cli import main
from heaptransient.output import run_to_directory


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    scene = Scene(name="short").with_overrides(width=19, flux=1, cells=50, t_end=50)
    _, run_dir = run_to_directory(scene, tmp_path_factory.mktemp("anim") / "short", plots=False)
    return run_dir


def test_mp4_from_stored_run(short_run):
    exe = ffmpeg_path()
    assert exe is not None, "imageio-ffmpeg is a dependency: its ffmpeg must be found"
    path = animate_run(short_run, max_frames=12)
    assert path.suffix == ".mp4" and path.stat().st_size > 1000
    # ffmpeg reads it back with the frames we wrote
    probe = subprocess.run([exe, "-i", str(path), "-map", "0:v:0", "-f", "null", "-"], capture_output=True, text=True)
    assert probe.returncode == 0
    assert "frame=   12" in probe.stderr or "frame=12" in probe.stderr.replace(" ", "")


def test_gif_fallback(short_run, tmp_path):
    path = animate_run(short_run, tmp_path / "a.gif", max_frames=6, fmt="gif")
    from PIL import Image

    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 6


def test_animate_command_and_bad_directory(short_run, tmp_path, capsys):
    assert main(["animate", str(short_run), "--gif", "--frames", "4", "--out", str(tmp_path / "x.gif")]) == 0
    assert (tmp_path / "x.gif").stat().st_size > 0
    assert main(["animate", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run_dir" in err and "states.h5" in err


def test_frame_indices_are_bounded_sorted_and_end_at_the_last_state():
    times = np.concatenate([[0.0], np.geomspace(0.1, 1000, 250)])
    idx = frame_indices(times, 30)
    assert len(idx) <= 31 and idx[0] == 0 and idx[-1] == len(times) - 1
    assert np.all(np.diff(idx) > 0)
    assert np.array_equal(frame_indices(times[:10], 30), np.arange(10))


@pytest.mark.slow
def test_run_with_animate_flag(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "heaptransient.cli", "run", "width=19", "flux=1", "cells=60",
                           "--animate", "--out", str(tmp_path / "r")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "r" / "animation.mp4").stat().st_size > 1000
