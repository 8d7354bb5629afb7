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
