"""A fed checkpoint reads back exactly what was written, and a kill mid-write never leaves half of one."""

import math

import numpy as np

from heaptransient.output import fed_checkpoint


def _snapshot(rng, *, stepped=True, pile=True):
    return {
        "t": 203742.36118240183,
        "y": rng.standard_normal(7),
        "mass0": 1.0 / 3.0,
        "phase": {"kind": "pile", "t_start": 0.1 + 0.2},
        "events": {"t_nucleation": math.pi, "t_accel": 0.0},
        "phases": [{"kind": "plane", "t_start": 0.0, "t_end": 2.5e-300}],
        "notes": ["θ passed θ2 — ünïcode"],
        "plane_y": rng.standard_normal(9) if pile else None,
        "dt": 1e-4,
        "info": {
            "steps": 12,
            "rejected": 1,
            "newton_failures": 0,
            "newton_iterations": 77,
            "rhs_evaluations": 99,
            "dt_max_accepted": 1.5e3,
            "method": "trbdf2",
            "history_t": list(rng.random(12)),
            "history_residual": list(rng.random(12)),
        },
        "monitor": {"flowed": True, "ratio": None},
        "solver_state": {
            "t": 203742.36118240183,
            "y": rng.standard_normal(7),
            "f": rng.standard_normal(7),
            "piece": 2,
            "dt_next": math.inf,
            "dt_last": 0.7,
        }
        if stepped
        else None,
    }


def _equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple, np.ndarray)) and not isinstance(a, str):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b and type(a) is type(b) or (isinstance(a, float) and float(b) == a)


def test_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(3)
    for stepped in (True, False):
        for pile in (True, False):
            snap = _snapshot(rng, stepped=stepped, pile=pile)
            fed_checkpoint.write(tmp_path / "checkpoint.npz", snap)
            back = fed_checkpoint.read(tmp_path / "checkpoint.npz")
            assert _equal(back, snap)


def test_a_write_replaces_the_file_atomically(tmp_path, monkeypatch):
    """A failure while writing leaves the previous checkpoint intact."""
    path = tmp_path / "checkpoint.npz"
    rng = np.random.default_rng(4)
    first = _snapshot(rng)
    fed_checkpoint.write(path, first)

    def broken(file, **arrays):
        with open(file, "wb") as fh:
            fh.write(b"half a checkpoint")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    try:
        fed_checkpoint.write(path, _snapshot(rng))
    except OSError:
        pass
    monkeypatch.undo()
    assert _equal(fed_checkpoint.read(path), first)
