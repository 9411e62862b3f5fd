"""Robustness of integral action against presliding friction (Ruderman, ``presliding_pid``).

The plant friction is the presliding instance ``friction`` of
``cosim.topologies.presliding.presliding_loop``: its stiffness scale S and Coulomb level Fc.
The scheme is the I-PD's integral action (Ki > 0; the study varies Ki too, the design value
24000 N/(m.s) from the poles -20, -30, -40), its baseline the same loop without it (PD,
Ki = 0), with Kp and Kd held. The figure of merit is the steady-state error after a fixed
horizon, beside the reduced first-order model's prediction and the predicted
discrete-instability level (docs/scenarios/presliding_pid.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ..engine.recorder import Result
from ..engine.system import System
from ..reporting import metrics
from ..reporting.report import figure as new_figure
from ..reporting.report import fmt, positive, save, table, zeros_note
from ..scenarios.presliding_pid import B_VALUES, discrete_limit_level
from ..sweep import Distribution, MetricSpec, SweepSpec, Values
from ..topologies.presliding import FC, KD, KI, KP, X_START, presliding_loop
from .analysis import (
    BETTER,
    Axis,
    Finding,
    MismatchMap,
    Resolution,
    beats,
    compare,
    map_finding,
    mc_finding,
    pair,
    value,
)
from .run import Analysis, StudyRun

NAME = "presliding_pid_robustness"
TITLE = "Robustness of integral action against presliding friction (Ruderman)"
SCENARIO = "presliding_pid"

STEP = 1e-3  # the paper's fixed step [Sec. 3.3]
HORIZON = 20.0  # [choice]: why in docs/studies.md
SEED = 1804  # Monte-Carlo seed [choice: fixed, recorded]
S_DESIGN = 1e3  # the loop's default S [paper], the reference of the S axis
# Errors below this are at the floating-point floor of the actuation: ulp(Fc) / Kp is
# 8.5e-20 m (docs/scenarios/presliding_pid.md, "Floating-point floor"); ten times that [choice]
FLOOR = 10.0 * np.spacing(FC) / KP
RES = Resolution(absolute=FLOOR, relative=0.01, unit="m")  # [choice]
READS = ["pid.e"]
ROUTH_KI = KP * KD  # Ki < Kp Kd keeps every dF/dz >= 0 stable (eq. 9)


def integral_loop(Ki: float = KI) -> System:
    """The presliding loop with integral gain ``Ki`` (0: PD), its integrator started so
    that the shifted step has the paper's dynamics (I0 = Kp x_start / Ki)."""
    loop = presliding_loop(S_DESIGN)
    return loop.with_parameters("pid", Ki=Ki, I0=KP * X_START / Ki if Ki > 0 else 0.0)


# --- the metrics of a run ------------------------------------------------------------------
def steady_state_error(result: Result) -> float:
    """Mean |x_ref - x| over the last 10% of the run [m]."""
    return metrics.steady_state_error(result["pid.e"])["mean"]


def log_slope(result: Result) -> float:
    """Slope of log10 |e| over the second half of the run [1/s] (negative: decreasing)."""
    t, e = result.time, np.abs(result["pid.e"])
    tail = t >= 0.5 * t[-1]
    with np.errstate(divide="ignore"):
        le = np.log10(np.maximum(e[tail], 1e-300))
    return float(np.polyfit(t[tail], le, 1)[0])


METRICS = (
    MetricSpec("sse", function=f"{__name__}:steady_state_error",
               options={"unit": "m", "reads": READS}),
    MetricSpec("slope", function=f"{__name__}:log_slope",
               options={"unit": "1/s", "reads": READS}),
)


# --- the sweeps ------------------------------------------------------------------------------
def s_values(quick: bool) -> tuple[float, ...]:
    """S from 1e2 to 1e5 1/m in half decades (quick: the paper's 1e3, 1e4, 1e5) [choice]."""
    if quick:
        return (1e3, 1e4, 1e5)
    return tuple(float(f"{x:.3g}") for x in np.logspace(2, 5, 7))


def ki_values(quick: bool) -> tuple[float, ...]:
    """Ki on a factor-2 ladder around the design 24000 N/(m.s), all below the Routh bound
    Kp Kd = 234000 [choice]."""
    return (12000.0, KI) if quick else tuple(KI * 2.0 ** k for k in range(-2, 4))


def draws(quick: bool) -> int:
    return 6 if quick else 80  # [choice: within the CPU budget]


def _spec(Ki: float, parameters: dict[str, Any], samples: int = 0) -> SweepSpec:
    return SweepSpec(topology=f"{__name__}:integral_loop", arguments={"Ki": Ki},
                     parameters=parameters, metrics=METRICS, stop=HORIZON, step=STEP,
                     samples=samples, sampling="monte-carlo", seed=SEED if samples else None)


def specs(quick: bool) -> dict[str, SweepSpec]:
    grid = {"friction.S": Values(s_values(quick), log=True), "friction.Fc": Values((FC,))}
    mc = {"friction.S": Distribution("log-uniform", 1e2, 1e5),
          "friction.Fc": Distribution("uniform", 0.5 * FC, 1.5 * FC)}
    out = {"map_pd": _spec(0.0, grid)}
    for Ki in ki_values(quick):
        out[f"map_ki{Ki:g}"] = _spec(Ki, grid)
    out["mc_pd"] = _spec(0.0, mc, draws(quick))
    out["mc_ipd"] = _spec(KI, mc, draws(quick))
    return out


# --- the reduced model's prediction -------------------------------------------------------
def reduced_error(t: float, B: float, Ki: float) -> float:
    """e(t) of the reduced model from B/e - Kp ln e = Ki t + B (docs/scenarios/
    presliding_pid.md; a unit step, e(0) = 1), solved in ln e."""
    f = lambda s: B * math.exp(-s) - KP * s - Ki * t - B  # noqa: E731  s = ln e
    return math.exp(brentq(f, -300.0, 0.0, xtol=1e-14))


def equivalent_b(e: float, Ki: float, t: float = HORIZON) -> float:
    """The B for which the reduced model's error at ``t`` is ``e`` (nan for e <= 0)."""
    if not e > 0 or e >= 1:
        return float("nan")
    return (Ki * t + KP * math.log(e)) * e / (1.0 - e)


# --- the analysis ----------------------------------------------------------------------------
AXES = (Axis("friction.S", "S", S_DESIGN, relative=False, unit="1/m"),
        Axis("pid.Ki", "Ki", KI, relative=False, unit="N/(m.s)"))


def map_pairs(run: StudyRun) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """(PD row, I-PD row) at equal S for every Ki, each tagged with its Ki."""
    out = []
    for key, spec in run.specs.items():
        if not key.startswith("map_ki"):
            continue
        Ki = float(spec.arguments["Ki"])
        for b, s in pair(run.rows("map_pd"), run.rows(key), ("friction.S",)):
            out.append(({**b, "pid.Ki": Ki}, {**s, "pid.Ki": Ki}))
    return out


def reduced_finding(pairs: list[tuple[dict[str, Any], dict[str, Any]]]) -> Finding:
    """The reduced model's prediction e = B/(Ki t) (B fixed by the friction) against the
    loop: per S, the B it would need at each Ki."""
    by_s: dict[float, list[tuple[float, float]]] = {}
    for _, s in pairs:
        by_s.setdefault(float(s["friction.S"]), []).append((float(s["pid.Ki"]),
                                                            value(s, "sse")))
    parts, data = [], {}
    for S in sorted(by_s):
        pts = sorted(by_s[S])
        resolved = [(k, e) for k, e in pts if e > FLOOR]
        bs = [equivalent_b(e, k) for k, e in resolved]
        data[f"S={S:g}"] = {"Ki": [k for k, _ in pts], "sse": [e for _, e in pts], "B": bs}
        if len(resolved) < 2:
            parts.append(f"S = {S:.3g}: {len(pts) - len(resolved)} of {len(pts)} errors at "
                         "the floating-point floor, not judged")
            continue
        spread = max(bs) / min(bs) if min(bs) > 0 else float("inf")
        parts.append(f"S = {S:.3g}: B from {fmt(min(bs))} to {fmt(max(bs))} N over Ki, a "
                     f"factor {fmt(spread)} ({'consistent with' if spread <= 2 else 'not'}"
                     f"{'' if spread <= 2 else ' consistent with'} one B)"
                     + (f", {len(pts) - len(resolved)} of {len(pts)} errors at the floor"
                        if len(resolved) < len(pts) else ""))
    lo = reduced_error(HORIZON, min(B_VALUES), KI)
    return Finding(
        "The reduced model's prediction",
        "The reduced model gives e(t) from B/e - Kp ln e = Ki t + B, about B/(Ki t): at "
        f"{HORIZON:g} s and the design Ki its smallest paper value B = {fmt(min(B_VALUES))} N "
        f"predicts {fmt(lo)} m. Read backwards, each run's error needs this B (the loop "
        "is consistent with the reduced model where one B fits every Ki): "
        + "; ".join(parts) + ".",
        f"B = (Ki t + Kp ln e) e / (1 - e) at t = {HORIZON:g} s; consistent when its "
        f"largest and smallest value over Ki are within a factor 2; errors below "
        f"{fmt(FLOOR)} m (ten times ulp(Fc)/Kp) are at the floating-point floor", data)


def level_finding(pairs: list[tuple[dict[str, Any], dict[str, Any]]]) -> Finding:
    design = sorted(((float(s["friction.S"]), value(s, "sse")) for _, s in pairs
                     if s["pid.Ki"] == KI))
    parts, near = [], []
    for S, e in design:
        level = discrete_limit_level(S, STEP)
        ratio = e / level if level > 0 else float("inf")
        if level > FLOOR:
            parts.append(f"S = {S:.3g}: {fmt(e)} m against {fmt(level)} m")
            if 0.1 <= ratio <= 10.0:
                near.append(f"{S:.3g}")
        else:
            parts.append(f"S = {S:.3g}: {fmt(e)} m (level {fmt(level)} m, below the floor)")
    return Finding(
        "The discrete-instability level",
        f"At the design Ki the error after {HORIZON:g} s against the predicted level "
        "(2/S) exp(-2 Kd/(h Fc S)) below which the held-force loop is unstable in the "
        "discrete sense: " + "; ".join(parts) + ". Within a factor 10 of the level at S = "
        + (", ".join(near) if near else "none") + ".",
        "the level is a prediction (docs/scenarios/presliding_pid.md), not a fit; 'near' "
        "means within a factor 10", {"design": design})


def analyse(run: StudyRun, figures: Path) -> Analysis:
    pairs = map_pairs(run)
    m = MismatchMap.build(pairs, AXES, "sse", "the error after the horizon", "m", RES)
    findings = [map_finding(
        "Steady-state error over S and Ki, integral action against PD", m, "integral action",
        "the PD loop (Ki = 0)",
        f"mean |e| over the last 10% of {HORIZON:g} s, paired at equal S; a benefit needs a "
        f"reduction above {RES.text()} (relative, or the floor {fmt(FLOOR)} m)")]
    findings.append(trend_finding(pairs))
    findings.append(reduced_finding(pairs))
    findings.append(level_finding(pairs))
    mc = pair(run.rows("mc_pd"), run.rows("mc_ipd"), ("friction.S", "friction.Fc"))
    findings.append(mc_finding(
        "Monte Carlo, integral action against PD", beats(mc, "sse", RES),
        f"S drawn log-uniformly from 1e2-1e5 1/m and Fc uniformly from {fmt(0.5 * FC)}-"
        f"{fmt(1.5 * FC)} N ({draws(run.quick)} draws; Ki = {KI:.3g})", "integral action",
        "the PD loop", "the error after the horizon",
        f"a draw counts when the error is lower by more than {RES.text()}"))
    figs = [error_figure(run, pairs, figures), mc_figure(mc, figures)]
    return Analysis(findings, sections(pairs, figs), setup(run))


def trend_finding(pairs: list[tuple[dict[str, Any], dict[str, Any]]]) -> Finding:
    """Where the error is largest and whether a higher Ki helps at each S."""
    rows = [s for _, s in pairs]
    worst = max(rows, key=lambda r: value(r, "sse"))
    floor = [r for r in rows if value(r, "sse") <= FLOOR]
    helps = []
    for S in sorted({float(r["friction.S"]) for r in rows}):
        sel = sorted((r for r in rows if r["friction.S"] == S), key=lambda r: r["pid.Ki"])
        e = [value(r, "sse") for r in sel]
        hi = sel[int(np.argmin(e))]["pid.Ki"]
        helps.append(f"S = {S:.3g}: Ki = {hi:.3g}")
    decreasing = [r for r in rows if value(r, "slope") < 0 and value(r, "sse") > FLOOR]
    return Finding(
        "Where integral action stops working",
        f"The largest error after {HORIZON:g} s is {fmt(value(worst, 'sse'))} m at S = "
        f"{worst['friction.S']:.3g} 1/m and Ki = {worst['pid.Ki']:.3g}; {len(floor)} of "
        f"{len(rows)} runs end at the floating-point floor (below {fmt(FLOOR)} m), and "
        f"{len(decreasing)} of the others are still decreasing over the second half. The "
        "smallest error per S is at " + "; ".join(helps) + ".",
        "the mean |e| over the last 10%; 'decreasing' is a negative slope of log10 |e| over "
        "the second half", {"worst": {"S": worst["friction.S"], "Ki": worst["pid.Ki"],
                                      "sse": value(worst, "sse")}})


def error_figure(run: StudyRun, pairs: list[tuple[dict[str, Any], dict[str, Any]]],
                 out: Path) -> Path:
    fig, axes = new_figure(1, 2, size=(12.0, 4.6))
    ax = axes[0]
    S = sorted({float(s["friction.S"]) for _, s in pairs})
    pd = {float(b["friction.S"]): value(b, "sse") for b, _ in pairs}
    for k, Ki in enumerate(sorted({float(s["pid.Ki"]) for _, s in pairs})):
        e = {float(s["friction.S"]): value(s, "sse") for _, s in pairs if s["pid.Ki"] == Ki}
        drawn, zeros = positive([e[x] for x in S])
        ax.loglog(S, drawn, "o-", ms=4, color=f"C{k}",
                  label=f"Ki = {Ki:.3g}{zeros_note(zeros)}")
    ax.loglog(S, [pd[x] for x in S], "ks--", ms=4, label="PD (Ki = 0)")
    level, _ = positive([discrete_limit_level(x, STEP) for x in S])
    level[level < FLOOR] = np.nan
    ax.loglog(S, level, "r:", lw=1.5, label="discrete-instability level")
    for B in B_VALUES:
        ax.axhline(reduced_error(HORIZON, B, KI), color="grey", lw=0.8, ls="-.")
    ax.axhline(FLOOR, color="k", lw=0.6, ls=":")
    ax.set(xlabel="S [1/m]", ylabel=f"mean |e| last 10% of {HORIZON:g} s [m]",
           title="Error after the horizon (grey: reduced model, B = "
                 + ", ".join(f"{b:g}" for b in B_VALUES) + " N at Ki = "
                 + f"{KI:g}; dotted: floor)")
    ax.legend(fontsize=7)
    ax = axes[1]
    for k, x in enumerate(S):
        sel = sorted((float(s["pid.Ki"]), value(s, "sse")) for _, s in pairs
                     if s["friction.S"] == x)
        bs = [equivalent_b(e, ki) if e > FLOOR else np.nan for ki, e in sel]
        drawn, _ = positive(bs)
        if np.any(np.isfinite(drawn)):
            ax.loglog([ki for ki, _ in sel], drawn, "o-", ms=4, color=f"C{k}",
                      label=f"S = {x:.3g} 1/m")
    ax.set(xlabel="Ki [N/(m.s)]", ylabel="B the reduced model needs [N]",
           title="Reduced model read backwards (one B per S if it holds)")
    if ax.get_lines():
        ax.legend(fontsize=7)
    else:
        ax.text(0.5, 0.5, "every error at the floating-point floor", ha="center",
                transform=ax.transAxes)
        ax.set_xscale("linear")
        ax.set_yscale("linear")
    return save(fig, out / "error.png")


def mc_figure(pairs: list[tuple[Any, Any]], out: Path) -> Path:
    fig, ax = new_figure(size=(6.4, 4.2))
    good = [(b["friction.S"], b["friction.Fc"]) for b, s in pairs
            if compare(value(b, "sse"), value(s, "sse"), RES) == BETTER]
    bad = [(b["friction.S"], b["friction.Fc"]) for b, s in pairs
           if compare(value(b, "sse"), value(s, "sse"), RES) != BETTER]
    for pts, mark, lab in ((good, "o", "integral action better"), (bad, "x", "no benefit")):
        if pts:
            x, y = zip(*pts)
            ax.semilogx(x, y, mark, ls="none", ms=5, label=f"{lab} ({len(pts)})")
    ax.set(xlabel="S [1/m]", ylabel="Fc [N]", title="Monte-Carlo draws")
    ax.legend(fontsize=7)
    return save(fig, out / "monte_carlo.png")


def setup(run: StudyRun) -> str:
    return (
        "What varies: the plant's presliding friction (instance `friction`): the stiffness "
        f"scale S = {', '.join(f'{x:.3g}' for x in s_values(run.quick))} 1/m (the paper's "
        "1e3, 1e4, 1e5 among them), and the controller's integral gain Ki = "
        f"{', '.join(f'{x:.3g}' for x in ki_values(run.quick))} N/(m.s) (the design "
        f"{fmt(KI)} from the poles -20, -30, -40; all below the Routh bound Kp Kd = "
        f"{fmt(ROUTH_KI)}), each I-PD run paired with the PD loop (Ki = 0) at the same S; "
        f"Kp = {fmt(KP)} N/m and Kd = {fmt(KD)} N.s/m held, Fc = {fmt(FC)} N. Monte Carlo: "
        f"S log-uniform on 1e2-1e5 1/m and Fc uniform on {fmt(0.5 * FC)}-{fmt(1.5 * FC)} N, "
        f"{draws(run.quick)} independent draws (seed {SEED}), integral action at the design "
        "Ki against PD at the same draws [choice].\n\n"
        f"Horizon: {HORIZON:g} s at the paper's 1 ms step [choice]: 180 times the reduced "
        "model's time constant Kp/Ki and 400 times the slowest linear pole's (1/20 s), so "
        "every loop is past its linear transient and in the regime the paper describes "
        "(creep, or an aperiodic pattern around an average); the paper's 200 s would cost "
        "ten times as much. The reduced model's error falls as 1/t, so the comparison with "
        "it holds at any horizon in that regime. Quick and full share the horizon; the "
        "quick variant has fewer S, Ki and draws. Figures: `figures/`."
    )


def sections(pairs: list[tuple[dict[str, Any], dict[str, Any]]], figs: list[Path]
             ) -> list[str]:
    rows = [(f'{s["friction.S"]:.3g}', f'{s["pid.Ki"]:.3g}', value(b, "sse"), value(s, "sse"),
             value(s, "slope"), discrete_limit_level(float(s["friction.S"]), STEP))
            for b, s in sorted(pairs, key=lambda bs: (bs[1]["friction.S"],
                                                      bs[1]["pid.Ki"]))]
    return ["## Error after the horizon\n\n![error](figures/" + figs[0].name + ")\n\n"
            + table(["S [1/m]", "Ki [N/(m.s)]", "PD [m]", "I-PD [m]",
                     "d log10|e|/dt, 2nd half [1/s]", "discrete level [m]"], rows) + "\n",
            "## Monte Carlo\n\n![draws](figures/" + figs[1].name + ")\n"]
