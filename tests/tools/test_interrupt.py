"""Stop requests (issue #12): acknowledged at once, the run ends at a step boundary, checkpointed there, resumable."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numba
import numpy as np
import pytest

from heaptransient.cli.commands import STOP_NOTICE
from heaptransient.config.scene import Scene
from heaptransient.output import read_checkpoint, read_diagnostics
from heaptransient.rundirs import RunInterrupted, resume_run, run_to_directory
from heaptransient.solvers import implicit as solver
from heaptransient.solvers import schemes
from heaptransient.solvers.fed import FedHeapSolver
from heaptransient.tools import interrupt

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

CLI = [sys.executable, "-m", "heaptransient.cli"]


@numba.njit(nogil=True)
def _spin(n):  # a long compiled call that releases the GIL, as the Newton kernels do
    acc = 0.0
    for i in range(n):
        acc += math.sqrt(i + acc % 3.0)
    return acc


def _spin_for(seconds):
    _spin(10)  # compile
    n, start = 10**6, time.perf_counter()
    _spin(n)
    return int(n * seconds / max(time.perf_counter() - start, 1e-6))


def _signal_later(delays, sig=signal.SIGTERM):
    def send():
        for delay in delays:
            time.sleep(delay)
            os.kill(os.getpid(), sig)

    thread = threading.Thread(target=send)
    thread.start()
    return thread


def test_the_first_signal_is_acknowledged_and_requests_a_stop_the_second_raises():
    calls = []
    previous = signal.getsignal(signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt) as err:
        with interrupt.graceful(on_request=calls.append):
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(100):  # the handler runs between two bytecodes
                time.sleep(0.001)
            assert interrupt.requested and calls == [signal.SIGTERM]
            with pytest.raises(interrupt.StopRequested):
                interrupt.check()
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                time.sleep(0.001)
    assert not isinstance(err.value, interrupt.StopRequested)  # raised at once, wherever the run was
    assert calls == [signal.SIGTERM]  # acknowledged once
    assert not interrupt.requested and signal.getsignal(signal.SIGTERM) is previous


def test_the_acknowledgement_does_not_wait_for_a_long_compiled_call():
    """The Python handler runs only after the call returns; the watcher thread acknowledges during it."""
    n = _spin_for(1.5)
    acked = []
    with interrupt.graceful(on_request=lambda signum: acked.append(time.perf_counter())):
        sender = _signal_later([0.2])
        start = time.perf_counter()
        _spin(n)
        returned = time.perf_counter()
        sender.join()
        assert acked and acked[0] - start < 0.5 < returned - start  # acknowledged while the call ran
        time.sleep(0.01)
        assert interrupt.requested


def test_two_signals_during_one_long_call_stop_at_once():
    n = _spin_for(1.5)
    with pytest.raises(KeyboardInterrupt) as err:
        with interrupt.graceful():
            sender = _signal_later([0.2, 0.2])  # both arrive while the compiled call runs
            _spin(n)
            sender.join()
            for _ in range(100):
                time.sleep(0.001)
    assert not isinstance(err.value, interrupt.StopRequested)


def test_nested_blocks_share_the_outer_handlers():
    calls = []
    with interrupt.graceful():
        handler = signal.getsignal(signal.SIGTERM)
        with interrupt.graceful(on_request=calls.append):  # a run's execution inside its setup
            assert signal.getsignal(signal.SIGTERM) is handler
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
        assert interrupt.requested and calls == [signal.SIGTERM]  # the inner block did not reset it
    assert not interrupt.requested


def test_after_the_stepping_a_signal_raises_at_once():
    """The plots after a run: nothing would look at a stop request any more."""
    calls = []
    with pytest.raises(KeyboardInterrupt) as err:
        with interrupt.graceful(on_request=calls.append):  # run_to_directory: setup, stepping, plots
            with interrupt.graceful():  # _execute: the stepping
                pass
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                time.sleep(0.001)
    assert not isinstance(err.value, interrupt.StopRequested) and calls == []


def test_outside_the_main_thread_signals_are_left_alone():
    seen = []

    def run():
        with interrupt.graceful(on_request=seen.append):
            seen.append(signal.getsignal(signal.SIGTERM))

    thread = threading.Thread(target=run)
    thread.start()
    thread.join()
    assert seen == [signal.getsignal(signal.SIGTERM)]
    with interrupt.graceful():  # nor does a run in a thread end the main thread's block
        handler = signal.getsignal(signal.SIGTERM)
        thread = threading.Thread(target=run)
        thread.start()
        thread.join()
        assert seen[-1] is handler and not interrupt._watch.over


# ------------------------------------------------- stops between stored times
SCENE = dict(cells=300, t_end=2000.0, t_store=500.0)  # few stored times: a stop lands between two
FED_SCENE = dict(feed=31.5, length=1000, initial_angle=24.5, cells=60, t_end=3000.0, t_store=1000.0)


def _stop_after(monkeypatch, cls, method, calls):
    """Request a stop (as SIGTERM does) inside the ``calls``-th call of ``cls.method``."""
    original, count = getattr(cls, method), [0]

    def counted(self, *args, **kwargs):
        count[0] += 1
        if count[0] == calls:
            interrupt.requested = True
        return original(self, *args, **kwargs)

    monkeypatch.setattr(cls, method, counted)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    result, run_dir = run_to_directory(Scene().with_overrides(**SCENE), tmp_path_factory.mktemp("ref"), plots=False)
    return result, run_dir


@pytest.mark.parametrize("where", ["between steps", "between the stages of a step"])
def test_a_stop_between_stored_times_is_checkpointed_and_resumes_as_the_uninterrupted_run(
    tmp_path, monkeypatch, reference, where
):
    ref, ref_dir = reference
    if where == "between steps":  # set before the 40th step: stopped at its start
        _stop_after(monkeypatch, solver.ImplicitHeapSolver, "_step", 40)
    else:  # set inside the first stage of the 40th step (TR-BDF2): the step is dropped
        # the stages are two compiled calls only on large columns (schemes.SPLIT_ABOVE): make this one large
        monkeypatch.setattr(schemes, "SPLIT_ABOVE", 0)
        _stop_after(monkeypatch, solver.ImplicitHeapSolver, "count_newton", 79)
    with pytest.raises(RunInterrupted) as err:
        run_to_directory(Scene().with_overrides(**SCENE), tmp_path, plots=False)
    monkeypatch.undo()
    summary = json.loads((tmp_path / "summary.json").read_text())
    stored = read_diagnostics(tmp_path / "diagnostics.csv")["t"]
    t_ck = read_checkpoint(tmp_path / "checkpoint.npz", "fixed")["t"]
    # the checkpoint holds the step boundary the run stopped at, after its last stored state
    assert stored[-1] < t_ck == summary["t_reached"] == err.value.t_reached < ref.times[-1]
    assert t_ck in ref.solver_info["history_t"]
    resumed, _ = resume_run(tmp_path, plots=False)
    assert resumed.status == ref.status
    np.testing.assert_array_equal(resumed.times, ref.times)
    np.testing.assert_allclose(resumed.u, ref.u, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(read_diagnostics(tmp_path / "diagnostics.csv")["t"], ref.times)


def test_a_fed_run_stopped_between_stored_times_resumes_as_the_uninterrupted_run(tmp_path, monkeypatch):
    scene = Scene().with_overrides(**FED_SCENE)
    ref, _ = run_to_directory(scene, tmp_path / "ref", plots=False)
    _stop_after(monkeypatch, FedHeapSolver, "_step", 25)
    with pytest.raises(RunInterrupted) as err:
        run_to_directory(scene, tmp_path / "run", plots=False)
    monkeypatch.undo()
    stored = read_diagnostics(tmp_path / "run" / "diagnostics.csv")["t"]
    assert stored[-1] < err.value.t_reached < ref.times[-1]
    resumed, _ = resume_run(tmp_path / "run", plots=False)
    assert resumed.status == ref.status
    assert resumed.solver_info["steps"] == ref.solver_info["steps"]
    np.testing.assert_array_equal(resumed.times, ref.times)
    np.testing.assert_allclose(resumed.u, ref.u, rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------ the command line
def _start(args, out_dir):
    proc = subprocess.Popen(
        [*CLI, "run", *args, "--no-plots", "--out", str(out_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines = []

    def read():
        for line in proc.stderr:
            lines.append((time.monotonic(), line.rstrip("\n")))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    return proc, lines, reader


def _stop_mid_run(args, out_dir, *, after_first_state=1.0, timeout=600, states=1):
    """Start a run, SIGTERM it ``after_first_state`` s after its ``states``-th stored state; (ack s, exit s, stderr)."""
    proc, lines, reader = _start(args, out_dir)
    rows = out_dir / "diagnostics.csv"
    start = time.monotonic()
    while not (rows.is_file() and rows.read_text().count("\n") >= 1 + states):
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it could be stopped: {lines}")
        if time.monotonic() - start > timeout:
            proc.kill()
            pytest.fail("the run stored no state")
        time.sleep(0.01)
    time.sleep(after_first_state)  # inside the first steps: a compiled Newton solve of seconds
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=timeout)
    ended = time.monotonic()
    reader.join(timeout=5)
    acks = [t for t, line in lines if line == STOP_NOTICE]
    assert acks, lines
    return acks[0] - sent, ended - sent, proc.returncode, [line for _, line in lines]


def _check_stopped_and_resume(out_dir, resume_timeout):
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert (
        read_checkpoint(out_dir / "checkpoint.npz", "fixed")["t"] == summary["t_reached"] > 0
    )  # the step boundary it stopped at
    done = subprocess.run(
        [*CLI, "run", "--resume", str(out_dir), "--json", "--no-plots"],
        capture_output=True,
        text=True,
        timeout=resume_timeout,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_sigterm_is_acknowledged_within_a_second_and_the_run_resumes(tmp_path):
    """2·10^5 cells: one compiled Newton solve takes about a second; t_end short enough to resume quickly.

    The stop comes right after the second stored state (t = 1e-5, so at least one step was taken:
    the boundary it stops at is > 0 however loaded the machine is) and eight intervals before t_end
    (however fast the machine, the run cannot end first).
    """
    out_dir = tmp_path / "run"
    ack, _, code, err = _stop_mid_run(
        ["cells=200000", "t_end=1e-4", "t_store=1e-5"], out_dir, after_first_state=0.05, states=2
    )
    assert ack < 1.0
    assert code == 130 and "Traceback" not in "\n".join(err)
    assert err[-1].startswith("heaptransient: interrupted at t* = ")
    t_reached = json.loads((out_dir / "summary.json").read_text())["t_reached"]
    resumed = _check_stopped_and_resume(out_dir, resume_timeout=300)
    # it goes on past the boundary it stopped at, to an end of its own (from rest the 2·10^5-cell
    # column is still slower than the creep velocity here: it may end "arrested" before t_end)
    assert resumed["status"] != "interrupted" and t_reached < resumed["t_end"] <= 1e-4 * (1 + 1e-12)


@pytest.mark.slow
def test_a_million_cells_acknowledge_at_once_and_stop_at_the_next_step(tmp_path):
    out_dir = tmp_path / "big"
    ack, stop, code, err = _stop_mid_run(["cells=1000000"], out_dir, after_first_state=20.0)
    assert ack < 1.0
    assert code == 130 and "Traceback" not in "\n".join(err)
    assert stop < 60.0  # the rest of a Newton stage (≤ 5 s here), then the summary of 10^6 cells
    summary = json.loads((out_dir / "summary.json").read_text())
    assert read_checkpoint(out_dir / "checkpoint.npz", "fixed")["t"] == summary["t_reached"] > 0
    # resumable: it goes on from that step (the run takes hours: stopped again)
    proc = subprocess.Popen(
        [*CLI, "run", "--resume", str(out_dir), "--no-plots"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    time.sleep(40.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and STOP_NOTICE in err and "Traceback" not in err
    again = json.loads((out_dir / "summary.json").read_text())
    assert (
        read_checkpoint(out_dir / "checkpoint.npz", "fixed")["t"] == again["t_reached"] >= summary["t_reached"]
    )  # from there on, not from t = 0
