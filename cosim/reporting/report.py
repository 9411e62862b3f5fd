"""Report helpers: figures in one style that a careful reader accepts, markdown tables, the
claims table with computed verdicts, metrics CSV, results written atomically.

Figures. ``save`` lays a figure out, moves any legend that covers plotted data (points or
line segments, in display coordinates) to a free place inside the axes or, failing that,
outside (right, or below a wide legend), then hands the figure to every active observer
(``observing_figures``) before writing it. ``figure_problems`` lists what a careful reader
would reject: an axis without a quantity and a unit ``[...]``, no tick labels, a log axis
whose limits are not finite or reach far beyond its positive data (or that has zeros or
negative values plotted, or spans more than 40 decades), a legend over data. ``positive``
masks the zeros of a quantity drawn on a log axis and counts them, so that they are noted
instead of drawn at a placeholder such as 1e-300.

Claims. A report opens with ``claims_section(claims)``: one row per claim of the paper,
``claim | paper value | measured | criterion | verdict``, each verdict computed from the
numbers by the criterion stated beside it (``Claim.judged``), or "not judged in this run"
with the reason (``Claim.not_judged``: a quick run's horizon, a missing run), or "not
judgeable" with its reason class (``Claim.not_judgeable``: bench, open, requirement); the
headline counts each class and ``claim_rows`` puts the rows, with the class, into
metrics.csv. ``ranking``,
``tie`` and ``reduction`` are the comparisons the sentences use: ties are ties, and a
percentage is only formed over a base that is not near zero.
"""

from __future__ import annotations

import contextlib
import csv
import math
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.transforms import offset_copy  # noqa: E402

from ..atomic import open_replacing, replacing  # noqa: E402

plt.rcParams.update({
    "figure.dpi": 110, "savefig.dpi": 110, "axes.grid": True, "grid.alpha": 0.3,
    "font.size": 9, "legend.fontsize": 8, "axes.titlesize": 10,
})


# --- figures --------------------------------------------------------------------------------
# Rows of a scenario's time-series CSV: a plotting resolution, about one row per pixel of a
# figure's width (every point is in the Parquet file beside it,
# ``cosim.master.write_result``); with it a full ``cosim reproduce`` stays under 50 MB.
CSV_POINTS = 1000


def figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (6.4, 4.0), **kw: Any):
    """A new figure and its axes."""
    return plt.subplots(nrows, ncols, figsize=size, **kw)


def positive(values: Any) -> tuple[np.ndarray, int]:
    """``values`` for a log axis: zeros (and negatives) replaced by nan, so they are not
    drawn, and how many exact zeros there were (to be noted in the legend or the text)."""
    a = np.array(values, dtype=float)
    zeros = int(np.sum(a == 0.0))
    a[~(a > 0)] = np.nan
    return a, zeros


def zeros_note(zeros: int) -> str:
    """The legend suffix for a log-axis curve with exact zeros left out ('' if none)."""
    return f" ({zeros} exact zeros not drawn)" if zeros else ""


def log_floor(ax: Axes, decades: float) -> str:
    """Limit a log y axis to ``decades`` below the largest value drawn on it, so values at
    round-off level (1e-40 next to 1e-4) do not flatten the curves; returns the note for
    the title ('' when nothing is cut off)."""
    values = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()
              if line.get_transform().contains_branch_seperately(ax.transData)[1]]
    y = np.concatenate(values) if values else np.array([])
    y = y[np.isfinite(y) & (y > 0)]
    if not len(y) or y.max() / y.min() <= 10 ** decades:
        return ""
    ax.set_ylim(bottom=y.max() / 10 ** decades)
    return f"values over {decades:g} decades below the peak not shown"


FigureObserver = Callable[[Path, Figure], None]
_OBSERVERS: list[FigureObserver] = []


@contextlib.contextmanager
def observing_figures(observer: FigureObserver) -> Iterator[None]:
    """While active, ``observer(path, fig)`` sees every figure ``save`` writes, laid out
    and drawn, just before it is written (the figure tests use it)."""
    _OBSERVERS.append(observer)
    try:
        yield
    finally:
        _OBSERVERS.remove(observer)


def save(fig: Figure, path: Path) -> Path:
    """Lay out, keep every legend off the data, show the figure to the observers, write
    the PNG whole (``cosim.atomic``) and close the figure."""
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(3):  # a legend moved outside shrinks the axes; check the others again
        fig.tight_layout()
        if not _place_legends(fig):
            break
    if _OBSERVERS:
        fig.draw_without_rendering()  # ticks and labels as they will be drawn
    for observer in list(_OBSERVERS):
        observer(path, fig)
    with replacing(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png")
    plt.close(fig)
    return path


LEGEND_PLACES: tuple[Any, ...] = ("upper right", "upper left", "lower left", "lower right",
                                  "center right", "center left", "upper center",
                                  "lower center", "center")


def _renderer(fig: Figure) -> Any:
    """The figure's Agg renderer (the backend this module selects)."""
    return cast(FigureCanvasAgg, fig.canvas).get_renderer()


def _place_legends(fig: Figure) -> bool:
    """Move each legend that covers data to the first free place inside its axes, else
    outside; True if any legend moved."""
    renderer = _renderer(fig)
    moved = False
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or not _covered(ax, leg.get_window_extent(renderer)):
            continue
        moved = True
        for place in LEGEND_PLACES:
            leg.set_loc(place)
            if not _covered(ax, leg.get_window_extent(renderer)):
                break
        else:
            _outside(ax, leg, renderer)
    return moved


def _outside(ax: Axes, leg: Any, renderer: Any) -> None:
    """Put a legend outside its axes: on the right when it is narrow, else below the axis
    labels (so a row of panels keeps its width)."""
    box, frame = leg.get_window_extent(renderer), ax.get_window_extent()
    if box.width <= 0.4 * frame.width:
        leg.set_bbox_to_anchor((1.02, 1.0), transform=ax.transAxes)
        leg.set_loc("upper left")
        return
    tight = ax.get_tightbbox(renderer)
    below = frame.y0 - (tight.y0 if tight is not None else frame.y0) + 4.0  # [px] labels
    leg.set_bbox_to_anchor((0.5, 0.0), transform=offset_copy(
        ax.transAxes, fig=cast(Figure, ax.figure), y=-below, units="dots"))
    leg.set_loc("upper center")


def _display_paths(ax: Axes) -> Iterator[tuple[np.ndarray, bool]]:
    """(display coordinates of the drawn points, joined by segments?) of each visible line
    and point collection of ``ax``."""
    for line in ax.get_lines():
        if not line.get_visible():
            continue
        xy = np.asarray(line.get_xydata(), dtype=float)
        if not len(xy):
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            pts = line.get_transform().transform(xy)
        joined = line.get_linestyle() not in ("None", "", " ", "none")
        yield pts, joined
    for coll in ax.collections:
        offsets = np.asarray(coll.get_offsets(), dtype=float)
        if coll.get_visible() and len(offsets):
            with np.errstate(invalid="ignore", divide="ignore"):
                yield coll.get_offset_transform().transform(offsets), False


LEGEND_MARGIN = 0.04  # [in] around a legend: a line touching its frame counts as covered


def _covered(ax: Axes, box: Any) -> int:
    """How many drawn points of ``ax`` lie in ``box`` (display coordinates) widened by
    LEGEND_MARGIN, segments crossing it counted as points; only the part inside the axes
    counts."""
    a = ax.get_window_extent()
    marks = [0.5 * (line.get_markersize() + line.get_linewidth()) for line in ax.get_lines()]
    pad = (LEGEND_MARGIN + max(marks, default=0.0) / 72.0) * ax.figure.dpi
    x0, x1 = max(box.x0 - pad, a.x0), min(box.x1 + pad, a.x1)
    y0, y1 = max(box.y0 - pad, a.y0), min(box.y1 + pad, a.y1)
    if x0 >= x1 or y0 >= y1:
        return 0
    count = 0
    for pts, joined in _display_paths(ax):
        ok = np.all(np.isfinite(pts), axis=1)
        inside = ok & (pts[:, 0] >= x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= y0) & (
            pts[:, 1] <= y1)
        count += int(np.sum(inside))
        if joined and len(pts) > 1:
            count += _segments_crossing(pts[:-1], pts[1:], ok[:-1] & ok[1:], (x0, y0, x1, y1))
    return count


def _segments_crossing(p: np.ndarray, q: np.ndarray, ok: np.ndarray,
                       box: tuple[float, float, float, float]) -> int:
    """Segments p-q that pass through the rectangle (Liang-Barsky clipping, vectorized)."""
    x0, y0, x1, y1 = box
    p, q = p[ok], q[ok]
    if not len(p):
        return 0
    d = q - p
    t_in, t_out = np.zeros(len(p)), np.ones(len(p))
    hit = np.ones(len(p), dtype=bool)
    for k, lo, hi in ((0, x0, x1), (1, y0, y1)):
        dk, pk = d[:, k], p[:, k]
        flat = dk == 0.0
        hit &= ~flat | ((pk >= lo) & (pk <= hi))
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo - pk) / dk, (hi - pk) / dk
        t_in = np.where(flat, t_in, np.maximum(t_in, np.minimum(ta, tb)))
        t_out = np.where(flat, t_out, np.minimum(t_out, np.maximum(ta, tb)))
    return int(np.sum(hit & (t_in <= t_out)))


_UNIT = re.compile(r"\[[^\]]+\]")


def figure_problems(fig: Figure) -> list[str]:
    """What a careful reader would reject in a drawn figure, one line per problem."""
    renderer = _renderer(fig)
    out = []
    for n, ax in enumerate(fig.axes):
        if not ax.axison:
            continue
        name = f"axes {n} ({ax.get_title() or 'untitled'})"
        colorbar = getattr(ax, "_colorbar", None)
        axes_to_check: tuple[str, ...] = ("x", "y")
        if colorbar is not None:
            axes_to_check = ("y",) if colorbar.orientation == "vertical" else ("x",)
        for which in axes_to_check:
            out += [f"{name}: {p}" for p in _axis_problems(ax, which)]
        leg = ax.get_legend()
        if leg is not None:
            hidden = _covered(ax, leg.get_window_extent(renderer))
            if hidden:
                out.append(f"{name}: the legend covers {hidden} plotted points or segments")
    return out


def _axis_problems(ax: Axes, which: str) -> list[str]:
    axis = ax.xaxis if which == "x" else ax.yaxis
    siblings = (ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
                ).get_siblings(ax)
    labelled = [_tick_labels(s.xaxis if which == "x" else s.yaxis) for s in siblings]
    out = []
    if not _tick_labels(axis) and not any(len(t) >= 2 for t in labelled):
        out.append(f"{which} axis has no tick labels")
    label = axis.get_label().get_text().strip()
    if not label:
        shared_label = any((s.xaxis if which == "x" else s.yaxis).get_label().get_text()
                           .strip() for s in siblings if s is not ax)
        if not (shared_label and not _tick_labels(axis)):
            out.append(f"{which} axis has no label")
    elif not _UNIT.search(label):
        out.append(f"{which} axis label {label!r} names no unit in [...]")
    elif len(_tick_labels(axis)) == 1 and not any(len(t) >= 2 for t in labelled):
        out.append(f"{which} axis has only one tick label")
    if axis.get_scale() == "log":
        out += [f"{which} axis (log): {p}" for p in _log_problems(ax, which)]
    return out


def _tick_labels(axis: Any) -> list[str]:
    """The non-empty, visible tick labels of ``axis`` inside its view."""
    lo, hi = sorted(axis.get_view_interval())
    found = []
    for locs, labels in ((axis.get_majorticklocs(), axis.get_majorticklabels()),
                         (axis.get_minorticklocs(), axis.get_minorticklabels())):
        for x, t in zip(locs, labels):
            if lo <= x <= hi and t.get_visible() and t.get_text().strip():
                found.append(t.get_text())
    return found


MAX_DECADES = 40  # a log axis wider than this flattens every curve on it


def _log_problems(ax: Axes, which: str) -> list[str]:
    """Limits finite, positive, at most a decade (or a tenth of the data's span) beyond
    the positive data (of every axes sharing the axis) and at most MAX_DECADES wide; no
    zero or negative value drawn."""
    k = 0 if which == "x" else 1
    values = []
    shared = (ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes())
    for a in shared.get_siblings(ax):  # shared axes have common limits: their data together
        for line in a.get_lines():
            branches = line.get_transform().contains_branch_seperately(a.transData)
            if line.get_visible() and branches[k]:
                values.append(np.asarray(line.get_xydata(), dtype=float)[:, k])
        for coll in a.collections:
            if coll.get_visible() and len(np.asarray(coll.get_offsets())):
                values.append(np.asarray(coll.get_offsets(), dtype=float)[:, k])
    data = np.concatenate(values) if values else np.array([])
    data = data[np.isfinite(data)]
    out = []
    if np.any(data <= 0):
        out.append(f"{int(np.sum(data <= 0))} zero or negative values plotted")
    pos = data[data > 0]
    lo, hi = sorted(ax.get_xlim() if which == "x" else ax.get_ylim())
    if not (math.isfinite(lo) and math.isfinite(hi) and lo > 0):
        return out + [f"limits ({lo:g}, {hi:g}) are not finite and positive"]
    if not len(pos):
        return out + ["no positive data"]
    span = math.log10(pos.max()) - math.log10(pos.min())
    slack = 10 ** max(1.0, 0.1 * span)
    if lo < pos.min() / slack or hi > pos.max() * slack:
        out.append(f"limits ({lo:.3g}, {hi:.3g}) reach far beyond the data "
                   f"({pos.min():.3g} .. {pos.max():.3g})")
    decades = math.log10(hi) - math.log10(lo)
    if decades > MAX_DECADES:
        out.append(f"limits ({lo:.3g}, {hi:.3g}) span {decades:.0f} decades "
                   f"(more than {MAX_DECADES}: zeros drawn at a placeholder value?)")
    return out


# --- numbers and tables ---------------------------------------------------------------------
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
        return text.replace("|", "\\|").replace("\n", " ")  # a bare pipe (|e|) splits a cell

    out = ["| " + " | ".join(cell(h) for h in headers) + " |", "|" + "---|" * len(headers)]
    for r in rows:
        out.append("| " + " | ".join(cell(fmt(c)) for c in r) + " |")
    return "\n".join(out)


def tie(a: float, b: float, tol: float) -> bool:
    """a and b are equal within the absolute tolerance ``tol`` (a tie)."""
    return abs(a - b) <= tol


def ranking(values: Mapping[str, float], tol: float) -> str:
    """Names ordered by value, ``<`` between distinct values and ``=`` for ties (within
    ``tol`` of the previous value); nan values are listed as 'not measured'."""
    finite = sorted(((v, k) for k, v in values.items() if np.isfinite(v)))
    text = ""
    for i, (v, k) in enumerate(finite):
        if i:
            text += " = " if tie(v, finite[i - 1][0], tol) else " < "
        text += k
    missing = [k for k, v in values.items() if not np.isfinite(v)]
    if missing:
        text += f" ({', '.join(missing)}: not measured)"
    return text


def ordered(values: Mapping[str, float], order: Sequence[str], tol: float) -> bool:
    """The values increase strictly (by more than ``tol``) in the order of ``order``."""
    v = [values[k] for k in order]
    return all(np.isfinite(x) for x in v) and all(b - a > tol for a, b in zip(v, v[1:]))


def reduction(base: float, x: float, floor: float = 0.0) -> float:
    """(base - x) / base in percent; nan unless |base| > ``floor`` (a base near zero
    makes any percentage meaningless) and both are finite."""
    if not (np.isfinite(base) and np.isfinite(x)) or not abs(base) > floor:
        return float("nan")
    return 100.0 * (base - x) / base


def percent(value: float) -> str:
    """A percentage for prose: '12.3%', or 'no percentage (base near zero)'."""
    return f"{value:.3g}%" if np.isfinite(value) else "no percentage (base near zero)"


def relation(x: float, lo: float, hi: float | None = None) -> str:
    """Where x lies against a value (or the range lo..hi): 'below', 'within', 'above'."""
    hi = lo if hi is None else hi
    if x < lo:
        return "below"
    if x > hi:
        return "above"
    return "equal to" if lo == hi else "within"


# --- claims ---------------------------------------------------------------------------------
REPRODUCED, NOT_REPRODUCED, NOT_JUDGED = "reproduced", "not reproduced", "not judged in this run"
NOT_JUDGEABLE = "not judgeable"
# What a claim row is (docs/scenarios/README.md, "How a claim is judged"): a result of the
# paper that a run can reproduce or not, or one the project cannot judge, for a named reason.
RESULT, BENCH, OPEN, REQUIREMENT = "result", "bench", "open", "requirement"
REASON_CLASSES = (BENCH, OPEN, REQUIREMENT)
CLASS_MEANING = {
    BENCH: "the paper's number comes from hardware the paper does not give",
    OPEN: "the paper leaves a value or a structure open",
    REQUIREMENT: "a design condition on the gains, not a result",
}


@dataclass(frozen=True)
class Claim:
    """One claim row: what the paper says, its value, what was measured, the criterion that
    decides, and the verdict computed from them.

    ``kind`` RESULT: ``holds`` decides reproduced / not reproduced (None: not judged in this
    run, ``reason`` why). ``kind`` BENCH, OPEN or REQUIREMENT: not judgeable, ``reason``
    names what is missing or open and the choices tried; ``holds`` (if computed) says whether
    the stated criterion is met, for information. ``variant``: the row belongs to a variant
    of the scenario's loop (its own count in the headline), '' for the scenario's own loop.
    """

    claim: str
    paper: str
    measured: str
    criterion: str
    holds: bool | None
    reason: str = ""
    kind: str = RESULT
    variant: str = ""

    @classmethod
    def judged(cls, claim: str, paper: str, measured: str, criterion: str,
               holds: bool, variant: str = "") -> Claim:
        return cls(claim, paper, measured, criterion, bool(holds), variant=variant)

    @classmethod
    def not_judged(cls, claim: str, paper: str, criterion: str, reason: str,
                   measured: str = "—", variant: str = "") -> Claim:
        return cls(claim, paper, measured, criterion, None, reason, variant=variant)

    @classmethod
    def not_judgeable(cls, kind: str, claim: str, paper: str, measured: str, criterion: str,
                      reason: str, holds: bool | None = None, variant: str = "") -> Claim:
        """A row the project cannot judge: ``kind`` is BENCH, OPEN or REQUIREMENT."""
        if kind not in REASON_CLASSES:
            raise ValueError(f"not a reason class: {kind!r}")
        return cls(claim, paper, measured, criterion, None if holds is None else bool(holds),
                   reason, kind, variant)

    @property
    def verdict(self) -> str:
        if self.kind != RESULT:
            return NOT_JUDGEABLE
        if self.holds is None:
            return NOT_JUDGED
        return REPRODUCED if self.holds else NOT_REPRODUCED

    @property
    def klass(self) -> str:
        """The row's class: reproduced, not reproduced, not judged in this run, or
        'not judgeable (bench|open|requirement)'."""
        return f"{NOT_JUDGEABLE} ({self.kind})" if self.kind != RESULT else self.verdict

    def verdict_text(self) -> str:
        text = self.klass
        if self.reason:
            text += f": {self.reason}"
        if self.kind != RESULT and self.holds is not None:
            text += f" (criterion {'met' if self.holds else 'not met'})"
        return text


def class_counts(claims: Sequence[Claim]) -> dict[str, int]:
    """How many rows of each class (every class listed, zeros included)."""
    classes = [REPRODUCED, NOT_REPRODUCED] + [f"{NOT_JUDGEABLE} ({k})" for k in
                                               REASON_CLASSES] + [NOT_JUDGED]
    return {k: sum(c.klass == k for c in claims) for k in classes}


def _count_sentence(claims: Sequence[Claim]) -> str:
    n = class_counts(claims)
    reasons = ", ".join(f"{k} {n[f'{NOT_JUDGEABLE} ({k})']}" for k in REASON_CLASSES)
    text = (f"{len(claims)} claims: {n[REPRODUCED]} reproduced, {n[NOT_REPRODUCED]} not "
            f"reproduced, {sum(n[f'{NOT_JUDGEABLE} ({k})'] for k in REASON_CLASSES)} not "
            f"judgeable ({reasons})")
    if n[NOT_JUDGED]:
        text += f", {n[NOT_JUDGED]} not judged in this run"
    return text


def claims_section(claims: Sequence[Claim], run: str) -> str:
    """The report's opening section: the claims table and the sentences that count it by
    class (the scenario's own rows, then each variant's)."""
    rows = [(c.claim + (f" [variant: {c.variant}]" if c.variant else ""), c.paper,
             c.measured, c.criterion, c.verdict_text()) for c in claims]
    own = [c for c in claims if not c.variant]
    summary = f"This {run} run: {_count_sentence(own)}."
    left = [c for c in own if c.verdict == NOT_JUDGED]
    if left:
        summary += (" Left out in this run (reasons in the table): "
                    + "; ".join(c.claim for c in left) + ".")
    for v in dict.fromkeys(c.variant for c in claims if c.variant):
        summary += f" Variant {v}: {_count_sentence([c for c in claims if c.variant == v])}."
    meaning = "; ".join(f"*{k}*: {m}" for k, m in CLASS_MEANING.items())
    return ("## The paper's claims, judged\n\n"
            "Each verdict is computed from the measured numbers by the criterion beside it. "
            f"A claim is not judgeable when {meaning} (docs/scenarios/README.md).\n\n"
            + table(["claim", "paper value", "measured", "criterion", "verdict"], rows)
            + "\n\n" + summary + "\n")


def claim_rows(scenario: str, claims: Sequence[Claim]) -> list[dict[str, Any]]:
    """The claims as metrics.csv rows: case 'claim' (or 'claim, variant V'), metric the
    claim, value its verdict, class its class, note the reason."""
    return [{"scenario": scenario, "case": "claim" + (f", variant {c.variant}" if c.variant
                                                      else ""),
             "metric": c.claim, "value": c.verdict, "unit": "", "paper": c.paper,
             "note": c.reason, "class": c.klass} for c in claims]


# --- files ----------------------------------------------------------------------------------
DOCS = Path(__file__).resolve().parent.parent.parent / "docs"


def doc_link(page: str, out_dir: Path) -> str:
    """A markdown link from a report written into ``out_dir`` to ``docs/<page>`` (the
    project's own description of a paper, its equations and parameters)."""
    rel = os.path.relpath(DOCS / page, Path(out_dir).resolve())
    return f"[docs/{page}]({Path(rel).as_posix()})"


METRIC_FIELDS = ["scenario", "case", "metric", "value", "unit", "paper", "note", "class"]


def write_metrics(path: Path, rows: list[dict[str, Any]]) -> Path:
    """Rows of METRIC_FIELDS as CSV; ``class`` is a claim row's class (``claim_rows``),
    empty for a measured figure of merit."""
    fields = METRIC_FIELDS
    with open_replacing(path) as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in fields})
    return path


@contextlib.contextmanager
def atomic_folder(final: Path, keep: Sequence[str] = ()) -> Iterator[Path]:
    """A fresh temporary folder beside ``final`` that replaces ``final`` when the block
    completes; on any exception (Ctrl-C included) it is removed and ``final`` is left as it
    was. ``keep``: entries of the old ``final`` copied in first (e.g. a study made
    earlier). Leftovers of a killed run (``.NAME.*.partial``) are removed first."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    for stale in final.parent.glob(f".{final.name}.*.partial"):
        shutil.rmtree(stale, ignore_errors=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp's 0700 would make the results private
    try:
        for name in keep:
            old = final / name
            if old.is_dir():
                shutil.copytree(old, tmp / name)
            elif old.exists():
                shutil.copy2(old, tmp / name)
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    retired = final.parent / f".{final.name}.old.partial"
    if final.exists():
        shutil.rmtree(retired, ignore_errors=True)
        final.rename(retired)
    tmp.rename(final)
    shutil.rmtree(retired, ignore_errors=True)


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

    def add_claims(self, claims: Sequence[Claim]) -> None:
        """The claims table's rows, with their class, into the metrics."""
        self.rows += claim_rows(self.scenario, claims)
