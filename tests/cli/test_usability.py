"""The command line a user expects: --version, a bare command, the scene fields in ``run --help``, steady's
defaults in its help, and run directories named after their overrides.

Truths: the scene's own dataclass defaults and flat names (heaptransient.config.scene),
the package version, and the labels a sweep gives its scenes.
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys

import pytest

import heaptransient
from heaptransient.cli import build_parser, main
from heaptransient.cli.scene_help import UNITS
from heaptransient.config.scene import DIMENSIONAL, FEED_OVERRIDES, OVERRIDES, Feed, Scene

CLI = [sys.executable, "-m", "heaptransient"]


def test_version_and_a_bare_command_print_and_exit_0():
    version = subprocess.run([*CLI, "--version"], capture_output=True, text=True, timeout=60)
    assert version.returncode == 0 and version.stdout.strip() == f"heaptransient {heaptransient.__version__}"
    bare = subprocess.run(CLI, capture_output=True, text=True, timeout=60)
    assert bare.returncode == 0 and bare.stderr == ""
    assert bare.stdout.startswith("usage: heaptransient") and "run" in bare.stdout and "steady" in bare.stdout


def _run_help() -> str:
    return build_parser().subcommands["run"].format_help()


def test_every_flat_scene_name_has_its_unit():
    assert set(UNITS) == set(OVERRIDES) | set(FEED_OVERRIDES)  # a new field without a unit fails here


@pytest.mark.parametrize("name", [*OVERRIDES, *FEED_OVERRIDES, *DIMENSIONAL])
def test_run_help_lists_each_scene_field_with_its_default_and_unit(name):
    scene = Scene()
    if name in OVERRIDES:
        section, field = OVERRIDES[name]
        default = getattr(getattr(scene, section), field)
    elif name in FEED_OVERRIDES:
        default = (
            None if name == "feed" else {f.name: f.default for f in dataclasses.fields(Feed)}[FEED_OVERRIDES[name]]
        )
    (line,) = [line for line in _run_help().splitlines() if re.match(rf"\s+{name}\s", line)]
    if name in DIMENSIONAL:
        assert DIMENSIONAL[name] in " ".join(line.split())
        return
    shown = line.split()[1]
    if default is None:
        assert shown == "none"
    elif isinstance(default, str):
        assert shown == default
    elif isinstance(default, bool):
        assert shown == str(default).lower()
    else:
        assert float(shown) == pytest.approx(default, rel=1e-5)
    assert UNITS[name].split()[0] in line


def test_steady_help_shows_its_defaults_and_uses_them(capsys):
    text = build_parser().subcommands["steady"].format_help()
    flat = " ".join(text.split())
    assert f"default {Scene().channel.width:g}" in flat and f"default {Scene().drive.flux:g}" in flat
    assert main(["steady", "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["q"] == Scene().drive.flux and out["width"] == Scene().channel.width


def test_a_run_directory_is_named_after_its_overrides_as_a_sweep_labels_its_scenes(tmp_path, monkeypatch, capsys):
    from heaptransient.sweep import expand

    monkeypatch.chdir(tmp_path)
    assert main(["run", "width=19", "flux=1", "cells=40", "--no-plots"]) == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    label = expand(Scene(name="default"), width=["19"], flux=["1"], cells=["40"])[0].name
    assert label == "default[width=19,flux=1,cells=40]"
    assert re.fullmatch(r"default-width=19,flux=1,cells=40-\d{8}-\d{6}", run_dir.name), run_dir.name
    assert f"output        runs/{run_dir.name}" in capsys.readouterr().out


def test_a_run_without_overrides_keeps_the_plain_name(tmp_path):
    from heaptransient.output.writer import default_run_dir, override_label

    assert re.fullmatch(r"default-\d{8}-\d{6}", default_run_dir(Scene(name="default"), tmp_path).name)
    assert override_label(["bottom=a/b"]) == "bottom=a_b"  # never a path separator
