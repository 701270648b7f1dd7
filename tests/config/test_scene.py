"""Scenes: validation of every field, cross-checks, flat overrides, dimensional input, scenario loading.

Every invalid value must raise :class:`heaptransient.SceneError` whose message names
the field path, the bad value and what is valid
(``"<path> = <value!r> is invalid: <rule>"``, see ``scene._fail``).
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from heaptransient import Bottom, Channel, Drive, Material, Numerics, Run, Scene, SceneError
from heaptransient.config.scene import DIMENSIONAL, OVERRIDES
from heaptransient.scenarios import DEFAULT_SCENE, load_scene, parse_overrides

NAN, INF = float("nan"), float("inf")
G = 9.81  # m/s², as the paper and heaptransient.theory.units use


def invalid(path, value_repr, rule):
    """Regex for the message ``"<path> = <value_repr> is invalid: ... <rule> ..."``."""
    return re.escape(f"{path} = {value_repr} is invalid:") + ".*" + re.escape(rule)


def build(cls, **kwargs):
    """Construct a section; the drive needs the other of angle/flux cleared."""
    if cls is Drive and "angle" in kwargs and "flux" not in kwargs:
        kwargs["flux"] = None
    return cls(**kwargs)


# ------------------------------------------------------------------ invalid fields
# (section, field, bad value, repr of the value in the message, fragment naming the valid range)
INVALID = [
    # Material
    (Material, "mu_s", 0.0, "0.0", "must be > 0"),
    (Material, "mu_s", -0.3, "-0.3", "must be > 0"),
    (Material, "mu_s", "0.4", "'0.4'", "must be a number"),
    (Material, "mu_s", None, "None", "a number is required"),
    (Material, "mu_2", 0.0, "0.0", "must be > 0"),
    (Material, "mu_2", 0.3, "0.3", "must be greater than material.mu_s = 0.381863"),
    (
        Material,
        "mu_2",
        math.tan(math.radians(20.9)),
        repr(math.tan(math.radians(20.9))),
        "must be greater than material.mu_s",
    ),
    (Material, "i0", 0.0, "0.0", "must be > 0"),
    (Material, "i0", -0.279, "-0.279", "must be > 0"),
    (Material, "mu_w", 0.0, "0.0", "must be > 0"),
    (Material, "mu_w", -0.1, "-0.1", "must be > 0"),
    (Material, "phi", 0.0, "0.0", "must be > 0"),
    (Material, "phi", 1.2, "1.2", "must be ≤ 1"),
    (Material, "phi", True, "True", "must be a number"),
    (Material, "d_mm", 0.0, "0.0", "must be > 0"),
    (Material, "d_mm", -0.53, "-0.53", "must be > 0"),
    (Material, "rho_s", 0.0, "0.0", "must be > 0"),
    (Material, "rho_s", -2450, "-2450.0", "must be > 0"),
    # Channel
    (Channel, "width", 0.0, "0.0", "must be ≥ 1"),
    (Channel, "width", -57, "-57.0", "must be ≥ 1"),
    (Channel, "width", 2e7, "20000000.0", "must be ≤ 1e+07"),
    (Channel, "width", "57", "'57'", "must be a number"),
    (Channel, "wall", "rough", "'rough'", "choose one of 'coulomb', 'noslip'"),
    # Drive
    (Drive, "angle", 0.0, "0.0", "must be > 0"),
    (Drive, "angle", -5.0, "-5.0", "must be > 0"),
    (Drive, "angle", 90.0, "90.0", "must be < 90"),
    (Drive, "angle", 120, "120.0", "must be < 90"),
    (Drive, "flux", 0.0, "0.0", "must be > 0"),
    (Drive, "flux", -31.5, "-31.5", "must be > 0"),
    # Bottom
    (Bottom, "depth", 0.0, "0.0", "must be > 0"),
    (Bottom, "depth", -10, "-10.0", "must be > 0"),
    # Numerics
    (Numerics, "cells", 4.5, "4.5", "must be an integer ≥ 4"),
    (Numerics, "cells", 200.0, "200.0", "must be an integer ≥ 4"),
    (Numerics, "cells", "200", "'200'", "must be an integer ≥ 4"),
    (Numerics, "cells", True, "True", "must be an integer ≥ 4"),
    (Numerics, "cells", 3, "3", "must be an integer ≥ 4"),
    (Numerics, "cells", -100, "-100", "must be an integer ≥ 4"),
    (Numerics, "cells", None, "None", "must be an integer ≥ 4"),
    (Numerics, "regularisation", "bingham", "'bingham'", "choose one of 'sqrt', 'capped', 'papanastasiou'"),
    (Numerics, "regularisation", "SQRT", "'SQRT'", "choose one of 'sqrt'"),
    (Numerics, "eps", 0.0, "0.0", "must be > 0"),
    (Numerics, "eps", -1e-7, "-1e-07", "must be > 0"),
    (Numerics, "wall_eps", 0.0, "0.0", "must be > 0"),
    (Numerics, "wall_eps", -1e-6, "-1e-06", "must be > 0"),
    (Numerics, "method", "rk4", "'rk4'", "choose one of 'trbdf2', 'euler'"),
    (Numerics, "method", None, "None", "choose one of 'trbdf2', 'euler'"),
    (Numerics, "rtol", 0.0, "0.0", "must be > 0"),
    (Numerics, "rtol", 1.0, "1.0", "must be < 1"),
    (Numerics, "rtol", 2.0, "2.0", "must be < 1"),
    (Numerics, "atol", 0.0, "0.0", "must be > 0"),
    (Numerics, "atol", -1e-6, "-1e-06", "must be > 0"),
    (Numerics, "atol", 1.0, "1.0", "must be < 1"),
    (Numerics, "depth_factor", 1.0, "1.0", "must be > 1"),
    (Numerics, "depth_factor", 0.5, "0.5", "must be > 1"),
    (Numerics, "depth", 0.0, "0.0", "must be > 0"),
    (Numerics, "depth", -40, "-40.0", "must be > 0"),
    (Numerics, "grid", "log", "'log'", "choose one of 'graded', 'quadratic', 'uniform'"),
    (Numerics, "model", "2d", "'2d'", "choose one of 'column', 'section'"),
    (Numerics, "cells_y", 7, "7", "must be an integer ≥ 8"),
    (Numerics, "cells_y", 12.5, "12.5", "must be an integer ≥ 8"),
    (Numerics, "cells_y", True, "True", "must be an integer ≥ 8"),
    (Numerics, "cells_y", 9, "9", "must be even with half=true"),
    (Numerics, "half", "yes", "'yes'", "must be true or false"),
    # Run
    (Run, "t_end", 0.0, "0.0", "must be > 0"),
    (Run, "t_end", -1, "-1.0", "must be > 0"),
    (Run, "t_store", 0.0, "0.0", "must be > 0"),
    (Run, "t_store", -10, "-10.0", "must be > 0"),
    (Run, "steady_tol", 0.0, "0.0", "must be > 0"),
    (Run, "steady_tol", 1.0, "1.0", "must be < 1"),
    (Run, "initial", "relaxed", "'relaxed'", "choose one of 'rest', 'steady'"),
    (Run, "initial", -0.5, "-0.5", "must be ≥ 0"),
    (Run, "initial", True, "True", "must be a number"),
    (Run, "initial_angle", 0.0, "0.0", "must be > 0"),
    (Run, "initial_angle", 90.0, "90.0", "must be < 90"),
    (Run, "initial_angle", -1, "-1.0", "must be > 0"),
]


@pytest.mark.parametrize(
    "cls, name, value, shown, rule",
    INVALID,
    ids=[f"{c.__name__.lower()}.{n}={v!r}" for c, n, v, _, _ in INVALID],
)
def test_invalid_field_names_path_value_and_range(cls, name, value, shown, rule):
    path = f"{cls.__name__.lower()}.{name}"
    with pytest.raises(SceneError, match=invalid(path, shown, rule)):
        build(cls, **{name: value})


def test_invalid_table_covers_every_field():
    """Each field of every section has at least one invalid case above."""
    covered = {(c, n) for c, n, *_ in INVALID}
    for cls in (Material, Channel, Drive, Bottom, Numerics, Run):
        for f in dataclasses.fields(cls):
            assert (cls, f.name) in covered, f"no invalid case for {cls.__name__}.{f.name}"


# every real-valued field: NaN and ±inf are rejected
REAL_FIELDS = [
    (Material, "mu_s"),
    (Material, "mu_2"),
    (Material, "i0"),
    (Material, "mu_w"),
    (Material, "phi"),
    (Material, "d_mm"),
    (Material, "rho_s"),
    (Channel, "width"),
    (Drive, "angle"),
    (Drive, "flux"),
    (Bottom, "depth"),
    (Numerics, "eps"),
    (Numerics, "wall_eps"),
    (Numerics, "rtol"),
    (Numerics, "atol"),
    (Numerics, "depth_factor"),
    (Numerics, "depth"),
    (Run, "t_end"),
    (Run, "t_store"),
    (Run, "steady_tol"),
    (Run, "initial"),
    (Run, "initial_angle"),
]


# lengths whose absence means "infinitely far": +inf is the same as None there
INFINITE_IS_NONE = {(Channel, "width"), (Bottom, "depth")}
INFINITE_IS_NONE_FIELDS = {("channel", "width"), ("bottom", "depth")}


NON_FINITE = [
    (cls, name, bad, label)
    for cls, name in REAL_FIELDS
    for bad, label in ((NAN, "nan"), (INF, "inf"), (-INF, "-inf"))
    if not (bad == INF and (cls, name) in INFINITE_IS_NONE)
]  # test_infinite_length_is_none


@pytest.mark.parametrize(
    "cls, name, bad",
    [c[:3] for c in NON_FINITE],
    ids=[f"{c.__name__.lower()}.{n}-{label}" for c, n, _, label in NON_FINITE],
)
def test_non_finite_rejected(cls, name, bad):
    path = f"{cls.__name__.lower()}.{name}"
    with pytest.raises(SceneError, match=invalid(path, repr(bad), "must be finite")):
        build(cls, **{name: bad})


@pytest.mark.parametrize("key, section, fname", [("width", "channel", "width"), ("bottom", "bottom", "depth")])
@pytest.mark.parametrize("spelling", ["inf", "Inf", INF, "none"])
def test_infinite_length_is_none(key, section, fname, spelling):
    """One meaning of inf for every command: walls (or a bottom) infinitely far away are none."""
    base = Scene().with_overrides(bottom=20) if key == "width" else Scene()
    scene = base.with_overrides(**{key: spelling})
    assert getattr(getattr(scene, section), fname) is None


@pytest.mark.parametrize("bad", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
def test_non_finite_cells_rejected(bad):
    with pytest.raises(SceneError, match=invalid("numerics.cells", repr(bad), "must be an integer ≥ 4")):
        Numerics(cells=bad)


CHOICES = (
    "wall", "model", "cells_y", "half", "rheology", "fluidity_variant", "fluidity_surface", "fluidity_bottom",
    "fluidity_wall",
)  # fmt: skip
"""Flat names that take no real number (a word, a whole number, a switch)."""

NON_FINITE_TEXT = [
    (key, text)
    for key in sorted(k for k in OVERRIDES if k not in ("cells", "regularisation", "method", "grid", *CHOICES))
    for text in ("nan", "inf", "-inf", "NaN")
    if not (text == "inf" and OVERRIDES[key] in INFINITE_IS_NONE_FIELDS)
]


@pytest.mark.parametrize("key, text", NON_FINITE_TEXT, ids=[f"{k}-{t}" for k, t in NON_FINITE_TEXT])
def test_non_finite_rejected_through_overrides(key, text):
    """The same check from a command-line string, with the section path in the message."""
    section, fname = OVERRIDES[key]
    with pytest.raises(
        SceneError, match=re.escape(f"{section}.{fname} = ") + r"-?(nan|inf) is invalid: must be finite"
    ):
        Scene().with_overrides(**{key: text})


# edge values that are valid: the checks must not be stricter than the documented ranges
VALID_EDGES = [
    (Material, "phi", 1.0),
    (Material, "mu_2", 0.3819),
    (Channel, "width", None),
    (Channel, "width", 1.0),
    (Channel, "width", 1e7),
    (Drive, "angle", 89.9),
    (Drive, "angle", 0.1),
    (Drive, "flux", 1e-9),
    (Bottom, "depth", None),
    (Bottom, "depth", 0.5),
    (Numerics, "cells", 4),
    (Numerics, "depth_factor", 1.0001),
    (Numerics, "rtol", 0.999),
    (Numerics, "wall_eps", None),
    (Numerics, "regularisation", "papanastasiou"),
    (Numerics, "regularisation", "capped"),
    (Numerics, "method", "euler"),
    (Numerics, "grid", "uniform"),
    (Run, "initial", 0),
    (Run, "initial", 2.5),
    (Run, "initial", "steady"),
    (Run, "t_store", 5.0),
    (Run, "initial_angle", 30),
]


@pytest.mark.parametrize(
    "cls, name, value", VALID_EDGES, ids=[f"{c.__name__.lower()}.{n}={v!r}" for c, n, v in VALID_EDGES]
)
def test_valid_edge_values_accepted(cls, name, value):
    section = build(cls, **{name: value})
    got = getattr(section, name)
    assert got == value
    if isinstance(value, (int, float)) and not isinstance(value, bool) and name != "cells":
        assert isinstance(got, float)  # numbers are stored as floats
    if name == "cells":
        assert type(got) is int


@pytest.mark.parametrize(
    "kwargs", [{"angle": None, "flux": None}, {"angle": 25.0, "flux": 31.5}], ids=["neither", "both"]
)
def test_drive_needs_exactly_one_of_angle_and_flux(kwargs):
    with pytest.raises(SceneError, match=r"drive = .* is invalid: set exactly one of drive\.angle .* and drive\.flux"):
        Drive(**kwargs)


def test_initial_none_message_names_all_valid_choices():
    with pytest.raises(SceneError, match=r"run\.initial = None is invalid: .*'rest'"):
        Run(initial=None)


@pytest.mark.parametrize("key, value", [("width", np.int64(19)), ("cells", np.int64(100))])
def test_numpy_integers_accepted(key, value):
    scene = Scene().with_overrides(**{key: value})
    section, fname = OVERRIDES[key]
    assert getattr(getattr(scene, section), fname) == int(value)


# ------------------------------------------------------------------- cross checks
def test_no_side_walls_without_bottom_names_bottom_depth():
    with pytest.raises(SceneError, match=r"bottom\.depth = None is invalid: .*side walls.*bottom"):
        Scene(channel=Channel(width=None))
    with pytest.raises(SceneError, match=r"bottom\.depth = None is invalid"):
        Scene().with_overrides(width="none")


def test_no_side_walls_with_bottom_is_valid():
    scene = Scene(channel=Channel(width=None), bottom=Bottom(depth=20.0))
    assert scene.width is None and scene.bottom.depth == 20.0


@pytest.mark.parametrize(
    "part, cls",
    [
        ("material", Material),
        ("channel", Channel),
        ("drive", Drive),
        ("bottom", Bottom),
        ("numerics", Numerics),
        ("run", Run),
    ],
)
def test_scene_sections_must_have_their_type(part, cls):
    with pytest.raises(SceneError, match=invalid(part, "'glass'", f"must be a heaptransient.{cls.__name__}")):
        Scene(**{part: "glass"})


def test_frozen_dataclasses_cannot_be_mutated():
    scene = Scene()
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.name = "other"
    for part, fname in [
        ("material", "mu_s"),
        ("channel", "width"),
        ("drive", "flux"),
        ("bottom", "depth"),
        ("numerics", "cells"),
        ("run", "t_end"),
    ]:
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(getattr(scene, part), fname, 1)
    assert scene == Scene()


# -------------------------------------------------------------------- material
def test_glass_beads_are_the_papers():
    m = Material.glass_beads()
    assert m.mu_s == pytest.approx(math.tan(math.radians(20.9)), rel=1e-14)
    assert m.mu_2 == pytest.approx(math.tan(math.radians(32.76)), rel=1e-14)
    assert m.i0 == 0.279
    assert m.mu_w == pytest.approx(math.tan(math.radians(10.4)), rel=1e-14)
    assert m.phi == 0.6
    assert m.d_mm == 0.53
    assert m.rho_s == 2450.0
    assert m.theta_s_deg == pytest.approx(20.9, abs=1e-12)
    assert m.theta_2_deg == pytest.approx(32.76, abs=1e-12)
    assert m == Material()


# ------------------------------------------------------------------- overrides
# flat name -> a valid value different from the default
OVERRIDE_VALUES = {
    "mu_s": 0.4,
    "mu_2": 0.7,
    "i0": 0.3,
    "mu_w": 0.2,
    "phi": 0.55,
    "d_mm": 1.0,
    "rho_s": 2500.0,
    "width": 19.0,
    "angle": 25.0,
    "flux": 2.0,
    "bottom": 20.0,
    "cells": 64,
    "regularisation": "capped",
    "eps": 1e-6,
    "wall_eps": 1e-5,
    "method": "euler",
    "rtol": 1e-3,
    "atol": 1e-5,
    "depth_factor": 1.5,
    "grid_depth": 50.0,
    "grid": "uniform",
    "t_end": 100.0,
    "t_store": 10.0,
    "steady_tol": 1e-6,
    "initial": "steady",
    "initial_angle": 30.0,
    "wall": "noslip",
    "model": "section",
    "cells_y": 16,
    "half": False,
    "rheology": "nonlocal",
    "nonlocal_a": 0.3,
    "t0": 2.0,
    "fluidity_variant": "saturating",
    "fluidity_surface": "dirichlet",
    "fluidity_bottom": "neumann",
    "fluidity_wall": "dirichlet",
    "fluidity_seed": 1e-2,
    "fluidity_floor": 1e-10,
}
CONTEXT = {"wall": {"model": "section"}}
"""The scene a flat name is set on where the default scene cannot take it alone (no-slip walls need the section)."""


def test_override_table_covers_every_flat_name():
    assert set(OVERRIDE_VALUES) == set(OVERRIDES)


def _flat(scene):
    return {(s, f): v for s, sec in scene.to_dict().items() if isinstance(sec, dict) for f, v in sec.items()}


@pytest.mark.parametrize("as_text", [False, True], ids=["value", "string"])
@pytest.mark.parametrize("key", sorted(OVERRIDE_VALUES))
def test_override_sets_exactly_its_field(key, as_text):
    value = OVERRIDE_VALUES[key]
    raw = str(value) if as_text else value
    base = Scene().with_overrides(**CONTEXT.get(key, {}))
    scene = base.with_overrides(**{key: raw})
    section, fname = OVERRIDES[key]
    got = getattr(getattr(scene, section), fname)
    assert got == value and type(got) is type(value)
    changed = {k for k, v in _flat(scene).items() if v != _flat(base)[k]}
    expected = {(section, fname)}
    if key == "angle":
        expected.add(("drive", "flux"))  # setting the angle clears the flux
    assert changed == expected
    assert base == Scene().with_overrides(**CONTEXT.get(key, {}))  # the original is untouched


@pytest.mark.parametrize("text, expected", [("19", 19.0), (" 19 ", 19.0), ("1.9e1", 19.0), ("142", 142.0)])
def test_string_numbers_are_parsed(text, expected):
    width = Scene().with_overrides(width=text).channel.width
    assert width == expected and isinstance(width, float)


@pytest.mark.parametrize(
    "key, text",
    [("bottom", "none"), ("wall_eps", "None"), ("grid_depth", "null"), ("t_store", "off"), ("initial_angle", "NONE")],
)
def test_none_words_give_none(key, text):
    base = Scene().with_overrides(**{key: OVERRIDE_VALUES[key]})
    section, fname = OVERRIDES[key]
    assert getattr(getattr(base.with_overrides(**{key: text}), section), fname) is None


def test_width_none_with_bottom_is_wall_free():
    scene = Scene().with_overrides(width="none", bottom="20", angle="24")
    assert scene.channel.width is None and scene.bottom.depth == 20.0 and scene.drive.angle == 24.0


@pytest.mark.parametrize("text, expected", [("400", 400), ("4", 4), ("1e3", 1000), ("64.0", 64)])
def test_cells_string_becomes_int(text, expected):
    cells = Scene().with_overrides(cells=text).numerics.cells
    assert cells == expected and type(cells) is int


@pytest.mark.parametrize(
    "text, rule",
    [
        ("4.5", "must be an integer"),
        ("abc", "must be a number"),
        ("", "must be a number"),
        ("nan", "must be an integer"),
        ("inf", "must be an integer"),
    ],
)
def test_cells_string_errors(text, rule):
    with pytest.raises(SceneError, match=invalid("cells", repr(text), rule)):
        Scene().with_overrides(cells=text)


def test_cells_string_below_minimum_names_numerics_cells():
    with pytest.raises(SceneError, match=invalid("numerics.cells", "3", "must be an integer ≥ 4")):
        Scene().with_overrides(cells="3")


@pytest.mark.parametrize("key", ["width", "mu_s", "t_end", "bottom"])
def test_non_numeric_string_for_number(key):
    with pytest.raises(SceneError, match=invalid(key, "'wide'", "must be a number")):
        Scene().with_overrides(**{key: "wide"})


@pytest.mark.parametrize("text, expected", [("rest", "rest"), ("steady", "steady"), ("0.5", 0.5), ("0", 0.0)])
def test_initial_accepts_word_or_number(text, expected):
    initial = Scene().with_overrides(initial=text).run.initial
    assert initial == expected and type(initial) is type(expected)


def test_string_choice_passes_through_and_is_checked():
    assert Scene().with_overrides(method="euler").numerics.method == "euler"
    with pytest.raises(SceneError, match=invalid("numerics.method", "'rk4'", "choose one of")):
        Scene().with_overrides(method="rk4")


def test_angle_clears_flux_and_flux_clears_angle():
    by_angle = Scene().with_overrides(angle="25")
    assert by_angle.drive == Drive(angle=25.0, flux=None)
    by_flux = by_angle.with_overrides(flux="1")
    assert by_flux.drive == Drive(angle=None, flux=1.0)


def test_angle_and_flux_together_is_an_error():
    with pytest.raises(SceneError, match=r"set exactly one of drive\.angle .* and drive\.flux"):
        Scene().with_overrides(angle=25, flux=1)


def test_name_override():
    scene = Scene().with_overrides(name="narrow", width=19)
    assert scene.name == "narrow" and scene.width == 19.0
    assert Scene(name="kept").with_overrides(width=19).name == "kept"


def test_no_overrides_is_an_equal_copy():
    assert Scene().with_overrides() == Scene()


def test_unknown_key_suggests_and_lists_valid_names():
    with pytest.raises(SceneError, match=r"unknown scene field 'widht'\. Did you mean 'width'\?") as info:
        Scene().with_overrides(widht=19)
    message = str(info.value)
    for name in [*OVERRIDES, *DIMENSIONAL]:
        assert re.search(rf"\b{re.escape(name)}\b", message), name


@pytest.mark.parametrize(
    "typo, suggestion", [("widht", "width"), ("anlge", "angle"), ("cels", "cells"), ("mu2", "mu_2"), ("t_ned", "t_end")]
)
def test_unknown_key_close_match(typo, suggestion):
    with pytest.raises(SceneError, match=re.escape(f"Did you mean {suggestion!r}?")):
        Scene().with_overrides(**{typo: 1})


def test_unknown_key_without_close_match_has_no_suggestion():
    with pytest.raises(SceneError, match=r"unknown scene field 'zzzzzz'\. Valid names: ") as info:
        Scene().with_overrides(zzzzzz=1)
    assert "Did you mean" not in str(info.value)


# ---------------------------------------------------------- dimensional inputs
def test_width_cm_converts_with_grain_diameter():
    # W* = W_cm * 10 / d_mm
    assert Scene().with_overrides(width_cm=1.0).width == pytest.approx(10.0 / 0.53, rel=1e-14)
    assert Scene().with_overrides(width_cm="3.021").width == pytest.approx(57.0, rel=1e-14)
    # the scene's own d_mm, also when set in the same call
    assert Scene().with_overrides(d_mm=1.0, width_cm="2").width == pytest.approx(20.0, rel=1e-14)
    assert Scene().with_overrides(d_mm=2.0).with_overrides(width_cm=1).width == pytest.approx(5.0, rel=1e-14)


def test_flux_m2s_converts_with_grain_diameter():
    # Q* = Q / (d sqrt(g d)), d = 0.53 mm: d sqrt(g d) = 0.53e-3 * sqrt(9.81 * 0.53e-3) = 3.8216e-5 m²/s
    d = 0.53e-3
    scale = d * math.sqrt(G * d)
    assert scale == pytest.approx(3.82163e-5, rel=1e-5)
    scene = Scene().with_overrides(flux_m2s="1e-3")
    assert scene.drive.flux == pytest.approx(1e-3 / scale, rel=1e-13)
    assert scene.drive.angle is None
    d1 = 1e-3
    assert Scene().with_overrides(d_mm=1.0, flux_m2s=1e-3).drive.flux == pytest.approx(
        1e-3 / (d1 * math.sqrt(G * d1)), rel=1e-13
    )


def test_flux_m2s_clears_angle():
    scene = Scene().with_overrides(angle=25).with_overrides(flux_m2s=1e-4)
    assert scene.drive.angle is None and scene.drive.flux > 0


def test_mass_flow_converts_with_width_density_and_solid_fraction():
    # Q = m_dot / (W rho_s phi), W = 57 d = 3.021 cm; Q* = Q / (d sqrt(g d))
    d = 0.53e-3
    m_dot = 0.05
    q_si = m_dot / (57 * d * 2450.0 * 0.6)
    expected = q_si / (d * math.sqrt(G * d))
    assert expected == pytest.approx(29.4614, rel=1e-5)
    assert Scene().with_overrides(mass_flow=m_dot).drive.flux == pytest.approx(expected, rel=1e-13)
    # with a width in cm, another density and solid fraction set in the same call
    q_si = m_dot / (2e-2 * 2500.0 * 0.5)
    expected = q_si / (d * math.sqrt(G * d))
    scene = Scene().with_overrides(width_cm=2, rho_s=2500, phi=0.5, mass_flow=str(m_dot))
    assert scene.drive.flux == pytest.approx(expected, rel=1e-13)
    # with a dimensionless width
    q_si = m_dot / (19 * d * 2450.0 * 0.6)
    assert Scene().with_overrides(width=19, mass_flow=m_dot).drive.flux == pytest.approx(
        q_si / (d * math.sqrt(G * d)), rel=1e-13
    )


def test_mass_flow_round_trips_the_steady_dimensional_output():
    """The steady state's mass flow for Q* = 31.5 fed back as mass_flow gives Q* = 31.5."""
    scene = Scene()
    m_dot = scene.steady().to_dict(scene.material)["dimensional"]["mass_flow_kg_per_s"]
    assert Scene().with_overrides(mass_flow=m_dot).drive.flux == pytest.approx(31.5, rel=1e-13)


def test_mass_flow_needs_a_width():
    with pytest.raises(SceneError, match=r"mass_flow needs a channel width"):
        Scene().with_overrides(width=None, bottom=20, mass_flow=0.05)


@pytest.mark.parametrize(
    "key, value, shown, rule",
    [
        ("width_cm", -1, "-1.0", "must be > 0"),
        ("width_cm", 0, "0.0", "must be > 0"),
        ("width_cm", "nan", "nan", "must be finite"),
        ("flux_m2s", 0, "0.0", "must be > 0"),
        ("flux_m2s", "-1e-3", "-0.001", "must be > 0"),
        ("mass_flow", -0.05, "-0.05", "must be > 0"),
        ("mass_flow", "inf", "inf", "must be finite"),
    ],
)
def test_dimensional_inputs_validated(key, value, shown, rule):
    with pytest.raises(SceneError, match=invalid(key, shown, rule)):
        Scene().with_overrides(**{key: value})


@pytest.mark.parametrize("key", sorted(DIMENSIONAL))
def test_dimensional_input_non_numeric_string(key):
    with pytest.raises(SceneError, match=invalid(key, "'abc'", "must be a number")):
        Scene().with_overrides(**{key: "abc"})


def test_mass_flow_with_zero_width_names_channel_width():
    with pytest.raises(SceneError, match=r"channel\.width = 0\.0 is invalid"):
        Scene().with_overrides(width=0, mass_flow=0.05)


@pytest.mark.parametrize(
    "overrides",
    [
        {"width": 19, "width_cm": 2},
        {"flux": 1, "flux_m2s": 1e-4},
        {"flux_m2s": 1e-4, "mass_flow": 0.05},
    ],
    ids=["width+width_cm", "flux+flux_m2s", "flux_m2s+mass_flow"],
)
def test_conflicting_dimensional_and_dimensionless_inputs(overrides):
    with pytest.raises(SceneError):
        Scene().with_overrides(**overrides)


# ------------------------------------------------------------------- scenarios
def test_load_scene_default():
    scene = load_scene(None)
    assert scene == DEFAULT_SCENE
    assert scene.name == "default"
    assert scene.width == 57.0 and scene.drive.flux == 31.5 and scene.drive.angle is None
    assert scene.steady().theta_deg == pytest.approx(25.0, abs=0.01)


def test_load_scene_first_positional_override():
    scene = load_scene("width=19", ["flux=1"])
    assert scene.width == 19.0 and scene.drive.flux == 1.0
    assert scene.numerics == DEFAULT_SCENE.numerics
    assert load_scene("width=19").width == 19.0


def test_load_scene_repeated_override_is_an_error():
    """``run width=19 width=57`` used to keep the last value silently."""
    with pytest.raises(SceneError, match=re.escape("override 'width' given twice (width=19 and width=57)")):
        load_scene("width=19", ["width=57"])


@pytest.mark.parametrize("items, bad", [(["width"], "width"), (["width=19", "flux"], "flux"), (["=19"], "=19")])
def test_parse_overrides_rejects_missing_equals(items, bad):
    with pytest.raises(SceneError, match=re.escape(f"override {bad!r} is not of the form key=value")):
        parse_overrides(items)


def test_parse_overrides_keeps_strings():
    assert parse_overrides(["width=19", " flux =1", "initial=steady", "bottom="]) == {
        "width": "19",
        "flux": "1",
        "initial": "steady",
        "bottom": "",
    }


def test_missing_scenario_is_a_scene_error(tmp_path):
    missing = tmp_path / "no_such_scenario.py"
    with pytest.raises(SceneError, match=r"scenario .*no_such_scenario\.py.* not found"):
        load_scene(str(missing))
    with pytest.raises(SceneError, match=r"scenario 'no_such_scenario_xyz' not found"):
        load_scene("no_such_scenario_xyz", ["width=19"])


def test_scenario_file_is_loaded_with_overrides(tmp_path):
    path = tmp_path / "narrow.py"
    path.write_text(
        '"""A narrow channel."""\n'
        "from heaptransient import Scene\n"
        "SCENE = Scene(name='narrow').with_overrides(width=19, flux=1)\n"
    )
    scene = load_scene(str(path), ["cells=64"])
    assert scene.name == "narrow" and scene.width == 19.0 and scene.numerics.cells == 64


def test_scenario_file_without_scene_is_an_error(tmp_path):
    path = tmp_path / "empty.py"
    path.write_text('"""Nothing here."""\n')
    with pytest.raises(SceneError, match=r"defines no SCENE"):
        load_scene(str(path))


def test_from_dict_reads_a_run_directorys_scene_json_with_its_format_version():
    """scene.json carries the run-file format_version beside the sections: the scene itself is unchanged."""
    scene = Scene(channel=Channel(width=19.0))
    data = scene.to_dict()
    assert Scene.from_dict({**data, "format_version": 1}) == Scene.from_dict(data) == scene


def test_a_resumed_run_stores_its_resume_time_only_if_it_is_a_stored_time_not_yet_stored():
    run = Scene().with_overrides(t_end=5e-5, t_store=1e-5).run
    later = [3e-5, 4e-5, 5e-5]
    assert list(run.times_still_to_store(2e-5, last_stored=2e-5)) == pytest.approx(later)
    # stopped on the 2e-5 boundary before its trackers stored it: 2e-5 is still to store
    assert list(run.times_still_to_store(2e-5, last_stored=1e-5)) == pytest.approx([2e-5, *later])
    assert list(run.times_still_to_store(2.5e-5, last_stored=2e-5)) == pytest.approx(later)  # between stored times
    assert list(run.times_still_to_store(5e-5, last_stored=4e-5)) == pytest.approx([5e-5])  # the end itself
