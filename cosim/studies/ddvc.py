"""Robustness of the steering gear's friction compensation (DDVC, Liang, ``ddvc_steering``).

The plant friction that the study varies is the rudder-side LuGre instance
``friction_rudder`` of ``cosim.topologies.ddvc.ddvc_loop`` (its bristle stiffness sigma0
and Coulomb level Fc); the motor-side friction stays at its values. The controllers keep
their design: the P and I-PD gains, and the ARC's known bristle curve g (from the design Fc,
Fs and sigma0), its nominal estimates and the bounds of its adaptation (0.5 to 1.5 times the
design sigma0, sigma1 and beta). Each point runs the positive 5 deg step with no
compensation (P), the I-PD and the ARC; the figures of merit are the starting dead zone,
the stick-slip duration and the RMD, and for the ARC whether its estimates ran into the
bounds of their range.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..engine.recorder import Result
from ..reporting.report import figure as new_figure
from ..reporting.report import fmt, save, table
from ..scenarios.ddvc_steering import step_metrics
from ..sweep import Distribution, MetricSpec, SweepSpec, Values
from ..topologies.ddvc import AMPLITUDE, DEG, LUGRE_RUDDER, SIGNALS, STEP, arc_tuning
from .analysis import (
    Axis,
    Finding,
    MismatchMap,
    Resolution,
    beats,
    map_finding,
    mc_finding,
    pair,
    value,
)
from .figures import MARK_NOTE, heat_map
from .run import Analysis, StudyRun

NAME = "ddvc_steering_robustness"
TITLE = "Robustness of the steering gear's friction compensation (DDVC, I-PD and ARC, Liang)"
SCENARIO = "ddvc_steering"

SIGNAL = "positive step"
SEED = 1803  # Monte-Carlo seed [choice: fixed, recorded]
KINDS = {"none": "none", "ipd": "I-PD", "arc": "ARC"}
SCHEMES = ("ipd", "arc")
BASE = "no compensation"
SIGMA0, FC = LUGRE_RUDDER["sigma0"], LUGRE_RUDDER["Fc"]
AXES = (Axis("friction_rudder.sigma0", "sigma0", SIGMA0), Axis("friction_rudder.Fc", "Fc", FC))
PAIR = tuple(a.name for a in AXES)
READS = ["command.r", "plant.theta", "plant.theta_dot", "prefilter.r_f"]
ESTIMATES = ("sigma0", "sigma1", "beta")
# the scenario's resolution: one communication step per duration, 1e-4 of the commanded
# change per angle (docs/scenarios/ddvc_steering.md)
RESOLUTION = {"dead_zone": Resolution(absolute=STEP, unit="s"),
              "stick_slip": Resolution(absolute=STEP, unit="s"),
              "rmd": Resolution(absolute=1e-4 * AMPLITUDE, unit="deg", scale=1 / DEG)}
WHAT = {"dead_zone": ("starting dead zone", "s", 1.0),
        "stick_slip": ("stick-slip duration", "s", 1.0),
        "rmd": ("RMD after the step", "deg", 1 / DEG)}


def horizon(quick: bool) -> float:
    """The scenario's 3 s step (quick: 1 s, which shows the dead zone; the stick-slip of
    the uncompensated loop only starts after about 1 s, so the quick run cannot judge it)."""
    return 1.0 if quick else SIGNALS[SIGNAL]


# --- the metrics of a run ------------------------------------------------------------------
def _step(result: Result) -> dict[str, Any]:
    return step_metrics(result, AMPLITUDE)


def dead_zone(result: Result) -> float:
    """The starting dead zone: how long the rudder stays stuck after the raw command
    changes [s] (the scenario's)."""
    return float(_step(result)["starting dead zone"])


def stick_slip(result: Result) -> float:
    """The stick-slip duration after the dead zone [s] (the scenario's)."""
    return float(_step(result)["stick-slip duration"])


def rmd(result: Result) -> float:
    """The RMD of command - angle from the step on [rad] (the scenario's)."""
    return float(_step(result)["RMD"])


def time_at_bound(result: Result, estimate: str) -> float:
    """How long the ARC's estimate of ``estimate`` sits at a bound of its range [s]."""
    par = arc_tuning()
    lo, hi = par[f"{estimate}_min"], par[f"{estimate}_max"]
    x = np.asarray(result[f"controller.{estimate}_hat"])
    tol = 1e-9 * max(abs(lo), abs(hi))
    at = (x <= lo + tol) | (x >= hi - tol)
    return float(np.sum(at) * STEP)


def at_bound_end(result: Result, estimate: str) -> float:
    """1 if the ARC's estimate ends at a bound of its range, else 0."""
    par = arc_tuning()
    lo, hi = par[f"{estimate}_min"], par[f"{estimate}_max"]
    x = float(result[f"controller.{estimate}_hat"][-1])
    tol = 1e-9 * max(abs(lo), abs(hi))
    return float(x <= lo + tol or x >= hi - tol)


def _metric(name: str, function: str, unit: str, reads: list[str], **options: Any
            ) -> MetricSpec:
    return MetricSpec(name, function=f"{__name__}:{function}",
                      options={"unit": unit, "reads": reads, **options})


STEP_METRICS = (_metric("dead_zone", "dead_zone", "s", READS),
                _metric("stick_slip", "stick_slip", "s", READS),
                _metric("rmd", "rmd", "rad", READS))
ARC_READS = [f"controller.{e}_hat" for e in ESTIMATES]
ARC_METRICS = tuple(m for e in ESTIMATES for m in (
    _metric(f"{e}_bound_time", "time_at_bound", "s", ARC_READS, estimate=e),
    _metric(f"{e}_bound_end", "at_bound_end", "1", ARC_READS, estimate=e)))


# --- the sweeps ------------------------------------------------------------------------------
def grid(quick: bool) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """sigma0 and Fc ratios of the map [choice: sigma0 on a factor-2 ladder, beyond the
    ARC's bounds 0.5-1.5 on both sides; Fc +-50%]."""
    if quick:
        return (0.5, 1.0, 2.0), (1.0,)
    return (0.25, 0.5, 1.0, 2.0, 4.0), (0.5, 1.0, 1.5)


def draws(quick: bool) -> int:
    return 3 if quick else 20  # [choice: within the CPU budget]


def _spec(kind: str, parameters: dict[str, Any], quick: bool, samples: int = 0) -> SweepSpec:
    metrics = STEP_METRICS + (ARC_METRICS if kind == "arc" else ())
    return SweepSpec(topology="cosim.topologies.ddvc:ddvc_loop",
                     arguments={"kind": KINDS[kind], "signal": SIGNAL}, parameters=parameters,
                     metrics=metrics, stop=horizon(quick), step=STEP, samples=samples,
                     sampling="monte-carlo", seed=SEED if samples else None)


def specs(quick: bool) -> dict[str, SweepSpec]:
    s0, fc = grid(quick)
    base = {"friction_rudder.sigma0": Values(tuple(x * SIGMA0 for x in s0)),
            "friction_rudder.Fc": Values(tuple(x * FC for x in fc))}
    mc = {"friction_rudder.sigma0": Distribution("log-uniform", 0.25 * SIGMA0, 4.0 * SIGMA0),
          "friction_rudder.Fc": Distribution("uniform", 0.5 * FC, 1.5 * FC)}
    out = {}
    for kind in KINDS:
        out[f"map_{kind}"] = _spec(kind, base, quick)
        out[f"mc_{kind}"] = _spec(kind, mc, quick, draws(quick))
    return out


# --- the analysis ----------------------------------------------------------------------------
def maps(run: StudyRun) -> dict[tuple[str, str], MismatchMap]:
    out = {}
    for scheme in SCHEMES:
        pairs = pair(run.rows("map_none"), run.rows(f"map_{scheme}"), PAIR)
        for metric, (what, unit, _) in WHAT.items():
            out[(scheme, metric)] = MismatchMap.build(pairs, AXES, metric, f"the {what}", unit,
                                                     RESOLUTION[metric])
    return out


def judged(run: StudyRun, metric: str) -> bool:
    return not (run.quick and metric == "stick_slip")


def bound_finding(run: StudyRun) -> Finding:
    rows = run.rows("map_arc")
    lo, hi = 0.5, 1.5  # the ARC's bounds as ratios to the design values [choice]
    parts, data = [], {}
    for e in ESTIMATES:
        hit = [r for r in rows if value(r, f"{e}_bound_time") > 0]
        end = [r for r in rows if value(r, f"{e}_bound_end") > 0]
        data[e] = {"hit": len(hit), "end": len(end), "points": len(rows)}
        parts.append(f"{e}_hat reaches a bound at {len(hit)} of {len(rows)} points and ends "
                     f"there at {len(end)}")
    outside = [r for r in rows if not lo <= r["friction_rudder.sigma0"] / SIGMA0 <= hi]
    stuck = [r for r in outside if value(r, "sigma0_bound_end") > 0]
    text = "; ".join(parts)
    if outside:
        text += (f". Of the {len(outside)} points whose plant sigma0 lies outside the ARC's "
                 f"range ({fmt(lo)}-{fmt(hi)} times the design value), sigma0_hat ends at a "
                 f"bound at {len(stuck)}")
    return Finding("The ARC's adaptation range", text + ".",
                   "an estimate is at a bound when it lies within 1e-9 of the bound (the "
                   "discrete projection clips onto it); counted over the map's points",
                   data)


def analyse(run: StudyRun, figures: Path) -> Analysis:
    m = maps(run)
    findings = []
    for scheme in SCHEMES:
        for metric, (what, _, scale) in WHAT.items():
            topic = f"{what} over sigma0 and Fc, {KINDS[scheme]} against no compensation"
            crit = (f"the {what} of the {horizon(run.quick):g} s positive 5 deg step, paired at "
                    f"equal plant friction; a benefit needs a reduction above "
                    f"{RESOLUTION[metric].text()} (the scenario's resolution)")
            if not judged(run, metric):
                findings.append(Finding(topic, "Not judged in the quick run: in the scenario's "
                                        "run the uncompensated loop's stick-slip starts after "
                                        "about 1 s, beyond the quick run's 1 s horizon (the "
                                        "full run has the scenario's 3 s).", crit))
                continue
            findings.append(map_finding(topic, m[(scheme, metric)], KINDS[scheme], BASE, crit,
                                        scale))
    findings.append(bound_finding(run))
    drawn = ("the rudder's sigma0 drawn log-uniformly from 0.25-4 and Fc uniformly from "
             f"0.5-1.5 times the design values ({draws(run.quick)} draws)")
    for scheme in SCHEMES:
        pairs = pair(run.rows("mc_none"), run.rows(f"mc_{scheme}"), PAIR)
        for metric, (what, _, _) in WHAT.items():
            if not judged(run, metric):
                continue
            findings.append(mc_finding(f"Monte Carlo, {what}, {KINDS[scheme]}",
                                       beats(pairs, metric, RESOLUTION[metric]), drawn,
                                       KINDS[scheme], BASE, f"the {what}",
                                       f"a draw counts when the {what} is lower by more than "
                                       f"{RESOLUTION[metric].text()}"))
    figs = [map_figure(run, m, figures)]
    return Analysis(findings, sections(run, m, figs), setup(run))


def map_figure(run: StudyRun, m: dict[tuple[str, str], MismatchMap], out: Path) -> Path:
    metrics = [k for k in WHAT if judged(run, k)]
    fig, axes = new_figure(len(SCHEMES) + 1, len(metrics), size=(4.6 * len(metrics), 10.0),
                           squeeze=False)
    for col, metric in enumerate(metrics):
        what, unit, scale = WHAT[metric]
        base = m[(SCHEMES[0], metric)]
        values = np.concatenate([base.array("base").ravel()] + [
            m[(s, metric)].array("scheme").ravel() for s in SCHEMES]) * scale
        values = values[np.isfinite(values)]
        span = (float(values.min()), float(values.max())) if len(values) else None
        heat_map(axes[0, col], base, "base", scale, f"{what} [{unit}]",
                 title=f"{what}, no compensation", norm_range=span)
        for row, scheme in enumerate(SCHEMES, 1):
            heat_map(axes[row, col], m[(scheme, metric)], "scheme", scale, f"{what} [{unit}]",
                     marks=True, title=f"{what}, {KINDS[scheme]}", norm_range=span)
    return save(fig, out / "maps.png")


def setup(run: StudyRun) -> str:
    s0, fc = grid(run.quick)
    par = arc_tuning()
    return (
        "What varies: the rudder-side LuGre friction (instance `friction_rudder`) as ratios "
        f"to the design values sigma0 = {fmt(SIGMA0)} N.m/rad and Fc = {fmt(FC)} N.m "
        "[choice, docs/scenarios/ddvc_steering.md]; its sigma1, Fs, omega_s and sigma2 and "
        "the motor-side friction keep their values. The controllers keep their design: P "
        "and I-PD gains; the ARC's known bristle curve (g_c = "
        f"{fmt(par['g_c'])} rad, g_s = {fmt(par['g_s'])} rad from the design values), its "
        f"nominal estimates and its adaptation bounds (sigma0 {fmt(par['sigma0_min'])}-"
        f"{fmt(par['sigma0_max'])} N.m/rad, 0.5-1.5 times the design). Map: sigma0 x "
        f"{', '.join(fmt(x) for x in s0)} and Fc x {', '.join(fmt(x) for x in fc)} "
        f"({len(s0) * len(fc)} points) for each controller; Monte Carlo: sigma0 "
        "log-uniform on 0.25-4 and Fc uniform on 0.5-1.5 times the design values, "
        f"{draws(run.quick)} independent draws (seed {SEED}), the same draws for every "
        "controller [choice].\n\n"
        f"Horizon: {horizon(run.quick):g} s of the positive 5 deg step at t = 0.2 s, "
        + ("shorter than the scenario's 3 s: it shows the starting dead zone and the RMD of "
           "the first second, but not the stick-slip, which the uncompensated loop shows "
           "from about 1.1 s on in the scenario's run; the quick run leaves the stick-slip "
           "findings out."
           if run.quick else
           "the scenario's: in the scenario's run the uncompensated loop's stick-slip runs "
           "from about 1.1 s to the end, so a shorter run would cut the metric.")
        + " Figures: `figures/`."
    )


def sections(run: StudyRun, m: dict[tuple[str, str], MismatchMap], figs: list[Path]
             ) -> list[str]:
    rows = []
    for metric, (what, unit, scale) in WHAT.items():
        d = m[(SCHEMES[0], metric)].design_index()
        if d is None or not judged(run, metric):
            continue
        vals = [m[(SCHEMES[0], metric)].points[d].base] + [
            m[(s, metric)].points[d].scheme for s in SCHEMES]
        rows.append((f"{what} [{unit}]", *(v * scale for v in vals)))
    return ["## Maps over sigma0 and Fc\n\n![maps](figures/" + figs[0].name + ")\n\n"
            f"{MARK_NOTE}; the design point is framed in red; each column shares one colour "
            "scale. At the design point:\n\n"
            + table(["figure of merit", "no compensation", "I-PD", "ARC"], rows) + "\n"]
