"""PNG figures: matplotlib without a display (Agg), and one way to write and close a figure."""
from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the Agg backend (headless CI, worker processes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path, dpi: int = 110) -> Path:
    """Lay out `fig`, write it as PNG at `path` (creating the folder), close it; return the path."""
    from harness.paths import ensure_dir

    path = Path(path)
    fig.tight_layout()
    ensure_dir(path.parent)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path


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
