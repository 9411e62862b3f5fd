"""Robustness of the EKF friction compensation (modified Tustin, ``tustin_ekf``).

The plant friction is the Tustin instance ``friction`` of
``cosim.topologies.tustin.shaft_loop`` and the sensor its instance ``sensor``; the EKF holds
its design values (the random-walk variance Q_a from the design viscous slope c1, the
measurement variance R from the design noise, J, Ts) and the PID its gains. The study
scales the plant's Coulomb level c0 and Stribeck level c2 on a grid, varies the sensor noise
(with R held), and draws all five c0..c4 at random (Monte Carlo), for each of the three
references, and compares WFC with NFC by the paper's RMD and peak error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..engine.recorder import Result
from ..reporting import metrics
from ..reporting.report import figure as new_figure
from ..reporting.report import fmt, save, table
from ..sweep import Distribution, MetricSpec, SweepSpec, Values
from ..topologies.tustin import SIGMA_N, STEP, TUSTIN, WAVEFORMS
from .analysis import (
    Axis,
    Finding,
    MismatchMap,
    Resolution,
    beats,
    map_finding,
    mc_finding,
    pair,
    short_change,
    value,
)
from .figures import MARK_NOTE, heat_map
from .run import Analysis, StudyRun

NAME = "tustin_ekf_robustness"
TITLE = "Robustness of the EKF friction compensation (modified Tustin, rotating shaft)"
SCENARIO = "tustin_ekf"

SIGNALS = tuple(WAVEFORMS)
SEED = 1802  # Monte-Carlo seed [choice: fixed, recorded]
RES = Resolution(absolute=SIGMA_N, unit="rad/s")  # the design sensor noise [choice]
READS = ["reference.r", "shaft.v"]
METRIC_NAMES = {"rmd": "RMD", "pe": "peak error"}
AXES = (Axis("friction.c0", "c0", TUSTIN["c0"]), Axis("friction.c2", "c2", TUSTIN["c2"]))
PAIR = ("friction.c0", "friction.c2", "sensor.sigma")


def horizon(quick: bool) -> float:
    """20 s, two periods of the 0.1 Hz references (the scenario's runs); quick: one period
    (the least over which the RMD and peak error of a periodic reference mean the same)."""
    return 10.0 if quick else 20.0


# --- the metrics of a run ------------------------------------------------------------------
def rmd(result: Result) -> float:
    """RMD of e = r - v, the true shaft velocity's error [rad/s] (paper eq. 18)."""
    return metrics.rmd(result["reference.r"] - result["shaft.v"])


def peak_error(result: Result) -> float:
    """max |r - v| over the run [rad/s] (paper eq. 19)."""
    return metrics.peak_error(result["reference.r"] - result["shaft.v"])


METRICS = (
    MetricSpec("rmd", function=f"{__name__}:rmd", options={"unit": "rad/s", "reads": READS}),
    MetricSpec("pe", function=f"{__name__}:peak_error",
               options={"unit": "rad/s", "reads": READS}),
)


# --- the sweeps ------------------------------------------------------------------------------
def grid(quick: bool) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The c0 and c2 ratios of the map [choice]."""
    if quick:
        return (0.5, 1.0, 1.5), (1.0,)
    return (0.5, 0.75, 1.0, 1.25, 1.5), (0.5, 1.0, 1.5)


def noise_levels(quick: bool) -> tuple[float, ...]:
    """Sensor noise std besides the design 1e-3 rad/s (the map's) [choice]."""
    return (1e-2,) if quick else (1e-4, 3e-3, 1e-2)


def draws(quick: bool) -> int:
    return 2 if quick else 10  # per reference [choice: within the CPU budget]


def _spec(signal: str, compensated: bool, parameters: dict[str, Any], quick: bool,
          samples: int = 0) -> SweepSpec:
    return SweepSpec(topology="cosim.topologies.tustin:shaft_loop",
                     arguments={"signal": signal, "compensated": compensated},
                     parameters=parameters, metrics=METRICS, stop=horizon(quick), step=STEP,
                     samples=samples, sampling="monte-carlo",
                     seed=SEED if samples else None)


def specs(quick: bool) -> dict[str, SweepSpec]:
    c0, c2 = grid(quick)
    base = {"friction.c0": Values(tuple(x * TUSTIN["c0"] for x in c0)),
            "friction.c2": Values(tuple(x * TUSTIN["c2"] for x in c2)),
            "sensor.sigma": Values((SIGMA_N,))}
    noise = {"friction.c0": Values((TUSTIN["c0"],)), "friction.c2": Values((TUSTIN["c2"],)),
             "sensor.sigma": Values(noise_levels(quick))}
    mc: dict[str, Any] = {f"friction.c{k}": Distribution("uniform", 0.5 * TUSTIN[f"c{k}"],
                                                          1.5 * TUSTIN[f"c{k}"])
                          for k in range(5)}
    mc["sensor.sigma"] = Values((SIGMA_N,))
    out = {}
    for signal in SIGNALS:
        for case, comp in (("nfc", False), ("wfc", True)):
            out[f"map_{signal}_{case}"] = _spec(signal, comp, base, quick)
            out[f"noise_{signal}_{case}"] = _spec(signal, comp, noise, quick)
            out[f"mc_{signal}_{case}"] = _spec(signal, comp, mc, quick, draws(quick))
    return out


# --- the analysis ----------------------------------------------------------------------------
def maps(run: StudyRun) -> dict[tuple[str, str], MismatchMap]:
    out = {}
    for signal in SIGNALS:
        pairs = pair(run.rows(f"map_{signal}_nfc"), run.rows(f"map_{signal}_wfc"), PAIR)
        for m, what in METRIC_NAMES.items():
            out[(signal, m)] = MismatchMap.build(pairs, AXES, m, f"the {what}", "rad/s", RES)
    return out


def noise_rows(run: StudyRun, signal: str) -> list[dict[str, float]]:
    """Per noise level (the design level from the map): both metrics of NFC and WFC."""
    rows = pair(run.rows(f"noise_{signal}_nfc"), run.rows(f"noise_{signal}_wfc"), PAIR)
    rows += [(b, s) for b, s in pair(run.rows(f"map_{signal}_nfc"),
                                     run.rows(f"map_{signal}_wfc"), PAIR)
             if b["friction.c0"] == TUSTIN["c0"] and b["friction.c2"] == TUSTIN["c2"]]
    out = []
    for b, s in sorted(rows, key=lambda bs: bs[0]["sensor.sigma"]):
        row = {"sigma": float(b["sensor.sigma"])}
        for m in METRIC_NAMES:
            row[f"{m}_nfc"], row[f"{m}_wfc"] = value(b, m), value(s, m)
        out.append(row)
    return out


def noise_finding(rows: list[dict[str, float]], signal: str) -> Finding:
    parts = []
    for m, what in METRIC_NAMES.items():
        kept = [r["sigma"] for r in rows if r[f"{m}_wfc"] < r[f"{m}_nfc"]
                - RES(r[f"{m}_nfc"], r[f"{m}_wfc"])]
        text = f"WFC lowers the {what} at {len(kept)} of {len(rows)} noise levels ("
        text += ", ".join(f"{short_change(r[f'{m}_nfc'], r[f'{m}_wfc'], RES)} at "
                          f"{r['sigma']:g}" for r in rows) + " rad/s)"
        parts.append(text)
    return Finding(f"Sensor noise, {signal}", "With the EKF's R held at the design noise "
                   f"(std {fmt(SIGMA_N)} rad/s) and the friction at its design values: "
                   + "; ".join(parts) + ".",
                   f"a benefit needs WFC below NFC by more than {RES.text()}; the percentage "
                   "is the reduction (NFC - WFC) / NFC, 'tie' a difference within the "
                   "resolution", {"rows": rows})


def analyse(run: StudyRun, figures: Path) -> Analysis:
    m = maps(run)
    findings = []
    for signal in SIGNALS:
        for metric, what in METRIC_NAMES.items():
            findings.append(map_finding(
                f"{what} over c0 and c2, {signal}", m[(signal, metric)], "WFC", "NFC",
                f"the {what} of e = r - v over the {horizon(run.quick):g} s run, paired at "
                f"equal plant friction; a benefit needs a reduction above {RES.text()} "
                "(the design sensor noise)"))
    for signal in SIGNALS:
        findings.append(noise_finding(noise_rows(run, signal), signal))
    drawn = ("c0..c4 drawn independently and uniformly from 0.5-1.5 times the design "
             f"values ({draws(run.quick)} draws per reference)")
    for signal in SIGNALS:
        pairs = pair(run.rows(f"mc_{signal}_nfc"), run.rows(f"mc_{signal}_wfc"),
                     [f"friction.c{k}" for k in range(5)])
        for metric, what in METRIC_NAMES.items():
            findings.append(mc_finding(f"Monte Carlo, {what}, {signal}",
                                       beats(pairs, metric, RES), drawn, "WFC", "NFC",
                                       f"the {what}",
                                       f"a draw counts when WFC is lower by more than "
                                       f"{RES.text()}"))
    figs = [map_figure(m, figures), noise_figure(run, figures)]
    return Analysis(findings, sections(m, figs), setup(run))


# --- figures and text --------------------------------------------------------------------------
def map_figure(m: dict[tuple[str, str], MismatchMap], out: Path) -> Path:
    fig, axes = new_figure(2, 3, size=(14.0, 7.5))
    gains = np.concatenate([x.array("reduction").ravel() for x in m.values()])
    gains = gains[np.isfinite(gains)]
    span = float(np.max(np.abs(gains))) if len(gains) else 1.0
    for col, signal in enumerate(SIGNALS):
        for row, (metric, what) in enumerate(METRIC_NAMES.items()):
            heat_map(axes[row, col], m[(signal, metric)], "reduction", 1.0,
                     f"WFC gain in {what} (NFC - WFC)/NFC [%]", marks=True,
                     title=f"{what}, {signal}", norm_range=(-span, span))
    return save(fig, out / "maps.png")


def noise_figure(run: StudyRun, out: Path) -> Path:
    fig, axes = new_figure(1, 2, size=(11.0, 4.0))
    for ax, (metric, what) in zip(axes, METRIC_NAMES.items()):
        for k, signal in enumerate(SIGNALS):
            rows = noise_rows(run, signal)
            s = [r["sigma"] for r in rows]
            ax.loglog(s, [r[f"{metric}_nfc"] for r in rows], "--o", color=f"C{k}", ms=4,
                      label=f"{signal} NFC")
            ax.loglog(s, [r[f"{metric}_wfc"] for r in rows], "-s", color=f"C{k}", ms=4,
                      label=f"{signal} WFC")
        ax.set(xlabel="sensor noise std [rad/s]", ylabel=f"{what} [rad/s]",
               title=f"{what} against the sensor noise (EKF's R held)")
        ax.legend(fontsize=7, ncol=2)
    return save(fig, out / "noise.png")


def setup(run: StudyRun) -> str:
    c0, c2 = grid(run.quick)
    return (
        "What varies: the plant's Tustin friction (instance `friction`) as ratios to the "
        f"design values c0 = {fmt(TUSTIN['c0'])} N.m (Coulomb) and c2 = {fmt(TUSTIN['c2'])} "
        "N.m (Stribeck level), and the sensor's noise std (instance `sensor`); the EKF keeps "
        f"its design Q_a and R = ({fmt(SIGMA_N)} rad/s)^2, J and Ts, the PID its gains. "
        f"Map: c0 x {', '.join(fmt(x) for x in c0)} and c2 x {', '.join(fmt(x) for x in c2)}"
        f" ({len(c0) * len(c2)} points) at the design noise; noise: std "
        f"{', '.join(f'{x:g}' for x in noise_levels(run.quick))} rad/s besides the design "
        f"{fmt(SIGMA_N)} at the design friction; Monte Carlo: c0..c4 (c3 the Stribeck "
        "velocity and c4 its exponent included) uniform on 0.5-1.5 times the design values, "
        f"{draws(run.quick)} independent draws per reference (seed {SEED}), the same draws "
        "for NFC and WFC [choice]. Every point is run for the sine, triangle and square "
        "references, NFC and WFC, with the same sensor noise stream (seed 1).\n\n"
        f"Horizon: {horizon(run.quick):g} s; "
        + ("one period of the 0.1 Hz references, the least over which the RMD and the "
           "peak error of a periodic reference mean the same thing; the full variant runs "
           "the scenario's 20 s (two periods), so the quick numbers differ from the full "
           "and the scenario's." if run.quick else
           "two periods of the 0.1 Hz references, the scenario's horizon: the map's design "
           "point runs the scenario's loops.")
        + " Figures: `figures/`."
    )


def sections(m: dict[tuple[str, str], MismatchMap], figs: list[Path]) -> list[str]:
    rows = []
    for signal in SIGNALS:
        d = m[(signal, "rmd")].design_index()
        if d is None:
            continue
        r, p = m[(signal, "rmd")].points[d], m[(signal, "pe")].points[d]
        rows.append((signal, r.base, r.scheme, p.base, p.scheme))
    return [
        "## Maps over c0 and c2\n\n![maps](figures/" + figs[0].name + ")\n\n"
        f"{MARK_NOTE} (here {RES.text()}); the design point is framed in red. The design "
        "point:\n\n" + table(["reference", "RMD NFC [rad/s]", "RMD WFC [rad/s]",
                              "PE NFC [rad/s]", "PE WFC [rad/s]"], rows) + "\n",
        "## Sensor noise\n\n![noise](figures/" + figs[1].name + ")\n",
    ]
