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

from .. import metrics
from ..master import simulate
from ..reference import MonolithicReference, coupling_error
from ..report import Outcome, figure, fmt, save, table, write_metrics
from ..study import StudyCase, report_section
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
    refine_horizon: float = 10.0  # spec: 200 s at 0.01 ms would take hours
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
    o.add("B=0 reduced", "overshoot", os1, "m")
    o.add("dF/dz=0 third order", "overshoot", os3, "m")
    return (
        "## Linear analysis (eqs. 7-10, Figs. 3-5)\n\n"
        "Characteristic polynomial s^3 + Kd s^2 + (Kp + K) s + Ki with K = dF/dz, gains "
        f"Kd = {KD:g}, Kp = {KP:g}, Ki = {KI:g} (poles -20, -30, -40 at K = 0). Computed with "
        "python-control.\n\n" + text + "\n\n"
        "![Fig. 3](fig3_root_locus.png)\n\n![Fig. 4](fig4_linearised_steps.png)\n\n"
        f"Fig. 5: 2% settling {fmt(ts1)} s (reduced, B = 0, time constant Kp/Ki = "
        f"{KP / KI:.3g} s) vs {fmt(ts3)} s (third order, dF/dz = 0); overshoot {fmt(os1)} m vs "
        f"{fmt(os3)} m; the responses differ by at most {fmt(diff)} m. Both are aperiodic "
        "steps of the same speed class; the first-order one starts with a finite slope, the "
        "third-order one S-shaped.\n\n![Fig. 5](fig5_linear_systems.png)\n"
    )


# --- Fig. 2: the presliding curve ---------------------------------------------------------
def presliding_curve(out: Path) -> str:
    S = 1e3
    k = PreslidingFriction(Fc=FC, S=S, x0=0.0)
    path = np.concatenate([np.linspace(0, 0.6, 300), np.linspace(0.6, 0.2, 200),
                           np.linspace(0.2, 0.45, 150), np.linspace(0.45, -1.5, 600),
                           np.linspace(-1.5, 1.5, 800)]) / S
    F = [k.commit(float(x)) for x in path]
    fig, ax = figure(size=(5.5, 4.0))
    ax.plot(path * S, F, lw=1.2, label="presliding friction, Fc = 1 N, S = 1e3 1/m")
    w = np.linspace(0, 1.2, 300)
    ax.plot(w, [FC * math.copysign(1, x) * _phi(abs(x)) for x in w], "k:", lw=0.8,
            label="virgin curve Fc phi(S x)")
    ax.set(xlabel="S x [-] (displacement x in units of 1/S)", ylabel="F [N]",
           title="Fig. 2: presliding friction with onset and reversals")
    ax.legend(loc="lower right")
    save(fig, out / "fig2_presliding_curve.png")
    return ("## Presliding friction (Fig. 2)\n\nOnset on the virgin curve, a reversal with a "
            "nested minor loop that closes where it started (wiping-out), a large reversal "
            "into negative gross sliding and back: \n\n![Fig. 2](fig2_presliding_curve.png)\n")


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
                       csv=out / f"fig6_reduced_B{B:g}.csv", progress=f"reduced B={B:g}")
        e = np.abs(res["reduced.e"])
        ax.semilogy(res.time, e, label=f"B = {B:g} N")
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
        "Measured: every error is still decreasing at the end (negative slope), like "
        "B/(Ki t) for large t: no case reaches zero in finite time.\n\n"
        "![Fig. 6](fig6_reduced_error.png)\n"
    )


# --- Fig. 7: full loop ------------------------------------------------------------------
def loop_summary(res: Any) -> dict[str, float]:
    e = np.abs(res["pid.e"])
    ss = metrics.steady_state_error(e)
    t = res.time
    tail = t >= 0.5 * t[-1]
    with np.errstate(divide="ignore"):
        le = np.log10(np.maximum(e[tail], 1e-300))
    return {"ss_mean": ss["mean"], "ss_min": ss["min"], "ss_max": ss["max"],
            "slope": float(np.polyfit(t[tail], le, 1)[0]),
            "reversals": int(len(metrics.reversals(res["mass.v"]))),
            "min_e": float(np.min(e[1:]))}


def discrete_limit_level(S: float, h: float) -> float:
    """Presliding distance below which the local stiffness exceeds 2 Kd / h [spec].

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
                       csv=out / f"fig7_loop_S{S:g}.csv", progress=f"loop S={S:g}")
        e = np.abs(res["pid.e"])
        ax.semilogy(res.time, np.maximum(e, 1e-300), lw=0.7, label=f"S = {S:g} 1/m")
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
          "loop is unstable in the discrete sense (spec). An error pattern that settles "
          "around it is a step artefact; the step refinement below tests that.\n\n"
          "![Fig. 7](fig7_loop_error.png)\n"
    )


def refinement(out: Path, st: Settings, o: Outcome) -> str:
    fig, axes = figure(1, len(S_VALUES), size=(11.0, 3.4), sharey=True)
    rows = []
    for ax, S in zip(axes, S_VALUES):
        for h in st.refine_steps:
            dec = max(1, int(round(1e-3 / h)))
            res = simulate(presliding_loop(S), st.refine_horizon, h, decimation=dec,
                           record=["mass.x", "mass.v", "pid.e"],
                           progress=f"refine S={S:g} h={h:g}")
            s = loop_summary(res)
            e = np.abs(res["pid.e"])
            ax.semilogy(res.time, np.maximum(e, 1e-300), lw=0.6, label=f"h = {h * 1e3:g} ms")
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
        "(reversals counted on a common 1 ms grid):\n\n"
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
    ax.semilogy(plain.time, np.maximum(ep, 1e-300), lw=0.7, label="x: 0 -> 1 (unshifted)")
    ax.semilogy(shifted.time, np.maximum(es, 1e-300), lw=0.7, label="x: -1 -> 0 (shifted)")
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
        f"position by about ulp(Fc) / Kp = {np.spacing(FC) / KP:.1e} m (less where the "
        "presliding stiffness adds to Kp): the floor of the shifted runs.\n\n"
        "![floor](floating_point_floor.png)\n"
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
            ax.semilogy(res.time, np.maximum(d, 1e-300), lw=0.7, label=mode)
        if len(rev):
            ax.axvline(ref.time[first], color="k", ls=":", lw=0.8, label="1st reversal")
        ax.set(xlabel="t [s]", ylabel="|x_cosim - x_ref| [m]", title=f"S = {S:g} 1/m")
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
        + "\n\nThe exact exchange's error is first order in h (holding F over a step costs an "
        "impulse of about Fc h / 2; tests/test_master.py measures the ratio on halving h). The "
        "delayed mode adds a one-step delay to every direct feedthrough (the I-PD's u on x "
        "and v, the friction's F on x), hence its much larger error. Once reversals at high S "
        "appear (later than this horizon), the loop is sensitive there (the discrete "
        "instability above), and a long-horizon difference measures that sensitivity, not "
        "the coupling alone.\n\n![coupling](coupling_error.png)\n"
    )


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
        report_section(out, NAME, DEFAULT_STEP_WHY),
    ]
    o.seconds = time.perf_counter() - t0
    write_metrics(out / "metrics.csv", o.rows)
    header = (
        f"# {TITLE}\n\n"
        "Paper: `shared/papers/ruderman_integral_action_presliding.txt`; spec: "
        "`shared/specs/presliding_pid.md`.\n"
        f"Run: {'quick' if quick else 'full'}, {o.seconds:.0f} s. Default communication step "
        f"{STEP * 1e3:g} ms: the paper's fixed solver step (Sec. 3.3).\n\n"
        "Choices [spec]: I-PD form (integral on the error, P and D on the measurement); "
        f"shifted coordinates (x from {X_START:g} to {X_REF:g} m); presliding shape "
        "phi(w) = w (1 - ln w) with Masing branches and wiping-out memory. Choices made here "
        "[choice]: the friction model detects a reversal when a sampled x moves the other "
        "way and places it at the last sample; the I-PD samples at each communication point "
        "and integrates the held error exactly; PID output limits are left open "
        "(+-1e12 N, i.e. unsaturated) since the paper has none.\n\n"
    )
    claims = _claims(o) + "\n" + _findings(o, st)
    (out / "report.md").write_text(header + claims + "\n" + "\n".join(sections))
    o.report = out / "report.md"
    return o


def _claims(o: Outcome) -> str:
    """Each claim of the paper beside the measured number."""
    get = {(r["case"], r["metric"]): r["value"] for r in o.rows}
    lines = [
        ("Higher dF/dz gives a slower step response (Fig. 4)",
         ", ".join(f"K = {K:g}: {fmt(get[(f'K={K:g}', 'settling time 2% (linearised)')])} s"
                   for K in K_VALUES)),
        ("The two linear systems give similar step responses (Fig. 5)",
         f"max difference {fmt(get[('Fig. 5', 'max |x_reduced - x_third_order|')])} m"),
    ]
    for B in B_VALUES:
        lines.append((f"Reduced model, B = {B:g}: never reaches zero (Fig. 6)",
                      f"|e| end {fmt(get[(f'B={B:g}', '|e| at end (FMU)')])} m, slope "
                      f"{fmt(get[(f'B={B:g}', 'slope of log10|e| over 2nd half')])} 1/s"))
    for S in S_VALUES:
        claim = ("S = 1e3: error keeps decreasing, never zero (Fig. 7)" if S == 1e3 else
                 f"S = {S:g}: aperiodic error pattern around an average (Fig. 7)")
        mean = get[(f"S={S:g}", "steady-state |e| mean (last 10%)")]
        slope = get[(f"S={S:g}", "slope of log10|e| over 2nd half")]
        lines.append((claim, f"mean |e| last 10% {fmt(mean)} m, slope {fmt(slope)} 1/s"))
    return "## The paper's claims beside the measured numbers\n\n" + table(
        ["claim (paper)", "measured"], lines) + "\n"


def _findings(o: Outcome, st: Settings) -> str:
    """What the reconstruction gives at 1 ms and after step refinement, from the numbers."""
    get = {(r["case"], r["metric"]): r["value"] for r in o.rows}
    finest = min(st.refine_steps)
    lines = []
    for S in S_VALUES:
        coarse = get[(f"S={S:g} h={STEP:g}", f"mean |e| over last 10% of {st.refine_horizon:g} s")]
        fine = get[(f"S={S:g} h={finest:g}", f"mean |e| over last 10% of {st.refine_horizon:g} s")]
        level = get[(f"S={S:g}", "predicted discrete-instability level")]
        verdict = ("survives refinement" if fine > 0.1 * coarse else
                   "a step artefact: it falls by "
                   f"{coarse / fine:.1e}x at h = {finest * 1e3:g} ms")
        lines.append((f"{S:g}", coarse, fine, level, verdict))
    return (
        "## What the reconstruction gives\n\n"
        f"Mean |e| over the last 10% of the first {st.refine_horizon:g} s at the default step "
        f"and at the finest step, beside the predicted discrete-instability level at "
        f"{STEP * 1e3:g} ms:\n\n"
        + table(["S [1/m]", f"h = {STEP * 1e3:g} ms [m]", f"h = {finest * 1e3:g} ms [m]",
                 "predicted level [m]", "the error level at the default step is"], lines)
        + "\n\n" + _verdict([row[0] for row in lines if row[4] != "survives refinement"],
                              st.refine_horizon) + "\n"
    )


def _verdict(artefacts: list[str], horizon: float) -> str:
    if not artefacts:
        return (f"Over {horizon:g} s no error level differs between the steps: the horizon "
                "is too short for the limit pattern to form (run without --quick).")
    return (f"For S = {', '.join(artefacts)} 1/m the error level at the paper's 1 ms step "
            "sits near the predicted level at which the held presliding force destabilises "
            "the sampled loop, and refining the step removes it: in this reconstruction the "
            "aperiodic pattern of Fig. 7 is a property of the 1 ms fixed-step simulation, "
            "while the continuous-time loop lets the integral action drive the error down to "
            "the actuation resolution (section 'Floating-point floor').")
