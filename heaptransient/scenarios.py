"""Finding and loading scenario scripts, and the helpers the scripts import.

The finding and loading (:func:`find_scenario`, :func:`load_module`,
:func:`load_scene`, :func:`list_scenarios`, :func:`parse_overrides`) live in
:mod:`heaptransient.scenario_lookup` and are re-exported here; the helpers of the
scripts (:func:`plot_result`, :func:`plot_panel`, :func:`script`) are defined here.

What a scenario is and where ``heaptransient run NAME`` looks for it: the docstring of
:mod:`heaptransient.scenario_lookup`. A scenario's ``plot(results, out_dir)`` draws its
own figure: ``heaptransient run NAME --all`` calls it with the Results of all its
``SCENES`` (:func:`plot_panel`), unless it draws one run only (:func:`plot_result`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

# the lookup lives in heaptransient.scenario_lookup (the CLI imports it there; this module imports the CLI)
from .scenario_lookup import (  # noqa: F401
    DEFAULT_SCENE,
    PACKAGED_SCENARIOS,
    SCENARIO_DIRS,
    _scenario_dirs,
    find_scenario,
    installed_scenario_dir,
    list_scenarios,
    load_module,
    load_scene,
    parse_overrides,
)

if TYPE_CHECKING:
    from heaptransient.run.result import Result as AnyResult  # one Result for fixed and fed runs


# ------------------------------------------------ pieces shared by the scripts
SECTION_EPS_HAT = 2e-3
"""The section scenarios' γ̇ε relative to the column's mean shear rate V_col/h_col at their (W*, Q*)."""


def surface_across(result: Any) -> tuple[Any, Any]:
    """(y/W, V*_surf) over the whole channel of a section Result (the half channel mirrored)."""
    import numpy as np

    row = result.summary()["across"]
    y, v = np.asarray(row["y"]) / result.scene.width, np.asarray(row["v_surf"])
    if result.pde.grid.symmetric:
        y, v = np.concatenate([y, 1.0 - y[::-1]]), np.concatenate([v, v[::-1]])
    return y, v


def section_scene(name: str, width: float, flux: float, cells_y: int = 24) -> Any:
    """The section scene of the scenario scripts at (W*, Q*): a coarse grid (48 cells in depth, ``cells_y``
    across, the grid 2.5 closed-form depths deep) and γ̇ε = :data:`SECTION_EPS_HAT` · V_col/h_col, the
    scaling of ``benchmarks/section_validation.py`` (its limit ε̂ → 0 is the converged section)."""
    from heaptransient.config.scene import Scene

    column = Scene().with_overrides(width=width, flux=flux).steady()
    eps = float(f"{SECTION_EPS_HAT * column.v_surf / column.h:.3g}")
    return Scene(name=name).with_overrides(
        model="section", width=width, flux=flux, cells=48, cells_y=cells_y, depth_factor=2.5, eps=eps
    )


def plot_result(result: AnyResult, out_dir: str | Path) -> list[Path]:
    """profile.png, timeseries.png, kymograph.png of one Result into ``out_dir`` (a scenario's ``plot``).

    A fed run's time series add θ(t) and H(t). It draws one run only (``single_run``):
    ``heaptransient run SCENARIO --all`` draws no comparison figure with it.
    """
    from heaptransient.output.rundata import RunData
    from heaptransient.viz.plotting import plot_run

    return plot_run(RunData.from_result(result), out_dir)


plot_result.single_run = True  # type: ignore[attr-defined]


def plot_panel(
    results: AnyResult | list[AnyResult] | tuple[AnyResult, ...],
    out_dir: str | Path,
    figure: Callable[[list[Any], Path], Any],
    filename: str,
) -> list[Any]:
    """The paper panel ``figure`` (from :mod:`heaptransient.figures`) of several Results, or one Result's plots."""
    from heaptransient import figures

    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [figure([figures.row_from_result(r) for r in results], out_dir / filename)]


def script(path: str | Path, argv: Sequence[str] | None = None) -> int:
    """``python scenarios/NAME.py key=value …`` does what ``heaptransient run NAME key=value …`` does."""
    import sys

    from heaptransient import cli

    return cli.main(["run", str(path), *(sys.argv[1:] if argv is None else argv)])
