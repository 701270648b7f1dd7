"""The steady theory's own protocols: it names no class of the scene, and any object with the attributes will do."""

from __future__ import annotations

import ast
import math
from pathlib import Path
from types import SimpleNamespace

import pytest

import heaptransient.theory
from heaptransient import Scene
from heaptransient.config.scene import Feed
from heaptransient.theory import fed_steady, steady
from heaptransient.theory.feed import FeedSchedule

THEORY = Path(heaptransient.theory.__file__).parent


def _imported_modules(path: Path) -> set[str]:
    """Every module an import statement of ``path`` names, anywhere (``if TYPE_CHECKING:`` and functions too)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("path", sorted(THEORY.glob("*.py")), ids=lambda p: p.name)
def test_the_theory_names_nothing_above_it_not_even_for_types(path):
    above = ("heaptransient.config", "heaptransient.column", "heaptransient.solvers", "heaptransient.run")
    assert not {m for m in _imported_modules(path) if m.startswith(above)}


def _stand_in(material):
    """A plain object with the material's attributes (no heaptransient class)."""
    return SimpleNamespace(**{k: getattr(material, k) for k in ("mu_s", "mu_2", "i0", "mu_w", "phi", "d_mm", "rho_s")})


def test_a_stand_in_material_gives_the_scene_materials_steady_state():
    material = Scene().material
    ours = steady.steady_state(material, 57.0, q=31.5)
    theirs = steady.steady_state(_stand_in(material), 57.0, q=31.5)
    assert ours == theirs and ours.regime == "pile"
    # the stand-in is really read: another wall friction moves the angle
    other = SimpleNamespace(**{**vars(_stand_in(material)), "mu_w": 1.1 * material.mu_w})
    assert steady.steady_state(other, 57.0, q=31.5).tan_theta > ours.tan_theta


def test_a_stand_in_scene_and_feed_give_the_fed_steady_state():
    scene = Scene().with_overrides(feed=31.5, feed_to=16.0, feed_time=100.0)
    feed = scene.feed
    plain_feed = SimpleNamespace(
        **{k: getattr(feed, k) for k in ("flux", "kind", "flux_to", "time", "duration", "times", "values", "incline")}
    )
    plain = SimpleNamespace(feed=plain_feed, width=scene.width, material=_stand_in(scene.material))
    assert fed_steady.fed_steady_state(plain) == fed_steady.fed_steady_state(scene) == scene.steady()
    assert FeedSchedule.from_feed(plain_feed).final == 16.0
    assert math.isclose(scene.steady().q, 16.0)


def test_fed_steady_state_refuses_a_scene_without_a_feed():
    with pytest.raises(ValueError, match="no feed"):
        fed_steady.fed_steady_state(Scene())


def test_the_scene_feed_is_what_the_protocol_describes():
    feed = Feed(flux=2.0, flux_to=3.0, time=1.0, duration=2.0)
    assert FeedSchedule.from_feed(feed).value(2.0) == pytest.approx(2.5)  # halfway up the ramp
