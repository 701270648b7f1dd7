"""The scene fields of ``heaptransient run --help``: flat names, defaults and units, from the scene definition.

The names and defaults are read from :mod:`heaptransient.config.scene` — its
:data:`~heaptransient.config.scene.OVERRIDES`, :data:`~heaptransient.config.scene.FEED_OVERRIDES`,
:data:`~heaptransient.config.scene.DIMENSIONAL` and the defaults of its dataclasses — so a
field added there appears here; :data:`UNITS` says what each is measured in (a test
checks that every flat name has its entry).
"""

from __future__ import annotations

import dataclasses
import textwrap

UNITS = {
    "mu_s": "μs = tan θs, friction coefficient",
    "mu_2": "μ2 = tan θ2, friction coefficient",
    "i0": "I0 of μ(I), dimensionless",
    "mu_w": "μw, wall friction coefficient",
    "phi": "solid fraction",
    "d_mm": "grain diameter, mm (SI output only)",
    "rho_s": "grain density, kg/m³ (SI output only)",
    "width": "W* = W/d (none: no side walls)",
    "wall": "side walls: coulomb (sliding, μw) or noslip (section only)",
    "angle": "surface angle, degrees (clears flux)",
    "flux": "Q* per unit width, d√(gd) (clears angle)",
    "bottom": "rigid bottom depth z_b* = z_b/d (none: a pile)",
    "cells": "finite-volume cells in depth",
    "regularisation": "μ(I) near γ̇ = 0, or exact",
    "eps": "shear-rate scale γ̇ε, √(g/d)",
    "wall_eps": "wall-sign velocity scale, √(gd) (none: eps)",
    "method": "time integrator: trbdf2 or euler",
    "rtol": "relative local error tolerance",
    "atol": "absolute tolerance, of the steady V_surf",
    "depth_factor": "grid depth / yield depth h on a pile",
    "grid_depth": "grid depth D, d (none: depth_factor · h)",
    "grid": "quadratic or uniform cells",
    "model": "column (1-D, uniform across) or section (u(y, z) between the walls)",
    "cells_y": "section: cells across the channel (none: 24)",
    "half": "section: the half channel with a symmetry plane (true/false)",
    "t_end": "final time, √(d/g)",
    "t_store": "storage interval, √(d/g) (none: geometric)",
    "steady_tol": "steady residual, of φ sin θ",
    "initial": "rest, steady, or a factor of the steady profile",
    "initial_angle": "start from the steady profile at this angle, degrees",
    "rheology": "stress law: local (μ(I)) or nonlocal (granular fluidity)",
    "nonlocal_a": "non-local amplitude A, d (nonlocal)",
    "t0": "fluidity time scale t0, √(d/g) (nonlocal)",
    "fluidity_variant": "linear (μs + bI) or saturating local limit (nonlocal)",
    "fluidity_surface": "fluidity at the surface: neumann or dirichlet (nonlocal)",
    "fluidity_bottom": "fluidity at a rigid bottom: neumann or dirichlet (nonlocal)",
    "fluidity_wall": "fluidity at the side walls: neumann or dirichlet (nonlocal section)",
    "fluidity_seed": "fluidity added at rest to start a run, √(g/d) (nonlocal)",
    "fluidity_floor": "fluidity floor g_ε of the viscosity, √(g/d) (nonlocal)",
    "feed": "fed flux Q_in* at t = 0, d√(gd) (none: no feed)",
    "feed_kind": "constant, step, ramp or table (none: inferred)",
    "feed_to": "flux after the step or ramp, d√(gd)",
    "feed_time": "time of the step or ramp start, √(d/g)",
    "feed_duration": "duration of the ramp, √(d/g)",
    "feed_times": "table times, √(d/g), comma-separated",
    "feed_values": "table fluxes, d√(gd), comma-separated",
    "length": "fed segment length L, d",
    "position": "column distance from the lip, d (none: L/2)",
    "incline": "rough incline θ_b, degrees (none: a heap)",
}
"""What each flat scene name is measured in (the DIMENSIONAL names describe themselves)."""


def _text(value: object) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"  # what the command line takes
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def flat_defaults() -> dict[str, object]:
    """``{flat name: default}`` of every scene field (:data:`OVERRIDES`, then the feed's: :data:`FEED_OVERRIDES`)."""
    from heaptransient.config.scene import FEED_OVERRIDES, OVERRIDES, Feed
    from heaptransient.scenario_lookup import DEFAULT_SCENE

    out: dict[str, object] = {}
    for name, (section, field) in OVERRIDES.items():
        out[name] = getattr(getattr(DEFAULT_SCENE, section), field)
    feed_defaults = {f.name: f.default for f in dataclasses.fields(Feed)}
    for name, field in FEED_OVERRIDES.items():
        out[name] = None if name == "feed" else feed_defaults[field]  # the default scene has no feed
    return out


def scene_fields_help(width: int = 100) -> str:
    """The epilog of ``run --help``: each flat name, its default (the default scene's) and its unit."""
    from heaptransient.config.scene import DIMENSIONAL

    rows = [(name, _text(default), UNITS[name]) for name, default in flat_defaults().items()]
    rows += [(name, "", what) for name, what in DIMENSIONAL.items()]
    key_w = max(len(name) for name, _, _ in rows)
    val_w = max(len(default) for _, default, _ in rows)
    lines = [
        "scene fields (key=value; defaults of the default scene, units of the paper: lengths in grain",
        "diameters d, times in √(d/g), velocities in √(gd)):",
    ]
    for name, default, unit in rows:
        head = f"  {name:<{key_w}}  {default:<{val_w}}  "
        lines += textwrap.wrap(unit, width, initial_indent=head, subsequent_indent=" " * len(head)) or [head]
    return "\n".join(lines)
