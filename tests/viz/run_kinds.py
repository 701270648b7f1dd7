"""The kinds of run the plots must draw: steady, arrested, accelerating, fed, on an incline without side walls,
non-local (``rheology=nonlocal``), all small and quick, and interrupted."""

from __future__ import annotations

from heaptransient import Scene
from heaptransient.scenario_lookup import load_scene

KINDS = {
    "steady": Scene(name="steady").with_overrides(width=19, flux=1, cells=40),
    "arrested": load_scene("arrest_below_theta_s", ["cells=40"]),
    "accelerating": load_scene("acceleration_above_theta_2", ["cells=40"]),
    "fed": Scene(name="fed").with_overrides(
        width=57, feed=20, feed_to=31.5, feed_time=500, length=1000, initial="steady", cells=40, t_end=3000
    ),
    "no_walls": Scene(name="no_walls").with_overrides(width="inf", bottom=20, angle=25, cells=40),
    "nonlocal": Scene(name="nonlocal").with_overrides(rheology="nonlocal", width=19, angle=24, cells=40),
}
RUN_KINDS = (*KINDS, "interrupted")
