"""Make the figures of docs/theory.md from the closed-form steady state.

    python3 docs/figures/make_theory_figures.py

writes, next to this file,

* ``mu_of_I.png``: the friction law μ(I) of the glass beads (paper fig. 8);
* ``profiles_q31.5.png``: steady velocity profiles V*(z*) at Q* = 31.5 for
  W* = 19, 57 and 283 (paper fig. 10).

Runs in about a second; needs only matplotlib (Agg backend) and heaptransient.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from heaptransient.config.scene import Material  # noqa: E402
from heaptransient.theory import (
    rheology,  # noqa: E402
    steady,
)

HERE = Path(__file__).resolve().parent
DPI = 100
MATERIAL = Material()


def plot_mu_of_i(path):
    """μ(I) = μs + (μ2 − μs)/(I0/I + 1) with its two limits and I = I0 marked."""
    m = MATERIAL
    inertial = np.geomspace(1e-3, 1e2, 400)
    mu = rheology.friction(inertial, m.mu_s, m.mu_2, m.i0)
    fig, ax = plt.subplots(figsize=(5.0, 3.4))
    ax.semilogx(inertial, mu, "k-", lw=1.8, label=r"$\mu(I)$")
    ax.axhline(m.mu_s, color="0.45", ls="--", lw=1.0, label=rf"$\mu_s = \tan {m.theta_s_deg:.1f}^\circ$")
    ax.axhline(m.mu_2, color="0.45", ls=":", lw=1.2, label=rf"$\mu_2 = \tan {m.theta_2_deg:.2f}^\circ$")
    ax.plot([m.i0], [0.5 * (m.mu_s + m.mu_2)], "ko", ms=4, label=rf"$I = I_0 = {m.i0}$")
    ax.set_xlabel(r"inertial number $I = |\dot\gamma|\, d / \sqrt{P/\rho_s}$")
    ax.set_ylabel(r"friction coefficient $\mu = |\tau|/P$")
    ax.set_ylim(0.35, 0.67)
    ax.legend(loc="lower right", frameon=False, fontsize=9)
    ax.set_title(r"The $\mu(I)$ law of the glass beads (paper fig. 8)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_profiles(path, q=31.5, widths=(19.0, 57.0, 283.0)):
    """V*(z*) at a fixed flux for several widths, depth downward, as in the paper."""
    styles = {19.0: "--", 57.0: ":", 283.0: "-"}
    fig, ax = plt.subplots(figsize=(4.4, 3.8))
    deepest = 0.0
    for width in widths:
        state = steady.steady_state(MATERIAL, width, q=q)
        z = np.linspace(0.0, 1.15 * state.h, 300)
        v = steady.velocity_profile(z, state.tan_theta, width, MATERIAL)
        ax.plot(
            v,
            z,
            "k",
            ls=styles.get(width, "-"),
            lw=1.6,
            label=rf"$W^* = {width:g}$: $\theta = {state.theta_deg:.2f}^\circ$, $h^* = {state.h:.1f}$",
        )
        deepest = max(deepest, 1.15 * state.h)
    ax.set_ylim(deepest, 0.0)
    ax.set_xlim(left=0.0)
    ax.set_xlabel(r"velocity $V^* = V/\sqrt{gd}$")
    ax.set_ylabel(r"depth $z^* = z/d$")
    ax.legend(loc="lower right", frameon=False, fontsize=8.5)
    ax.set_title(rf"Steady profiles at $Q^* = {q:g}$ (paper fig. 10)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def main():
    plot_mu_of_i(HERE / "mu_of_I.png")
    plot_profiles(HERE / "profiles_q31.5.png")


if __name__ == "__main__":
    main()
