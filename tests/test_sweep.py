"""Sweeps: local processes and a Dask cluster give the same table; failures are rows, not crashes.

With --out the table is checked before any run, written row by row, never
overwritten without --overwrite, and continued with --resume.
"""

from __future__ import annotations

import pytest

from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.run import simulation
from heaptransient.sweep import expand, read_csv, run_sweep, write_csv

BASE = Scene(name="s").with_overrides(cells=60)
SCENES = expand(BASE, width=[19, 57], flux=[1, 31.5])
STABLE = ("scene", "status", "width", "flux_in", "theta_deg", "v_surf", "q", "h", "err_q", "steps")


def _stable(rows):
    return [{k: r[k] for k in STABLE} for r in rows]


def test_expand_is_the_cartesian_product():
    assert [s.name for s in SCENES] == [
        "s[width=19,flux=1]",
        "s[width=19,flux=31.5]",
        "s[width=57,flux=1]",
        "s[width=57,flux=31.5]",
    ]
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
    seen = []
    rows = run_sweep(SCENES, workers=2, on_row=lambda index, row: seen.append((index, row["scene"])))
    assert _stable(rows) == _stable(serial_rows)
    # every finished row is handed over (in the order the runs finish) with its index into the scenes
    assert sorted(seen) == [(i, s.name) for i, s in enumerate(SCENES)]


def test_dask_local_cluster_gives_the_same_table(serial_rows):
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        rows = run_sweep(SCENES, scheduler=client)
        assert _stable(rows) == _stable(serial_rows)
        # and by scheduler address, as a user on a cluster gives it
        rows = run_sweep(SCENES[:1], scheduler=cluster.scheduler_address)
        assert _stable(rows) == _stable(serial_rows[:1])


def test_a_failing_scene_is_a_row(tmp_path, monkeypatch):
    real = simulation.simulate

    def fails_for_bad(scene, **kwargs):
        # a run that raises (a pile below θ_s used to, before it became a valid arrested run)
        if scene.name == "bad":
            raise ValueError("numerics.depth: no grid depth for a pile with no flowing layer\nsecond line")
        return real(scene, **kwargs)

    monkeypatch.setattr(simulation, "simulate", fails_for_bad)
    bad = BASE.with_overrides(name="bad")
    rows = run_sweep([bad, SCENES[0]], workers=1)
    assert (
        rows[0]["status"] == "failed"
        and rows[0]["error"] == "ValueError: numerics.depth: no grid depth for a pile with no flowing layer"
    )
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


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["sweep", "widht=19,57"], "widht"),
        (["sweep", "width=19", "flux"], "key=v1,v2"),
        (["sweep", "width=19,abc"], "width"),
        # the last one used to win silently
        (["sweep", "width=19", "width=57"], "sweep axis 'width' given twice: give all values in one, width=19,57"),
        (["sweep", "width=19,57,19"], "repeats the value 19"),
        (["sweep", "width=19", "--workers", "0"], "--workers"),
        (["sweep", "width=19", "--workers", "-3"], "--workers"),
        (["sweep", "width=19", "--resume"], "--out"),
    ],
)
def test_sweep_bad_axes_are_one_line_errors(argv, fragment, capsys, runs):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err
    assert runs == []


# ------------------------------------------------- nothing lost, nothing overwritten
TINY = ["width=19,57,142", "flux=1", "cells=40"]  # three runs of ~0.05 s each
TINY_LABELS = [f"default[width={w},flux=1,cells=40]" for w in (19, 57, 142)]
TIMING = ("wall_time_s",)


@pytest.fixture
def runs(monkeypatch):
    """The scenes simulated during the test (the real simulation runs; the sweep runs in this process)."""
    real = simulation.simulate
    names = []

    def counting(scene, **kwargs):
        names.append(scene.name)
        return real(scene, **kwargs)

    monkeypatch.setattr(simulation, "simulate", counting)
    return names


def _sweep(out, *extra):
    return main(["sweep", *TINY, "--workers", "1", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The table of the uninterrupted sweep."""
    out = tmp_path_factory.mktemp("reference") / "table.csv"
    assert _sweep(out) == 0
    return read_csv(out)


def _untimed(rows):
    return [{k: v for k, v in r.items() if k not in TIMING} for r in rows]


@pytest.mark.parametrize(
    "make_out",
    [
        lambda tmp: "/proc/heaptransient-test/table.csv",  # not writable, even for root
        lambda tmp: (
            (tmp / "plain-file").write_text("x") and tmp / "plain-file" / "table.csv"
        ),  # a file, not a directory
        lambda tmp: (tmp / "a-dir").mkdir() or tmp / "a-dir",  # a directory, not a file
    ],
)
def test_unwritable_out_is_refused_before_any_run(make_out, tmp_path, capsys, runs):
    out = make_out(tmp_path)
    assert _sweep(out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("heaptransient: error: --out ") and str(out) in err
    assert runs == []  # refused before the first run, not after all of them


def test_an_existing_table_is_refused_without_overwrite(tmp_path, capsys, runs):
    out = tmp_path / "table.csv"
    out.write_text("somebody's results\n")
    assert _sweep(out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err and str(out) in err
    assert out.read_text() == "somebody's results\n" and runs == []
    assert _sweep(out, "--overwrite") == 0
    assert [r["scene"] for r in read_csv(out)] == TINY_LABELS


class Crash(BaseException):
    """A failure that ends the whole sweep (a killed process, an out-of-memory kill), not one run."""


@pytest.mark.parametrize("how", ["ctrl-c", "ctrl-c inside py-pde", "crash"])
def test_a_stopped_sweep_keeps_its_rows_and_resume_completes_it(how, tmp_path, capsys, monkeypatch, reference):
    out = tmp_path / "table.csv"
    real = simulation.simulate
    on_disk = []

    def stop_at_second(scene, **kwargs):
        if scene.name == TINY_LABELS[1]:
            on_disk.extend(read_csv(out))  # what a crash now would leave behind
            if how == "ctrl-c":
                raise KeyboardInterrupt
            if how == "crash":
                raise Crash
            result = real(scene, **kwargs)
            result.status = "interrupted"  # py-pde's controller catches Ctrl-C and returns the run so far
            return result
        return real(scene, **kwargs)

    monkeypatch.setattr(simulation, "simulate", stop_at_second)
    if how == "crash":
        with pytest.raises(Crash):
            _sweep(out)
    else:
        assert _sweep(out) == 130
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "1 of 3" in err and "--resume" in err and str(out) in err
    # the first row was on disk before the second run started, and stays there
    assert [r["scene"] for r in on_disk] == TINY_LABELS[:1]
    first = read_csv(out)
    assert [r["scene"] for r in first] == TINY_LABELS[:1]

    # without --resume the partial table is refused, and the message says how to continue it
    monkeypatch.setattr(simulation, "simulate", real)
    assert _sweep(out) == 2
    err = capsys.readouterr().err
    assert "1 of the 3 rows" in err and "--resume" in err

    done = []
    monkeypatch.setattr(simulation, "simulate", lambda scene, **kw: done.append(scene.name) or real(scene, **kw))
    assert _sweep(out, "--resume") == 0
    assert "3 rows" in capsys.readouterr().out
    assert done == TINY_LABELS[1:]  # only the runs not done yet
    table = read_csv(out)
    assert table[0] == first[0]  # the stored row, not a new run of it
    assert _untimed(table) == _untimed(reference)  # scene order, as the uninterrupted sweep


def test_resume_keeps_rows_finished_in_any_order_and_writes_them_in_scene_order(tmp_path, capsys, runs, reference):
    out = tmp_path / "table.csv"
    header = out.parent / "header.csv"
    assert main(["sweep", "width=142", "flux=1", "cells=40", "--workers", "1", "--out", str(header)]) == 0
    # a table whose last row finished first, and whose last line a crash cut short
    text = header.read_text().replace("default[width=142,flux=1,cells=40]", TINY_LABELS[2])
    out.write_text(text + '"default[width=19,flu')
    runs.clear()
    assert _sweep(out, "--resume") == 0
    assert runs == TINY_LABELS[:2]  # the cut-short row is run again
    assert [r["scene"] for r in read_csv(out)] == TINY_LABELS


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("scene,status,v_surf\nx,steady,1\n", "columns"),  # not a sweep table
        (None, "not in this sweep"),  # another sweep's table
    ],
)
def test_resume_refuses_a_table_that_is_not_part_of_this_sweep(content, fragment, tmp_path, capsys, runs):
    out = tmp_path / "table.csv"
    if content is None:
        assert main(["sweep", "width=20", "flux=1", "cells=40", "--workers", "1", "--out", str(out)]) == 0
        capsys.readouterr()
    else:
        out.write_text(content)
    before = out.read_text()
    runs.clear()
    assert _sweep(out, "--resume") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "--overwrite" in err
    assert out.read_text() == before and runs == []


def test_without_out_the_table_goes_to_stdout(capsys):
    assert main(["sweep", "width=19", "flux=1", "cells=40", "--workers", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    # the swept keys not in the summary come right after the scene label (width is the summary's own column)
    assert lines[0].startswith("scene,flux,cells,status,") and len(lines) == 2
