"""What a robustness study computes from its rows: paired comparisons of a scheme with its
baseline, the mismatch range over which the scheme keeps its benefit, where it loses it,
the worst case, and Monte-Carlo probabilities with their confidence intervals.

Every metric here is one where lower is better (an error, a dead zone, a duration). A run
of the scheme and a run of its baseline are paired by their parameter values (the two
sweeps share their grid, seed and draws). Their difference is judged against a stated
resolution: closer than it is a tie, never a benefit; a percentage is only formed over a
baseline above the resolution (``cosim.report.reduction``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

from ..reporting.report import fmt, percent, reduction

BETTER, TIE, WORSE, UNKNOWN = "better", "tie", "worse", "not measured"
Row = Mapping[str, Any]


@dataclass(frozen=True)
class Finding:
    """One computed statement of a study: its topic, the sentence generated from the
    numbers, the criterion that decided it, and the numbers (for ``findings.json``)."""

    topic: str
    statement: str
    criterion: str
    data: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Resolution:
    """Two values closer than max(absolute, relative x the larger magnitude) are a tie."""

    absolute: float = 0.0
    relative: float = 0.0
    unit: str = ""
    scale: float = 1.0  # display factor (e.g. 1/track)

    def __call__(self, a: float, b: float) -> float:
        return max(self.absolute, self.relative * max(abs(a), abs(b)))

    def text(self) -> str:
        parts = []
        if self.absolute:
            parts.append(f"{fmt(self.absolute * self.scale)} {self.unit}".strip())
        if self.relative:
            parts.append(f"{fmt(100 * self.relative)}% of the larger value")
        return " or ".join(parts) if parts else "0"


def change_text(base: float, scheme: float, resolution: Resolution) -> str:
    """'a tie within the resolution', or the verdict with the reduction in percent."""
    verdict = compare(base, scheme, resolution)
    if verdict in (TIE, UNKNOWN):
        return "a tie within the resolution" if verdict == TIE else verdict
    return f"{verdict}; reduction {percent(reduction(base, scheme, resolution(base, scheme)))}"


def short_change(base: float, scheme: float, resolution: Resolution) -> str:
    """'87%' (a benefit: the reduction), 'tie', 'worse (-3%)' or 'not measured'."""
    verdict = compare(base, scheme, resolution)
    change = percent(reduction(base, scheme, resolution(base, scheme)))
    return {BETTER: change, TIE: "tie", WORSE: f"worse ({change})"}.get(verdict, verdict)


def compare(base: float, scheme: float, resolution: Resolution) -> str:
    """BETTER (the scheme lower by more than the resolution), WORSE, TIE or UNKNOWN."""
    if base is None or scheme is None or not (math.isfinite(base) and math.isfinite(scheme)):
        return UNKNOWN
    tol = resolution(base, scheme)
    if scheme < base - tol:
        return BETTER
    if scheme > base + tol:
        return WORSE
    return TIE


def key_of(row: Row, names: Sequence[str]) -> tuple[float, ...]:
    """A row's parameter values, rounded to 12 digits (the pairing key)."""
    return tuple(float(f"{float(row[n]):.12g}") for n in names)


def pair(base: Sequence[Row], scheme: Sequence[Row], names: Sequence[str]
         ) -> list[tuple[Row, Row]]:
    """(baseline row, scheme row) with equal values of the parameters ``names``; every row
    of ``scheme`` must find its baseline (a ValueError names the first that does not)."""
    by = {key_of(r, names): r for r in base}
    out = []
    for r in scheme:
        b = by.get(key_of(r, names))
        if b is None:
            raise ValueError(f"no baseline run at {dict(zip(names, key_of(r, names)))}")
        out.append((b, r))
    return out


def value(row: Row, metric: str) -> float:
    """The row's metric, nan where the run failed or the metric is missing."""
    x = row.get(metric) if row.get("status", "ok") == "ok" else None
    return float("nan") if x is None else float(x)


# --- a scheme against its baseline over a grid --------------------------------------------
@dataclass(frozen=True)
class Axis:
    """A varied parameter, shown as its ratio to the design value ('Fc x 1.2'), or with
    ``relative=False`` as its value ('S = 1e+04'), the design value then the reference."""

    name: str  # 'instance.parameter'
    label: str
    design: float
    relative: bool = True
    unit: str = "-"  # of an absolute axis

    def scale(self, v: float) -> float:
        return float(f"{v / self.design if self.relative else v:.10g}")

    @property
    def one(self) -> float:
        """The scale of the design value."""
        return 1.0 if self.relative else self.scale(self.design)

    def at(self, x: float) -> str:
        return f"{self.label} x {fmt(x)}" if self.relative else f"{self.label} = {x:.3g}"


@dataclass(frozen=True)
class Point:
    """One grid point: its scales per axis, both metric values and the verdict."""

    scales: tuple[float, ...]
    base: float
    scheme: float
    verdict: str

    @property
    def difference(self) -> float:
        """scheme - baseline (positive: the scheme is worse)."""
        return self.scheme - self.base


@dataclass
class MismatchMap:
    """One metric of a scheme and its baseline over a grid of plant parameters."""

    metric: str
    what: str  # e.g. 'the steady-state error'
    unit: str
    resolution: Resolution
    axes: tuple[Axis, ...]
    grid: tuple[tuple[float, ...], ...]  # the scales of each axis, ascending
    points: dict[tuple[int, ...], Point]

    @classmethod
    def build(cls, pairs: Sequence[tuple[Row, Row]], axes: Sequence[Axis], metric: str,
              what: str, unit: str, resolution: Resolution,
              scheme_metric: str | None = None) -> MismatchMap:
        grid = tuple(tuple(sorted({a.scale(float(b[a.name])) for b, _ in pairs}))
                     for a in axes)
        points = {}
        for b, s in pairs:
            scales = tuple(a.scale(float(b[a.name])) for a in axes)
            idx = tuple(g.index(x) for g, x in zip(grid, scales))
            vb, vs = value(b, metric), value(s, scheme_metric or metric)
            points[idx] = Point(scales, vb, vs, compare(vb, vs, resolution))
        return cls(metric, what, unit, resolution, tuple(axes), grid, points)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(g) for g in self.grid)

    def array(self, which: str) -> np.ndarray:
        """'base', 'scheme', 'difference' or 'reduction' (percent of the baseline, nan
        where the baseline is within the resolution) over the grid (nan: no point)."""
        a = np.full(self.shape, np.nan)
        for idx, p in self.points.items():
            a[idx] = (reduction(p.base, p.scheme, self.resolution(p.base, p.scheme))
                      if which == "reduction" else getattr(p, which))
        return a

    def design_index(self) -> tuple[int, ...] | None:
        """The grid index of the design point (every scale 1), if it is on the grid."""
        idx = []
        for a, g in zip(self.axes, self.grid):
            hit = [i for i, x in enumerate(g) if abs(x - a.one) <= 1e-9 * abs(a.one)]
            if not hit:
                return None
            idx.append(hit[0])
        return tuple(idx)

    def count(self, verdict: str) -> int:
        return sum(p.verdict == verdict for p in self.points.values())

    def box(self) -> tuple[tuple[float, float], ...] | None:
        """The largest axis-aligned box of grid points, all BETTER, containing the design
        point, as (low, high) scales per axis; None if the design point is not BETTER."""
        d = self.design_index()
        if d is None or d not in self.points or self.points[d].verdict != BETTER:
            return None
        best, size = None, 0
        ranges = [[(lo, hi) for lo in range(0, di + 1) for hi in range(di, n)]
                  for di, n in zip(d, self.shape)]
        for box in itertools.product(*ranges):
            cells = list(itertools.product(*(range(lo, hi + 1) for lo, hi in box)))
            if len(cells) <= size:
                continue
            if all(c in self.points and self.points[c].verdict == BETTER for c in cells):
                best, size = box, len(cells)
        assert best is not None
        return tuple((g[lo], g[hi]) for g, (lo, hi) in zip(self.grid, best))

    def worst(self) -> Point | None:
        """The measured point where the scheme does least well against its baseline."""
        measured = [p for p in self.points.values() if p.verdict != UNKNOWN]
        return max(measured, key=lambda p: p.difference) if measured else None

    def where(self, p: Point) -> str:
        return ", ".join(a.at(x) for a, x in zip(self.axes, p.scales))

    def losing(self) -> list[Point]:
        return [p for p in self.points.values() if p.verdict in (TIE, WORSE)]

    def statement(self, scheme: str, base: str, scale: float = 1.0) -> str:
        """The computed sentence: where ``scheme`` keeps its benefit over ``base``, where
        it loses it, the worst case (``scale``: display factor of the metric's unit)."""
        n = len(self.points)
        nb, nt, nw = self.count(BETTER), self.count(TIE), self.count(WORSE)
        nu = self.count(UNKNOWN)
        text = (f"With {scheme}, {self.what} is lower than with {base} by more than the "
                f"resolution at {nb} of {n} grid points")
        if nb == n:
            return text + " (everywhere on the grid)" + self._worst_text(scheme, base, scale)
        if nb == 0 and not nu:
            return (text + f" (nowhere on the grid: {nt} ties, {nw} worse than with {base})"
                    + self._worst_text(scheme, base, scale))
        box = self.box()
        if box is not None:
            span = "; ".join(f"{a.at(lo)}-{fmt(hi) if a.relative else f'{hi:.3g}'}"
                             for a, (lo, hi) in zip(self.axes, box))
            text += f"; around the design point it keeps that benefit over {span}"
            text += " (the largest box of such points that contains it)"
        elif self.design_index() is not None:
            text += "; it has no benefit at the design point itself"
        lost = self.losing()
        if lost:
            text += (f"; it loses the benefit at {len(lost)} points ({nt} ties, {nw} worse "
                     f"than {base})")
            text += self._region(lost)
        if nu:
            text += f"; {nu} points not measured (a run failed)"
        return text + self._worst_text(scheme, base, scale)

    def _region(self, lost: Sequence[Point]) -> str:
        """Where the lost points lie, per axis where they all lie on one side of 1."""
        sides = []
        for k, a in enumerate(self.axes):
            xs = [p.scales[k] for p in lost]
            if min(xs) == max(xs) and len(self.grid[k]) > 1:
                sides.append(f"{a.at(min(xs))}")
            elif min(xs) > a.one * (1.0 + 1e-9):
                sides.append(f"{a.at(min(xs))} or more")
            elif max(xs) < a.one * (1.0 - 1e-9):
                sides.append(f"{a.at(max(xs))} or less")
        if sides:
            return ", all at " + " and ".join(sides)
        shown = sorted(lost, key=lambda p: p.scales)[:4]
        more = f" and {len(lost) - len(shown)} more" if len(lost) > len(shown) else ""
        return ": " + "; ".join(f"({self.where(p)})" for p in shown) + more

    def _worst_text(self, scheme: str, base: str, scale: float) -> str:
        w = self.worst()
        if w is None:
            return "."
        what = "Least benefit" if w.verdict == BETTER else "Worst case"
        return (f". {what} at {self.where(w)}: {fmt(w.scheme * scale)} {self.unit} with "
                f"{scheme} against {fmt(w.base * scale)} {self.unit} with {base} "
                f"({change_text(w.base, w.scheme, self.resolution)}).")

    def data(self) -> dict[str, Any]:
        """The map as plain data (findings.json)."""
        return {"metric": self.metric, "unit": self.unit,
                "axes": [a.name for a in self.axes],
                "points": [{"scales": list(p.scales), "base": p.base, "scheme": p.scheme,
                            "verdict": p.verdict} for p in self.points.values()],
                "box": self.box(), "counts": {v: self.count(v) for v in
                                              (BETTER, TIE, WORSE, UNKNOWN)}}


def map_finding(topic: str, m: MismatchMap, scheme: str, base: str, criterion: str,
                scale: float = 1.0) -> Finding:
    """The finding of one map: where ``scheme`` keeps its benefit over ``base``."""
    return Finding(topic, m.statement(scheme, base, scale), criterion, m.data())


# --- Monte Carlo --------------------------------------------------------------------------
CONFIDENCE = 0.95
CI_METHOD = "Wilson score"


@dataclass(frozen=True)
class Probability:
    """How often a scheme beat its baseline over independent draws: k of n (failed draws
    left out and counted), with the Wilson score interval at CONFIDENCE."""

    k: int
    n: int
    failed: int
    low: float
    high: float

    @property
    def p(self) -> float:
        return self.k / self.n if self.n else float("nan")

    def text(self) -> str:
        if not self.n:
            return "not judged: no draw was measured"
        note = f" ({self.failed} draws failed and are left out)" if self.failed else ""
        return (f"{self.k} of {self.n} draws: P = {self.p:.2f}, {100 * CONFIDENCE:g}% "
                f"{CI_METHOD} interval {self.low:.2f}-{self.high:.2f}{note}")

    def data(self) -> dict[str, Any]:
        return {"k": self.k, "n": self.n, "failed": self.failed, "p": self.p,
                "low": self.low, "high": self.high, "confidence": CONFIDENCE,
                "method": CI_METHOD}


def wilson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion k / n (scipy's)."""
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def beats(pairs: Sequence[tuple[Row, Row]], metric: str, resolution: Resolution,
          scheme_metric: str | None = None) -> Probability:
    """How often the scheme's metric is below the baseline's by more than the resolution."""
    verdicts = [compare(value(b, metric), value(s, scheme_metric or metric), resolution)
                for b, s in pairs]
    n = sum(v != UNKNOWN for v in verdicts)
    k = verdicts.count(BETTER)
    low, high = wilson(k, n) if n else (float("nan"), float("nan"))
    return Probability(k, n, len(verdicts) - n, low, high)


def monotone(xs: Sequence[float], ys: Sequence[float], tol: Callable[[float, float], float]
             ) -> str:
    """'rises', 'falls', 'flat' or 'not monotone' for ys over ascending xs (steps within
    ``tol`` count as flat)."""
    order = np.argsort(xs)
    y = [ys[i] for i in order]
    steps = [(b - a) if abs(b - a) > tol(a, b) else 0.0 for a, b in zip(y, y[1:])]
    if all(s == 0.0 for s in steps):
        return "flat"
    if all(s >= 0.0 for s in steps):
        return "rises"
    if all(s <= 0.0 for s in steps):
        return "falls"
    return "not monotone"


def mc_finding(topic: str, p: Probability, drawn: str, scheme: str, base: str, what: str,
               criterion: str) -> Finding:
    """The finding of a Monte-Carlo comparison: how often ``scheme`` beat ``base``."""
    return Finding(topic, f"With {drawn}, {what} is lower with {scheme} than with {base} "
                   f"in {p.text()}.", criterion + "; independent (Monte-Carlo) draws, so the "
                   "binomial interval applies", p.data())
