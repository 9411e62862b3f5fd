"""Figures of merit, defined once (``shared/specs/metrics.md``); e = r - y on the grid."""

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
