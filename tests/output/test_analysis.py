"""The analysis API: ``load_run(run_dir).to_xarray()`` and ``.to_dataframe()``, and the README's example.

Truths: the run's in-memory Result (times, depths, profiles, diagnostics) and the time
scale √(d/g) computed here.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from heaptransient import Scene
from heaptransient.output import load_run
from heaptransient.rundirs import run_to_directory

README = Path(__file__).resolve().parents[2] / "README.md"
SCENE = Scene(name="analysis").with_overrides(width=19, flux=1, cells=60)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return run_to_directory(SCENE, tmp_path_factory.mktemp("analysis") / "run", plots=False)


def test_to_xarray_holds_states_and_diagnostics_on_one_time_axis(run):
    result, run_dir = run
    ds = load_run(run_dir).to_xarray()
    assert isinstance(ds, xr.Dataset)
    np.testing.assert_array_equal(ds.t, result.times)
    np.testing.assert_array_equal(ds.z, result.z)
    np.testing.assert_array_equal(ds.u.transpose("t", "z"), result.u)
    for name in ("v_surf", "q", "h", "kinetic_energy"):
        assert ds[name].dims == ("t",)
        np.testing.assert_array_equal(ds[name], result.diagnostics[name])
    # real coordinates: selecting by time and depth gives the stored values
    i = len(result.times) // 2
    assert float(ds.u.sel(t=result.times[i], z=result.z[3])) == result.u[i, 3]
    np.testing.assert_allclose(ds.t_s, result.times * math.sqrt(0.53e-3 / 9.81), rtol=1e-12)


def test_to_dataframe_is_the_diagnostics_one_row_per_stored_time(run):
    result, run_dir = run
    frame = load_run(run_dir).to_dataframe()
    assert frame.index.name == "t"
    np.testing.assert_array_equal(frame.index, result.times)
    for name in ("v_surf", "q", "h", "residual"):
        np.testing.assert_array_equal(frame[name], result.diagnostics[name])
    np.testing.assert_allclose(frame["t_s"], result.times * math.sqrt(0.53e-3 / 9.81), rtol=1e-12)


def _readme_example() -> str:
    text = README.read_text(encoding="utf-8")
    match = re.search(r"<!-- analysis example -->\s*```python\n(.*?)```", text, re.S)
    assert match, "README.md has no analysis example after <!-- analysis example -->"
    return match.group(1)


def test_the_readme_example_plots_v_surf_of_a_stored_run(run, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    result, run_dir = run
    code = _readme_example()
    assert len([line for line in code.splitlines() if line.strip()]) <= 5
    placeholder = re.search(r'load_run\("([^"]+)"\)', code).group(1)
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code.replace(placeholder, str(run_dir)), "README.md", "exec"), namespace)  # noqa: S102
    assert (tmp_path / "v_surf.png").stat().st_size > 0
    (line,) = namespace["ax"].get_lines()
    np.testing.assert_array_equal(line.get_xdata(), result.times)
    np.testing.assert_array_equal(line.get_ydata(), result.diagnostics["v_surf"])
    import matplotlib.pyplot as plt

    plt.close("all")
