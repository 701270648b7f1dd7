"""The package's public names: every name of ``__all__`` resolves (the heavy ones on first use)."""

import subprocess
import sys

import heaptransient


def test_every_public_name_resolves():
    for name in heaptransient.__all__:
        assert getattr(heaptransient, name) is not None, name
    assert heaptransient.steady is heaptransient.theory.steady  # the closed forms, as the docstring says


def test_star_import_works_in_a_fresh_interpreter():
    code = "from heaptransient import *; print(simulate.__name__, steady.__name__)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["simulate", "heaptransient.theory.steady"]
