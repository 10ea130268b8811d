"""Shared by every figure: matplotlib (Agg backend, imported on first use) and the
atomic PNG/PDF writer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rsolc.fileio import atomic_output, check_plot_suffix


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write a figure by its suffix (.png or .pdf), atomically, and close it."""
    p = Path(path)
    check_plot_suffix(p)
    plt = _pyplot()
    with atomic_output(p) as tmp:
        fig.savefig(tmp, format=p.suffix.lower()[1:], dpi=150, bbox_inches="tight")
    plt.close(fig)
    return p
