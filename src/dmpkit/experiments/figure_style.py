"""The house style of every figure: colours, matplotlib settings, a new figure, PNG bytes.

The experiments' figures and the command line's overview figures
(:mod:`dmpkit.interface.figures`) share it; it sits in the experiments layer so that both can
import it without an import going upward.
"""

from __future__ import annotations

import io

from matplotlib.figure import Figure

DEMO = "#9aa0a6"
"""Colour of a demonstration."""
REPLAY = "#1a73e8"
"""Colour of a replay."""
ACCENT = "#e8710a"
"""Colour of what a figure points out."""
GOOD = "#188038"
"""Colour of a claim that holds."""
BAD = "#d93025"
"""Colour of a claim that does not hold."""
PALETTE = ("#1a73e8", "#e8710a", "#188038", "#a142f4", "#d93025", "#12b5cb", "#f9ab00")
"""Colours of several lines, in order."""

STYLE = {
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.color": "#e8eaed",
    "grid.linewidth": 0.8,
    "axes.edgecolor": "#5f6368",
    "axes.labelcolor": "#202124",
    "axes.titlesize": 10,
    "axes.titleweight": "bold",
    "axes.labelsize": 9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "xtick.color": "#5f6368",
    "ytick.color": "#5f6368",
    "legend.fontsize": 8,
    "legend.frameon": False,
    "font.family": "DejaVu Sans",
}
"""matplotlib settings of every figure."""


def new_figure(width: float, height: float) -> Figure:
    """Return a figure with the house style and constrained layout."""
    import matplotlib

    matplotlib.rcParams.update(STYLE)
    return Figure(figsize=(width, height), layout="constrained")


def png_bytes(fig: Figure, dpi: int = 100) -> bytes:
    """Return the figure as PNG bytes."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, facecolor="white")
    return buffer.getvalue()
