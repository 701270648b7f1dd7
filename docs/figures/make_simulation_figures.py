"""Make the simulated figures of docs/figures.md (the paper's figs. 8, 10–16, numbered as in its LaTeX source).

    python3 docs/figures/make_simulation_figures.py     # same as: heaptransient figures

runs the 43 transient simulations of :mod:`heaptransient.figures` in parallel
(local processes; pass a Dask scheduler address as the first argument to use a
cluster), checks every point of figs. 11–14 against the closed form to 1e-3,
and writes the PNGs next to this file. About 20 s on 2 cores.
"""

import sys
from pathlib import Path

from heaptransient.figures import make_figures

if __name__ == "__main__":
    # this script regenerates the committed figures in place: replacing them is its purpose
    report = make_figures(
        Path(__file__).resolve().parent, scheduler=sys.argv[1] if len(sys.argv) > 1 else None, overwrite=True
    )
    print(f"{report['runs']} runs in {report['seconds']:.1f} s; largest deviations: {report['max_deviation']}")
