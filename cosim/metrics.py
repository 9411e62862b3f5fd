"""Figures of merit, defined once (``docs/scenarios/metrics.md``); e = r - y on the grid."""

from __future__ import annotations

import numpy as np


def rmd(e: np.ndarray) -> float:
    """Root mean square deviation sqrt(mean(e^2)) [modified_tustin_pid_ekf eq. 18]."""
    e = np.asarray(e, dtype=float)
    return float(np.sqrt(np.mean(e * e)))


def peak_error(e: np.ndarray) -> float:
    """max |e| [modified_tustin_pid_ekf eq. 19]."""
    return float(np.max(np.abs(e)))


def steady_state_error(e: np.ndarray, fraction: float = 0.1) -> dict[str, float]:
    """Mean of |e| over the last ``fraction`` of the run, with its min and max."""
    e = np.abs(np.asarray(e, dtype=float))
    tail = e[-max(1, int(round(fraction * len(e)))):]
    return {"mean": float(tail.mean()), "min": float(tail.min()), "max": float(tail.max())}


def settling_time(t: np.ndarray, e: np.ndarray, band: float) -> float:
    """The last time |e| leaves ``band`` (nan: not settled at the end; t[0]: always inside)."""
    outside = np.abs(np.asarray(e)) > band
    if outside[-1]:
        return float("nan")
    idx = np.nonzero(outside)[0]
    return float(t[0]) if len(idx) == 0 else float(t[idx[-1] + 1])


def reversals(v: np.ndarray) -> np.ndarray:
    """Indices where the velocity changes sign (a zero sample counts with the next sign)."""
    s = np.sign(np.asarray(v, dtype=float))
    nz = np.nonzero(s)[0]
    if len(nz) < 2:
        return np.array([], dtype=int)
    flips = np.nonzero(s[nz[1:]] != s[nz[:-1]])[0]
    return nz[flips + 1]


# --- liang2018 (DDVC steering gear) -------------------------------------------------------
def stuck(v: np.ndarray, fraction: float = 1e-3) -> np.ndarray:
    """Samples where |v| < ``fraction`` of the run's peak |v| ("stuck",
    docs/scenarios/metrics.md)."""
    a = np.abs(np.asarray(v, dtype=float))
    return a < fraction * float(np.max(a)) if len(a) else a.astype(bool)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index pairs of the True runs of ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    d = np.diff(m.astype(int))
    return list(zip(np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]))


def starting_dead_zone(t: np.ndarray, y: np.ndarray, t_cmd: float, change: float,
                       fraction: float = 0.01) -> float:
    """From the command change at ``t_cmd`` until y has moved by > ``fraction`` |change|.

    nan when the output never moves that far.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k0 = int(np.searchsorted(t, t_cmd - 1e-12))
    moved = np.nonzero(np.abs(y[k0:] - y[k0]) > fraction * abs(change))[0]
    return float(t[k0 + moved[0]] - t[k0]) if len(moved) else float("nan")


def stick_slip_intervals(t: np.ndarray, v: np.ndarray, e: np.ndarray, band: float,
                         t_from: float, fraction: float = 1e-3) -> list[tuple[float, float]]:
    """Intervals after ``t_from`` in which the output alternates between stuck and slipping
    while |e| > ``band``.

    Within each run of |e| > band (after ``t_from``), the interval goes from the start of
    the first stuck phase to the end of the last slipping phase that follows a stuck one;
    a run without a stuck phase followed by slipping has none (a stuck phase that lasts to
    the end of the run is rest, not stick-slip).
    """
    t = np.asarray(t, dtype=float)
    st = stuck(v, fraction)
    out = (np.abs(np.asarray(e, dtype=float)) > band) & (t >= t_from)
    found = []
    for a, b in _runs(out):
        s = st[a:b]
        phases = _runs(s)
        starts = [a + i for i, j in phases if a + j < b]  # stuck phases followed by slipping
        if not starts:
            continue
        last_stuck_end = max(a + j for i, j in phases if a + j < b)
        slip_after = _runs(~s[last_stuck_end - a:])
        end = last_stuck_end + (slip_after[0][1] if slip_after else 0)
        found.append((float(t[starts[0]]), float(t[min(end, len(t) - 1)])))
    return found


def stick_slip_duration(t: np.ndarray, v: np.ndarray, e: np.ndarray, band: float,
                        t_from: float, fraction: float = 1e-3) -> float:
    """Sum of the stick-slip intervals (docs/scenarios/metrics.md; the paper's 1.81 s is such
    a sum)."""
    return float(sum(b - a for a, b in stick_slip_intervals(t, v, e, band, t_from, fraction)))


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
    """Peak-to-peak of y minus its centred moving average over ``intervals`` (0 if none)."""
    t = np.asarray(t, dtype=float)
    if not intervals:
        return 0.0
    d = np.asarray(y, dtype=float) - centred_moving_average(t, y, window)
    sel = np.zeros(len(t), dtype=bool)
    for a, b in intervals:
        sel |= (t >= a) & (t <= b)
    return float(np.ptp(d[sel])) if sel.any() else 0.0


def flat_top_durations(t: np.ndarray, v: np.ndarray, t_reversals: np.ndarray,
                       fraction: float = 1e-3) -> list[float]:
    """Per reference reversal: how long the output stays stuck after it.

    The stuck phase counted is the first one ending after the reversal and starting before
    the next reversal; only its part after the reversal counts (0 when there is none).
    """
    t = np.asarray(t, dtype=float)
    phases = [(t[i], t[min(j, len(t) - 1)]) for i, j in _runs(stuck(v, fraction))]
    edges = list(np.asarray(t_reversals, dtype=float)) + [float(t[-1])]
    out = []
    for tr, tn in zip(edges[:-1], edges[1:]):
        hit = [(a, b) for a, b in phases if b > tr and a < tn]
        out.append(float(hit[0][1] - max(hit[0][0], tr)) if hit else 0.0)
    return out
