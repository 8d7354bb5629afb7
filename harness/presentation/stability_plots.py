"""Figures of the stability analysis: unstable counts, growth rate, boundary, time-domain agreement.

Inputs come from harness.analysis.boundary (StabilityGrid, BoundaryCurve) and
harness.analysis.time_domain (TimeDomainComparison); the paper's Table 3 is mentioned
only on grids that hold Table 3 cells.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np


from harness.analysis.boundary import BoundaryCurve, StabilityGrid
from harness.analysis.time_domain import TimeDomainComparison
from harness.presentation import figures


def _map_size(grid, per_force: float, per_speed: float) -> tuple:
    """Figure size [in] of a heat map: per cell, but wide and tall enough for both unit
    scales (N and MPa, rpm and km/h) and the colour bar on the smallest grids."""
    return (max(6.0, 2.5 + per_force * len(grid.forces)),
            max(3.5, 1.8 + per_speed * len(grid.speeds)))


def _map_figure(grid, per_force: float, per_speed: float, title: str, fontsize: float = 9,
                colorbar_room: float = 0.95):
    """(fig, ax, cax) of a heat map of grid in a fixed layout (figures.heatmap_axes)."""
    w, h = _map_size(grid, per_force, per_speed)
    return figures.heatmap_axes(w, h + 0.4, title, fontsize=fontsize, colorbar_room=colorbar_room,
                                rotated_x=len(grid.forces) > 12)


def _axes_labels(ax, grid):
    ax.set_xticks(range(len(grid.forces)))
    ax.set_xticklabels([f"{f:g}" for f in grid.forces], rotation=45 if len(grid.forces) > 12 else 0)
    ax.set_yticks(range(len(grid.speeds)))
    ax.set_yticklabels([f"{v:g}" for v in grid.speeds])
    ax.set_xlabel("clamp force F [N]")
    ax.set_ylabel("disc speed v0 [rpm]")
    figures.category_labels_in_user_units(ax, grid.forces, grid.speeds, grid.parameters)


def count_map_title(grid: StabilityGrid) -> str:
    if grid.has_paper_cells:
        return "Unstable eigenvalues: model (paper Table 3 in brackets, differing cells outlined)"
    return "Unstable eigenvalues of the linearization"


def plot_count_map(grid: StabilityGrid, path) -> Path:
    """Heat map of unstable counts; on Table 3 cells the paper's value in brackets,
    differing cells outlined."""
    plt = figures.pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap
    paper = grid.paper()
    fig, ax, cax = _map_figure(grid, 0.75, 0.5, count_map_title(grid))
    cmap = ListedColormap(["#f7f7f7", "#fdd49e", "#fc8d59", "#b30000"])
    im = ax.imshow(grid.n_unstable, cmap=cmap, norm=BoundaryNorm([-1, 1, 3, 5, 7], 4),
                   origin="lower", aspect="auto")
    small = len(grid.forces) * len(grid.speeds) <= 400
    for i in range(len(grid.speeds)):
        for j in range(len(grid.forces)):
            n = int(grid.n_unstable[i, j])
            if paper[i, j] >= 0:
                ax.text(j, i, f"{n}\n({paper[i, j]})", ha="center", va="center", fontsize=8)
                if paper[i, j] != n:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                               edgecolor="blue", linewidth=2.5))
            elif small:
                ax.text(j, i, f"{n}", ha="center", va="center", fontsize=8)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, cax=cax, ticks=[0, 2, 4, 6])
    cb.set_label("eigenvalues with Re > 0")
    return figures.save(fig, path, dpi=120, layout=False)


def plot_growth_map(grid: StabilityGrid, path) -> Path:
    """Heat map of the growth rate (largest real part), diverging about 0."""
    plt = figures.pyplot()
    from matplotlib.colors import TwoSlopeNorm
    g = grid.growth_rate
    lo, hi = min(float(g.min()), -1e-3), max(float(g.max()), 1e-3)
    fig, ax, cax = _map_figure(grid, 0.75, 0.5, "Growth rate of the least-stable mode",
                               colorbar_room=1.05)
    im = ax.imshow(g, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, lo, hi), origin="lower", aspect="auto")
    if g.size <= 400:
        for i in range(g.shape[0]):
            for j in range(g.shape[1]):
                ax.text(j, i, f"{g[i, j]:.2f}", ha="center", va="center", fontsize=7)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, cax=cax)
    cb.set_ticks(np.r_[np.linspace(lo, 0.0, 4), np.linspace(0.0, hi, 5)[1:]])
    cb.set_label("growth rate max Re(λ) [1/s]")
    return figures.save(fig, path, dpi=120, layout=False)


def plot_boundary(force_curve: BoundaryCurve, grid: Optional[StabilityGrid], path,
                  speed_curve: Optional[BoundaryCurve] = None) -> Path:
    """Critical clamp force vs disc speed (n >= 2, 4, 6), with the grid cells marked.

    Critical values at the ends of their range (0 or inf: boundary.critical_force) are
    not drawn; a speed curve's bands (delta > 1) are drawn as their edges."""
    plt = figures.pyplot()
    # a fixed layout [in] (no tight_layout: it draws the figure once more to measure it):
    # room left for the force ticks and label, right for the pressure scale, above for the
    # title and the speed scale, below for the speed label and the legend under the axes
    w, h, left, right, top, bottom = 7.0, 5.2, 0.85, 0.55, 0.7, 1.1
    fig = plt.figure(figsize=(w, h))
    ax = fig.add_axes([left / w, bottom / h, (w - left - right) / w, (h - top - bottom) / h])
    styles = {2: "-", 4: "--", 6: ":"}
    for k in sorted(force_curve.critical):
        fc = force_curve.critical[k]
        ax.plot(force_curve.values, np.where(np.isfinite(fc), fc, np.nan), "k" + styles.get(k, "-"),
                label=f"critical force, n_unstable >= {k}")
    if speed_curve is not None:
        vc = speed_curve.critical[2]
        inside = (vc > 0) & np.isfinite(vc)
        ax.plot(vc[inside], speed_curve.values[inside], "o", ms=3, mfc="none", color="gray",
                label="critical speed vs force (n >= 2)")
        if speed_curve.bands is not None:   # delta > 1: unstable between two speeds
            edges = np.concatenate(speed_curve.bands[2])
            forces = np.concatenate([speed_curve.values, speed_curve.values])
            inside = np.isfinite(edges)
            ax.plot(edges[inside], forces[inside], "^", ms=3, mfc="none", color="gray",
                    label="edges of the unstable speeds (n >= 2)")
    if grid is not None:
        paper = grid.paper()
        V, F = np.meshgrid(grid.speeds, grid.forces, indexing="ij")
        unstable = grid.n_unstable > 0
        differs = (paper >= 0) & (paper != grid.n_unstable)
        # one line of markers per kind (a line per cell costs a draw each)
        ax.plot(V[~unstable], F[~unstable], "s", color="#2166ac", ms=5, ls="none")
        ax.plot(V[unstable], F[unstable], "o", color="#b30000", ms=5, ls="none")
        if np.any(differs):
            ax.plot(V[differs], F[differs], "o", ms=11, mfc="none", mec="blue", mew=1.5, ls="none")
        ax.plot([], [], "o", color="#b30000", label="grid cell, model unstable")
        ax.plot([], [], "s", color="#2166ac", label="grid cell, model stable")
        if grid.has_paper_cells:
            ax.plot([], [], "o", ms=11, mfc="none", mec="blue", label="differs from paper")
    ax.set_xlabel("disc speed v0 [rpm]")
    ax.set_ylabel("clamp force F [N]")
    figures.force_axis_in_mpa(ax, force_curve.parameters,
                              axis="y")
    figures.speed_axis_in_kmh(ax, axis="x")
    # the title at a fixed place above the speed scale (ax.set_title would measure the
    # secondary axis on every draw to find room for it)
    fig.text(0.5, 1 - 0.1 / h, "Stability boundary of the sliding equilibrium (unstable above "
             "the curves)", ha="center", va="top", fontsize=9)
    # below the axes: inside, it hid the grid cells at the lowest speeds
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
    ax.grid(alpha=0.3)
    return figures.save(fig, path, dpi=120, layout=False)


def plot_agreement_map(comp: TimeDomainComparison, path) -> Path:
    """Heat map of eigenvalue vs time-domain agreement, with the time-domain verdicts."""
    plt = figures.pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap
    grid = comp.grid
    arr = comp.status_array()
    title = (f"FMU time domain ({comp.stop_time:g} s from rest) vs eigenvalues; text: verdict, "
             f"growth rate [1/s]; marginal: |g| < {comp.marginal_rate:.3f} 1/s")
    fig, ax, cax = _map_figure(grid, 0.85, 0.55, title, colorbar_room=0.85)
    cmap = ListedColormap(["#d73027", "#fee08b", "#1a9850"])
    im = ax.imshow(arr, cmap=cmap, norm=BoundaryNorm([-1.5, -0.5, 0.5, 1.5], 3), origin="lower",
                   aspect="auto")
    short = {"decaying": "dec", "growing": "grow", "limit cycle": "LC", "marginal": "marg",
             "failed": "FAIL"}
    if arr.size <= 400:
        for k, c in enumerate(comp.cells):
            i, j = divmod(k, len(grid.forces))
            ax.text(j, i, f"{short.get(c.td.verdict, c.td.verdict)}\n{c.growth_rate:+.2f}",
                    ha="center", va="center", fontsize=7)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, cax=cax, ticks=[-1, 0, 1])
    cb.ax.set_yticklabels(["disagree", "marginal", "agree"])
    return figures.save(fig, path, dpi=120, layout=False)
