"""Scenario: integral action in presliding (Ruderman), Sec. 3 and Figs. 2-7.

Systems: the linearised loop (eqs. 7-10), the reduced first-order model (eqs. 11-12) as an
FMU behind a step source, and the full loop unit mass + presliding friction FMU + I-PD FMU.
Figures: 2 presliding curve, 3 root locus over dF/dz, 4 linearised step responses, 5 both
linear systems, 6 reduced model |e| over 200 s for three B, 7 full loop |e| over 200 s for
three S. Studies: step refinement (first 10 s at 0.1 and 0.01 ms), floating-point floor
(shifted vs unshifted coordinates), coupling error against the monolithic reference.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import control
import numpy as np
from scipy.optimize import brentq

from components.friction.presliding import PreslidingFriction

from ..accuracy.coupling_error import StudyCase, report_section
from ..accuracy.kernel_loop import simulate_kernels
from ..accuracy.reference import MonolithicReference, coupling_error
from ..atomic import write_text
from ..engine.master import simulate
from ..reporting import metrics
from ..reporting.report import (
    CSV_POINTS,
    REQUIREMENT,
    Claim,
    Outcome,
    claims_section,
    doc_link,
    figure,
    fmt,
    log_floor,
    positive,
    save,
    table,
    write_metrics,
    zeros_note,
)
from ..studies import study_link
from ..topologies.presliding import FC, KD, KI, KP, X_REF, X_START, presliding_loop, reduced_loop

NAME = "presliding_pid"
TITLE = "Integral action in presliding friction (Ruderman)"
DEFAULT_STEP_WHY = (
    "1 ms, the paper's fixed solver step (Sec. 3.3); the I-PD samples at every communication "
    "point, so it is also the controller's sample time. In the study the PID keeps 1 ms "
    "(its own step) and the mass and friction FMUs step at h.")
STUDY = (
    StudyCase("presliding_S1e3", "presliding", "mass.x", 0.3, True,
              "The first 0.3 s of the loop (S = 1e3 1/m): the mass moves one way only (the "
              "reference's v >= 0, no reversal), so the presliding force is a smooth function "
              "of time and the theoretical orders apply."),
)
B_VALUES = (0.01, 1.0, 100.0)
S_VALUES = (1e3, 1e4, 1e5)
K_VALUES = (0.0, 1e3, 1e6)
STEP = 1e-3  # the paper's fixed step [Sec. 3.3]; also the default communication step


@dataclass
class Settings:
    """Horizons of one reproduction (full, or --quick for a smoke run)."""

    horizon: float = 200.0  # Figs. 6-7 [paper]
    refine_horizon: float = 10.0  # [choice]: 200 s at 0.01 ms would take hours
    refine_steps: tuple[float, ...] = (1e-3, 1e-4, 1e-5)
    coupling_horizon: float = 2.0
    decimation: int = 10  # keep every 10th point of the 200 s runs (CSV size)

    @classmethod
    def quick(cls) -> Settings:
        return cls(horizon=20.0, refine_horizon=1.0, coupling_horizon=0.5, decimation=10)


# --- linear analysis (eqs. 7-10) ----------------------------------------------------------
def closed_loop(K: float) -> control.TransferFunction:
    """x / x_ref of the linearised loop, s^3 + Kd s^2 + (Kp + K) s + Ki (eq. 7, rhs Ki x_ref)."""
    return control.tf([KI], [1.0, KD, KP + K, KI])


def reduced_linear() -> control.TransferFunction:
    """Eq. 11-12 with B = 0: (Kp/Ki) x' + x = x_ref."""
    return control.tf([KI], [KP, KI])


def settling(t: np.ndarray, y: np.ndarray, band: float = 0.02) -> float:
    return metrics.settling_time(t, 1.0 - y, band)


def linear_analysis(out: Path, o: Outcome) -> str:
    # Fig. 3: root locus over K = dF/dz in [0, 1e6]
    Ks = np.concatenate([[0.0], np.logspace(0, 6, 400)])
    roots = np.array([np.sort_complex(np.roots([1.0, KD, KP + K, KI])) for K in Ks])
    o.add("root locus", "largest real part over dF/dz in [0, 1e6]", float(roots.real.max()),
          "1/s", paper="stable for every dF/dz >= 0 when Kp > Ki/Kd (eqs. 8-9)",
          note=f"Kp - Ki/Kd = {KP - KI / KD:.4g} N/m")
    fig, ax = figure(size=(6.0, 4.2))
    for j in range(3):
        sc = ax.scatter(roots[:, j].real, roots[:, j].imag, c=np.log10(Ks + 1.0), s=4,
                        cmap="viridis")
    ax.plot(roots[0].real, roots[0].imag, "kx", ms=8, label="dF/dz = 0: poles -20, -30, -40")
    ax.plot([0], [0], "ko", mfc="none", ms=8, label="zero of b(s) = s")
    fig.colorbar(sc, ax=ax, label="log10(1 + dF/dz [N/m])")
    ax.set(xlabel="Re s [1/s]", ylabel="Im s [1/s]", xlim=(-95, 5),
           title="Fig. 3: root locus over K = dF/dz (1 + K s / a(s) = 0)")
    ax.legend(loc="upper left")
    save(fig, out / "fig3_root_locus.png")

    # Fig. 4: linearised step responses for K = 0, 1e3, 1e6
    fig, axes = figure(1, 3, size=(10.0, 3.2))
    rows = []
    for ax, K in zip(axes, K_VALUES):
        poles = np.roots([1.0, KD, KP + K, KI])
        dominant = poles[np.argmax(poles.real)]
        T_end = max(0.5, 8.0 / abs(dominant.real))
        t = np.linspace(0.0, T_end, 4000)
        resp = control.step_response(closed_loop(K), t)
        ts = settling(resp.time, resp.outputs)
        rows.append((K, dominant.real, -1.0 / dominant.real, ts))
        ax.plot(resp.time, resp.outputs, label=f"dF/dz = {K:g} N/m")
        ax.set(xlabel="t [s]", ylabel="x [m]", title=f"Fig. 4: dF/dz = {K:g} N/m")
        ax.legend(loc="lower right")
        o.add(f"K={K:g}", "dominant pole", dominant.real, "1/s", note="linearised loop")
        o.add(f"K={K:g}", "settling time 2% (linearised)", ts, "s",
              paper="higher dF/dz, slower response")
    save(fig, out / "fig4_linearised_steps.png")

    # Fig. 5: the two linear systems (B = 0 and dF/dz = 0)
    t = np.linspace(0.0, 1.0, 2001)
    r3 = control.step_response(closed_loop(0.0), t)
    r1 = control.step_response(reduced_linear(), t)
    diff = float(np.max(np.abs(r3.outputs - r1.outputs)))
    ts3, ts1 = settling(t, r3.outputs), settling(t, r1.outputs)
    fig, axes = figure(1, 2, size=(9.0, 3.2), sharey=True)
    axes[0].plot(t, r1.outputs, label="eqs. 11-12, B = 0: (Kp/Ki) x' + x = x_ref")
    axes[1].plot(t, r3.outputs, color="C1", label="eq. 6, dF/dz = 0 (poles -20, -30, -40)")
    for ax, lab in zip(axes, ("(a)", "(b)")):
        ax.set(xlabel="t [s]", ylabel="x [m]", title=f"Fig. 5 {lab}")
        ax.legend(loc="lower right")
    save(fig, out / "fig5_linear_systems.png")
    o.add("B=0 reduced", "settling time 2%", ts1, "s")
    o.add("dF/dz=0 third order", "settling time 2%", ts3, "s")
    o.add("Fig. 5", "max |x_reduced - x_third_order|", diff, "m", paper="similar responses")

    text = table(["dF/dz [N/m]", "dominant pole [1/s]", "time constant [s]",
                  "2% settling [s]"], rows)
    os1 = float(np.max(r1.outputs) - 1.0)
    os3 = float(np.max(r3.outputs) - 1.0)
    slope1 = float((r1.outputs[1] - r1.outputs[0]) / (t[1] - t[0]))
    slope3 = float((r3.outputs[1] - r3.outputs[0]) / (t[1] - t[0]))
    o.add("B=0 reduced", "overshoot", os1, "m")
    o.add("dF/dz=0 third order", "overshoot", os3, "m")
    return (
        "## Linear analysis (eqs. 7-10, Figs. 3-5)\n\n"
        "Characteristic polynomial s^3 + Kd s^2 + (Kp + K) s + Ki with K = dF/dz, gains "
        f"Kd = {KD:g}, Kp = {KP:g}, Ki = {KI:g} (poles -20, -30, -40 at K = 0). Computed with "
        "python-control.\n\n" + text + "\n\n"
        "![Fig. 3](fig3_root_locus.png)\n\n![Fig. 4](fig4_linearised_steps.png)\n\n"
        f"Routh (eqs. 8-9): Kp - Ki/Kd = {KP - KI / KD:.4g} N/m > 0, and the largest real "
        f"part of the closed-loop poles over dF/dz in [0, 1e6] N/m is "
        f"{roots.real.max():.3g} 1/s: "
        + ("stable over the whole locus." if roots.real.max() < 0 else
           "a pole crosses into the right half-plane.") + "\n\n"
        f"Fig. 5: 2% settling {fmt(ts1)} s (reduced, B = 0, time constant Kp/Ki = "
        f"{KP / KI:.3g} s) vs {fmt(ts3)} s (third order, dF/dz = 0); overshoot {fmt(os1)} m vs "
        f"{fmt(os3)} m; the responses differ by at most {fmt(diff)} m; initial slope "
        f"{fmt(slope1)} m/s vs {fmt(slope3)} m/s ("
        + ("both aperiodic" if max(os1, os3) < 0.02 else "not both aperiodic")
        + f", settling times {ts1 / ts3:.2g} times apart).\n\n"
        "![Fig. 5](fig5_linear_systems.png)\n"
    )


# --- Fig. 2: the presliding curve ---------------------------------------------------------
def presliding_curve(out: Path) -> str:
    S = 1e3
    k = PreslidingFriction(Fc=FC, S=S, x0=0.0)
    path = np.concatenate([np.linspace(0, 0.6, 300), np.linspace(0.6, 0.2, 200),
                           np.linspace(0.2, 0.45, 150), np.linspace(0.45, -1.5, 600),
                           np.linspace(-1.5, 1.5, 800)]) / S
    F = [k.commit(float(x)) for x in path]
    closure = abs(_force_after([0.6, 0.2, 0.45, 0.1], S) - _force_after([0.6, 0.1], S))
    fig, ax = figure(size=(5.5, 4.0))
    ax.plot(path * S, F, lw=1.2, label="presliding friction, Fc = 1 N, S = 1e3 1/m")
    w = np.linspace(0, 1.2, 300)
    ax.plot(w, [FC * math.copysign(1, x) * _phi(abs(x)) for x in w], "k:", lw=0.8,
            label="virgin curve Fc phi(S x)")
    ax.set(xlabel="S x [-] (displacement x in units of 1/S)", ylabel="F [N]",
           title="Fig. 2: presliding friction with onset and reversals")
    ax.legend(loc="lower right")
    save(fig, out / "fig2_presliding_curve.png")
    return ("## Presliding friction (Fig. 2)\n\nOnset on the virgin curve, a reversal at "
            "S x = 0.6, a minor loop from S x = 0.2 to 0.45 and back, a large reversal into "
            "negative gross sliding and back. At S x = 0.1 on the way down the force with "
            f"the minor loop differs from the force without it by {closure:.2g} N: "
            + ("the minor loop closed where it started and the branch continues as if it "
               "had never been (wiping-out)." if closure < 1e-9 * FC else
               "the minor loop left a trace (no wiping-out).")
            + "\n\n![Fig. 2](fig2_presliding_curve.png)\n")


def _force_after(turns: list[float], S: float) -> float:
    """The presliding force at the end of a path from 0 through the turning points
    ``turns`` (in units of 1/S), walked in fine steps."""
    k = PreslidingFriction(Fc=FC, S=S, x0=0.0)
    x, F = 0.0, 0.0
    for target in turns:
        for xi in np.linspace(x, target, 400)[1:]:
            F = k.commit(float(xi) / S)
        x = target
    return F


def _phi(w: float) -> float:
    from components.friction.presliding import phi

    return phi(w)


# --- Fig. 6: reduced model --------------------------------------------------------------
def exact_reduced_error(t: float, B: float) -> float:
    """e(t) from B/e - Kp ln e = Ki t + B (x(0) = 0, x_ref = 1), solved in log e."""
    if t == 0.0:
        return 1.0
    f = lambda s: B * math.exp(-s) - KP * s - KI * t - B  # noqa: E731  s = ln e
    return math.exp(brentq(f, -200.0, 0.0, xtol=1e-14))


def reduced_runs(out: Path, st: Settings, o: Outcome) -> str:
    fig, ax = figure(size=(6.0, 4.0))
    rows = []
    for B in B_VALUES:
        res = simulate(reduced_loop(B), st.horizon, STEP, decimation=st.decimation,
                       record=["reference.r", "reduced.x", "reduced.e"],
                       csv=out / f"fig6_reduced_B{B:g}.csv", progress=f"reduced B={B:g}",
                       csv_points=CSV_POINTS)
        e = np.abs(res["reduced.e"])
        drawn, zeros = positive(e)
        ax.semilogy(res.time, drawn, label=f"B = {B:g} N{zeros_note(zeros)}")
        exact_end = exact_reduced_error(res.time[-1], B)
        ss = metrics.steady_state_error(e)
        tail = res.time >= 0.5 * res.time[-1]
        slope = np.polyfit(res.time[tail], np.log10(e[tail]), 1)[0]
        rows.append((B, e[-1], exact_end, e[-1] / exact_end - 1.0, ss["mean"], slope))
        o.add(f"B={B:g}", "|e| at end (FMU)", e[-1], "m", paper="never zero")
        o.add(f"B={B:g}", "|e| at end (exact solution)", exact_end, "m")
        o.add(f"B={B:g}", "steady-state |e| mean (last 10%)", ss["mean"], "m",
              note=f"min {ss['min']:.3e}, max {ss['max']:.3e}")
        o.add(f"B={B:g}", "slope of log10|e| over 2nd half", slope, "1/s",
              note="negative: still decreasing")
    ax.set(xlabel="t [s]", ylabel="|x_ref - x| [m]",
           title="Fig. 6: reduced model (eqs. 11-12), step error")
    ax.legend()
    save(fig, out / "fig6_reduced_error.png")
    return (
        "## Reduced first-order model (eqs. 11-12, Fig. 6)\n\n"
        "The FMU `FirstOrderPresliding` (RK4, 1 ms sub-steps) behind the step source, "
        f"{st.horizon:g} s at {STEP * 1e3:g} ms, against the exact solution "
        "B/e - Kp ln e = Ki t + B.\n\n"
        + table(["B [N]", "|e| end, FMU [m]", "|e| end, exact [m]", "rel. difference",
                 "mean |e| last 10% [m]", "d log10|e|/dt, 2nd half [1/s]"], rows)
        + "\n\nPaper: 'the convergence shapes are similar for all B and neither reaches zero'. "
        + _reduced_reading(rows) + "\n\n![Fig. 6](fig6_reduced_error.png)\n"
    )


def _reduced_reading(rows: list[tuple]) -> str:
    """What the reduced runs show, from their numbers."""
    decreasing = [r[0] for r in rows if r[5] < 0]
    worst = max(abs(r[3]) for r in rows)
    text = (f"Measured: the FMU's final error is within {worst:.1e} (relative) of the exact "
            "solution, which is positive for every t (B/e - Kp ln e grows without bound as "
            "e -> 0); ")
    if len(decreasing) == len(rows):
        text += ("every error is still decreasing at the end (negative slope), like "
                 "B/(Ki t) for large t: no case reaches zero in finite time.")
    else:
        flat = [f"{r[0]:g}" for r in rows if r[5] >= 0]
        text += f"for B = {', '.join(flat)} N the error no longer decreases at the end."
    return text


# --- Fig. 7: full loop ------------------------------------------------------------------
# The floor of the loop's resolution: the friction force is resolved to ulp(Fc), which moves
# the rest position by ulp(Fc)/Kp (section 'Floating-point floor'); below MARGIN times it a
# trend of |e| is round-off jitter, not the loop's [choice].
FLOOR = float(np.spacing(FC) / KP)
MARGIN = 10.0
# [choice, revised] the trend is read after the step's transient: its slowest pole without
# presliding stiffness is -20 1/s, so by 0.5 s the transient has decayed by e^-10. A first
# choice (from 1 s, over at least 1 s) did not fit the stretch that can be resolved: the
# S = 1e3 error reaches the floor at 1.87 s, so only 0.86 s were left after 1 s and the row
# failed on its window, not on the loop.
T_TREND = 0.5
MIN_SAMPLES = 10  # [choice] a slope is fitted through at least 10 recorded samples
FLAT = 0.01  # [choice] |slope of log10|e|| below 0.01 1/s: neither converging nor diverging


def trend_before_floor(t: np.ndarray, e: np.ndarray) -> dict[str, float]:
    """Slope of log10|e| from T_TREND on until |e| first falls to MARGIN x FLOOR, how many
    samples and seconds that stretch has, and when the floor was reached (nan: never)."""
    t, e = np.asarray(t, dtype=float), np.abs(np.asarray(e, dtype=float))
    keep = metrics.above_floor(t, e, MARGIN * FLOOR)
    hit = np.nonzero(~keep)[0]
    sel = keep & (t >= T_TREND)
    span = float(t[sel][-1] - t[sel][0]) if sel.sum() > 1 else 0.0
    return {"slope": metrics.log_slope(t[sel], e[sel]), "span": span,
            "samples": float(sel.sum()),
            "t_floor": float(t[hit[0]]) if len(hit) else float("nan")}


def decreasing_before_floor(trend: dict[str, float]) -> bool:
    """Ruderman's 'keeps decreasing' judged where it can be seen: a negative slope of
    log10|e| (below -FLAT) through at least MIN_SAMPLES samples above the floor."""
    return trend["samples"] >= MIN_SAMPLES and trend["slope"] < -FLAT


def aperiodic_pattern(slope: float, lo: float, hi: float) -> bool:
    """Ruderman's 'aperiodic pattern around an average' (Fig. 7): over the second half the
    level neither falls nor grows (|slope of log10|e|| < 0.01 1/s), it varies (max/min |e|
    over the last 10% > 2), and it lies above the floor (min > MARGIN x FLOOR), so it is the
    loop's pattern and not round-off jitter."""
    return abs(slope) < FLAT and hi / lo > 2.0 and lo > MARGIN * FLOOR


def loop_summary(res: Any) -> dict[str, float]:
    e = np.abs(res["pid.e"])
    ss = metrics.steady_state_error(e)
    t = res.time
    tail = t >= 0.5 * t[-1]
    trend = trend_before_floor(t, e)
    return {"ss_mean": ss["mean"], "ss_min": ss["min"], "ss_max": ss["max"],
            "slope": metrics.log_slope(t[tail], e[tail]),
            "slope_floor": trend["slope"], "span_floor": trend["span"],
            "samples_floor": trend["samples"],
            "t_floor": trend["t_floor"],
            "reversals": int(len(metrics.reversals(res["mass.v"]))),
            "min_e": float(np.min(e[1:]))}


def discrete_limit_level(S: float, h: float) -> float:
    """Presliding distance below which the local stiffness exceeds 2 Kd / h [std].

    dF/dz = -Fc S ln w on a branch (w = S z / 2), so dF/dz > 2 Kd / h for
    z < (2 / S) exp(-2 Kd / (h Fc S)): inside it the held-force loop is unstable in the
    discrete sense, so the error cannot settle below about this distance.
    """
    return 2.0 / S * math.exp(-2.0 * KD / (h * FC * S))


def full_runs(out: Path, st: Settings, o: Outcome) -> str:
    fig, ax = figure(size=(6.0, 4.0))
    rows = []
    for S in S_VALUES:
        res = simulate(presliding_loop(S), st.horizon, STEP, decimation=st.decimation,
                       record=["reference.r", "mass.x", "mass.v", "pid.e", "pid.u",
                               "friction.F"],
                       csv=out / f"fig7_loop_S{S:g}.csv", progress=f"loop S={S:g}",
                       csv_points=CSV_POINTS)
        drawn, zeros = positive(np.abs(res["pid.e"]))
        ax.semilogy(res.time, drawn, lw=0.7, label=f"S = {S:g} 1/m{zeros_note(zeros)}")
        s = loop_summary(res)
        level = discrete_limit_level(S, STEP)
        rows.append((S, s["ss_mean"], s["ss_min"], s["ss_max"], s["slope"], s["reversals"],
                     level))
        o.add(f"S={S:g}", "predicted discrete-instability level", level, "m",
              note="(2/S) exp(-2 Kd / (h Fc S))")
        o.add(f"S={S:g}", "steady-state |e| mean (last 10%)", s["ss_mean"], "m",
              paper="S=1e3 decreasing; higher S aperiodic around an average",
              note=f"min {s['ss_min']:.3e}, max {s['ss_max']:.3e}")
        o.add(f"S={S:g}", "slope of log10|e| over 2nd half", s["slope"], "1/s")
        o.add(f"S={S:g}", "slope of log10|e| before the floor", s["slope_floor"], "1/s",
              note=f"from {T_TREND:g} s over {s['span_floor']:.3g} s, until |e| <= "
                   f"{MARGIN:g} ulp(Fc)/Kp")
        o.add(f"S={S:g}", "stretch above the floor", s["span_floor"], "s")
        o.add(f"S={S:g}", "samples above the floor", s["samples_floor"], "")
        o.add(f"S={S:g}", "time |e| reaches the floor", s["t_floor"], "s",
              note=f"{MARGIN:g} ulp(Fc)/Kp = {MARGIN * FLOOR:.2g} m; nan: never")
        o.add(f"S={S:g}", "steady-state |e| min (last 10%)", s["ss_min"], "m")
        o.add(f"S={S:g}", "steady-state |e| max (last 10%)", s["ss_max"], "m")
        o.add(f"S={S:g}", "velocity reversals (sampled every 10 ms)", s["reversals"], "")
    ax.set(xlabel="t [s]", ylabel="|x_ref - x| [m]",
           title=f"Fig. 7: PID loop with presliding friction, h = {STEP * 1e3:g} ms")
    ax.legend()
    save(fig, out / "fig7_loop_error.png")
    return (
        "## Full loop with the presliding friction FMU (eq. 6, Fig. 7)\n\n"
        f"Unit mass + presliding friction + I-PD FMUs, {st.horizon:g} s at "
        f"{STEP * 1e3:g} ms (exact exchange, no artificial delay); the error is recorded every "
        f"{st.decimation} steps.\n\n"
        + table(["S [1/m]", "mean |e| last 10% [m]", "min [m]", "max [m]",
                 "d log10|e|/dt, 2nd half [1/s]", "reversals",
                 "level where dF/dz = 2 Kd/h [m]"], rows)
        + "\n\nThe last column is a prediction, not a fit: the presliding distance z below "
          "which the branch stiffness -Fc S ln(S z / 2) exceeds 2 Kd / h, where the held-force "
          "loop is unstable in the discrete sense (`docs/scenarios/presliding_pid.md`). An "
          "error pattern that settles "
          "around it is a step artefact; the step refinement below tests that.\n\n"
          "![Fig. 7](fig7_loop_error.png)\n"
    )


def refinement(out: Path, st: Settings, o: Outcome) -> str:
    fig, axes = figure(1, len(S_VALUES), size=(11.0, 3.4), sharey=True)
    rows = []
    for ax, S in zip(axes, S_VALUES):
        for h in st.refine_steps:
            dec = max(1, int(round(1e-3 / h)))
            res = simulate_kernels(presliding_loop(S), st.refine_horizon, h, decimation=dec,
                                   record=["mass.x", "mass.v", "pid.e"],
                                   progress=f"refine S={S:g} h={h:g}")
            s = loop_summary(res)
            drawn, zeros = positive(np.abs(res["pid.e"]))
            ax.semilogy(res.time, drawn, lw=0.6, label=f"h = {h * 1e3:g} ms{zeros_note(zeros)}")
            rows.append((S, h, s["ss_mean"], s["ss_min"], s["ss_max"], s["slope"],
                         s["reversals"], discrete_limit_level(S, h)))
            o.add(f"S={S:g} h={h:g}", f"mean |e| over last 10% of {st.refine_horizon:g} s",
                  s["ss_mean"], "m")
            o.add(f"S={S:g} h={h:g}", "velocity reversals (1 ms samples)", s["reversals"], "")
        ax.set(xlabel="t [s]", title=f"S = {S:g} 1/m", ylabel="|x_ref - x| [m]")
        ax.legend(loc="upper right")
    save(fig, out / "refinement.png")
    return (
        f"## Step refinement (first {st.refine_horizon:g} s)\n\n"
        "With F held over a step the loop is unstable in the discrete sense while the local "
        f"presliding stiffness exceeds about 2 Kd / h ({2 * KD / 1e-3:.3g} N/m at 1 ms), which "
        "happens just after every reversal at high S. Each S is rerun at finer steps "
        "(reversals counted on a common 1 ms grid); the loop's exact exchange is computed "
        "on the FMUs' kernels in this process (`cosim.kernel_loop`: bitwise the "
        "co-simulation's numbers, without the FMI layer):\n\n"
        + table(["S [1/m]", "h [s]", "mean |e| last 10% [m]", "min [m]", "max [m]",
                 "d log10|e|/dt [1/s]", "reversals", "predicted level [m]"], rows)
        + "\n\n![refinement](refinement.png)\n"
    )


def floating_point_floor(out: Path, st: Settings, o: Outcome) -> str:
    S = S_VALUES[0]
    shifted = simulate(presliding_loop(S), st.horizon, STEP, decimation=st.decimation,
                       record=["pid.e", "mass.v", "mass.x"], progress="floor shifted")
    plain = simulate(presliding_loop(S, x_start=0.0, x_ref=1.0), st.horizon, STEP,
                     decimation=st.decimation, record=["pid.e", "mass.v", "mass.x"],
                     progress="floor unshifted")
    es, ep = np.abs(shifted["pid.e"]), np.abs(plain["pid.e"])
    nz = ep[ep > 0]
    floor_plain = float(np.min(nz)) if len(nz) else 0.0
    zeros = int(np.sum(ep == 0.0))
    o.add("x_ref=1 (unshifted)", "smallest nonzero |e|", floor_plain, "m",
          note=f"{zeros} samples with e exactly 0")
    o.add("x_ref=0 (shifted)", "smallest |e|", float(np.min(es[1:])), "m")
    fig, ax = figure(size=(6.0, 3.8))
    drawn, zp = positive(ep)
    ax.semilogy(plain.time, drawn, lw=0.7, label=f"x: 0 -> 1 (unshifted){zeros_note(zp)}")
    drawn, zs = positive(es)
    ax.semilogy(shifted.time, drawn, lw=0.7, label=f"x: -1 -> 0 (shifted){zeros_note(zs)}")
    ax.axhline(np.spacing(1.0) / 2, color="k", ls=":", label="half ulp of 1.0 (1.1e-16)")
    ax.set(xlabel="t [s]", ylabel="|x_ref - x| [m]", title=f"Floating-point floor, S = {S:g}")
    ax.legend()
    save(fig, out / "floating_point_floor.png")
    return (
        "## Floating-point floor\n\n"
        "Doubles are spaced 1.1e-16 just below 1.0 (2.2e-16 above), so near x = 1 the error "
        "cannot be resolved below that. Unshifted (x from 0 to 1) the smallest nonzero |e| "
        f"is {fmt(floor_plain)} m and {zeros} recorded samples have e exactly 0 (x rounded "
        "onto 1.0); shifted (x from -1 to 0, as every other run here) the smallest |e| is "
        f"{fmt(float(np.min(es[1:])))} m. The integrator and the position use compensated "
        "(Neumaier) sums, so increments e h below one ulp of the integral are not lost. What "
        "remains is the resolution of the actuation itself: u is a double near Fc = "
        f"{FC:g} N, resolved to ulp(Fc) = {np.spacing(FC):.2e} N, which moves the rest "
        f"position by about ulp(Fc) / Kp = {np.spacing(FC) / KP:.1e} m where Kp alone holds "
        "the mass, less where the presliding stiffness adds to Kp; the shifted run's "
        f"smallest |e| is {float(np.min(es[1:])) / (np.spacing(FC) / KP):.1e} times that "
        "estimate.\n\n![floor](floating_point_floor.png)\n"
    )


def coupling(out: Path, st: Settings, o: Outcome) -> str:
    rows = []
    fig, axes = figure(1, len(S_VALUES), size=(11.0, 3.2))
    for ax, S in zip(axes, S_VALUES):
        system = presliding_loop(S)
        ref = MonolithicReference(system).run(st.coupling_horizon, STEP)
        for mode in ("exact", "delayed"):
            res = simulate(system, st.coupling_horizon, STEP, mode=mode)
            rev = metrics.reversals(ref["mass.v"])
            first = int(rev[0]) if len(rev) else len(ref) - 1
            t_rev = float(ref.time[first]) if len(rev) else float("nan")
            d = np.abs(res["mass.x"] - ref["mass.x"])
            ce = coupling_error(res, ref, "mass.x")
            rows.append((S, mode, t_rev, float(np.max(d[:first + 1])), ce["max_abs"],
                         ce["relative"]))
            o.add(f"S={S:g} {mode}", "coupling error mass.x to 1st reversal",
                  float(np.max(d[:first + 1])), "m",
                  note=f"1st reversal at {t_rev:.3f} s" if len(rev) else
                  f"no reversal within {st.coupling_horizon:g} s")
            o.add(f"S={S:g} {mode}", f"coupling error mass.x over {st.coupling_horizon:g} s",
                  ce["max_abs"], "m", note=f"relative {ce['relative']:.2e}")
            drawn, zeros = positive(d)
            ax.semilogy(res.time, drawn, lw=0.7, label=mode + zeros_note(zeros))
        if len(rev):
            ax.axvline(ref.time[first], color="k", ls=":", lw=0.8, label="1st reversal")
        cut = log_floor(ax, 8)
        ax.set(xlabel="t [s]", ylabel="|x_cosim - x_ref| [m]",
               title=f"S = {S:g} 1/m" + (f"\n({cut})" if cut else ""))
        ax.legend(loc="lower right")
    save(fig, out / "coupling_error.png")
    return (
        "## Coupling error (co-simulation vs monolithic reference)\n\n"
        "Reference: the same kernels in one solve_ivp run (DOP853, rtol 1e-11), the I-PD "
        "sampled at the same 1 ms instants, the friction force following x(t) continuously "
        "with a segment end at every velocity reversal. Co-simulation: F held over each "
        "1 ms step.\n\n"
        + "A dash: the reference has no velocity reversal within the horizon.\n\n"
        + table(["S [1/m]", "mode", "1st reversal [s]", "max |dx| to 1st reversal [m]",
                 f"max |dx| over {st.coupling_horizon:g} s [m]", "relative"], rows)
        + "\n\n" + _coupling_reading(rows, st.coupling_horizon)
        + "\n\n![coupling](coupling_error.png)\n"
    )


def _coupling_reading(rows: list[tuple], horizon: float) -> str:
    """The exact and delayed modes compared, and whether a reversal fell in the horizon."""
    ratio = [d[4] / e[4] for e, d in zip(rows[::2], rows[1::2]) if e[4] > 0]
    text = ("Holding F over a step costs an impulse of about Fc h / 2 per step, so the exact "
            "exchange's error is first order in h (the study below measures the order). "
            "The delayed mode adds a one-step delay to every direct feedthrough (the I-PD's u "
            "on x and v, the friction's F on x): its error is "
            f"{min(ratio):.3g} to {max(ratio):.3g} times the exact exchange's here. ")
    reversed_ = [f"{r[0]:g}" for r in rows[::2] if np.isfinite(r[2])]
    if reversed_:
        text += (f"For S = {', '.join(reversed_)} 1/m the reference reverses within the "
                 f"{horizon:g} s: past a reversal the loop is sensitive (the discrete "
                 "instability above), and the difference measures that sensitivity, not the "
                 "coupling alone.")
    else:
        text += (f"No reference run reverses within {horizon:g} s, so the whole horizon "
                 "measures the coupling of a smooth motion.")
    return text


def run(out: Path, quick: bool = False) -> Outcome:
    """Run every study of the scenario, write figures, CSVs, metrics and the report."""
    st = Settings.quick() if quick else Settings()
    out.mkdir(parents=True, exist_ok=True)
    o = Outcome(NAME)
    t0 = time.perf_counter()
    sections = [
        presliding_curve(out),
        linear_analysis(out, o),
        reduced_runs(out, st, o),
        full_runs(out, st, o),
        refinement(out, st, o),
        floating_point_floor(out, st, o),
        coupling(out, st, o),
        report_section(out, NAME, DEFAULT_STEP_WHY, STUDY),
    ]
    o.seconds = time.perf_counter() - t0
    run_kind = "quick" if quick else "full"
    header = (
        f"# {TITLE}\n\n"
        f"The paper, its equations and every parameter with its provenance: "
        f"{doc_link('scenarios/presliding_pid.md', out)}.\n"
        f"{study_link(NAME, out)}\n"
        f"Run: {run_kind}, {o.seconds:.0f} s. Default communication step "
        f"{STEP * 1e3:g} ms: the paper's fixed solver step (Sec. 3.3).\n\n"
        "Choices [choice, fixed before any run]: I-PD form (integral on the error, P and D "
        f"on the measurement); shifted coordinates (x from {X_START:g} to {X_REF:g} m); "
        "presliding shape [std] phi(w) = w (1 - ln w) with Masing branches and wiping-out "
        "memory. Further [choice]: the friction model detects a reversal when a sampled x "
        "moves the other way and places it at the last sample; the I-PD samples at each "
        "communication point and integrates the held error exactly; PID output limits are "
        "left open (+-1e12 N, i.e. unsaturated) since the paper has none.\n\n"
    )
    claim_list = _claims(o, st)
    o.add_claims(claim_list)
    write_metrics(out / "metrics.csv", o.rows)
    claims = claims_section(claim_list, run_kind) + "\n" + _findings(o, st)
    write_text(out / "report.md", header + claims + "\n" + "\n".join(sections))
    o.report = out / "report.md"
    return o


FULL = Settings()


def _claims(o: Outcome, st: Settings) -> list[Claim]:
    """The paper's claims (Figs. 3-7, eqs. 8-12), each judged by its stated criterion or
    left out with the reason."""
    get = {(r["case"], r["metric"]): r["value"] for r in o.rows}
    out = []
    ts = [get[(f"K={K:g}", "settling time 2% (linearised)")] for K in K_VALUES]
    out.append(Claim.judged(
        "Higher presliding stiffness dF/dz, slower step response (Fig. 4)",
        "dF/dz = 0, 1e3, 1e6 N/m: slower and slower",
        ", ".join(f"{K:g}: {fmt(t)} s" for K, t in zip(K_VALUES, ts)) + " (2% settling)",
        "2% settling time strictly increasing with dF/dz", all(b > a for a, b in zip(ts, ts[1:]))))
    re_max = get[("root locus", "largest real part over dF/dz in [0, 1e6]")]
    out.append(routh_claim(KP, KI, KD, re_max))
    ts1, ts3 = get[("B=0 reduced", "settling time 2%")], get[("dF/dz=0 third order",
                                                             "settling time 2%")]
    os_ = max(get[("B=0 reduced", "overshoot")], get[("dF/dz=0 third order", "overshoot")])
    out.append(Claim.judged(
        "The two linear systems give similar step responses (Fig. 5)", "'similar'",
        f"2% settling {fmt(ts1)} s vs {fmt(ts3)} s, "
        + (f"overshoot at most {fmt(os_)} m" if os_ > 0 else "no overshoot") + ", max "
        f"difference {fmt(get[('Fig. 5', 'max |x_reduced - x_third_order|')])} m",
        "both aperiodic (overshoot < 2% of the step) and settling times within a factor 2",
        os_ < 0.02 and max(ts1, ts3) / min(ts1, ts3) <= 2.0))
    long_run = st.horizon >= FULL.horizon
    short = f"quick run: {st.horizon:g} s of the paper's {FULL.horizon:g} s"
    claim6 = "Reduced model: no B reaches zero error (Fig. 6, assumption (ii))"
    crit6 = (f"|e| > 0 at {FULL.horizon:g} s and within 1% of the exact solution for every "
             "B, and still decreasing (slope < 0)")
    claim6b = "Reduced model: similar convergence shapes for all B (Fig. 6)"
    crit6b = "slopes of log10|e| over the second half within 20% of each other"
    if long_run:
        end = [get[(f"B={B:g}", "|e| at end (FMU)")] for B in B_VALUES]
        exact = [get[(f"B={B:g}", "|e| at end (exact solution)")] for B in B_VALUES]
        slopes = [get[(f"B={B:g}", "slope of log10|e| over 2nd half")] for B in B_VALUES]
        out.append(Claim.judged(
            claim6, "B = 0.01, 1, 100: neither reaches zero",
            ", ".join(f"B = {B:g}: {fmt(e)} m" for B, e in zip(B_VALUES, end)) + " at the end",
            crit6, all(e > 0 and abs(e / x - 1) < 0.01 for e, x in zip(end, exact))
            and all(sl < 0 for sl in slopes)))
        out.append(Claim.judged(
            claim6b, "'similar'", "slopes " + ", ".join(fmt(sl) for sl in slopes) + " 1/s",
            crit6b, max(slopes) < 0 and min(slopes) / max(slopes) <= 1.2))
    else:
        out.append(Claim.not_judged(claim6, "B = 0.01, 1, 100: neither reaches zero", crit6,
                                    short))
        out.append(Claim.not_judged(claim6b, "'similar'", crit6b, short))
    claim7 = "S = 1e3: the error keeps decreasing without reaching zero (Fig. 7)"
    crit7 = (f"slope of log10|e| < -{FLAT:g} 1/s from {T_TREND:g} s until |e| reaches {MARGIN:g} "
             f"ulp(Fc)/Kp = {MARGIN * FLOOR:.2g} m (below it the error is round-off), through "
             f"at least {MIN_SAMPLES} samples")
    claim7b = "S = 1e4, 1e5: an aperiodic error pattern around an average value (Fig. 7)"
    crit7b = (f"over the second half |slope of log10|e|| < {FLAT:g} 1/s (neither converging nor "
              "diverging), max/min |e| over the last 10% > 2 (a pattern, not a rest) and min "
              f"|e| over the last 10% above {MARGIN:g} ulp(Fc)/Kp (the loop's, not round-off)")
    if long_run:
        c = "S=1000"
        trend = {"slope": get[(c, "slope of log10|e| before the floor")],
                 "span": get[(c, "stretch above the floor")],
                 "samples": get[(c, "samples above the floor")],
                 "t_floor": get[(c, "time |e| reaches the floor")]}
        reached = (f"|e| reaches the floor at {fmt(trend['t_floor'])} s"
                   if np.isfinite(trend["t_floor"]) else "|e| stays above the floor")
        out.append(Claim.judged(
            claim7, "decreasing, never zero",
            f"slope {fmt(trend['slope'])} 1/s over {fmt(trend['span'])} s "
            f"({trend['samples']:.0f} samples); {reached} (after "
            "it, 'never zero' cannot be told from the resolution)", crit7,
            decreasing_before_floor(trend)))
        parts, holds = [], True
        for S in S_VALUES[1:]:
            sl = get[(f"S={S:g}", "slope of log10|e| over 2nd half")]
            lo = get[(f"S={S:g}", "steady-state |e| min (last 10%)")]
            hi = get[(f"S={S:g}", "steady-state |e| max (last 10%)")]
            parts.append(f"S = {S:g}: slope {fmt(sl)} 1/s, max/min {hi / lo:.3g}, min "
                         f"{fmt(lo)} m")
            holds &= aperiodic_pattern(sl, lo, hi)
        out.append(Claim.judged(claim7b, "aperiodic, around an average", "; ".join(parts),
                                crit7b, holds))
    else:
        out.append(Claim.not_judged(claim7, "decreasing, never zero", crit7, short))
        out.append(Claim.not_judged(claim7b, "aperiodic, around an average", crit7b, short))
    return out


def routh_claim(kp: float, ki: float, kd: float, re_max: float) -> Claim:
    """Eqs. 8-9's condition Kp > Ki/Kd, computed for the gains: a requirement (arithmetic on
    the gains, Routh's criterion for s^3 + Kd s^2 + (Kp + K) s + Ki), not a result."""
    return Claim.not_judgeable(
        REQUIREMENT, "Stable for any dF/dz >= 0 when Kp > Ki/Kd (Routh, eqs. 8-9)",
        "Kp - Ki/Kd > 0", f"Kp - Ki/Kd = {kp - ki / kd:.4g} N/m; largest real part of the "
        f"poles over dF/dz in [0, 1e6]: {re_max:.3g} 1/s", "Kp - Ki/Kd > 0",
        "a design condition on the gains (the loop's stability follows from it by Routh's "
        "criterion), not a result of a run", kp - ki / kd > 0)


def _findings(o: Outcome, st: Settings) -> str:
    """What the reconstruction gives at 1 ms and after step refinement, from the numbers."""
    get = {(r["case"], r["metric"]): r["value"] for r in o.rows}
    finest = min(st.refine_steps)
    judged = st.refine_horizon >= FULL.refine_horizon
    lines, artefacts = [], []
    for S in S_VALUES:
        key = f"mean |e| over last 10% of {st.refine_horizon:g} s"
        coarse = get[(f"S={S:g} h={STEP:g}", key)]
        fine = get[(f"S={S:g} h={finest:g}", key)]
        level = get[(f"S={S:g}", "predicted discrete-instability level")]
        if not judged:
            verdict = "not judged: horizon too short"
        elif fine > 0.1 * coarse:
            verdict = "survives refinement"
        else:
            verdict = (f"a step artefact: it falls by {coarse / fine:.1e}x at "
                       f"h = {finest * 1e3:g} ms")
            artefacts.append((S, coarse, level))
        lines.append((f"{S:g}", coarse, fine, level, verdict))
    return (
        "## What the reconstruction gives\n\n"
        "A finding about the paper's numerics, not a claim of the paper: whether Fig. 7's "
        "error pattern is the loop's or its 1 ms fixed step's (criterion: the level at the "
        "finest step within a factor 10 of the level at 1 ms means it survives refinement). "
        f"Mean |e| over the last 10% of the first {st.refine_horizon:g} s at the default step "
        f"and at the finest step, beside the predicted discrete-instability level at "
        f"{STEP * 1e3:g} ms (a step artefact: the finer step lowers the level more than "
        "tenfold):\n\n"
        + table(["S [1/m]", f"h = {STEP * 1e3:g} ms [m]", f"h = {finest * 1e3:g} ms [m]",
                 "predicted level [m]", "the error level at the default step is"], lines)
        + "\n\n" + _verdict(artefacts, judged, st.refine_horizon) + "\n"
    )


def _verdict(artefacts: list[tuple[float, float, float]], judged: bool, horizon: float) -> str:
    if not judged:
        return (f"Not judged in this run: {horizon:g} s end before the loop settles to its "
                f"rest pattern (the full run refines the first {FULL.refine_horizon:g} s).")
    if not artefacts:
        return "No error level changes by more than tenfold with the step: no step artefact."
    ratios = ", ".join(f"{c / lv:.2g} times it for S = {S:g}" for S, c, lv in artefacts
                       if lv > 0)
    near = [f"{S:g}" for S, c, lv in artefacts if lv > 0 and 0.1 <= c / lv <= 10.0]
    return (f"For S = {', '.join(f'{S:g}' for S, _, _ in artefacts)} 1/m refining the step "
            "removes the error level of the paper's 1 ms step. Against the predicted level "
            "at which the held presliding force destabilises the sampled loop, the 1 ms level "
            f"lies at {ratios}"
            + (f"; within a factor 10 of it for S = {', '.join(near)} 1/m." if near else
               "; within a factor 10 for none.")
            + " In this reconstruction the aperiodic pattern of Fig. 7 is a property of the "
            "1 ms fixed-step simulation, while the continuous-time loop lets the integral "
            "action drive the error far lower (section 'Floating-point floor').")
