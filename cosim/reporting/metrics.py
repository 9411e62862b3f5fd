"""Figures of merit, defined once (``docs/scenarios/metrics.md``); e = r - y on the grid.

Each function's docstring names the paper definition it implements, in the project's words,
or says that it is the project's own choice where no paper defines the quantity.
``tests/test_metrics.py`` and ``tests/test_ddvc_metrics.py`` check every one on a
constructed signal with a known value.
"""

from __future__ import annotations

import numpy as np


def rmd(e: np.ndarray) -> float:
    """Root mean square deviation sqrt(mean(e^2)) over the run: the Tustin/EKF paper's RMD
    (its eq. 18, the square root of the mean squared difference between the reference and
    the output over all samples)."""
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e * e)))


def peak_error(e: np.ndarray) -> float:
    """max |e|: the Tustin/EKF paper's peak error P.E (its eq. 19, the largest absolute
    difference between the reference and the output over the run)."""
    return float(np.max(np.abs(e)))


def steady_state_error(e: np.ndarray, fraction: float = 0.1) -> dict[str, float]:
    """Mean of |e| over the last ``fraction`` of the run, with its min and max.

    No paper defines it [choice]: the papers read a final error off their figures; a mean
    over the tail (never the last sample alone) is what such a reading measures.
    """
    e = np.abs(np.asarray(e, dtype=float))
    tail = e[-max(1, int(round(fraction * len(e)))):]
    return {"mean": float(tail.mean()), "min": float(tail.min()), "max": float(tail.max())}


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """The last time |e| leaves ``band`` (nan: not settled at the end; t[0]: always inside).

    The textbook settling time (the band is the caller's; no paper here defines one).
    """
    outside = np.abs(np.asarray(e)) > band
    if outside[-1]:
        return float("nan")
    idx = np.nonzero(outside)[0]
    return float(t[0]) if len(idx) == 0 else float(t[idx[-1] + 1])


def reversals(v: np.ndarray) -> np.ndarray:
    """Indices where the velocity changes sign (a zero sample counts with the next sign).

    The direction changes at which the DDVC paper (Liang 2018, Fig. 6) sees flat tops.
    """
    s = np.sign(np.asarray(v, dtype=float))
    nz = np.nonzero(s)[0]
    if len(nz) < 2:
        return np.array([], dtype=int)
    flips = np.nonzero(s[nz[1:]] != s[nz[:-1]])[0]
    return nz[flips + 1]


def log_slope(t: np.ndarray, e: np.ndarray) -> float:
    """Least-squares slope of log10|e| against t [1/s] (nan with fewer than two samples).

    Ruderman's Figs. 6-7 judge convergence by the trend of |e| on a log axis; this is that
    trend as a number (negative: still decreasing). Zeros are taken as 1e-300.
    """
    t, e = np.asarray(t, dtype=float), np.abs(np.asarray(e, dtype=float))
    if len(t) < 2:
        return float("nan")
    return float(np.polyfit(t, np.log10(np.maximum(e, 1e-300)), 1)[0])


def above_floor(t: np.ndarray, e: np.ndarray, floor: float) -> np.ndarray:
    """The samples before |e| first falls to ``floor`` (a resolution below which |e| is
    round-off, not the loop's): what a trend may be judged on."""
    e = np.abs(np.asarray(e, dtype=float))
    hit = np.nonzero(e <= floor)[0]
    keep = np.ones(len(e), dtype=bool)
    if len(hit):
        keep[hit[0]:] = False
    return keep


# --- liang2018 (DDVC steering gear) -------------------------------------------------------
def stuck(v: np.ndarray, v_stuck: float) -> np.ndarray:
    """Samples where |v| < ``v_stuck``: the rudder "does not move" in the DDVC paper's
    sense (Liang 2018 Sec. 4: it sticks while the torque stays below the static friction).

    ``v_stuck`` is absolute, the same for every controller compared (the scenario states its
    physical argument: one angle-sensor count per controller sample).
    """
    return np.abs(np.asarray(v, dtype=float)) < v_stuck


def peak_fraction(v: np.ndarray, fraction: float) -> float:
    """``fraction`` of the run's peak |v|: a stuck threshold relative to the run, for the
    generic sweep metric only (a comparison of runs needs one absolute threshold)."""
    a = np.abs(np.asarray(v, dtype=float))
    return fraction * float(np.max(a)) if len(a) else 0.0


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs of ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    d = np.diff(m.astype(int))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def dead_zone(t: np.ndarray, v: np.ndarray, t_cmd: float, v_stuck: float) -> float:
    """How long the output stays stuck after the command changes at ``t_cmd``: the DDVC
    paper's starting dead zone (Liang 2018 Sec. 4, Fig. 5A: "from 0.23 s to 0.48 s", the
    time the rudder does not start while its torque is below the static friction).

    0 when it is already moving at ``t_cmd``; nan when it never moves.
    """
    t = np.asarray(t, dtype=float)
    k0 = int(np.searchsorted(t, t_cmd - 1e-12))
    moving = np.nonzero(~stuck(np.asarray(v)[k0:], v_stuck))[0]
    return float(t[k0 + moving[0]] - t[k0]) if len(moving) else float("nan")


def starting_dead_zone(t: np.ndarray, y: np.ndarray, t_cmd: float, change: float,
                       fraction: float = 0.01) -> float:
    """From the command change at ``t_cmd`` until y has moved by > ``fraction`` |change|.

    A position reading of the dead zone [choice], kept for the generic sweep metric; it
    counts every lag of the loop (a prefilter's too), so the DDVC claims use ``dead_zone``.
    nan when the output never moves that far.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k0 = int(np.searchsorted(t, t_cmd - 1e-12))
    moved = np.nonzero(np.abs(y[k0:] - y[k0]) > fraction * abs(change))[0]
    return float(t[k0 + moved[0]] - t[k0]) if len(moved) else float("nan")


def stick_slip_intervals(t: np.ndarray, v: np.ndarray, t_from: float, v_stuck: float,
                         e: np.ndarray | None = None,
                         band: float = 0.0) -> list[tuple[float, float]]:
    """Intervals after ``t_from`` in which the output alternates between stuck and slipping:
    the DDVC paper's stick-slip ("a repeated shift between the dynamic and static
    frictions", Liang 2018 Sec. 4; its 1.81 s is the sum 0.48-0.99 s plus 1.33-2.63 s).

    The interval goes from the start of the first stuck phase to the end of the last
    slipping phase that follows a stuck one; a stuck phase lasting to the end is rest, not
    stick-slip. With an error ``e`` and a ``band`` > 0 only the samples with |e| > band are
    searched, each out-of-band run on its own (the generic sweep metric; the paper has no
    band, so the DDVC claims search without one).
    """
    t = np.asarray(t, dtype=float)
    st = stuck(v, v_stuck)
    window = t >= t_from
    if e is not None and band > 0.0:
        window &= np.abs(np.asarray(e, dtype=float)) > band
    found = []
    for a, b in _runs(window):
        s = st[a:b]
        phases = [(i, j) for i, j in _runs(s) if a + j < b]  # stuck phases followed by slip
        if not phases:
            continue
        last_stuck_end = a + phases[-1][1]
        slip_after = _runs(~s[last_stuck_end - a:])
        end = last_stuck_end + (slip_after[0][1] if slip_after else 0)
        found.append((float(t[a + phases[0][0]]), float(t[min(end, len(t) - 1)])))
    return found


def stick_slip_duration(t: np.ndarray, v: np.ndarray, t_from: float, v_stuck: float,
                        e: np.ndarray | None = None, band: float = 0.0) -> float:
    """Sum of the stick-slip intervals (``stick_slip_intervals``; the paper's 1.81 s is
    such a sum)."""
    return float(sum(b - a for a, b in stick_slip_intervals(t, v, t_from, v_stuck, e, band)))


def centred_moving_average(t: np.ndarray, y: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of y over ``window`` seconds (edges: shrinking window)."""
    y = np.asarray(y, dtype=float)
    dt = float(np.median(np.diff(t)))
    half = max(1, int(round(window / dt / 2.0)))
    c = np.concatenate(([0.0], np.cumsum(y)))
    idx = np.arange(len(y))
    lo, hi = np.maximum(idx - half, 0), np.minimum(idx + half + 1, len(y))
    return (c[hi] - c[lo]) / (hi - lo)


def chattering_amplitude(t: np.ndarray, y: np.ndarray,
                         intervals: list[tuple[float, float]], window: float = 0.05) -> float:
    """Peak-to-peak of y minus its centred moving average over ``intervals`` (nan if none).

    The DDVC paper's "amplitude of chattering" (Liang 2018, Table 4: reduced by 85.7% with
    the PID) is the size of the rudder's oscillation while it chatters; the paper gives no
    formula, so the oscillation about the local mean [choice] is measured, not the travel.
    """
    t = np.asarray(t, dtype=float)
    sel = np.zeros(len(t), dtype=bool)
    for a, b in intervals:
        sel |= (t >= a) & (t <= b)
    if not sel.any():
        return float("nan")
    d = np.asarray(y, dtype=float) - centred_moving_average(t, y, window)
    return float(np.ptp(d[sel]))


def flat_top_durations(t: np.ndarray, v: np.ndarray, t_reversals: np.ndarray,
                       v_stuck: float) -> list[float]:
    """Per reference reversal: how long the output stays stuck after it, the DDVC paper's
    flat-topped phenomenon (Liang 2018, Fig. 6: the rudder stands still while the command
    changes direction).

    The stuck phase counted is the first one ending after the reversal and starting before
    the next reversal; only its part after the reversal counts (0 when there is none).
    """
    t = np.asarray(t, dtype=float)
    phases = [(t[i], t[min(j, len(t) - 1)]) for i, j in _runs(stuck(v, v_stuck))]
    edges = list(np.asarray(t_reversals, dtype=float)) + [float(t[-1])]
    out = []
    for tr, tn in zip(edges[:-1], edges[1:]):
        hit = [(a, b) for a, b in phases if b > tr and a < tn]
        out.append(float(hit[0][1] - max(hit[0][0], tr)) if hit else 0.0)
    return out
