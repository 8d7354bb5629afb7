"""PNG figures: matplotlib without a display (Agg), and one way to write and close a figure."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (headless CI, worker processes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def pyplot_without_docstrings():
    """pyplot() for a process that only draws (the renderer, whose figure processes it forks):
    matplotlib imported without writing its artists' property tables into their docstrings.

    When its modules load, matplotlib writes into the docstring of every Artist class's set()
    and of the plotting functions a table of the class's properties (matplotlib.artist.kwdoc,
    which inspects every setter): a quarter of the import's CPU (0.45 -> 0.33 s, measured in
    docs/benchmarks.md). Nothing drawn reads a docstring, so the figures are the same bytes
    (tests/test_verb_speed.py). Where pyplot is already imported this is pyplot(); never call
    it in a process whose user may ask for help()."""
    import sys

    if "matplotlib.pyplot" not in sys.modules:
        import matplotlib.artist

        if callable(getattr(matplotlib.artist, "kwdoc", None)):
            matplotlib.artist.kwdoc = lambda artist: ""
    return pyplot()


#: zlib level of the PNG files (Pillow's own default is 6). The pixels are the same at any
#: level; at 3 the encoding takes 35-55 % less time (a 1320 x 825 phase plot: 120 -> 70 ms,
#: a 1110 x 744 heat map: 39 -> 22 ms) and a file is 10-15 % larger, or smaller where
#: lines are dense (the phase plot: 546 -> 473 kB). Measured in docs/benchmarks.md.
PNG_COMPRESS_LEVEL = 3


def savefig(fig, path, dpi: int = 110) -> Path:
    """Write `fig` as PNG at `path` at `dpi` (PNG_COMPRESS_LEVEL), creating the folder."""
    from harness.paths import ensure_dir

    path = Path(path)
    ensure_dir(path.parent)
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
    return path


def save(fig, path, dpi: int = 110, layout: bool = True) -> Path:
    """Lay out `fig` (tight_layout; layout=False: the figure has a fixed layout of its own, e.g.
    heatmap_axes), write it as PNG at `path` (creating the folder), close it; return the path."""
    if layout:
        fig.tight_layout()
    path = savefig(fig, path, dpi)
    pyplot().close(fig)
    return path


def fixed_layout(fig, left: float, right: float, top: float, bottom: float, wgap: float = 0.0,
                 hgap: float = 0.0) -> None:
    """Place a figure's subplot grid by margins in inches (left, right, top, bottom; wgap,
    hgap between the columns and rows): a fixed layout, so that save(layout=False) need not
    draw the figure a second time to measure it as tight_layout does."""
    w, h = fig.get_size_inches()
    gs = fig.axes[0].get_subplotspec().get_gridspec() if fig.axes else None
    nrows, ncols = gs.get_geometry() if gs is not None else (1, 1)
    aw = (w - left - right - (ncols - 1) * wgap) / ncols
    ah = (h - top - bottom - (nrows - 1) * hgap) / nrows
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h,
                        wspace=wgap / aw if ncols > 1 else None,
                        hspace=hgap / ah if nrows > 1 else None)


def fixed_title(ax, text: str, **kwargs):
    """ax.set_title(text, **kwargs) at the title's default height (y = 1, above the axes):
    for axes with nothing above them (no top ticks, labels or secondary scale, no y offset
    text). An automatic title is placed anew on every draw by measuring every tick label of
    the axes and of its child axes (a third of a spectrum figure's time) to find whether it
    must move up; on such axes it never does, so the figure is the same."""
    return ax.set_title(text, y=1.0, **kwargs)


def decimate(x, y, columns: int):
    """(x, y) of a line over increasing x reduced to what `columns` pixel columns can show:
    per column its first and last sample and its extremes (min and max) in their order, so
    that the drawn line keeps every peak and every column's vertical extent. Lines of at
    most 4 samples a column are returned as they are."""
    import numpy as np

    x, y = np.asarray(x), np.asarray(y)
    if x.size <= 4 * columns or x.size < 2 or not x[-1] > x[0]:
        return x, y
    col = np.minimum(((x - x[0]) / (x[-1] - x[0]) * columns).astype(np.int64), columns - 1)
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    ends = np.r_[starts[1:], x.size] - 1
    imin = np.minimum.reduceat(np.where(np.isnan(y), np.inf, y), starts)
    imax = np.maximum.reduceat(np.where(np.isnan(y), -np.inf, y), starts)
    keep = np.zeros(x.size, dtype=bool)
    keep[starts] = keep[ends] = True
    keep[np.isnan(y)] = True
    # the first sample of each column at its minimum and at its maximum
    seg = np.repeat(np.arange(starts.size), np.diff(np.r_[starts, x.size]))
    for ext in (imin, imax):
        hit = np.flatnonzero(y == ext[seg])
        first = hit[np.r_[True, seg[hit][1:] != seg[hit][:-1]]] if hit.size else hit
        keep[first] = True
    return x[keep], y[keep]


def force_axis_in_mpa(ax, p, axis: str = "x"):
    """A second scale beside a clamp-force axis [N]: the line pressure [MPa] (F = p A_piston).

    p: the physics.Parameters of the plotted brake (its A_piston); axis: 'x' (pressure on
    top) or 'y' (pressure on the right). Conversions from harness.units.
    """
    from harness import units

    fwd = lambda F: units.mpa_from_pa(units.pressure_from_force(1.0, p)) * F  # noqa: E731
    inv = lambda m: m / units.mpa_from_pa(units.pressure_from_force(1.0, p))  # noqa: E731
    sec = ax.secondary_xaxis("top", functions=(fwd, inv)) if axis == "x" else \
        ax.secondary_yaxis("right", functions=(fwd, inv))
    (sec.set_xlabel if axis == "x" else sec.set_ylabel)("line pressure [MPa]", fontsize=8)
    sec.tick_params(labelsize=7)
    return sec


def speed_axis_in_kmh(ax, axis: str = "y", rolling_radius: float | None = None):
    """A second scale beside a disc-speed axis [rpm]: the vehicle speed [km/h]."""
    from harness import units
    from harness.paper import ROLLING_RADIUS

    r = ROLLING_RADIUS if rolling_radius is None else rolling_radius
    k = units.kmh_from_rpm(1.0, r)
    sec = ax.secondary_yaxis("right", functions=(lambda v: v * k, lambda s: s / k)) \
        if axis == "y" else ax.secondary_xaxis("top", functions=(lambda v: v * k, lambda s: s / k))
    (sec.set_ylabel if axis == "y" else sec.set_xlabel)(
        f"vehicle speed [km/h] (rolling radius {r:g} m)", fontsize=8)
    sec.tick_params(labelsize=7)
    return sec


def category_labels_in_user_units(ax, forces, speeds, p, rolling_radius: float | None = None):
    """Heat maps with one column per force and one row per speed: MPa on top, km/h right."""
    from harness import units
    from harness.paper import ROLLING_RADIUS

    r = ROLLING_RADIUS if rolling_radius is None else rolling_radius
    top = ax.secondary_xaxis("top")
    top.set_xticks(range(len(forces)))
    top.set_xticklabels([f"{units.mpa_from_pa(units.pressure_from_force(f, p)):.3g}"
                         for f in forces], fontsize=7,
                        rotation=45 if len(forces) > 12 else 0)
    top.set_xlabel("line pressure [MPa]", fontsize=8)
    right = ax.secondary_yaxis("right")
    right.set_yticks(range(len(speeds)))
    right.set_yticklabels([f"{units.kmh_from_rpm(v, r):.3g}" for v in speeds], fontsize=7)
    right.set_ylabel(f"vehicle speed [km/h] (r = {r:g} m)", fontsize=8)


def wrap_title(text: str, width_in: float, fontsize: float) -> str:
    """text broken into lines that fit width_in inches at fontsize [pt] (DejaVu Sans: about
    0.5 em per character on average, taken wider so that no line is clipped)."""
    import textwrap

    per_line = max(16, int(width_in * 72.0 / (0.56 * fontsize)))
    return "\n".join(textwrap.wrap(text, per_line)) or text


def heatmap_axes(width: float, height: float, title: str, fontsize: float = 9,
                 colorbar_room: float = 0.95, rotated_x: bool = False):
    """A figure with a fixed layout for a heat map with unit scales on all four sides
    (category_labels_in_user_units) and a colour bar: (fig, ax, cax).

    width, height [in]: the figure without the title's lines (the title is wrapped to the
    figure's width and the figure grows by its extra lines); colorbar_room [in]: right of
    the colour bar, for its tick labels and label. Every margin is fixed in inches (no
    tight_layout): the right-hand speed label, the colour bar and its labels never meet.
    """
    plt = pyplot()
    text = wrap_title(title, width - 0.3, fontsize)
    lines = text.count("\n") + 1
    line_h = fontsize * 1.3 / 72.0
    height = height + (lines - 1) * line_h
    fig = plt.figure(figsize=(width, height))
    top = 0.1 + lines * line_h + (0.72 if rotated_x else 0.5)  # title, the top scale's ticks, label
    left, bottom = 0.85, (0.85 if rotated_x else 0.62)
    bar_w, gap = 0.18, 0.15
    right_scale = 0.62                        # the right scale's tick labels and its label
    right = right_scale + gap + bar_w + colorbar_room
    ax = fig.add_axes([left / width, bottom / height, (width - left - right) / width,
                       (height - bottom - top) / height])
    cax = fig.add_axes([(width - colorbar_room - bar_w) / width, bottom / height, bar_w / width,
                        (height - bottom - top) / height])
    fig.text(0.5, 1 - 0.1 / height, text, ha="center", va="top", fontsize=fontsize)
    return fig, ax, cax
