"""Animations read the stored run and write a non-empty MP4 (imageio_ffmpeg.write_frames) or GIF."""

from __future__ import annotations

import inspect
import subprocess
import sys

import imageio_ffmpeg
import numpy as np
import pytest

import heaptransient.viz.animate as animate
from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.output import load_run
from heaptransient.rundirs import run_to_directory
from heaptransient.viz.animate import _even_frame, animate_run, ffmpeg_path, frame_indices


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


def _mp4_facts(path):
    """(frame count, (width, height)) of an MP4 as ffmpeg reads it back, after checking its ftyp box."""
    head = path.read_bytes()[:12]
    assert head[4:8] == b"ftyp", f"not an MP4 (no ftyp box): {head!r}"
    nframes, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    reader = imageio_ffmpeg.read_frames(str(path))
    try:
        meta = reader.__next__()
    finally:
        reader.close()
    return nframes, tuple(meta["size"]), meta


@pytest.mark.parametrize("dpi", [100, 75, 75.125], ids=["800x450", "odd-height-600x337", "odd-width-601x338"])
def test_mp4_is_valid_with_the_frames_requested_and_even_size(short_run, tmp_path, dpi):
    expected = len(frame_indices(load_run(short_run).times, 9))
    path = animate_run(short_run, tmp_path / "a.mp4", max_frames=9, fmt="mp4", dpi=dpi)
    nframes, (width, height), meta = _mp4_facts(path)
    assert nframes == expected
    assert width % 2 == 0 and height % 2 == 0
    # padded by at most one row/column, never rescaled
    assert width - 1 <= 8.0 * dpi <= width and height - 1 <= int(4.5 * dpi) <= height
    assert "yuv420p" in meta.get("pix_fmt", "")


def test_even_frame_pads_by_repeating_the_edge_and_keeps_the_pixels():
    rgba = np.random.default_rng(1).integers(0, 256, (5, 7, 4), dtype=np.uint8)
    padded = _even_frame(rgba)
    assert padded.shape == (6, 8, 4)
    assert np.array_equal(padded[:5, :7], rgba)
    assert np.array_equal(padded[5, :7], rgba[4]) and np.array_equal(padded[:5, 7], rgba[:, 6])
    even = rgba[:4, :6]
    assert _even_frame(even) is even


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_mp4_writer_stops_ffmpeg_and_removes_the_partial_file_on_error(short_run, tmp_path, monkeypatch, error):
    started = []
    real_popen = subprocess.Popen

    def recording_popen(*args, **kwargs):
        proc = real_popen(*args, **kwargs)
        started.append(proc)
        return proc

    monkeypatch.setattr(subprocess, "Popen", recording_popen)
    real_blit = animate._blit_frames

    def failing_blit(*args):
        for n, frame in enumerate(real_blit(*args)):
            if n == 3:
                raise error("stop mid-animation")
            yield frame

    monkeypatch.setattr(animate, "_blit_frames", failing_blit)
    target = tmp_path / "broken.mp4"
    with pytest.raises(error, match="stop mid-animation"):
        animate_run(short_run, target, max_frames=8, fmt="mp4")
    assert len(started) == 1 and "ffmpeg" in str(started[0].args[0])
    assert started[0].returncode is not None, "ffmpeg still running (or not reaped) after the error"
    assert not target.exists()


def test_mp4_path_uses_no_private_matplotlib_writer(short_run, tmp_path):
    source = inspect.getsource(animate)
    for private in ("_proc", "FFMpegWriter", "matplotlib.animation", "grab_frame"):
        assert private not in source
    code = (
        "import sys; from heaptransient.viz.animate import animate_run; "
        f"p = animate_run({str(short_run)!r}, {str(tmp_path / 'b.mp4')!r}, max_frames=3, fmt='mp4'); "
        "print(p.suffix, 'matplotlib.animation' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == [".mp4", "False"]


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
    assert err.count("\n") == 1 and str(tmp_path / "nothing") in err and "no such directory" in err


def test_frame_indices_are_bounded_sorted_and_end_at_the_last_state():
    times = np.concatenate([[0.0], np.geomspace(0.1, 1000, 250)])
    idx = frame_indices(times, 30)
    assert len(idx) <= 31 and idx[0] == 0 and idx[-1] == len(times) - 1
    assert np.all(np.diff(idx) > 0)
    assert np.array_equal(frame_indices(times[:10], 30), np.arange(10))


@pytest.mark.slow
def test_run_with_animate_flag(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "heaptransient.cli",
            "run",
            "width=19",
            "flux=1",
            "cells=60",
            "--animate",
            "--out",
            str(tmp_path / "r"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "r" / "animation.mp4").stat().st_size > 1000
