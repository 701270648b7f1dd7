"""Fed heaps and inclines in time (issue #4): the floors, checked against independent truths.

- the paper's closed forms (heaptransient.theory.steady, computed here, not by the code under test):
  θ(Q*, W), h, V_surf of the pile; the plane depth H with q(θ_b, H) = Q_in solved here
  with scipy; the plane's largest flux Q(θ_b, W);
- the mass balance: the fed mass integrated here in closed form, the stored mass from the
  geometry (tan θ or H of the time series), the outflux accumulated by the run (itself
  checked against a quadrature of q(t));
- the universal 2/3 exponent of a slow passage through a saddle-node (the nucleation lag
  on a ramp), and the quasi-static relaxation time L²/(2 dQ/dσ) of a heap in the limit
  of a long segment.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from heaptransient import Scene, simulate
from heaptransient.cli import main as cli_main
from heaptransient.run.result import Result
from heaptransient.theory import steady as st
from heaptransient.theory.fed_steady import regime

M = Scene().material
TAN_B = math.tan(math.radians(25.0))
MASS_TOL = 1e-10  # of the fed mass, over the whole run


def theta_of(q, width):
    return math.degrees(math.atan(st.angle_from_flux(q, width, M)))


def fed_mass(feed, t):
    """∫_0^t Q_in dt in closed form for the constant, step and ramp feeds used here."""
    if feed.kind == "constant":
        return feed.flux * t
    if feed.kind == "step":
        return feed.flux * min(t, feed.time) + feed.flux_to * max(0.0, t - feed.time)
    if feed.kind == "ramp":
        t1, t2 = feed.time, feed.time + feed.duration
        inside = min(max(t - t1, 0.0), feed.duration)
        slope = (feed.flux_to - feed.flux) / feed.duration
        return feed.flux * min(t, t1) + feed.flux * inside + 0.5 * slope * inside**2 + feed.flux_to * max(0.0, t - t2)
    raise AssertionError(feed.kind)


def stored_mass_change(result):
    """Change of the stored volume per unit width, from the surface geometry of the time series."""
    feed, d = result.scene.feed, result.diagnostics
    length = feed.length
    if feed.incline is None:  # heap: L²/2 tan θ
        return 0.5 * length**2 * (d["tan_theta"][-1] - d["tan_theta"][0])
    h0 = d["surface"][0]
    if result.phases[-1]["kind"] == "plane":  # plane: L H
        return length * (d["surface"][-1] - h0)
    t_switch = result.phases[-1]["t_start"]  # pile on the incline: L H_n + L²/2 tan(θ − θ_b)
    h_n = d["surface"][np.searchsorted(result.times, t_switch)]
    sigma = math.tan(math.radians(d["theta"][-1] - feed.incline))
    return length * (h_n - h0) + 0.5 * length**2 * sigma


def assert_mass_conserved(result):
    fed = fed_mass(result.scene.feed, float(result.times[-1]))
    balance = fed - result.diagnostics["outflux"][-1] - stored_mass_change(result)
    assert abs(balance) <= MASS_TOL * fed, (balance / fed, result.scene.name)
    assert result.mass_error <= MASS_TOL
    assert result.summary()["mass_error"] == result.mass_error


# --------------------------------------------------------------- fed heaps
HEAPS = [  # (W*, Q*, initial angle offset in degrees)
    (19, 2.0, -0.7),
    (19, 10.0, -0.7),
    (19, 40.0, -0.7),
    (57, 10.0, -0.7),
    (57, 31.5, +0.7),
    (57, 100.0, -0.7),
    (570, 31.5, -0.7),
    (570, 100.0, +0.7),
    (570, 300.0, -0.7),
]


@pytest.mark.parametrize("width, q, offset", HEAPS, ids=[f"W{w}-Q{q}-{o:+}" for w, q, o in HEAPS])
def test_fed_heap_settles_at_the_closed_form_angle_thickness_and_velocity(width, q, offset):
    theta = theta_of(q, width)
    scene = Scene().with_overrides(width=width, feed=q, length=1000, initial_angle=theta + offset, t_end=2e5)
    result = simulate(scene)
    assert result.status == "steady", result.notes
    fin = result.final
    tan = math.tan(math.radians(theta))
    assert abs(fin["theta"] - theta) < 0.01
    assert abs(fin["h"] / st.flowing_depth(tan, width, M.mu_s, M.mu_w) - 1) < 1e-3
    assert abs(fin["v_surf"] / st.surface_velocity(tan, width, M) - 1) < 1e-3
    assert abs(fin["q"] / q - 1) < 1e-3
    assert fin["theta"] != pytest.approx(theta + offset, abs=0.1)  # the angle did move
    assert_mass_conserved(result)


def test_outflux_is_the_time_integral_of_the_column_flux():
    scene = Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, t_store=5.0, t_end=3000.0)
    result = simulate(scene)
    d = result.diagnostics
    quadrature = np.trapezoid(d["q"], result.times)
    assert d["outflux"][-1] == pytest.approx(quadrature, rel=1e-6)
    assert_mass_conserved(result)


@pytest.mark.parametrize("method", ["trbdf2", "euler"])
def test_mass_is_conserved_on_a_ramp_with_both_integrators(method):
    scene = Scene().with_overrides(
        width=57,
        feed=20,
        feed_to=35,
        feed_time=300,
        feed_duration=2000,
        length=600,
        initial_angle=25,
        method=method,
        t_end=5000.0,
    )
    result = simulate(scene)
    assert result.scene.feed.kind == "ramp"
    assert_mass_conserved(result)


def test_a_step_in_the_feed_is_conserved_and_relaxes_to_the_new_angle():
    scene = Scene().with_overrides(
        width=57, feed=20, feed_to=31.5, feed_time=500, length=1000, initial="steady", t_end=2e5
    )
    result = simulate(scene)
    assert result.status == "steady" and result.t_steady > 500
    assert abs(result.final["theta"] - theta_of(31.5, 57)) < 0.01
    before = result.times < 500
    assert np.allclose(result.diagnostics["theta"][before], theta_of(20, 57), atol=1e-4)
    assert_mass_conserved(result)


def _relaxation_time(length):
    """τ of the exponential tail of tan θ after a step 20 → 31.5 at W* = 57, column at the lip."""
    from heaptransient.theory.fed_steady import heap_relaxation_time

    tau_qs = heap_relaxation_time(31.5, 57.0, M, length)
    scene = Scene().with_overrides(
        width=57,
        feed=20,
        feed_to=31.5,
        feed_time=100,
        length=length,
        position=1,
        initial="steady",
        t_store=tau_qs / 25,
        t_end=100 + 25 * tau_qs,
        steady_tol=1e-13,
    )
    result = simulate(scene)
    t, tan = result.times, result.diagnostics["tan_theta"]
    dev = np.abs(tan - tan[-1])
    total = dev[np.searchsorted(t, 100.0)]
    tail = (t > 100) & (dev < 1e-2 * total) & (dev > 1e-4 * total)
    assert tail.sum() > 20
    return -1.0 / np.polyfit(t[tail], np.log(dev[tail]), 1)[0] / tau_qs


def test_heap_relaxation_time_tends_to_the_quasi_static_one_on_long_segments():
    ratios = [_relaxation_time(length) for length in (1000.0, 2000.0, 4000.0)]
    assert ratios[0] < ratios[1] < ratios[2] < 1.0  # the flow's own lag shortens the slow mode
    assert 1.0 - ratios[2] < 0.01


# ---------------------------------------------------------------- inclines
def closed_form_plane_depth(q, width=57.0):
    h = st.flowing_depth(TAN_B, width, M.mu_s, M.mu_w)
    return brentq(lambda depth: st.flux(TAN_B, width, M, bottom=depth) - q, 1e-6, h, xtol=1e-14, rtol=1e-15)


@pytest.mark.parametrize("q", [10.0, 20.0, 30.0])
def test_feeds_below_the_threshold_end_as_plane_flows_of_the_closed_form_depth(q):
    scene = Scene().with_overrides(width=57, feed=q, incline=25, length=1000, bottom=12, initial="steady", t_end=2e5)
    result = simulate(scene)
    assert result.status == "steady" and result.nucleation is None
    assert [p["kind"] for p in result.phases] == ["plane"] and regime(q, 57.0, M, TAN_B) == "plane"
    depth = closed_form_plane_depth(q)
    fin = result.final
    assert abs(fin["surface"] / depth - 1) < 1e-3
    assert abs(fin["v_surf"] / st.surface_velocity(TAN_B, 57.0, M, bottom=depth) - 1) < 1e-3
    assert abs(fin["h"] / depth - 1) < 1e-3  # the whole layer flows: the yield depth is the bottom
    assert fin["theta"] == 25.0
    assert_mass_conserved(result)


@pytest.mark.parametrize("q", [35.0, 50.0])
def test_feeds_above_the_threshold_nucleate_a_static_layer_and_build_a_pile(q):
    q_b = st.flux(TAN_B, 57.0, M)
    assert q > q_b and regime(q, 57.0, M, TAN_B) == "pile"
    scene = Scene().with_overrides(width=57, feed=q, incline=25, length=1000, bottom=12, initial="steady", t_end=2e5)
    result = simulate(scene)
    nuc = result.nucleation
    assert nuc is not None and nuc["q"] == q and 0 < nuc["t"] < result.phases[1]["t_start"] + 1e-9
    assert nuc["q_threshold"] == q_b
    # Bottom stress of a thickening plane (grains fixed in the bed, the surface rising at dH/dt):
    # τ_b/P_b = tan θ_b − μw H/W + (dH/dt) V_surf/(cos θ_b H), so the bottom stops at
    # H_n ≈ h + W (dH/dt) V_surf/(μw cos θ_b h) with dH/dt ≈ (Q_in − Q_b)/L (leading order in dH/dt).
    h = st.flowing_depth(TAN_B, 57.0, M.mu_s, M.mu_w)
    shift = 57.0 * (q - q_b) / 1000.0 * st.surface_velocity(TAN_B, 57.0, M) / (M.mu_w * math.cos(math.radians(25)) * h)
    assert nuc["depth"] - h == pytest.approx(shift, rel=0.25)
    assert [p["kind"] for p in result.phases] == ["plane", "pile"]
    assert result.status == "steady"
    assert abs(result.final["theta"] - theta_of(q, 57)) < 0.01 and result.final["theta"] > 25.0
    assert result.summary()["regime"] == "pile"
    assert_mass_conserved(result)


def _ramp(duration):
    scene = Scene().with_overrides(
        width=57,
        feed=25,
        feed_to=38,
        feed_duration=duration,
        incline=25,
        length=1000,
        initial="steady",
        t_end=1.5 * duration + 2e5,
    )
    return simulate(scene)


@pytest.fixture(scope="module")
def ramps():
    return {duration: _ramp(duration) for duration in (1e5, 4e5)}


def test_a_slow_ramp_shows_the_plane_to_pile_transition_at_the_threshold_flux(ramps):
    result = ramps[4e5]
    q_b = st.flux(TAN_B, 57.0, M)
    nuc = result.nucleation
    assert 0 < nuc["q"] / q_b - 1 < 0.01  # the static layer forms once the feed exceeds Q(θ_b, W)
    assert [p["kind"] for p in result.phases] == ["plane", "pile"]
    assert result.status == "steady" and abs(result.final["theta"] - theta_of(38.0, 57)) < 0.01
    theta = result.diagnostics["theta"]
    assert np.all(theta[result.times < nuc["t"]] == 25.0) and np.all(np.diff(theta) >= -1e-9)
    assert_mass_conserved(result)


def test_nucleation_lag_follows_the_saddle_node_passage_exponent(ramps):
    """Past the threshold q(H) ≈ Q_b − k(h − H)², so L dH/dt = βt + k(h − H)²: the lag is ∝ β^(2/3)."""
    q_b = st.flux(TAN_B, 57.0, M)
    lags = {d: r.nucleation["q"] - q_b for d, r in ramps.items()}
    exponent = math.log(lags[1e5] / lags[4e5]) / math.log(4.0)  # β ∝ 1/duration
    assert exponent == pytest.approx(2.0 / 3.0, abs=0.02)
    for result in ramps.values():
        assert_mass_conserved(result)


def test_a_column_too_close_to_the_end_stops_at_nucleation_and_says_why():
    scene = Scene().with_overrides(width=57, feed=40, incline=25, length=400, bottom=20, initial="steady")
    result = simulate(scene)
    assert result.status == "nucleated" and result.nucleation["q"] == 40.0
    assert "X ≥ W/μw" in result.notes[0]
    assert_mass_conserved(result)


def test_a_wall_free_incline_settles_at_bagnolds_depth():
    scene = Scene().with_overrides(width=None, incline=25, feed=5, bottom=10, initial="steady", length=1000, t_end=1e5)
    result = simulate(scene)
    i_theta = (TAN_B - M.mu_s) * M.i0 / (M.mu_2 - TAN_B)
    depth = (5.0 / (0.4 * i_theta * math.sqrt(M.phi * math.cos(math.radians(25))))) ** 0.4  # appendix A
    assert result.status == "steady" and abs(result.final["surface"] / depth - 1) < 1e-3
    assert_mass_conserved(result)


def test_below_theta_s_any_feed_builds_a_pile_from_the_start():
    scene = Scene().with_overrides(width=57, incline=20, feed=10, bottom=10, initial="steady", length=1000, t_end=1e5)
    assert regime(10.0, 57.0, M, math.tan(math.radians(20))) == "pile"
    result = simulate(scene)
    assert result.nucleation["t"] == 0.0 and [p["kind"] for p in result.phases] == ["pile"]
    assert result.status == "steady" and abs(result.final["theta"] - theta_of(10.0, 57)) < 0.01
    assert_mass_conserved(result)


def test_a_pile_eroded_back_to_the_incline_angle_stops_and_says_why():
    scene = Scene().with_overrides(
        width=57,
        incline=25,
        feed_times="0,3000,3001",
        feed_values="40,40,10",
        bottom=20,
        initial="steady",
        length=1000,
        t_end=1e5,
    )
    result = simulate(scene)
    assert result.status == "unfinished" and "eroded back to θ_b" in result.notes[0] and len(result.notes) == 1
    t_eroded = result.events["t_eroded"]
    assert f"at t = {t_eroded:.6g}" in result.notes[0]
    # located inside the step that crosses it, not at its end: the same whatever the storage cadence
    other = simulate(scene.with_overrides(t_store=50.0))  # at its step's end the two were 1e-3 apart
    assert other.events["t_eroded"] == pytest.approx(t_eroded, rel=1e-5)
    assert result.phases[-1]["t_end"] - t_eroded <= 1e-3 * t_eroded  # the phase ends with that short step
    assert [p["kind"] for p in result.phases] == ["plane", "pile"] and result.times[-1] < 1e5
    fed = 40.0 * 3000 + 0.5 * 50.0 + 10.0 * (result.times[-1] - 3001)
    balance = fed - result.diagnostics["outflux"][-1] - stored_mass_change(result)
    assert abs(balance) <= MASS_TOL * fed


# ------------------------------------------------------------- acceleration
def test_a_feed_above_q_max_steepens_the_heap_past_theta_2_and_accelerates():
    q_max = st.max_flux(19.0, M)
    assert regime(300.0, 19.0, M) == "accelerating" and 300.0 > q_max
    result = simulate(Scene().with_overrides(width=19, feed=300, initial_angle=30, length=1000, t_end=2e4))
    assert result.status == "accelerating"
    d = result.diagnostics
    t_accel = result.t_accel
    crossing = result.times[np.nonzero(d["tan_theta"] >= M.mu_2)[0][0]]
    assert 0 < t_accel <= crossing
    assert d["v_surf"][-1] > 2 * d["v_surf"][np.searchsorted(result.times, 2 * t_accel)]
    summary = result.summary()
    assert summary["t_accel"] == t_accel and summary["surface_acceleration"] > 0
    assert_mass_conserved(result)


def test_a_feed_just_below_q_max_is_steady_near_theta_2():
    q = 0.95 * st.max_flux(19.0, M)
    result = simulate(Scene().with_overrides(width=19, feed=q, initial_angle=30, length=1000, t_end=2e5))
    assert result.status == "steady" and abs(result.final["theta"] - theta_of(q, 19)) < 0.01


# ------------------------------------------------------------ integration
def test_scenes_without_a_feed_never_load_the_fed_modules():
    code = (
        "import sys; from heaptransient import Scene, simulate; "
        "r = simulate(Scene().with_overrides(cells=40, t_end=5)); "
        "print(type(r).__module__, sorted(m for m in sys.modules if m.startswith('heaptransient.fed')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split() == ["heaptransient.run.result", "[]"]
    assert isinstance(simulate(Scene().with_overrides(cells=40, t_end=5)), Result)


def test_the_fed_solver_is_a_py_pde_solver():
    from heaptransient.column.fed_setup import build_pde
    from heaptransient.column.model import HeapFlowPDE

    eq = build_pde(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5))
    state = eq.make_state()
    s0 = eq.surface
    final, info = eq.solve(state, t_range=(0, 200), dt=1e-3, solver="heap-fed", tracker=None, ret_info=True)
    assert info["solver"]["steps"] > 0 and eq.surface > s0 and not np.array_equal(final.data, eq.make_state().data)
    with pytest.raises(TypeError, match="heap-fed"):
        HeapFlowPDE(Scene()).solve(HeapFlowPDE(Scene()).make_state(), t_range=1, solver="heap-fed")
    with pytest.raises(NotImplementedError, match="heap-fed"):
        eq.evolution_rate(state)


def test_reruns_are_bitwise_equal():
    scene = Scene().with_overrides(
        width=57, feed=20, feed_to=31.5, feed_time=100, length=600, initial="steady", t_end=3000
    )
    a, b = simulate(scene), simulate(scene)
    assert np.array_equal(a.u, b.u) and all(np.array_equal(a.diagnostics[k], b.diagnostics[k]) for k in a.diagnostics)


def test_cli_runs_a_fed_heap_and_reports_the_mass_error(tmp_path, capsys):
    import json

    out = tmp_path / "run"
    assert cli_main(["run", "feed=31.5", "length=1000", "initial_angle=24.5", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["status"] == "steady" and summary["mass_error"] <= MASS_TOL
    assert abs(summary["theta_deg"] - theta_of(31.5, 57)) < 0.01
    for name in ("states.h5", "diagnostics.csv", "summary.json", "scene.json", "timeseries.png"):
        assert (out / name).is_file()
    from heaptransient.output import load_run

    data = load_run(out)
    assert data.u.shape == (len(data.times), data.z.size) and "theta" in data.diagnostics


def test_cli_accepts_the_incline_names_and_plain_runs_have_no_mass_error(tmp_path, capsys):
    import json

    argv = [
        "run",
        "feed=20",
        "length=1000",
        "initial_angle=24",
        "incline=25",
        "bottom=12",
        "t_end=300",
        "--out",
        str(tmp_path / "a"),
        "--json",
        "--no-plots",
    ]
    assert cli_main(argv) == 0
    fed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert fed["feed"]["incline"] == 25.0 and fed["phases"][0]["kind"] == "plane" and "mass_error" in fed
    assert cli_main(["run", "cells=40", "t_end=5", "--out", str(tmp_path / "b"), "--json", "--no-plots"]) == 0
    assert "mass_error" not in json.loads(capsys.readouterr().out.strip().splitlines()[-1])


FED_STEP = dict(width=57, feed=20, feed_to=31.5, feed_time=100, length=600, initial="steady", t_end=3000, t_store=10)


@pytest.mark.parametrize(
    "overrides, status",
    [(FED_STEP, "steady"), (dict(width=57, feed=40, incline=25, length=400, bottom=20, initial="steady"), "nucleated")],
)
def test_a_fed_status_carries_only_its_own_times(overrides, status):
    result = simulate(Scene().with_overrides(**overrides))
    summary = result.summary()
    assert result.status == status
    own = {"steady": {"t_steady"}, "nucleated": set()}[status]
    for key in ("t_steady", "t_arrest", "t_accel"):
        assert (summary[key] is not None) == (key in own), (key, summary[key])
    assert (summary["nucleation"] is not None) == (status == "nucleated")


def test_a_fed_steady_time_is_interpolated_inside_the_step_that_crosses_the_tolerance():
    result = simulate(Scene().with_overrides(**FED_STEP))
    t, r = np.array(result.solver_info["history_t"]), np.array(result.solver_info["history_residual"])
    first = int(np.nonzero((r < result.scene.run.steady_tol) & (t >= result.pde.schedule.last_change))[0][0])
    assert t[first - 1] < result.t_steady < t[first]  # before: t[first], the first step below it
    # log(residual) linear in t between the two steps: the crossing of the tolerance
    frac = (result.t_steady - t[first - 1]) / (t[first] - t[first - 1])
    log_r = (1 - frac) * math.log(r[first - 1]) + frac * math.log(r[first])
    assert log_r == pytest.approx(math.log(result.scene.run.steady_tol), rel=1e-12)


def test_the_arrest_of_a_fed_run_is_located_inside_the_step_once_the_feed_has_stopped():
    from heaptransient.run.events import EVENT_TIME_TOL
    from heaptransient.run.fed_simulation import PhaseMonitor, prepare

    scene = Scene().with_overrides(width=19, feed=10, feed_to=0, feed_time=100, length=100, cells=40)
    _, eq, _ = prepare(scene)
    events = {}
    monitor = PhaseMonitor(eq, events)
    n = eq.cells
    y = eq.pack(np.zeros(n))
    creep = scene.numerics.creep_velocity(eq.geometry.scale(y[n])[0] * eq.grid.depth)
    fast, slow = y.copy(), y.copy()
    fast[:n], slow[:n] = 2 * creep, 0.5 * creep
    assert monitor(fast, 50.0, slow, 50.0 + 1e-6) is None and "t_arrest" not in events  # the feed is still on
    t0 = 200.0
    assert monitor(fast, t0 - 1.0, fast, t0) is None
    assert monitor(fast, t0, slow, t0 + 1.0) == "refine"
    dt = 0.5 * EVENT_TIME_TOL * t0
    assert monitor(fast, t0, slow, t0 + dt) is None
    assert events["t_arrest"] == pytest.approx(t0 + 0.5 * dt, rel=1e-14)  # log max|u| passes log creep half way
    assert monitor(slow, t0 + dt, slow, t0 + 1.0) is None and events["t_arrest"] == pytest.approx(t0 + 0.5 * dt)
    assert monitor(slow, t0 + 1.0, fast, t0 + 2.0) is None and "t_arrest" not in events  # flowing again


def test_the_heaps_crossing_of_theta_2_is_interpolated_from_the_step_it_is_given():
    """θ2 is crossed between the two states of the step as given: a step from another state than the last one
    ended at (after a refinement, or a monitor called out of turn) interpolates from its own start."""
    from heaptransient.run.fed_simulation import PhaseMonitor, prepare

    _, eq, _ = prepare(Scene().with_overrides(width=19, feed=300, initial_angle=30, length=1000, cells=20))
    n, mu_2 = eq.cells, eq.scene.material.mu_2

    def at(tan):  # a state whose surface is at tan θ
        y = eq.pack(np.zeros(n))
        y[n] = tan  # a heap: σ = tan(θ − 0)
        return y

    low, high = at(0.9 * mu_2), at(1.1 * mu_2)
    events = {}
    monitor = PhaseMonitor(eq, events)
    assert monitor(at(0.5 * mu_2), 0.0, low, 1.0) is None and "t_accel" not in events
    assert monitor(at(0.99 * mu_2), 1.0, high, 2.0) is None  # not from `low`, where the last step ended
    assert events["t_accel"] == pytest.approx(1.0 + 0.01 / 0.11, rel=1e-9)
    events.clear()
    again = PhaseMonitor(eq, events)
    assert again(at(0.5 * mu_2), 0.0, low, 1.0) is None
    assert again(low, 1.0, high, 2.0) is None  # from where the last step ended
    assert events["t_accel"] == pytest.approx(1.5, rel=1e-9)
