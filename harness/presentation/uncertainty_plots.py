"""The uncertainty verb's figure: probability of instability beside the boundaries."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from harness.analysis import uncertainty as unc
from harness.analysis.boundary import critical_force
from harness.paper import table3_boundary
from harness.presentation import figures


def plot_probability_map(res: unc.MonteCarloResult, path) -> Path:
    """P(unstable) per cell with the P = 0.5 contour, the spread of the sampled critical
    forces, the deterministic boundary of the base parameters and the paper's Table 3
    boundary (midpoints between its last stable and first unstable column)."""
    plt = figures.pyplot()
    title = (f"Probability of instability, {res.samples.n} samples of the Stribeck fit "
             f"(seed {res.samples.seed})")
    # fixed layout: the km/h scale's label and the colour bar each have their own room
    fig, ax, cax = figures.heatmap_axes(8.0, 5.5, title, fontsize=10, colorbar_room=0.85)
    F, V = res.forces, res.speeds
    if len(F) > 1 and len(V) > 1:
        mesh = ax.pcolormesh(F, V, res.probability, shading="nearest", cmap="RdYlBu_r",
                             vmin=0, vmax=1)
        ax.contour(F, V, res.probability, levels=[0.5], colors="k", linewidths=1.5)
        ax.plot([], [], "k-", lw=1.5, label="P = 0.5 contour (grid)")
    else:
        mesh = ax.scatter(np.repeat(F[None, :], len(V), 0).ravel(),
                          np.repeat(V[:, None], len(F), 1).ravel(), c=res.probability.ravel(),
                          cmap="RdYlBu_r", vmin=0, vmax=1, s=200)
    fig.colorbar(mesh, cax=cax, label="P(linearization unstable)")
    st = res.f_crit_stats()
    ax.fill_betweenx(V, st["q05"], st["q95"], color="k", alpha=0.12,
                     label="5-95 % of sampled F_crit")
    ax.plot(st["q50"], V, "k:", lw=1.2, label="median sampled F_crit (P = 0.5)")
    vv = np.linspace(V.min(), V.max(), 60) if len(V) > 1 else V
    fc = np.array([critical_force(v, 2, p=res.samples.base) for v in vv])
    ax.plot(np.where(np.isfinite(fc), fc, np.nan), vv, "m--", lw=1.5,
            label="deterministic boundary (base parameters)")
    if res.paper_comparable:  # Table 3 is the paper's brake: drawn beside that brake only
        tb = table3_boundary()
        ax.plot([b for _, b in tb], [v for v, _ in tb], "gs-", ms=5, lw=1,
                label="paper Table 3 boundary (midpoints)")
    ax.set_xlabel("clamp force F [N]")
    ax.set_ylabel("disc speed v0 [rpm]")
    figures.force_axis_in_mpa(ax, res.samples.base, axis="x")
    figures.speed_axis_in_kmh(ax, axis="y")
    ax.legend(fontsize=7, loc="upper left")
    return figures.save(fig, path, dpi=120, layout=False)
