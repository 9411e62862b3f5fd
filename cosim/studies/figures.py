"""Figures of the robustness studies, in the reports' style (``cosim.report.save`` checks).

``heat_map`` draws one metric over a 2-D grid of plant-parameter ratios (index axes with
the ratios as tick labels, so a logarithmic grid is evenly spaced without a log axis), the
design point framed in red and, for a scheme compared with its baseline, each cell marked
with its verdict (``MARK_NOTE``, which the report states beside the figure).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.colors import LogNorm, Normalize
from matplotlib.patches import Rectangle

from ..report import fmt
from .analysis import BETTER, TIE, WORSE, MismatchMap

MARK = {BETTER: "+", TIE: "=", WORSE: "-"}
MARK_NOTE = ("Marks: + lower than the baseline by more than the resolution, = a tie, - higher "
             "by more than the resolution")


def heat_map(ax: Axes, m: MismatchMap, which: str, scale: float, label: str,
             log: bool = False, marks: bool = False, title: str = "",
             norm_range: tuple[float, float] | None = None) -> Any:
    """``which`` ('base', 'scheme' or 'difference') of ``m`` times ``scale`` on ``ax``;
    ``label`` names the colour bar's quantity and unit. Returns the image."""
    a = m.array(which) * scale
    finite = a[np.isfinite(a)]
    norm: Normalize
    if log:
        pos = finite[finite > 0]
        lo, hi = (float(pos.min()), float(pos.max())) if len(pos) else (1e-300, 1.0)
        if norm_range is not None:
            lo, hi = norm_range
        if hi <= lo:
            hi = lo * 10.0
        a = np.where(a > 0, a, np.nan)
        norm = LogNorm(lo, hi)
    else:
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
