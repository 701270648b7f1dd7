"""The command line: ``heaptransient steady`` and ``heaptransient run``.

Mostly in-process through :func:`heaptransient.cli.main` (fast, captured with
capsys); a few real subprocesses check exit codes and that bad input ends with a
single line on stderr and no traceback.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from heaptransient import Material
from heaptransient.cli import main
from heaptransient.theory.steady import steady_state

GLASS = Material.glass_beads()
STEADY_KEYS = ("theta_deg", "h", "v_surf", "q", "regime")


def run_cli(capsys, *argv):
    """Exit status, stdout and stderr of ``heaptransient argv...`` run in-process."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def one_json(out):
    """stdout must be exactly one JSON object on one line."""
    lines = out.strip().splitlines()
    assert len(lines) == 1, out
    obj = json.loads(lines[0])
    assert isinstance(obj, dict)
    return obj


def assert_one_line_error(err, *fragments):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("heaptransient: error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, err)


def tan(deg):
    return math.tan(math.radians(deg))


def assert_matches(out, state):
    for key in ("theta_deg", "h", "v_surf", "q"):
        assert out[key] == pytest.approx(getattr(state, key), rel=1e-12), key
    assert out["regime"] == state.regime


# ---------------------------------------------------------------- steady --json
def test_steady_json_default_channel(capsys):
    status, out, err = run_cli(capsys, "steady", "--width", "57", "--flux", "31.5", "--json")
    assert status == 0 and err == ""
    obj = one_json(out)
    assert set(STEADY_KEYS) <= set(obj)
    assert_matches(obj, steady_state(GLASS, 57.0, q=31.5))
    assert obj["regime"] == "pile"
    assert obj["q"] == 31.5
    assert obj["theta_deg"] == pytest.approx(25.0, abs=0.01)  # the default scene's θ ≈ 25.00°
    # on a pile h is the yield depth W (tan θ − μs)/μw (eq. htheta)
    assert obj["h"] == pytest.approx(57.0 * (tan(obj["theta_deg"]) - GLASS.mu_s) / GLASS.mu_w, rel=1e-12)


def test_steady_json_fixed_angle(capsys):
    status, out, _ = run_cli(capsys, "steady", "--width", "57", "--angle", "25", "--json")
    assert status == 0
    obj = one_json(out)
    assert_matches(obj, steady_state(GLASS, 57.0, tan_theta=tan(25.0)))
    assert obj["theta_deg"] == pytest.approx(25.0, abs=1e-12)
    assert obj["regime"] == "pile"


def test_steady_json_angle_and_flux_are_inverse(capsys):
    """Feeding the flux printed for --angle 25 back as --flux gives 25° again."""
    _, out, _ = run_cli(capsys, "steady", "--angle", "25", "--json")
    q = one_json(out)["q"]
    _, out, _ = run_cli(capsys, "steady", "--flux", repr(q), "--json")
    assert one_json(out)["theta_deg"] == pytest.approx(25.0, abs=1e-9)


def test_steady_json_bottom_gives_plane(capsys):
    status, out, _ = run_cli(capsys, "steady", "--bottom", "10", "--json")
    assert status == 0
    obj = one_json(out)
    assert obj["regime"] == "plane"
    assert obj["h"] == 10.0  # the whole layer flows
    assert obj["q"] == 31.5
    assert_matches(obj, steady_state(GLASS, 57.0, q=31.5, bottom=10.0))
    # a plane at the same flux must be steeper than the pile
    assert obj["theta_deg"] > steady_state(GLASS, 57.0, q=31.5).theta_deg


def test_steady_json_wall_free_is_bagnold(capsys):
    status, out, _ = run_cli(capsys, "steady", "--width", "none", "--bottom", "20", "--angle", "24", "--json")
    assert status == 0
    obj = one_json(out)
    assert obj["width"] is None
    assert obj["regime"] == "plane"
    assert_matches(obj, steady_state(GLASS, None, tan_theta=tan(24.0), bottom=20.0))
    # Bagnold (appendix A): V_surf = 2/3 I_θ sqrt(φ cos θ) z_b^{3/2}, q = 2/5 I_θ sqrt(φ cos θ) z_b^{5/2}
    t = tan(24.0)
    i_theta = GLASS.i0 * (t - GLASS.mu_s) / (GLASS.mu_2 - t)
    rate = i_theta * math.sqrt(GLASS.phi * math.cos(math.radians(24.0)))
    assert obj["v_surf"] == pytest.approx(2.0 / 3.0 * rate * 20.0**1.5, rel=1e-12)
    assert obj["q"] == pytest.approx(0.4 * rate * 20.0**2.5, rel=1e-12)


def test_steady_json_above_theta_2_accelerates(capsys):
    status, out, err = run_cli(capsys, "steady", "--angle", "40", "--json")
    assert status == 0 and err == ""
    obj = one_json(out)
    assert obj["regime"] == "accelerating"
    assert obj["theta_deg"] == pytest.approx(40.0)
    assert obj["h"] is None and obj["v_surf"] is None and obj["q"] is None  # no steady value: NaN -> null
    # unbalanced surface layer W (tan θ − μ2)/μw
    assert obj["accel_depth"] == pytest.approx(57.0 * (tan(40.0) - GLASS.mu_2) / GLASS.mu_w, rel=1e-12)


def test_steady_json_below_theta_s_is_arrested(capsys):
    status, out, _ = run_cli(capsys, "steady", "--angle", "15", "--json")
    assert status == 0
    obj = one_json(out)
    assert obj["regime"] == "arrested"
    assert obj["v_surf"] == 0.0 and obj["q"] == 0.0 and obj["h"] == 0.0


def q_max(width):
    """eq. (Qmax): 4/15 I0 sqrt(φ cos θ2) (Δμ/μw)^{5/2} W^{5/2}."""
    m = GLASS
    cos2 = math.cos(math.radians(32.76))
    return 4.0 / 15.0 * m.i0 * math.sqrt(m.phi * cos2) * ((m.mu_2 - m.mu_s) / m.mu_w) ** 2.5 * width**2.5


@pytest.mark.parametrize("factor, regime", [(0.99, "pile"), (1.01, "accelerating"), (100.0, "accelerating")])
def test_steady_json_flux_around_q_max(capsys, factor, regime):
    q = factor * q_max(57.0)
    status, out, err = run_cli(capsys, "steady", "--width", "57", "--flux", repr(q), "--json")
    assert status == 0 and err == ""
    obj = one_json(out)
    assert obj["regime"] == regime
    assert obj["q"] == pytest.approx(q, rel=1e-12)
    if regime == "pile":
        assert obj["theta_deg"] < GLASS.theta_2_deg
    else:
        assert obj["v_surf"] is None and obj["h"] is None


# -------------------------------------------------------------- human-readable
def test_steady_human_readable_contains_the_numbers(capsys):
    status, out, err = run_cli(capsys, "steady", "--width", "57", "--flux", "31.5")
    assert status == 0 and err == ""
    s = steady_state(GLASS, 57.0, q=31.5)
    assert "pile" in out and "W* = 57" in out
    assert f"{s.theta_deg:.6f}" in out
    assert f"{s.h:.6g}" in out
    assert f"{s.v_surf:.6g}" in out
    assert "31.5" in out
    assert f"{s.q / 57.0**2.5:.6g}" in out


def test_steady_human_readable_plane_and_accelerating(capsys):
    _, out, _ = run_cli(capsys, "steady", "--angle", "25", "--bottom", "10")
    s = steady_state(GLASS, 57.0, tan_theta=tan(25.0), bottom=10.0)
    assert "plane" in out and "bottom z_b* = 10" in out
    assert f"{s.v_surf:.6g}" in out and f"{s.q:.6g}" in out
    status, out, _ = run_cli(capsys, "steady", "--angle", "40")
    assert status == 0
    assert "accelerating" in out and "no steady state" in out
    assert f"{57.0 * (tan(40.0) - GLASS.mu_2) / GLASS.mu_w:.6g}" in out


def test_steady_human_readable_wall_free(capsys):
    _, out, _ = run_cli(capsys, "steady", "--width", "none", "--bottom", "20", "--angle", "24")
    assert "no side walls" in out and "24.000000" in out


# ------------------------------------------------------------------- bad input
BAD = [
    (["steady", "--width", "-57"], ["channel.width", "-57", "≥ 1"]),
    (["steady", "--width", "0", "--angle", "25"], ["channel.width", "≥ 1"]),
    (["steady", "--angle", "nan"], ["--angle", "nan"]),
    (["steady", "--flux", "inf"], ["--flux", "inf"]),
    (["steady", "--angle", "steep"], ["--angle", "steep"]),
    (["steady", "--angle", "95"], ["drive.angle", "95", "< 90"]),
    (["steady", "--flux", "-1"], ["drive.flux", "> 0"]),
    (["steady", "--flux", "1", "--angle", "25"], ["--angle", "--flux"]),
    (["steady", "--bottom", "0"], ["bottom.depth", "> 0"]),
    (["steady", "--width", "none", "--angle", "24"], ["bottom.depth", "side walls"]),
    (["frobnicate"], ["frobnicate", "run", "steady"]),
    # a bare `heaptransient` prints its help and exits 0 (issue #16): tests/cli/test_usability.py
    (["run", "widht=19"], ["'widht'", "Did you mean 'width'"]),
    (["run", "width=19", "anlge=25"], ["'anlge'", "Did you mean 'angle'"]),
    (["run", "cells=abc"], ["cells", "'abc'", "must be a number"]),
    (["run", "cells=4.5"], ["cells", "'4.5'", "must be an integer"]),
    (["run", "width=-1"], ["channel.width", "-1", "≥ 1"]),
    (["run", "width=19", "flux"], ["'flux'", "key=value"]),
    (["run", "flux=1", "angle=25"], ["drive.angle", "drive.flux"]),
    (["run", "no_such_scenario_xyz"], ["no_such_scenario_xyz", "not found"]),
    (["run", "width=none"], ["bottom.depth"]),
    (["run", "method=rk4", "cells=50"], ["numerics.method", "'rk4'", "trbdf2"]),
]


@pytest.mark.parametrize("argv, fragments", BAD, ids=[" ".join(a) or "<empty>" for a, _ in BAD])
def test_bad_input_exits_2_with_one_line(capsys, argv, fragments):
    status, out, err = run_cli(capsys, *argv)
    assert status == 2
    assert out == ""
    assert_one_line_error(err, *fragments)


@pytest.mark.parametrize("width", ["1e300", "1e-300"])
def test_extreme_width_does_not_crash(capsys, width):
    status, _, err = run_cli(capsys, "steady", "--width", width, "--flux", "1")
    assert status in (0, 2)
    if status == 2:
        assert_one_line_error(err, "width")


def test_tiny_flux_message_names_the_field(capsys):
    status, _, err = run_cli(capsys, "steady", "--flux", "1e-40")
    assert status == 0 or "flux" in err


def test_zero_width_with_mass_flow_is_a_usage_error(capsys):
    status, _, err = run_cli(capsys, "run", "width=0", "mass_flow=0.05")
    assert status == 2
    assert_one_line_error(err, "channel.width")


# --------------------------------------------------------------------- run
RUN_KEYS = ("status", "t_steady", "v_surf", "q", "h", "theta_deg", "errors")
QUICK = ["run", "width=19", "flux=1", "cells=100"]


def test_run_json_quick_scene_reaches_the_closed_form(capsys):
    status, out, err = run_cli(capsys, *QUICK, "--json")
    assert status == 0 and err == ""
    s = one_json(out)
    assert set(RUN_KEYS) <= set(s)
    assert s["status"] == "steady"
    assert s["regime"] == "pile"
    assert s["width"] == 19.0 and s["solver"]["cells"] == 100
    assert 0.0 < s["t_steady"] <= s["t_end"]
    cf = steady_state(GLASS, 19.0, q=1.0)
    assert s["theta_deg"] == pytest.approx(cf.theta_deg, rel=1e-12)
    for key in ("v_surf", "q", "h", "profile"):
        assert s["errors"][key] is not None and abs(s["errors"][key]) < 1e-3, (key, s["errors"])
    assert s["q"] == pytest.approx(1.0, rel=1e-3)
    assert s["v_surf"] == pytest.approx(cf.v_surf, rel=1e-3)
    assert s["h"] == pytest.approx(cf.h, rel=1e-3)
    assert s["closed_form"]["q"] == pytest.approx(1.0, rel=1e-12)


def test_run_human_readable(capsys):
    status, out, err = run_cli(capsys, *QUICK)
    assert status == 0 and err == ""
    cf = steady_state(GLASS, 19.0, q=1.0)
    assert "status        steady at t* =" in out
    assert "regime pile" in out
    assert f"{cf.theta_deg:.6f}" in out
    assert f"closed form {cf.v_surf:.6g}" in out
    assert "trbdf2" in out


# --------------------------------------------------------------- subprocesses
def heaptransient(*argv, cwd):
    return subprocess.run(
        [sys.executable, "-m", "heaptransient.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
    )


def test_subprocess_steady_json(tmp_path):
    proc = heaptransient("steady", "--width", "57", "--flux", "31.5", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    obj = one_json(proc.stdout)
    assert_matches(obj, steady_state(GLASS, 57.0, q=31.5))


@pytest.mark.parametrize(
    "argv, field",
    [
        (["run", "widht=19"], "widht"),
        (["steady", "--angle", "nan"], "--angle"),
    ],
)
def test_subprocess_bad_input(tmp_path, argv, field):
    proc = heaptransient(*argv, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    assert_one_line_error(proc.stderr, field)


# ------------------------------------------------- honest diagnoses (no steady state)
def test_steady_above_q_max_says_why_without_nan_rows(capsys):
    status, out, err = run_cli(capsys, "steady", "--width", "57", "--flux", "1e9")
    assert status == 0 and err == ""
    assert "accelerating" in out and "nan" not in out
    assert f"exceeds the largest steady flux Q_max = {q_max(57.0):.6g} for W* = 57" in out
    status, out, _ = run_cli(capsys, "steady", "--width", "57", "--flux", "1e9", "--json")
    assert "Q_max" in one_json(out)["reason"]


def test_steady_above_theta_2_and_below_theta_s_say_why(capsys):
    _, out, _ = run_cli(capsys, "steady", "--angle", "40")
    assert "nan" not in out and "is above θ2 = 32.76°" in out
    _, out, _ = run_cli(capsys, "steady", "--angle", "20")
    assert "is not above θs = 20.9°" in out and "nothing flows" in out
    _, out, _ = run_cli(capsys, "steady", "--angle", "25")
    assert "why" not in out  # a steady flow needs no excuse


def test_run_above_q_max_is_refused_in_one_line(capsys, tmp_path):
    status, out, err = run_cli(capsys, "run", "flux=1e12", "--out", str(tmp_path / "r"))
    assert status == 2 and out == ""
    assert_one_line_error(err, "flux = 1e+12 exceeds the largest steady flux Q_max", "angle=", "feed=")
    assert not (tmp_path / "r").exists()  # refused before anything is written


def test_run_below_theta_s_from_rest_is_arrested_at_once(capsys, tmp_path):
    """Below θs from rest nothing flows: arrested at t = 0, on a default grid (no grid_depth needed)."""
    status, out, err = run_cli(capsys, "run", "angle=20", "--no-plots", "--json", "--out", str(tmp_path / "r"))
    assert status == 0, err
    s = one_json(out)
    assert s["status"] == "arrested" and s["t_arrest"] == 0.0
    assert s["solver"]["grid_depth"] == 57.0  # one channel width: where wall friction acts


@pytest.mark.parametrize("spelling", ["inf", "none"])
def test_inf_means_no_walls_for_run_as_for_steady(capsys, tmp_path, spelling):
    status, out, err = run_cli(
        capsys,
        "run",
        f"width={spelling}",
        "bottom=10",
        "angle=24",
        "cells=40",
        "t_end=1",
        "--no-plots",
        "--json",
        "--out",
        str(tmp_path / "r"),
    )
    assert status == 0, err
    assert one_json(out)["width"] is None
    status, out, _ = run_cli(capsys, "steady", "--width", spelling, "--bottom", "10", "--angle", "24", "--json")
    assert one_json(out)["width"] is None and one_json(out)["regime"] == "plane"
    status, out, _ = run_cli(capsys, "steady", "--bottom", "inf", "--json")
    assert one_json(out)["bottom"] is None


@pytest.mark.parametrize(
    "argv, fragments",
    [
        (["run", "width=19", "width=57"], ["'width' given twice"]),
        (["run", "name=../escape"], ["name = '../escape'", "safe file name"]),
        (["run", "name=a/b"], ["name = 'a/b'"]),
        (["run", "feed=31.5", "regularisation=exact", "cells=20"], ["numerics.regularisation", "moving surface"]),
    ],
)
def test_cli_rules_bad_input(capsys, tmp_path, argv, fragments):
    status, out, err = run_cli(capsys, *argv, "--out", str(tmp_path / "r"))
    assert status == 2 and out == ""
    assert_one_line_error(err, *fragments)
    assert not (tmp_path / "r").exists()


# ------------------------------------------------- bugs are not bad input
def test_internal_error_shows_its_traceback_and_exit_3(capsys, monkeypatch):
    import heaptransient.cli as cli

    def broken(args):
        raise ValueError("an internal inconsistency")  # a ValueError is not bad input by itself

    monkeypatch.setattr(cli, "_steady", broken)
    status, out, err = run_cli(capsys, "steady")
    assert status == 3
    assert "Traceback" in err and "an internal inconsistency" in err and "internal error" in err


def test_closed_stdout_ends_quietly(capsys, monkeypatch):
    import heaptransient.cli as cli

    def reader_gone(args):
        raise BrokenPipeError

    monkeypatch.setattr(cli, "_steady", reader_gone)
    monkeypatch.setattr(cli, "_silence_stdout", lambda: None)
    status, _, err = run_cli(capsys, "steady")
    assert status == 141 and err == ""
