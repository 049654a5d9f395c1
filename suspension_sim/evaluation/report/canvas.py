"""
What every figure module shares: the headless backend, the file writer, legends, spans.

The figure modules (:mod:`.figures`, :mod:`.spectra`, :mod:`.actuator`) import matplotlib
through this one, so the backend is chosen once, before any figure is made.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

# Files only, no display: the report is written on headless machines (CI, a robot).
matplotlib.use('Agg')
from matplotlib.figure import Figure  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

DPI = 110
#: Fill of the scoring window in the time figures.
WINDOW_COLOUR = '#fff1c9'


def save(fig: Figure, path: Path) -> str:
    """Write ``fig`` as a PNG at :data:`DPI`; return the path."""
    fig.savefig(path, dpi=DPI)
    return str(path)


def top_legend(ax, columns: int = 7):
    """One legend just above the axes, where it never hides a line."""
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, loc='lower center', bbox_to_anchor=(0.5, 1.0),
              ncol=min(columns, len(labels)), fontsize='small', frameon=False)


def span_mask(t: np.ndarray, span: tuple[float, float] | None) -> np.ndarray:
    """Select the samples with ``span[0] <= t <= span[1]`` (s); all for None."""
    if span is None:
        return np.ones(t.shape, dtype=bool)
    return (t >= span[0] - 1e-9) & (t <= span[1] + 1e-9)


def shade_window(ax, run, label: bool = False):
    """Shade ``run``'s scoring window behind the lines, unless it spans the whole run."""
    start, end = run.window
    if start > run.t[0] + 1e-9 or end < run.t[-1] - 1e-9:
        ax.axvspan(start, end, color=WINDOW_COLOUR, lw=0, zorder=0,
                   label='scoring window' if label else None)


def limit_lines(ax, value: float, text: str, scale: float = 1.0):
    """Dashed lines at +/- ``value`` (SI, times ``scale``), labelled at the right end."""
    for sign in (1, -1):
        ax.axhline(sign * value * scale, color='black', ls='--', lw=1.0)
    ax.text(0.99, value * scale, f'+/- {text}', transform=ax.get_yaxis_transform(),
            ha='right', va='bottom', fontsize='small')
