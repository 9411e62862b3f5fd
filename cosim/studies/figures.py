"""Figures of the robustness studies, in the reports' style (``cosim.report.save`` checks).

``heat_map`` draws one metric over a 2-D grid of plant-parameter ratios (index axes with
the ratios as tick labels, so a logarithmic grid is evenly spaced without a log axis), the
design point framed in red and, for a scheme compared with its baseline, each cell marked
with its verdict (``MARK_NOTE``, which the report states beside the figure).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.patches import Rectangle

from ..reporting.report import fmt
from .analysis import BETTER, TIE, WORSE, MismatchMap

MARK = {BETTER: "+", TIE: "=", WORSE: "-"}
MARK_NOTE = ("Marks: + lower than the baseline by more than the resolution, = a tie, - higher "
             "by more than the resolution")


def heat_map(ax: Axes, m: MismatchMap, which: str, scale: float, label: str,
             log: bool = False, marks: bool = False, title: str = "",
             norm_range: tuple[float, float] | None = None) -> Any:
    """``which`` ('base', 'scheme', 'difference' or 'reduction') of ``m`` times ``scale``
    on ``ax``; ``label`` names the colour bar's quantity and unit. A grid with one value on
    an axis is drawn as a line over the other. Returns the image (None for a line)."""
    if 1 in m.shape:
        _line(ax, m, which, scale, label, log, marks, title)
        return None
    a = m.array(which) * scale
    if log:  # a linear colour scale of log10 (a log-normed colour bar has no data to check)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(a > 0, np.log10(np.where(a > 0, a, 1.0)), np.nan)
        if norm_range is not None:
            norm_range = (math.log10(norm_range[0]), math.log10(norm_range[1]))
        quantity, _, unit = label.rpartition(" [")
        label = f"log10 of {quantity} in {unit.rstrip(']')} [-]"
    finite = a[np.isfinite(a)]
    lo, hi = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    if norm_range is not None:
        lo, hi = norm_range
    if hi <= lo:
        hi = lo + 1.0
    norm = Normalize(lo, hi)
    image = ax.imshow(a.T, origin="lower", aspect="auto", cmap="viridis", norm=norm)
    cbar = ax.figure.colorbar(image, ax=ax)
    cbar.set_label(label)
    ax.set_xticks(range(m.shape[0]), [fmt(x) for x in m.grid[0]])
    ax.set_yticks(range(m.shape[1]), [fmt(x) for x in m.grid[1]])
    for axis, par in ((ax.xaxis, m.axes[0]), (ax.yaxis, m.axes[1])):
        axis.set_label_text(f"{par.label} / design value [-]" if par.relative else
                            f"{par.label} [{par.unit}]")
    ax.grid(False)
    d = m.design_index()
    if d is not None:
        ax.add_patch(Rectangle((d[0] - 0.5, d[1] - 0.5), 1.0, 1.0, fill=False, lw=1.6,
                               ec="red"))
    if marks:
        small = max(m.shape) > 7
        outline = [patheffects.withStroke(linewidth=2.0, foreground="black")]
        for idx, p in m.points.items():
            if p.verdict in MARK:
                ax.text(idx[0], idx[1], MARK[p.verdict], ha="center", va="center",
                        color="white", fontsize=8 if small else 10, fontweight="bold",
                        path_effects=outline)
    ax.set_title(title, fontsize=9)
    return image


def _line(ax: Axes, m: MismatchMap, which: str, scale: float, label: str, log: bool,
          marks: bool, title: str) -> None:
    """A map with a single value on one axis: the quantity over the other axis."""
    k = 0 if m.shape[0] > 1 else 1
    par, fixed = m.axes[k], m.axes[1 - k]
    y = np.ravel(m.array(which)) * scale
    if log:
        y = np.where(y > 0, y, np.nan)
    x = np.arange(len(y))
    ax.plot(x, y, "o-")
    if log:
        ax.set_yscale("log")
    ax.set_xticks(x, [fmt(v) for v in m.grid[k]])
    ax.set_xlabel(f"{par.label} / design value [-]" if par.relative else
                  f"{par.label} [{par.unit}]")
    ax.set_ylabel(label)
    if marks:
        for i, idx in enumerate(sorted(m.points)):
            p = m.points[idx]
            if p.verdict in MARK and np.isfinite(y[i]):
                ax.annotate(MARK[p.verdict], (x[i], y[i]), textcoords="offset points",
                            xytext=(0, 6), ha="center", fontweight="bold")
    d = m.design_index()
    if d is not None:
        ax.axvline(d[k], color="red", lw=1.0, ls=":")
    ax.set_title(f"{title} ({fixed.at(m.grid[1 - k][0])})", fontsize=9)


def y_scale(ax: Axes) -> None:
    """A log y axis where the positive data drawn span more than a decade, else linear
    (a narrower log axis shows too few tick labels to read)."""
    y = np.concatenate([np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
                       or [np.array([])])
    pos = y[np.isfinite(y) & (y > 0)]
    ax.set_yscale("log" if len(pos) and pos.max() > 10.0 * pos.min() else "linear")
