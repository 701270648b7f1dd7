"""SI beside the dimensionless values in every summary: summary.json, ``run --json`` and the printed block.

Truths: the scales d, √(d/g), √(gd) computed here for the scene's own grain size, and
the ``dimensional`` entry of the closed form (:meth:`SteadyState.to_dict`), computed
by other code.
"""

from __future__ import annotations

import json
import math

import pytest

from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.theory.si import si_summary

G = 9.81


def test_the_closed_form_in_si_agrees_with_steady_s_dimensional_values():
    scene = Scene()
    state = scene.steady()
    summary = {"closed_form": {"v_surf": state.v_surf, "q": state.q, "h": state.h}, "q": state.q, "width": 57.0}
    si = si_summary(summary, scene.material)
    dimensional = state.to_dict(scene.material)["dimensional"]
    assert si["closed_form"]["v_surf_m_per_s"] == pytest.approx(dimensional["v_surf_m_per_s"], rel=1e-14)
    assert si["closed_form"]["q_m2_per_s"] == pytest.approx(dimensional["q_m2_per_s"], rel=1e-14)
    assert si["closed_form"]["h_m"] == pytest.approx(dimensional["h_m"], rel=1e-14)
    assert si["width_m"] == pytest.approx(dimensional["width_m"], rel=1e-14)
    assert si["mass_flow_kg_per_s"] == pytest.approx(dimensional["mass_flow_kg_per_s"], rel=1e-14)


def test_absent_and_null_entries_stay_so():
    si = si_summary({"t_steady": None, "h": 2.0}, Scene().material)
    assert si["t_steady_s"] is None and "t_arrest_s" not in si and "mass_flow_kg_per_s" not in si


def test_a_non_local_run_s_shear_rate_and_creep_length_in_si():
    """A shear rate and a fluidity scale with √(g/d) (1/s), the creep length with d (m)."""
    material = Scene().with_overrides(d_mm=2.0).material
    d = 2e-3
    si = si_summary({"surface_shear_rate": 0.05, "creep_length": 2.5, "max_fluidity": 0.3}, material)
    assert si["surface_shear_rate_per_s"] == pytest.approx(0.05 * math.sqrt(G / d), rel=1e-14)
    assert si["max_fluidity_per_s"] == pytest.approx(0.3 * math.sqrt(G / d), rel=1e-14)
    assert si["creep_length_m"] == pytest.approx(2.5 * d, rel=1e-14)
    assert si_summary({"creep_length": None}, material)["creep_length_m"] is None  # nothing creeps: none


@pytest.mark.parametrize("d_mm", [0.53, 2.0])
def test_a_run_s_summary_json_and_its_json_output_carry_si_for_its_grain_size(tmp_path, capsys, d_mm):
    args = ["run", "width=19", "flux=1", "cells=40", f"d_mm={d_mm}", "--no-plots", "--json", "--out", str(tmp_path)]
    assert main(args) == 0
    printed = json.loads(capsys.readouterr().out)
    stored = json.loads((tmp_path / "summary.json").read_text())
    d = d_mm * 1e-3
    for summary in (printed, stored):
        si = summary["si"]
        assert si["grain_diameter_m"] == pytest.approx(d, rel=1e-15) and si["gravity_m_per_s2"] == G
        assert si["t_steady_s"] == pytest.approx(summary["t_steady"] * math.sqrt(d / G), rel=1e-14)
        assert si["v_surf_m_per_s"] == pytest.approx(summary["v_surf"] * math.sqrt(G * d), rel=1e-14)
        assert si["q_m2_per_s"] == pytest.approx(summary["q"] * d * math.sqrt(G * d), rel=1e-14)
        assert si["h_m"] == pytest.approx(summary["h"] * d, rel=1e-14)
        assert si["width_m"] == pytest.approx(19 * d, rel=1e-14)
        assert si["closed_form"]["yield_depth_m"] == pytest.approx(summary["closed_form"]["yield_depth"] * d)
    assert printed["si"] == stored["si"]


def test_the_printed_block_names_the_si_units(tmp_path, capsys):
    assert main(["run", "width=19", "flux=1", "cells=40", "--no-plots", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    stored = json.loads((tmp_path / "summary.json").read_text())["si"]
    assert f"({stored['v_surf_m_per_s']:.4g} m/s)" in out
    assert f"({stored['q_m2_per_s']:.4g} m²/s)" in out
    assert f"({stored['h_m'] * 1e3:.4g} mm)" in out
    assert f"({stored['t_steady_s']:.4g} s)" in out
    assert "d = 0.53 mm, g = 9.81 m/s²" in out


def test_a_fed_summary_converts_the_feed(tmp_path, capsys):
    args = ["run", "width=57", "feed=31.5", "length=1000", "initial_angle=24.5", "cells=40", "t_end=500"]
    assert main([*args, "--no-plots", "--json", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    d = 0.53e-3
    feed = summary["si"]["feed"]
    assert feed["q_in_final_m2_per_s"] == pytest.approx(31.5 * d * math.sqrt(G * d), rel=1e-14)
    assert feed["length_m"] == pytest.approx(1000 * d, rel=1e-14)
    assert feed["outflux_m2"] == pytest.approx(summary["feed"]["outflux"] * d * d, rel=1e-14)
