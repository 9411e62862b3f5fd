"""Scenario: hard-disk positioning with LuGre friction, PTOS and bang-bang compensation (Lou 1998).

Systems (``cosim/topologies/hdd.py``): PTOS alone and PTOS + compensator, each with the
position-only state observer and with ideal state feedback, for the alternating seeks of
Fig. 6 and the single seek of Fig. 7, at the 10 us communication step. Figures: Fig. 6
(trajectories; F/Fs against v/v0 and y/y0), Fig. 7 (without / with compensator; compensator
output against the error), coupling error. Numbers: predicted e_s+- with and without the
observer's bias beside the measured steady-state errors, seek times, compensator share and
chatter, coupling error against the monolithic reference, the Lyapunov proof's pole condition.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..accuracy.coupling_error import StudyCase, report_section
from ..accuracy.reference import MonolithicReference, coupling_error
from ..atomic import write_text
from ..engine.master import simulate
from ..reporting import metrics
from ..reporting.report import (
    CSV_POINTS,
    OPEN,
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
from ..topologies.hdd import (
    A_GAIN,
    ALPHA,
    BETA0,
    BETA1,
    DELTA,
    DELTA_TABLE1,
    E_S,
    FS,
    I0,
    I_M,
    K1,
    K2,
    K_T,
    K_V,
    LUGRE,
    OMEGA_N,
    OMEGA_O,
    STEP,
    TRACK,
    V0,
    Y_L,
    ZETA,
    compensated_observer_bound,
    hdd_loop,
    horizon,
    observer_bias_bound,
)

NAME = "hdd_ptos"
TITLE = "Hard-disk positioning: LuGre friction, PTOS and robust bang-bang compensation (Lou)"
DEFAULT_STEP_WHY = (
    "10 us for every FMU [choice]: the PTOS, compensator and observer are digital at "
    "100 kHz, fast against the 5.8 ms seek and the actuator's 1.3 kHz bandwidth. In the "
    "study the PTOS (and observer) keep 10 us and the VCM, LuGre and amplifier step at h.")
STUDY = (
    StudyCase("hdd_fig7_ptos_ideal_acceleration", "hdd_fig7_ptos_ideal", "vcm.y", 2e-3, True,
              "The first 2 ms of the Fig. 7 seek under PTOS with ideal state feedback: the arm "
              "accelerates one way (no reversal, so LuGre's |v| is smooth). The amplifier's "
              "current only passes on the sampled PTOS output, so the master holds it (never "
              "extrapolated); the coupling error is that of the VCM-LuGre loop.",
              method="Radau"),
)
SEEK_BAND = 0.5 * TRACK  # seek time band [docs/scenarios/metrics.md]
A0 = A_GAIN * I0  # acceleration scale a_0 = k_t k_v i_0 [choice: the paper plots a/a0]
LOOPS = [(c, o) for o in (True, False) for c in (False, True)]  # (compensator, observer)
RECORD = ["reference.r", "vcm.y", "vcm.v", "vcm.a", "friction.F", "friction.z",
          "amplifier.i", "ptos.u", "ptos.e"]


@dataclass
class Settings:
    """What a reproduction runs (full, or --quick for a smoke run)."""

    coupling_loops: tuple[tuple[bool, bool], ...] = tuple(LOOPS)
    refine: bool = True  # coupling error also at h / 2

    @classmethod
    def quick(cls) -> Settings:
        return cls(coupling_loops=((False, True),), refine=False)


def label(compensator: bool, observer: bool) -> str:
    return ("PTOS + compensator" if compensator else "PTOS") + (
        ", observer" if observer else ", ideal state feedback")


def case(profile: str, compensator: bool, observer: bool) -> str:
    return f"{profile} {'comp' if compensator else 'ptos'} {'obs' if observer else 'ideal'}"


def record(compensator: bool, observer: bool) -> list[str]:
    extra = ["compensator.u", "compensator.eps"] if compensator else []
    return RECORD + extra + (["observer.y_hat", "observer.v_hat"] if observer else [])


def run_loop(profile: str, compensator: bool, observer: bool, out: Path) -> Any:
    res = simulate(hdd_loop(profile, compensator, observer), horizon(profile), STEP,
                   record=record(compensator, observer),
                   csv=out / f"{case(profile, compensator, observer).replace(' ', '_')}.csv",
                   csv_points=CSV_POINTS)
    return res


def error(res: Any) -> np.ndarray:
    """e = y* - y (true position) [choice: every reported error]."""
    return res["reference.r"] - res["vcm.y"]


# --- predictions ----------------------------------------------------------------------------
def rest_error_prediction(F: float, compensator: bool, observer: bool) -> float:
    """The rest error r - y the loop's equations give for a friction force F held at rest."""
    l1, l2 = 2.0 * OMEGA_O, OMEGA_O ** 2
    if compensator:
        return K_V * F * (1.0 + BETA1 * l1) / l2 if observer else 0.0
    return F / (K_T * K1) * ((1.0 + A_GAIN * (K1 + K2 * l1) / l2) if observer else 1.0)


def predictions(o: Outcome) -> str:
    e_obs = observer_bias_bound()
    e_comp_obs = compensated_observer_bound()
    o.add("prediction", "e_s+ = Fs / (k_t k1), ideal state feedback", E_S / TRACK, "track",
          paper="eq. 11")
    o.add("prediction", "e_s+ with the observer's rest bias", e_obs / TRACK, "track",
          note="Fs/(k_t k1) (1 + a (k1 + k2 l1)/l2)")
    o.add("prediction", "rest error bound with compensator and observer", e_comp_obs / TRACK,
          "track", note="k_v Fs (1 + beta1 l1)/l2")
    delta_lyap = design_condition(K1, ALPHA)["delta"]
    o.add("Lyapunov", "Delta = (k2 k_t k_v)^2 - 4 k1 k_t k_v", delta_lyap, "1/s2",
          paper=">= 0 required (eq. 10)")
    o.add("Lyapunov", "damping ratio of the linear PTOS region", ZETA, "",
          note="1/sqrt(2 alpha)")
    rows = [
        ("k1 [A/m] [choice]", K1), ("alpha [paper]", ALPHA), ("I_m [A] [paper]", I_M),
        ("a = k_t k_v [m/(s2 A)]", A_GAIN), ("k2 = sqrt(2 k1/(alpha a)) [A s/m]", K2),
        ("y_l = I_m/k1 [tracks]", Y_L / TRACK),
        ("omega_n = sqrt(a k1) [rad/s]", OMEGA_N), ("omega_n / 2 pi [Hz]", OMEGA_N / 2 / np.pi),
        ("zeta = a k2 / (2 omega_n)", ZETA),
        ("observer double pole omega_o = 4 omega_n [rad/s] [choice]", OMEGA_O),
        ("beta0 [choice]", BETA0), ("beta1 = 1/omega_n [s] [choice]", BETA1),
        ("delta [tracks] [choice]", DELTA / TRACK),
        ("e_s+ = Fs/(k_t k1) [tracks]", E_S / TRACK),
        ("e_s+ with observer bias [tracks]", e_obs / TRACK),
        ("rest bound, compensator + observer [tracks]", e_comp_obs / TRACK),
    ]
    return (
        "## Design values and predictions\n\n" + table(["quantity", "value"], rows) + "\n\n"
        "Derivation of the observer-inclusive bound: at rest (v = 0) k_t i = F with |F| <= Fs "
        "(LuGre at rest: F = sigma0 z, |z| <= Fs/sigma0). The observer's model has no "
        "friction, so it settles where its own derivatives vanish: y - y_hat = a i / l2 and "
        "v_hat = l1 a i / l2 (l1 = 2 omega_o, l2 = omega_o^2). The linear PTOS "
        "i = k1 (r - y_hat) - k2 v_hat then gives r - y = (F / (k_t k1)) "
        "(1 + a (k1 + k2 l1) / l2): the observer's bias multiplies the bound by "
        f"{e_obs / E_S:.4g}. With the compensator the infinite gain holds eps = "
        "(r - y_hat) - beta1 v_hat at 0, so r - y = k_v F (1 + beta1 l1) / l2, at most "
        f"{e_comp_obs / TRACK:.3g} tracks: the compensator cannot remove an error it does "
        "not see.\n"
    )


# --- Fig. 6 -------------------------------------------------------------------------------
def fig6(out: Path, o: Outcome, runs: dict) -> str:
    res = runs[("fig6", False, True)]
    t = res.time
    fig, axes = figure(2, 3, size=(13.0, 7.0))
    ax = axes[0, 0]
    ax.plot(t, res["vcm.y"] / TRACK / 1e4, label="y/y0 [x1e4]")
    ax.plot(t, res["reference.r"] / TRACK / 1e4, "k:", lw=0.8, label="y*/y0 [x1e4]")
    ax.plot(t, res["vcm.v"] / V0, label="v/v0")
    ax.plot(t, res["amplifier.i"] / I0, lw=0.7, label="i/i0")
    ax.set(xlabel="t [s]", ylabel="normalised [-]",
           title="Fig. 6(a): seeks between +-5000 tracks (PTOS, observer)")
    ax.legend(loc="lower right", ncol=2)
    F = res["friction.F"] / FS
    ax = axes[0, 1]
    ax.plot(res["vcm.v"] / V0, F, lw=0.7)
    ax.set(xlabel="v/v0 [-] (v0 = 1 m/s)", ylabel="F/Fs [-]",
           title="Fig. 6(b): friction against velocity")
    ax = axes[0, 2]
    ax.plot(res["vcm.y"] / TRACK / 1e4, F, lw=0.7)
    ax.set(xlabel="y/y0 [x1e4] (y0 = 1 track = 1 um)", ylabel="F/Fs [-]",
           title="Fig. 6(c): friction against position")
    # zooms on the hysteresis: low velocity and the neighbourhood of the targets
    v = res["vcm.v"]
    near = np.abs(v) < 20 * LUGRE["vs"]
    ax = axes[1, 0]
    ax.plot(v[near] / V0 * 1e3, F[near], ".", ms=1.5)
    ax.set(xlabel="v/v0 [x1e-3]", ylabel="F/Fs [-]",
           title="(b) zoomed: |v| < 20 vs (Stribeck region)")
    for ax, target in zip(axes[1, 1:], (5e-3, -5e-3)):
        sel = np.abs(res["vcm.y"] - target) < 30 * TRACK
        ax.plot((res["vcm.y"][sel] - target) / TRACK, F[sel], ".", ms=1.5)
        ax.set(xlabel=f"(y - {target / TRACK:+.0f} y0)/y0 [tracks]", ylabel="F/Fs [-]",
               title=f"(c) zoomed near the target {target / TRACK:+.0f} tracks")
    save(fig, out / "fig6_seeks_hysteresis.png")

    rows = []
    for key, r in runs.items():
        if key[0] != "fig6":
            continue
        e = error(r)
        for k in range(4):
            m = (r.time >= 0.025 * k - 1e-12) & (r.time < 0.025 * (k + 1) - 1e-9)
            ts = metrics.settling_time(r.time[m] - 0.025 * k, e[m], SEEK_BAND)
            ss = metrics.steady_state_error(e[m])
            rows.append((label(key[1], key[2]), k + 1, ts * 1e3, ss["mean"] / TRACK))
            o.add(case(*key), f"seek {k + 1}: seek time (0.5 track)", ts, "s",
                  note="nan: not settled in the band")
            o.add(case(*key), f"seek {k + 1}: steady-state |e| mean", ss["mean"] / TRACK,
                  "track", note=f"last 10% of the 25 ms; min {ss['min'] / TRACK:.3g}, "
                  f"max {ss['max'] / TRACK:.3g}")
    return (
        "## Fig. 6: alternating seeks and friction hysteresis\n\n"
        "The reference alternates between -5000 and +5000 tracks every 25 ms for 0.1 s "
        "[choice]; PTOS with the observer, no compensator. Normalised as the paper: "
        "y0 = 1 track, v0 = 1 m/s, i0 = 0.55 A, F by Fs. The zooms show the friction at low "
        "speed (the Stribeck region, |v| < 20 vs) and near the targets, where in presliding "
        f"the model's F changes by sigma0 y0 / Fs = {LUGRE['sigma0'] * TRACK / FS:.3g} Fs per "
        "track (the bristle spring).\n\n"
        "![Fig. 6](fig6_seeks_hysteresis.png)\n\n"
        + table(["loop", "seek", "seek time to +-0.5 track [ms]",
                 "mean |e| last 10% [tracks]"], rows)
        + "\n\n'—' means not settled within +-0.5 track (the error rests outside it).\n"
    )


# --- Fig. 7 -------------------------------------------------------------------------------
def _states(ax: Any, res: Any, title: str) -> None:
    t = res.time
    ax.plot(t, res["vcm.a"] / A0, lw=0.7, label="a/a0")
    ax.plot(t, res["vcm.v"] / V0, label="v/v0")
    ax.plot(t, res["vcm.y"] / TRACK / 1e4, label="y/y0 [x1e4]")
    ax.plot(t, error(res) / TRACK / 1e4, label="e/y0 [x1e4]")
    ax.set(xlabel="t [s]", ylabel="normalised [-]", title=title)
    ax.legend(loc="lower right", ncol=2)


def fig7(out: Path, o: Outcome, runs: dict) -> str:
    fig, axes = figure(3, 2, size=(12.0, 10.0))
    for col, observer in enumerate((True, False)):
        a, b = runs[("fig7", False, observer)], runs[("fig7", True, observer)]
        fb = "observer" if observer else "ideal state feedback"
        _states(axes[0, col], a, f"Fig. 7(a): PTOS, {fb}")
        _states(axes[1, col], b, f"Fig. 7(b): PTOS + compensator, {fb}")
        ax = axes[2, col]
        sel = b.time >= 0.004
        ax.plot(b.time[sel], b["compensator.u"][sel] / I0 * 100, lw=0.4, color="C2",
                alpha=0.5, label="i_c/i0 [x1e-2]")
        ax.plot(b.time[sel], error(b)[sel] / TRACK, color="C0", lw=1.2, zorder=3,
                label="e/y0 with compensator")
        ax.plot(a.time[sel], error(a)[sel] / TRACK, color="C1", lw=1.2, zorder=3,
                label="e/y0 without")
        ax.axhline(E_S / TRACK, color="k", ls=":", lw=0.8, label="+-e_s (ideal)")
        ax.axhline(-E_S / TRACK, color="k", ls=":", lw=0.8)
        if observer:
            ax.axhline(observer_bias_bound() / TRACK, color="C3", ls="--", lw=0.8,
                       label="+-e_s with observer bias")
            ax.axhline(-observer_bias_bound() / TRACK, color="C3", ls="--", lw=0.8)
        ax.set(xlabel="t [s]", ylabel="e/y0 [tracks], i_c/i0 [x1e-2]", ylim=(-6, 6),
               title=f"Fig. 7(c): error and compensator output, {fb}")
        ax.legend(loc="upper right", fontsize=7)
    save(fig, out / "fig7_compensation.png")

    fig, axes = figure(1, 2, size=(11.0, 3.8))
    for ax, observer in zip(axes, (True, False)):
        b = runs[("fig7", True, observer)]
        sel = b.time >= 0.004
        ax.plot(b["compensator.eps"][sel] / TRACK, b["compensator.u"][sel] * 1e3, ".", ms=1.5,
                label="recorded (eps, i_c)")
        eps = np.linspace(-(E_S + DELTA) * 1.3, (E_S + DELTA) * 1.3, 2001)
        ic = np.where((eps > 0) & (eps <= E_S + DELTA), K1 * (E_S + DELTA - eps),
                      np.where((eps < 0) & (eps >= -E_S - DELTA), K1 * (-E_S - DELTA - eps),
                               0.0))
        ax.plot(eps / TRACK, ic * 1e3, "k", lw=0.7, label="i_c(eps), Fig. 5 reading")
        ax.set(xlim=(-2.0 * (E_S + DELTA) / TRACK, 2.0 * (E_S + DELTA) / TRACK),
               xlabel="composite error eps/y0 [tracks]", ylabel="i_c [mA]",
               title=f"Compensator output vs composite error, "
                     f"{'observer' if observer else 'ideal state feedback'}")
        ax.legend(loc="upper right")
    save(fig, out / "fig7_compensator_characteristic.png")

    rows = [seek_metrics(o, case("fig7", c, ob), runs[("fig7", c, ob)], c, ob)
            for c, ob in LOOPS]
    return (
        "## Fig. 7: one seek, without and with the compensator\n\n"
        "One seek from -5000 to +5000 tracks over 0.02 s. Every error is y* - y (true "
        "position). a0 = k_t k_v i0 [choice], the rest as Fig. 6.\n\n"
        "![Fig. 7](fig7_compensation.png)\n\n"
        "![compensator](fig7_compensator_characteristic.png)\n\n"
        + table(SEEK_HEADERS, rows)
        + "\n\nBound: e_s (ideal, no compensator), the observer-inclusive e_s (observer, no "
          "compensator), 0 (ideal, compensator: the compensator's target) and the "
          "observer-bias rest bound (observer, compensator). The prediction column evaluates "
          "the rest-error formulas above at the friction force the run ends with; it is not "
          "fitted. 'pp i_c after settling' is taken after the seek time, or over the last 10% "
          "where the loop does not settle within 0.5 track.\n"
    )


SEEK_HEADERS = ["loop", "mean |e| last 10% [tracks]", "min", "max", "bound [tracks]",
                "|e| predicted from final F [tracks]", "final F/Fs",
                "seek time to 0.5 track [ms]", "rms(i_c)/rms(i)",
                "pp i_c after settling [mA]", "pp i_c / I_m"]


def seek_metrics(o: Outcome, c: str, r: Any, compensator: bool, observer: bool,
                 structure: str = "plain") -> list[Any]:
    """The Fig. 7 figures of merit of one run as metric rows of case ``c``; the table row.
    The bias-state observer leaves no rest bias, so its loop is predicted as the ideal one."""
    biased = observer and structure == "plain"
    e = error(r)
    ss = metrics.steady_state_error(e)
    ts = metrics.settling_time(r.time, e, SEEK_BAND)
    F_end = float(np.mean(r["friction.F"][-len(e) // 10:]))
    pred = rest_error_prediction(F_end, compensator, biased)
    bound = (compensated_observer_bound() if biased else 0.0) if compensator else (
        observer_bias_bound() if biased else E_S)
    o.add(c, "steady-state |e| mean", ss["mean"] / TRACK, "track",
          paper="within e_s" if not compensator else "goes to zero",
          note=f"last 10%: min {ss['min'] / TRACK:.3g}, max {ss['max'] / TRACK:.3g}")
    o.add(c, "steady-state |e| max", ss["max"] / TRACK, "track", note="last 10%")
    o.add(c, "rest error predicted from the final F", pred / TRACK, "track",
          note=f"F = {F_end:.3e} N ({F_end / FS:.3f} Fs)")
    o.add(c, "seek time (0.5 track)", ts, "s", note="nan: not settled in the band")
    row = [label(compensator, observer), ss["mean"] / TRACK, ss["min"] / TRACK,
           ss["max"] / TRACK, bound / TRACK, abs(pred) / TRACK, F_end / FS, ts * 1e3]
    if compensator:
        ic, i = r["compensator.u"], r["amplifier.i"]
        share = metrics.rmd(ic) / metrics.rmd(i)
        after = r.time >= (ts if np.isfinite(ts) else r.time[-1] * 0.9)
        pp = float(np.ptp(ic[after]))
        share_after = metrics.rmd(ic[after]) / metrics.rmd(i[after])
        o.add(c, "compensator share rms(i_c)/rms(i)", share, "",
              paper="chatter very small in the whole control output")
        o.add(c, "compensator share after settling", share_after, "")
        o.add(c, "peak-to-peak i_c after settling (chatter)", pp, "A",
              note=f"{pp / I_M:.3g} I_m; after {'seek' if np.isfinite(ts) else 'last 10%'}")
        o.add(c, "peak-to-peak y after settling", float(np.ptp(r["vcm.y"][after])) / TRACK,
              "track")
        row += [share, pp * 1e3, pp / I_M]
    else:
        row += [None, None, None]
    return row


# --- the observer loops over a longer horizon ----------------------------------------------
EXTENDED = 0.2  # [choice] ten times the Fig. 7 horizon


def extended(out: Path, o: Outcome) -> str:
    fig, axes = figure(1, 2, size=(11.0, 3.8))
    rows, seen = [], {}
    for compensator in (False, True):
        res = simulate(hdd_loop("fig7", compensator, True), EXTENDED, STEP,
                       record=["reference.r", "vcm.y", "friction.F", "friction.z"])
        e = error(res)
        ss = metrics.steady_state_error(e)
        F_end = float(np.mean(res["friction.F"][-len(e) // 10:]))
        pred = rest_error_prediction(F_end, compensator, True)
        c = f"fig7 {EXTENDED:g} s {'comp' if compensator else 'ptos'} obs"
        o.add(c, "steady-state |e| mean", ss["mean"] / TRACK, "track",
              note=f"last 10%: min {ss['min'] / TRACK:.3g}, max {ss['max'] / TRACK:.3g}")
        o.add(c, "final F/Fs", F_end / FS, "")
        rows.append((label(compensator, True), ss["mean"] / TRACK, ss["min"] / TRACK,
                     ss["max"] / TRACK, F_end / FS, abs(pred) / TRACK))
        k20 = int(np.searchsorted(res.time, horizon("fig7") - 1e-12))
        seen[compensator] = {"e20": abs(e[k20]) / TRACK, "F20": res["friction.F"][k20] / FS,
                             "e_end": ss["mean"] / TRACK, "F_end": F_end / FS,
                             "pred": abs(pred) / TRACK}
        axes[0].plot(res.time, e / TRACK, label=label(compensator, True))
        axes[1].plot(res.time, res["friction.F"] / FS, lw=0.6, label=label(compensator, True))
    axes[0].set(xlabel="t [s]", ylabel="e/y0 [tracks]", ylim=(-1, 3),
                title=f"Error after the seek, {EXTENDED:g} s")
    axes[1].set(xlabel="t [s]", ylabel="F/Fs [-]", ylim=(-1.2, 1.2),
                title="Friction force after the seek")
    for ax in axes:
        ax.legend(loc="upper right")
    save(fig, out / "observer_long_horizon.png")
    return (
        f"## The observer loops over {EXTENDED:g} s\n\n"
        "The Fig. 7 seek continued to ten times its horizon [choice], observer in the "
        "loop:\n\n"
        + table(["loop", "mean |e| last 10% [tracks]", "min", "max", "final F/Fs",
                 "|e| predicted from final F [tracks]"], rows)
        + "\n\n" + _extended_reading(seen) + "\n\n![long horizon](observer_long_horizon.png)\n"
    )


def _extended_reading(seen: dict) -> str:
    """What the long horizon shows, from the numbers at 20 ms and at the end."""
    a, b = seen[False], seen[True]
    text = (f"Without the compensator |e| is {fmt(a['e20'])} tracks at "
            f"{horizon('fig7') * 1e3:g} ms and {fmt(a['e_end'])} tracks at the end, F/Fs "
            f"{fmt(a['F20'])} and {fmt(a['F_end'])}: ")
    text += ("the head rests and the friction force, hence the observer's bias, stays where "
             "the seek left it. " if abs(a["e_end"] - a["e20"]) <= 0.01 * a["e20"] else
             "the rest error still changes after the seek. ")
    text += (f"With the compensator |e| goes from {fmt(b['e20'])} to {fmt(b['e_end'])} tracks "
             f"and F/Fs from {fmt(b['F20'])} to {fmt(b['F_end'])}. ")
    if abs(b["F_end"]) < 0.1 * abs(b["F20"]) and b["e_end"] < b["e20"]:
        text += ("The compensator's chatter keeps the head moving by small alternating "
                 "steps, each reversal lets the bristle deflection relax (z' = v - sigma0 |v| "
                 "z / g pulls z towards 0 under a symmetric dither), and with the friction "
                 "force the observer's rest bias k_v F (1 + beta1 l1) / l2 decays: at the end "
                 f"the formula gives {fmt(b['pred'])} tracks from the final force, against "
                 f"the {fmt(b['e_end'])} tracks measured, so what remains of the error is no "
                 "longer the friction's but the offset of the sampled bang-bang action's limit "
                 "cycle. The compensated observer loop approaches the target on the time "
                 "scale of the bristle relaxation rather than of the loop.")
    else:
        text += ("The friction force does not relax to a small fraction of its value after "
                 "the seek, so the observer's rest bias stays.")
    return text


# --- coupling error -------------------------------------------------------------------------
def coupling(out: Path, st: Settings, o: Outcome, runs: dict) -> str:
    rows = []
    fig, ax = figure(size=(7.0, 4.0))
    T = horizon("fig7")
    for compensator, observer in st.coupling_loops:
        system = hdd_loop("fig7", compensator, observer)
        steps = (STEP, STEP / 2) if (st.refine and (compensator, observer) == (False, True)) \
            else (STEP,)
        for h in steps:
            t0 = time.perf_counter()
            ref = MonolithicReference(system, method="Radau").run(T, h)
            t_ref = time.perf_counter() - t0
            res = runs[("fig7", compensator, observer)] if h == STEP else simulate(
                system, T, h, record=["vcm.y", "friction.F"])
            ce = coupling_error(res, ref, "vcm.y")
            cf = coupling_error(res, ref, "friction.F")
            d_end = abs(res["vcm.y"][-1] - ref["vcm.y"][-1])
            c = case("fig7", compensator, observer) + f" h={h:g}"
            o.add(c, "coupling error vcm.y over the seek", ce["max_abs"], "m",
                  note=f"relative {ce['relative']:.2e}, at t = {ce['at_time']:.4g} s")
            o.add(c, "coupling error friction.F", cf["max_abs"], "N",
                  note=f"relative {cf['relative']:.2e}")
            o.add(c, "|y_cosim - y_ref| at the end", d_end, "m")
            rows.append((label(compensator, observer), h * 1e6, ce["max_abs"] / TRACK,
                         ce["relative"], ce["at_time"] * 1e3, cf["max_abs"], d_end / TRACK,
                         t_ref))
            d, zeros = positive(np.abs(res["vcm.y"] - ref["vcm.y"]) / TRACK)
            ax.semilogy(res.time, d, lw=0.7, label=f"{label(compensator, observer)}, "
                        f"h = {h * 1e6:g} us{zeros_note(zeros)}")
    cut = log_floor(ax, 8)
    ax.set(xlabel="t [s]", ylabel="|y_cosim - y_ref| [tracks]",
           title="Coupling error against the monolithic reference (Fig. 7 seek)"
           + (f"\n({cut})" if cut else ""))
    ax.legend(loc="lower right", fontsize=7)
    save(fig, out / "coupling_error.png")
    return (
        "## Coupling error (co-simulation vs monolithic reference)\n\n"
        "Reference: the same kernels in one solve_ivp run (Radau, rtol 1e-11, atol 1e-14: "
        "the bristle ODE is stiff), the PTOS, the compensator and the observer sampled at the "
        "same instants as the co-simulation (they are digital: held outputs, the observer's "
        "exact zero-order-hold update), the VCM and the LuGre state integrated together with "
        "the friction force following v(t) within the step. Co-simulation: F evaluated at each "
        "communication point from z and v there and held over the step.\n\n"
        + table(["loop", "h [us]", "max |dy| [tracks]", "relative to max |y|",
                 "at t [ms]", "max |dF| [N]", "|dy| at the end [tracks]",
                 "reference run time [s]"], rows)
        + "\n\n" + _coupling_reading(rows, runs) + "\n\n![coupling](coupling_error.png)\n"
    )


def _coupling_reading(rows: list[tuple], runs: dict) -> str:
    """Where the largest position difference falls and how it scales with h (computed)."""
    base = runs[("fig7", False, True)]
    t_switch = float(base.time[int(np.argmax(base["vcm.v"]))])
    first = rows[0]
    lag = LUGRE["sigma2"] * A_GAIN * I_M * STEP / 2.0
    text = (f"The largest position difference ({fmt(first[2])} tracks, {first[0]}) is "
            f"reached at t = {fmt(first[4])} ms, "
            f"{'before' if first[4] * 1e-3 < t_switch else 'after'} the "
            f"switch from acceleration to deceleration at {t_switch * 1e3:.3g} ms: in sliding "
            "F follows Fc + sigma2 v, and held over a step it lags the continuous force by "
            f"about sigma2 y'' h / 2 = {lag:.2g} N at y'' = k_t k_v I_m, a lag that "
            "integrates over the acceleration phase. ")
    halved = [r for r in rows if r[1] == STEP / 2 * 1e6]
    if halved:
        full = next(r for r in rows if r[0] == halved[0][0] and r[1] == STEP * 1e6)
        text += (f"Halving h divides the position difference by "
                 f"{full[2] / halved[0][2]:.3g} and the force difference by "
                 f"{full[5] / halved[0][5]:.3g} (2 for first order). ")
    else:
        text += "No h/2 run in this run, so the order in h is not measured here. "
    ends = ", ".join(f"{r[0]} {fmt(r[6])}" for r in rows if r[1] == STEP * 1e6)
    return text + f"At the end of the seek the difference is (tracks): {ends}."


# --- report -------------------------------------------------------------------------------
def lyapunov_note(o: Outcome) -> str:
    d = design_condition(K1, ALPHA)["delta"]
    g = _get(o)
    worst = max(g[(case("fig7", c, ob), "steady-state |e| mean")] for c, ob in LOOPS)
    diverged = worst > E_S / TRACK
    return (
        "## The Lyapunov proof's real-pole condition\n\n"
        "The proof (eq. 10) builds kc, beta0 and beta1 from (k2 k_t k_v +- sqrt(Delta)) / 2 "
        "with Delta = (k2 k_t k_v)^2 - 4 k1 k_t k_v, which must be >= 0: real closed-loop "
        "poles of the linear PTOS region. With k2 from the PTOS relation k2 = "
        "sqrt(2 k1 / (alpha a)), Delta = 4 omega_n^2 (zeta^2 - 1) with zeta = 1/sqrt(2 alpha),"
        f" so Delta >= 0 needs alpha <= 0.5. Here alpha = {ALPHA:g} [paper]: zeta = "
        f"{ZETA:.4f}, Delta = {d:.4g} 1/s^2 {'<' if d < 0 else '>='} 0. "
        + ("The proof does not cover this tuning (nor the paper's own alpha = 0.7), and "
           "beta1 is therefore taken as 1/omega_n [choice] rather than from eq. 10. "
           if d < 0 else "The proof covers this tuning. ")
        + f"What the simulation does instead: the largest mean |e| over the last 10% of the "
          f"four Fig. 7 loops is {fmt(worst)} tracks, "
        + ("above e_s: a loop did not settle within the bound." if diverged else
           f"within e_s = {fmt(E_S / TRACK)} tracks: no loop diverged.") + "\n"
    )


def run(out: Path, quick: bool = False) -> Outcome:
    """Run every loop, write figures, CSVs, metrics and the report."""
    st = Settings.quick() if quick else Settings()
    out.mkdir(parents=True, exist_ok=True)
    o = Outcome(NAME)
    t0 = time.perf_counter()
    runs = {(p, c, ob): run_loop(p, c, ob, out) for p in ("fig6", "fig7") for c, ob in LOOPS}
    v_runs = variant_runs()
    t_runs = time.perf_counter() - t0
    sections = [predictions(o), fig6(out, o, runs), fig7(out, o, runs), variants(o, v_runs),
                extended(out, o), coupling(out, st, o, runs), lyapunov_note(o),
                report_section(out, NAME, DEFAULT_STEP_WHY, STUDY)]
    o.seconds = time.perf_counter() - t0
    run_kind = "quick" if quick else "full"
    header = (
        f"# {TITLE}\n\n"
        f"The paper, its equations and every parameter with its provenance: "
        f"{doc_link('scenarios/hdd_ptos.md', out)}; figures of merit: "
        f"{doc_link('scenarios/metrics.md', out)}.\n"
        f"{study_link(NAME, out)}\n"
        f"Run: {run_kind}, {o.seconds:.1f} s ({8 + len(v_runs)} co-simulations "
        f"{t_runs:.1f} s). Communication step {STEP * 1e6:g} us for every FMU [choice].\n\n"
        "Values: actuator, friction and normalisation [paper Table 1]; alpha = 0.7 [paper]; "
        "k1 = 2590 A/m [choice: Table 1's gains are illegible]; k2, y_l derived [paper "
        "eqs. 2-3]; beta0 = 1, beta1 = 1/omega_n [choice]; delta = 1 track [choice; "
        "variant: 10 tracks, Table 1]; observer: full order, no bias state, double pole at "
        "4 omega_n, estimate starting at the initial position at rest [choice; variant: "
        "with a bias state, triple pole at 4 omega_n; see 'Variants']; k_y = 1 (SI interfaces) "
        "[choice]. Further [choice]: the amplifier is a separate memoryless "
        "block i = sat(i_PTOS + i_c, +-I_m) (the one saturation, I_m declared), so the "
        "observer sees the saturated current; the observer is digital (exact zero-order-hold "
        "discretisation at the communication step); the compensator band uses e_s+- = "
        "+-Fs/(k_t k1) of eq. 11 also in the observer loop (the paper's design rule); the "
        "LuGre force at a communication point is evaluated from the state z and the velocity "
        "there; Fig. 6 shows the observer loop without compensation; a0 = k_t k_v i0; "
        "steady state = last 10% of the run (of each 25 ms half-period in Fig. 6); 'after "
        "settling' = after the seek time.\n\n"
    )
    claims = _claims(o) + [c for v in VARIANTS for c in _claims(o, v)]
    o.add_claims(claims)
    write_metrics(out / "metrics.csv", o.rows)
    write_text(out / "report.md", header + claims_section(claims, run_kind) + "\n"
                                   + "\n".join(sections) + "\n" + _closing(o))
    o.report = out / "report.md"
    return o


def _get(o: Outcome) -> dict:
    return {(r["case"], r["metric"]): r["value"] for r in o.rows}


ZERO = 0.01 * E_S / TRACK  # 'zero' error: below 1% of e_s [choice, stated in the claims]
OBSERVER_OPEN = ("the paper does not give its observer's structure; tried: a full-order "
                 "observer of position and speed without a bias (disturbance) state, whose "
                 "friction-free model leaves a rest bias (closing note; the default), and "
                 "one with a bias state (variant 'bias-state observer'); the compensator's "
                 "band delta is open too (variant 'delta = 10 tracks')")


def design_condition(k1: float, alpha: float) -> dict[str, Any]:
    """What the proof's condition Delta = (k2 a)^2 - 4 k1 a >= 0 (eq. 10) means for the
    gains: the linear PTOS region s^2 + a k2 s + a k1 has real roots, damping ratio
    zeta >= 1. With k2 from the PTOS relation (eq. 2) zeta = 1/sqrt(2 alpha), whatever k1."""
    k2 = math.sqrt(2.0 * k1 / (alpha * A_GAIN))
    wn = math.sqrt(A_GAIN * k1)
    roots = np.roots([1.0, A_GAIN * k2, A_GAIN * k1])
    return {"k2": k2, "zeta": A_GAIN * k2 / (2.0 * wn), "roots": roots,
            "delta": (k2 * A_GAIN) ** 2 - 4.0 * k1 * A_GAIN,
            "real": bool(np.all(np.abs(roots.imag) <= 1e-12 * np.abs(roots)))}


def design_condition_claim(k1: float, alpha: float) -> Claim:
    """The eq. 10 row: a requirement on the gains, computed for ``k1`` and ``alpha``."""
    d = design_condition(k1, alpha)
    roots = ", ".join(f"{r.real:.4g}{r.imag:+.4g}j" for r in d["roots"])
    return Claim.not_judgeable(
        REQUIREMENT, f"The proof's design condition (eq. 10) for the gains k1 = {k1:g} A/m, "
        f"alpha = {alpha:g}", "Delta = (k2 k_t k_v)^2 - 4 k1 k_t k_v >= 0",
        f"zeta = 1/sqrt(2 alpha) = {d['zeta']:.4g}; roots of the linear PTOS region "
        f"{roots} 1/s ({'real' if d['real'] else 'complex'}); Delta = {d['delta']:.4g} 1/s^2",
        "real roots of s^2 + a k2 s + a k1 (zeta >= 1, i.e. alpha <= 0.5)",
        "a condition the proof puts on the gains, not a result of the loop; with k2 from "
        "eq. 2 it depends on alpha alone, and the paper's alpha = 0.7 does not meet it (the "
        "loop's stability is judged in the next row)", bool(d["delta"] >= 0.0))


def _claims(o: Outcome, variant: Variant | None = None) -> list[Claim]:
    """The paper's claims (Fig. 7, §3-4), each judged by its stated criterion: of the default
    loops, or (``variant``) only the rows the variant changes, from its loops' metrics."""
    g = _get(o)
    name = variant.name if variant else ""

    def key(compensator: bool, ob: bool) -> str:
        c = case("fig7", compensator, ob)
        return variant.case(c) if variant and variant.changes(compensator, ob) else c

    def ss(compensator: bool, ob: bool) -> float:
        return g[(key(compensator, ob), "steady-state |e| mean")]

    def ss_max(compensator: bool, ob: bool) -> float:
        return g[(key(compensator, ob), "steady-state |e| max")]

    e_s = E_S / TRACK
    rows: list[tuple[bool, Claim]] = []  # (the variant changes the row, the row)
    for ob, fb in ((False, "ideal state feedback"), (True, "observer")):
        bias_free = ob and variant is not None and variant.structure == "bias"
        rows.append((variant is not None and variant.changes(False, ob), Claim.judged(
            f"Without compensation friction leaves a static error within e_s (Fig. 7(a), "
            f"eqs. 6, 11), {fb}", f"e_s = Fs/(k_t k1) = {fmt(e_s)} tracks",
            f"|e| over the last 10%: mean {fmt(ss(False, ob))}, max {fmt(ss_max(False, ob))} "
            "tracks" + (f" (observer-inclusive bound derived here: "
                        f"{fmt(observer_bias_bound() / TRACK)})" if ob and not bias_free
                        else ""),
            f"a static error: mean |e| above 1% of e_s ({fmt(ZERO)}) and max |e| <= e_s",
            ss(False, ob) > ZERO and ss_max(False, ob) <= e_s, variant=name)))
    for ob, fb in ((False, "ideal state feedback"), (True, "observer")):
        claim = f"With the compensator the error goes to zero (Fig. 7(b), §3), {fb}"
        measured = f"mean |e| over the last 10%: {fmt(ss(True, ob))} tracks"
        crit = f"mean |e| over the last 10% of the seek below 1% of e_s ({fmt(ZERO)} tracks)"
        changed = variant is not None and variant.changes(True, ob)
        if ob:
            rows.append((changed, Claim.not_judgeable(OPEN, claim, "|y_e| -> 0", measured,
                                                      crit, OBSERVER_OPEN,
                                                      ss(True, ob) < ZERO, variant=name)))
        else:
            rows.append((changed, Claim.judged(claim, "|y_e| -> 0", measured, crit,
                                               ss(True, ob) < ZERO, variant=name)))
    share = [g[(key(True, ob), "compensator share rms(i_c)/rms(i)")] for ob in (False, True)]
    pp = [g[(key(True, ob), "peak-to-peak i_c after settling (chatter)")] for ob in
          (False, True)]
    rows.append((variant is not None, Claim.judged(
        "The compensator's chatter is very small in the whole control output (§4)",
        "'very small' (no number)",
        f"rms(i_c)/rms(i) {fmt(share[0])} (ideal), {fmt(share[1])} (observer); pp i_c after "
        f"settling {fmt(pp[0] * 1e3)} / {fmt(pp[1] * 1e3)} mA, I_m = {I_M * 1e3:g} mA",
        "rms(i_c)/rms(i) < 0.1 and pp i_c after settling < 0.1 I_m, both loops",
        max(share) < 0.1 and max(pp) < 0.1 * I_M, variant=name)))
    rows.append((False, design_condition_claim(K1, ALPHA)))
    worst = max(ss_max(True, ob) for ob in (False, True))
    rows.append((variant is not None, Claim.judged(
        "The compensated loop is stable (globally asymptotically stable origin, §3)",
        "|y_e| -> 0, no divergence", f"largest max |e| over the last 10% with the "
        f"compensator: {fmt(worst)} tracks", "every compensated Fig. 7 loop ends with "
        "max |e| <= e_s", worst <= e_s, variant=name)))
    return [c for changed, c in rows if variant is None or changed]


# --- variants: the structures and values the paper leaves open, tried both ways ------------
@dataclass(frozen=True)
class Variant:
    """A Fig. 7 loop set with one open choice made the other way: the observer's
    ``structure`` (``cosim.topologies.hdd.OBSERVERS``) or the band margin ``delta``."""

    name: str
    structure: str = "plain"
    delta: float = DELTA

    def changes(self, compensator: bool, observer: bool) -> bool:
        """Whether this loop differs from the default one."""
        return (observer and self.structure != "plain") or (compensator and
                                                            self.delta != DELTA)

    def case(self, c: str) -> str:
        return f"{c} [{self.name}]"


VARIANTS = (
    Variant("bias-state observer", structure="bias"),
    Variant(f"delta = {DELTA_TABLE1 / TRACK:g} tracks (Table 1)", delta=DELTA_TABLE1),
)
DEFAULTS_WHY = (
    "Observer: the default has no bias state [choice, kept]: the paper's only word on its "
    "observer is the remark (§3) that observer-based compensation assumes a constant "
    "disturbance, which it calls unrealistic for friction at the micrometre level; an "
    "observer with a bias state (triple pole at the same omega_o, its estimate d_hat an "
    "output only, not fed forward, since the paper compensates by the bang-bang term alone) "
    "is the other defensible reading. delta: the default is one track, 1e-6 m [choice, "
    "kept]: the extracted Table 1 row is garbled and its gains column illegible (the spec "
    "read the gains as lost), so the value under delta's heading, 1 x 10^-5 m, is one "
    "legible reading and one track (the table's y0 beside it) the other. The defaults are "
    "kept so that the headline counts stay those the project reported before; each variant "
    "has its own rows and counts.")


def variant_runs() -> dict[tuple[str, bool, bool], Any]:
    """(variant name, compensator, observer) -> the Fig. 7 run of every loop a variant
    changes."""
    out = {}
    for v in VARIANTS:
        for c, ob in LOOPS:
            if v.changes(c, ob):
                rec = record(c, ob) + (["observer.d_hat"] if ob and v.structure == "bias"
                                       else [])
                out[(v.name, c, ob)] = simulate(
                    hdd_loop("fig7", c, ob, structure=v.structure, delta=v.delta),
                    horizon("fig7"), STEP, record=rec)
    return out


def variants(o: Outcome, runs: dict) -> str:
    """The variants' figures of merit (metric rows under the variant's case names) and
    the section that shows them beside the default loops."""
    rows = []
    for v in VARIANTS:
        for c, ob in LOOPS:
            if (v.name, c, ob) in runs:
                row = seek_metrics(o, v.case(case("fig7", c, ob)), runs[(v.name, c, ob)], c,
                                   ob, v.structure)
                rows.append([f"{row[0]} [{v.name}]"] + row[1:])
    bias = {ob_c: runs[("bias-state observer", ob_c, True)] for ob_c in (False, True)}
    r = bias[False]
    F = float(r["friction.F"][-1])
    d_hat = float(r["observer.d_hat"][-1])
    dy = abs(float(r["vcm.y"][-1] - r["observer.y_hat"][-1])) / TRACK
    absorbed = abs(d_hat + K_V * F) <= 0.01 * abs(K_V * F)
    reading = ("the observer's rest bias goes" if absorbed else
               "the bias estimate does not settle on the friction")
    return (
        "## Variants: the open structures tried both ways\n\n" + DEFAULTS_WHY + "\n\n"
        "Fig. 7 loops the variants change (the others are the default's):\n\n"
        + table(SEEK_HEADERS, rows) + "\n\n"
        f"With the bias state {reading}: at the end of the uncompensated seek the bias "
        f"estimate is d_hat = {fmt(d_hat)} m/s^2 against -k_v F = {fmt(-K_V * F)} m/s^2 (the "
        f"friction seen as an acceleration), and |y - y_hat| = {fmt(dy)} tracks; the "
        "bound and prediction columns use the rest-error formulas of ideal state feedback, "
        "which hold when the observer leaves no rest bias. Each variant's claims rows are in "
        "the claims table, marked with the variant's name.\n"
    )


def _closing(o: Outcome) -> str:
    g = _get(o)
    v = {c: g[(f"fig7 {c}", "steady-state |e| mean")] for c in
         ("ptos ideal", "ptos obs", "comp ideal", "comp obs")}
    pred = {c: abs(g[(f"fig7 {c}", "rest error predicted from the final F")]) for c in v}
    long = {c: g[(f"fig7 {EXTENDED:g} s {c}", "steady-state |e| mean")]
            for c in ("comp obs", "ptos obs")}

    def match(c: str) -> str:
        rel = abs(v[c] - pred[c]) / pred[c] if pred[c] > 0 else float("inf")
        return (f"{'matches' if rel <= 0.05 else 'differs from'} the rest-error formula at "
                f"the final friction force ({fmt(pred[c])} tracks, {100 * rel:.2g}% apart)")

    zero = {c: v[c] < ZERO for c in ("comp ideal", "comp obs")}
    text = (
        "## Closing note: steady-state errors without and with compensation\n\n"
        f"Without compensation the head rests {fmt(v['ptos ideal'])} tracks from the target "
        f"with ideal state feedback (bound e_s = {fmt(E_S / TRACK)}; {match('ptos ideal')}) and "
        f"{fmt(v['ptos obs'])} tracks with the observer (bound "
        f"{fmt(observer_bias_bound() / TRACK)}, the observer's bias included; "
        f"{match('ptos obs')}). With the compensator the mean |e| over the last 10% is "
        f"{fmt(v['comp ideal'])} tracks with ideal state feedback and {fmt(v['comp obs'])} "
        f"tracks with the observer (zero here: below {fmt(ZERO)} tracks, 1% of e_s). With the "
        "observer the compensator drives the *estimated* composite error to zero, and the "
        "friction-free observer's rest bias leaves a true error of k_v F (1 + beta1 l1) / l2, "
        f"{fmt(pred['comp obs'])} tracks at the friction force the seek leaves (bound "
        f"{fmt(compensated_observer_bound() / TRACK)}). Over {EXTENDED:g} s the error with the "
        f"observer becomes {fmt(long['comp obs'])} tracks with the compensator and "
        f"{fmt(long['ptos obs'])} without. "
    )
    if zero["comp ideal"] and not zero["comp obs"]:
        text += ("The paper's claim (error to zero) holds under ideal state feedback within "
                 "the seek's horizon; with its position-only, friction-free observer it does "
                 "not within that horizon" + (", and over ten times the horizon the error "
                                              "falls below the 'zero' threshold too."
                                              if long["comp obs"] < ZERO else
                                              f", nor within {EXTENDED:g} s.") + "\n")
    elif zero["comp ideal"] and zero["comp obs"]:
        text += "The paper's claim (error to zero) holds in both loops.\n"
    else:
        text += ("The paper's claim (error to zero) does not hold under ideal state feedback "
                 "in this run.\n")
    return text
