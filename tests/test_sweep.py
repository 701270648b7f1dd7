"""Sweeps: local processes and a Dask cluster give the same table; failures are rows, not crashes."""

from __future__ import annotations

import pytest

from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.sweep import expand, read_csv, run_sweep, write_csv

BASE = Scene(name="s").with_overrides(cells=60)
SCENES = expand(BASE, width=[19, 57], flux=[1, 31.5])
STABLE = ("scene", "status", "width", "flux_in", "theta_deg", "v_surf", "q", "h", "err_q", "steps")


def _stable(rows):
    return [{k: r[k] for k in STABLE} for r in rows]


def test_expand_is_the_cartesian_product():
    assert [s.name for s in SCENES] == ["s[width=19,flux=1]", "s[width=19,flux=31.5]",
                                        "s[width=57,flux=1]", "s[width=57,flux=31.5]"]
    assert [(s.width, s.drive.flux) for s in SCENES] == [(19, 1), (19, 31.5), (57, 1), (57, 31.5)]


@pytest.fixture(scope="module")
def serial_rows():
    return run_sweep(SCENES, workers=1)


def test_serial_rows_are_steady_and_match_the_closed_form(serial_rows):
    assert [r["scene"] for r in serial_rows] == [s.name for s in SCENES]
    for r in serial_rows:
        assert r["status"] == "steady"
        assert abs(r["err_q"]) < 1e-3 and abs(r["q"] / r["flux_in"] - 1) < 1e-3


def test_local_processes_give_the_same_table(serial_rows):
    assert _stable(run_sweep(SCENES, workers=2)) == _stable(serial_rows)


def test_dask_local_cluster_gives_the_same_table(serial_rows):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        rows = run_sweep(SCENES, scheduler=client)
        assert _stable(rows) == _stable(serial_rows)
        # and by scheduler address, as a user on a cluster gives it
        rows = run_sweep(SCENES[:1], scheduler=cluster.scheduler_address)
        assert _stable(rows) == _stable(serial_rows[:1])


def test_a_failing_scene_is_a_row(tmp_path):
    bad = BASE.with_overrides(name="below-theta_s", angle=20)  # a pile with no flowing layer and no grid depth
    rows = run_sweep([bad, SCENES[0]], workers=1)
    assert rows[0]["status"] == "failed" and "numerics.depth" in rows[0]["error"]
    assert rows[1]["status"] == "steady"
    table = read_csv(write_csv(rows, tmp_path / "t.csv"))
    assert [r["status"] for r in table] == ["failed", "steady"]
    assert table[0]["v_surf"] == ""


def test_sweep_command_writes_one_csv(tmp_path, capsys):
    out = tmp_path / "table.csv"
    assert main(["sweep", "width=19,57", "flux=1", "cells=40", "--workers", "1", "--out", str(out)]) == 0
    assert "wrote 2 rows" in capsys.readouterr().out
    rows = read_csv(out)
    assert [float(r["width"]) for r in rows] == [19.0, 57.0]
    assert all(r["status"] == "steady" for r in rows)


@pytest.mark.parametrize("argv, fragment", [
    (["sweep", "widht=19,57"], "widht"),
    (["sweep", "width=19", "flux"], "key=v1,v2"),
    (["sweep", "width=19,abc"], "width"),
])
def test_sweep_bad_axes_are_one_line_errors(argv, fragment, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err
