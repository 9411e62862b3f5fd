"""Report helpers: figures in one style, markdown tables, metrics CSV."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

plt.rcParams.update({
    "figure.dpi": 110, "savefig.dpi": 110, "axes.grid": True, "grid.alpha": 0.3,
    "font.size": 9, "legend.fontsize": 8, "axes.titlesize": 10,
})


def figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (6.4, 4.0), **kw: Any):
    """A new figure and its axes."""
    return plt.subplots(nrows, ncols, figsize=size, **kw)


def save(fig: Any, path: Path) -> Path:
    """Write a PNG and close the figure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def fmt(x: Any, digits: int = 3) -> str:
    """A number for a table: engineering-friendly, '—' for None/nan."""
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return str(int(x))
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if xf != xf:
        return "—"
    if xf == 0.0:
        return "0"
    if 1e-3 <= abs(xf) < 1e5:
        return f"{xf:.{digits}g}"
    return f"{xf:.{digits - 1}e}"


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A markdown table."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")  # a bare pipe (as in |e|) would split the cell

    out = ["| " + " | ".join(cell(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        out.append("| " + " | ".join(cell(fmt(c)) for c in r) + " |")
    return "\n".join(out)


def write_metrics(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Rows of {scenario, case, metric, value, unit, paper, note} as CSV."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = ["scenario", "case", "metric", "value", "unit", "paper", "note"]
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in fields})
    return path


@dataclass
class Outcome:
    """What a scenario run produced: metric rows, the report's path, the time it took."""

    scenario: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    report: Path | None = None
    seconds: float = 0.0

    def add(self, case: str, metric: str, value: Any, unit: str = "", paper: str = "",
            note: str = "") -> None:
        """One metric row (``paper``: the paper's number or claim beside it)."""
        self.rows.append({"scenario": self.scenario, "case": case, "metric": metric,
                          "value": value, "unit": unit, "paper": paper, "note": note})
