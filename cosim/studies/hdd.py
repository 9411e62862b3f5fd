"""Robustness of Lou's bang-bang friction compensator (hard-disk PTOS, ``hdd_ptos``).

The plant friction is the LuGre instance ``friction`` of ``cosim.topologies.hdd.hdd_loop``;
the compensator holds its design values (the band e_s+- = +-Fs/(k_t k1) from the design Fs,
the widening delta, k1, beta0, beta1) and the PTOS its gains. The study moves the plant's
Coulomb level Fc and stiction level Fs over +-50% of the design values on a grid (2-D), runs
PTOS alone and PTOS + compensator at every point, with the state observer and with ideal
state feedback, and compares the steady-state error and the chatter of the control current;
it varies the compensator's band widening delta at three stiction levels; and it draws Fc
and Fs at random (Monte Carlo) for the probability that the compensator beats PTOS alone.
Horizon: the Fig. 7 seek (docs/studies.md, "Hard-disk positioning").
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.ticker import NullLocator

from ..engine.recorder import Result
from ..reporting import metrics
from ..reporting.report import figure as new_figure
from ..reporting.report import fmt, save, table
from ..scenarios.hdd_ptos import error
from ..sweep import Distribution, MetricSpec, SweepSpec, Values
from ..topologies.hdd import DELTA, E_S, I_M, LUGRE, STEP, TRACK, horizon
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
from .figures import MARK_NOTE, heat_map, y_scale
from .run import Analysis, StudyRun

NAME = "hdd_ptos_robustness"
TITLE = "Robustness of the bang-bang friction compensator (hard-disk PTOS, Lou)"
SCENARIO = "hdd_ptos"

FC, FS = LUGRE["Fc"], LUGRE["Fs"]
HORIZON = horizon("fig7")  # the Fig. 7 seek [paper]; why in docs/studies.md
FRACTION = 0.1  # steady state: the last 10% of the run [choice, docs/scenarios/metrics.md]
SEED = 1801  # Monte-Carlo seed [choice: fixed, recorded]
RES = Resolution(absolute=0.01 * E_S, unit="tracks", scale=1 / TRACK)  # 1% of e_s [choice]
CHATTER_LIMIT = 0.1 * I_M  # the scenario's 'very small' chatter: below 0.1 I_m [choice]
FEEDBACK = {False: "ideal state feedback", True: "observer"}
PAIR = ("friction.Fc", "friction.Fs")
AXES = (Axis("friction.Fc", "Fc", FC), Axis("friction.Fs", "Fs", FS))
READS = ["reference.r", "vcm.y", "amplifier.i"]


# --- the metrics of a run (read by the sweep's workers) ----------------------------------
def steady_state_error(result: Result, fraction: float = FRACTION) -> float:
    """Mean |y* - y| (true position) over the last ``fraction`` of the run [m]."""
    return metrics.steady_state_error(error(result), fraction)["mean"]


def chatter(result: Result, fraction: float = FRACTION) -> float:
    """Peak-to-peak of the amplifier's output current over the last ``fraction`` [A]: the
    chatter in the whole control output (PTOS plus compensator)."""
    i = np.asarray(result["amplifier.i"])
    return float(np.ptp(i[-max(1, int(round(fraction * len(i)))):]))


METRICS = (
    MetricSpec("sse", function=f"{__name__}:steady_state_error",
               options={"unit": "m", "reads": READS}),
    MetricSpec("chatter", function=f"{__name__}:chatter",
               options={"unit": "A", "reads": READS}),
)


# --- the sweeps ------------------------------------------------------------------------------
def _grid(scales: tuple[float, ...], design: float) -> Values:
    return Values(tuple(s * design for s in scales))


def _spec(compensator: bool, observer: bool, parameters: dict[str, Any], samples: int = 0
          ) -> SweepSpec:
    return SweepSpec(
        topology="cosim.topologies.hdd:hdd_loop",
        arguments={"profile": "fig7", "compensator": compensator, "observer": observer},
        parameters=parameters, metrics=METRICS, stop=HORIZON, step=STEP,
        samples=samples, sampling="monte-carlo", seed=SEED if samples else None)


def grid_scales(quick: bool) -> tuple[float, ...]:
    """The Fc and Fs ratios of the 2-D map: 0.5 to 1.5 in steps of 0.1 (quick: 0.5, 1,
    1.5) [choice]."""
    n = 3 if quick else 11
    return tuple(float(f"{x:.10g}") for x in np.linspace(0.5, 1.5, n))


def band_values(quick: bool) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(delta / design delta, Fc ratios) of the band study [choice: Fc, not Fs, sets where
    PTOS alone comes to rest, hence whether the rest lies inside the band]."""
    if quick:
        return (0.3, 1.0, 3.0), (1.0, 1.5)
    return (0.1, 0.3, 1.0, 3.0, 10.0), (0.5, 1.0, 1.5)


def draws(quick: bool) -> int:
    return 20 if quick else 150  # [choice: within the CPU budget]


def specs(quick: bool) -> dict[str, SweepSpec]:
    s = grid_scales(quick)
    grid = {"friction.Fc": _grid(s, FC), "friction.Fs": _grid(s, FS)}
    deltas, fc = band_values(quick)
    band = {"friction.Fc": _grid(fc, FC), "friction.Fs": Values((FS,)),
            "compensator.delta": _grid(deltas, DELTA)}
    mc = {"friction.Fc": Distribution("uniform", 0.5 * FC, 1.5 * FC),
          "friction.Fs": Distribution("uniform", 0.5 * FS, 1.5 * FS)}
    out = {}
    for observer in (False, True):
        fb = "observer" if observer else "ideal"
        out[f"map_ptos_{fb}"] = _spec(False, observer, grid)
        out[f"map_comp_{fb}"] = _spec(True, observer, grid)
        out[f"band_{fb}"] = _spec(True, observer, band)
        out[f"mc_ptos_{fb}"] = _spec(False, observer, mc, draws(quick))
        out[f"mc_comp_{fb}"] = _spec(True, observer, mc, draws(quick))
    return out


# --- the analysis ----------------------------------------------------------------------------
def maps(run: StudyRun) -> dict[bool, dict[str, MismatchMap]]:
    """Per feedback: the steady-state error and the chatter maps, compensator vs PTOS."""
    out = {}
    for observer in (False, True):
        fb = "observer" if observer else "ideal"
        pairs = pair(run.rows(f"map_ptos_{fb}"), run.rows(f"map_comp_{fb}"), PAIR)
        out[observer] = {
            "sse": MismatchMap.build(pairs, AXES, "sse", "the steady-state error", "tracks",
                                     RES),
            "chatter": MismatchMap.build(pairs, AXES, "chatter", "the chatter", "mA",
                                         Resolution(absolute=1e-3 * I_M, unit="mA",
                                                    scale=1e3))}
    return out


def band_table(run: StudyRun, observer: bool) -> list[dict[str, Any]]:
    """The band study's rows beside the PTOS baseline at the same friction."""
    fb = "observer" if observer else "ideal"
    base = {tuple(round(r[n] / d, 9) for n, d in zip(PAIR, (FC, FS))): r
            for r in run.rows(f"map_ptos_{fb}")}
    out = []
    for r in run.rows(f"band_{fb}"):
        b = base.get((round(r["friction.Fc"] / FC, 9), round(r["friction.Fs"] / FS, 9)))
        vb = value(b, "sse") if b is not None else float("nan")
        vs = value(r, "sse")
        out.append({"Fc": r["friction.Fc"] / FC, "delta": r["compensator.delta"] / DELTA,
                    "base": vb, "sse": vs, "chatter": value(r, "chatter"),
                    "verdict": compare(vb, vs, RES)})
    return out


def analyse(run: StudyRun, figures: Path) -> Analysis:
    m = maps(run)
    findings: list[Finding] = []
    for observer in (False, True):
        fb = FEEDBACK[observer]
        sse = m[observer]["sse"]
        findings.append(map_finding(
            f"Steady-state error over Fc and Fs, {fb}", sse, "the compensator", "PTOS alone",
            f"mean |y* - y| over the last 10% of the {HORIZON * 1e3:g} ms seek, paired at "
            f"equal plant friction; a benefit needs a reduction above {RES.text()} (1% of "
            f"the design e_s = {fmt(E_S / TRACK)} tracks)", 1 / TRACK))
        findings.append(chatter_finding(m[observer]["chatter"], fb))
    for observer in (False, True):
        findings.append(band_finding(band_table(run, observer), FEEDBACK[observer]))
    drawn = ("Fc and Fs drawn independently and uniformly from 0.5-1.5 times the design "
             f"values ({draws(run.quick)} draws)")
    for observer in (False, True):
        fb = "observer" if observer else "ideal"
        pairs = pair(run.rows(f"mc_ptos_{fb}"), run.rows(f"mc_comp_{fb}"), PAIR)
        findings.append(mc_finding(
            f"Monte Carlo, {FEEDBACK[observer]}", beats(pairs, "sse", RES), drawn,
            "the compensator", "PTOS alone", "the steady-state error",
            f"a draw counts when the compensator lowers the error by more than {RES.text()}"))
    figs = [map_figure(m, figures), band_figure(run, figures), mc_figure(run, figures)]
    return Analysis(findings, sections(run, m, figs), setup(run))


def chatter_finding(ch: MismatchMap, fb: str) -> Finding:
    scheme = ch.array("scheme")
    base = ch.array("base")
    worst = ch.worst()
    over = int(np.sum(scheme > CHATTER_LIMIT))
    text = (f"The compensated loop's chatter (peak-to-peak of the amplifier current over the "
            f"last 10%) is at most {fmt(np.nanmax(scheme) * 1e3)} mA on the grid "
            f"({fmt(np.nanmax(scheme) / I_M)} I_m), against at most "
            f"{fmt(np.nanmax(base) * 1e3)} mA with PTOS alone; it stays below "
            f"0.1 I_m = {fmt(CHATTER_LIMIT * 1e3)} mA at {scheme.size - over} of {scheme.size} "
            "points")
    if worst is not None:
        text += f"; the largest increase is at {ch.where(worst)}"
    return Finding(f"Chatter over Fc and Fs, {fb}", text + ".",
                   "the scenario's 'very small' chatter: peak-to-peak below 0.1 I_m",
                   ch.data())


def band_finding(rows: list[dict[str, Any]], fb: str) -> Finding:
    parts = []
    for fc in sorted({float(r["Fc"]) for r in rows}):
        sel = sorted((r for r in rows if r["Fc"] == fc), key=lambda r: r["delta"])
        good = [fmt(r["delta"] * DELTA / TRACK) for r in sel if r["verdict"] == BETTER]
        chat = [r["chatter"] for r in sel]
        part = (f"at Fc x {fmt(fc)} the compensator beats PTOS alone for "
                + (f"delta = {', '.join(good)} tracks ({len(good)} of {len(sel)} values)"
                   if good else f"none of the {len(sel)} values of delta"))
        if len(chat) > 1 and all(np.isfinite(chat)):
            over = [fmt(r["delta"] * DELTA / TRACK) for r in sel
                    if r["chatter"] > CHATTER_LIMIT]
            part += (f"; its chatter goes from {fmt(chat[0] * 1e3)} mA at the smallest delta "
                     f"to {fmt(chat[-1] * 1e3)} mA at the largest, "
                     + (f"above 0.1 I_m at delta = {', '.join(over)} tracks" if over else
                        "below 0.1 I_m throughout"))
        parts.append(part)
    ds = sorted({fmt(float(r["delta"]) * DELTA / TRACK) for r in rows}, key=float)
    return Finding(f"Band widening delta, {fb}",
                   "With delta from " + f"{ds[0]} to {ds[-1]} tracks (design "
                   f"{fmt(DELTA / TRACK)}) and Fs at its design value: "
                   + "; ".join(parts) + ".",
                   f"the steady-state error below PTOS alone's at the same friction by more "
                   f"than {RES.text()}; the chatter against 0.1 I_m = "
                   f"{fmt(CHATTER_LIMIT * 1e3)} mA", {"rows": rows})


# --- figures -------------------------------------------------------------------------------
def map_figure(m: dict[bool, dict[str, MismatchMap]], out: Path) -> Path:
    fig, axes = new_figure(2, 3, size=(14.0, 8.5))
    values = np.concatenate([m[o]["sse"].array(w).ravel() for o in m for w in ("base",
                                                                                "scheme")])
    pos = values[np.isfinite(values) & (values > 0)] / TRACK
    rng = (float(pos.min()), float(pos.max())) if len(pos) else None
    for row, observer in enumerate((False, True)):
        fb = FEEDBACK[observer]
        sse, ch = m[observer]["sse"], m[observer]["chatter"]
        heat_map(axes[row, 0], sse, "base", 1 / TRACK, "mean |e| last 10% [tracks]", log=True,
                 title=f"PTOS alone, {fb}", norm_range=rng)
        heat_map(axes[row, 1], sse, "scheme", 1 / TRACK, "mean |e| last 10% [tracks]",
                 log=True, marks=True, title=f"PTOS + compensator, {fb}", norm_range=rng)
        heat_map(axes[row, 2], ch, "scheme", 1e3, "pp amplifier current last 10% [mA]",
                 title=f"chatter with the compensator, {fb} (scale up to 0.1 I_m)",
                 norm_range=(0.0, CHATTER_LIMIT * 1e3))
    return save(fig, out / "maps.png")


def band_figure(run: StudyRun, out: Path) -> Path:
    fig, axes = new_figure(2, 2, size=(11.0, 7.0), sharex=True)
    for col, observer in enumerate((False, True)):
        rows = band_table(run, observer)
        for k, fc in enumerate(sorted({float(r["Fc"]) for r in rows})):
            sel = sorted((r for r in rows if r["Fc"] == fc), key=lambda r: r["delta"])
            d = [r["delta"] * DELTA / TRACK for r in sel]
            sse = np.array([r["sse"] for r in sel]) / TRACK
            ax = axes[0, col]
            ax.semilogx(d, np.where(sse > 0, sse, np.nan), "o-", color=f"C{k}",
                        label=f"compensator, Fc x {fmt(fc)}")
            base = sel[0]["base"] / TRACK
            if np.isfinite(base) and base > 0:
                ax.semilogx(d, [base] * len(d), "--", color=f"C{k}",
                            label=f"PTOS alone, Fc x {fmt(fc)}")
            axes[1, col].semilogx(d, [r["chatter"] * 1e3 for r in sel], "o-", color=f"C{k}",
                                  label=f"Fc x {fmt(fc)}")
        y_scale(axes[0, col])
        axes[0, col].set(ylabel="mean |e| last 10% [tracks]",
                         title=f"Band widening, {FEEDBACK[observer]} (Fs at design)")
        axes[1, col].set(xlabel="delta [tracks]", ylabel="pp amplifier current [mA]",
                         title="chatter with the compensator")
        axes[1, col].axhline(CHATTER_LIMIT * 1e3, color="k", ls=":", lw=1.0, label="0.1 I_m")
        ticks = sorted({r["delta"] * DELTA / TRACK for r in rows})
        for ax in axes[:, col]:
            ax.set_xticks(ticks, [fmt(x) for x in ticks])
            ax.xaxis.set_minor_locator(NullLocator())
            ax.legend(fontsize=7)
    return save(fig, out / "band.png")


def mc_figure(run: StudyRun, out: Path) -> Path:
    fig, axes = new_figure(1, 2, size=(11.0, 4.2))
    for ax, observer in zip(axes, (False, True)):
        fb = "observer" if observer else "ideal"
        pairs = pair(run.rows(f"mc_ptos_{fb}"), run.rows(f"mc_comp_{fb}"), PAIR)
        good = [(b["friction.Fc"] / FC, b["friction.Fs"] / FS) for b, s in pairs
                if compare(value(b, "sse"), value(s, "sse"), RES) == BETTER]
        bad = [(b["friction.Fc"] / FC, b["friction.Fs"] / FS) for b, s in pairs
               if compare(value(b, "sse"), value(s, "sse"), RES) != BETTER]
        for pts, mark, lab in ((good, "o", "compensator better"),
                               (bad, "x", "no benefit (tie or worse)")):
            if pts:
                x, y = zip(*pts)
                ax.plot(x, y, mark, ls="none", ms=5, label=f"{lab} ({len(pts)})")
        ax.set(xlabel="Fc / design value [-]", ylabel="Fs / design value [-]",
               xlim=(0.45, 1.55), ylim=(0.45, 1.55),
               title=f"Monte-Carlo draws, {FEEDBACK[observer]}")
        ax.legend(fontsize=7)
    return save(fig, out / "monte_carlo.png")


# --- report text -----------------------------------------------------------------------------
def setup(run: StudyRun) -> str:
    s = grid_scales(run.quick)
    deltas, fc = band_values(run.quick)
    return (
        "What varies: the plant's LuGre Coulomb level Fc and stiction level Fs (instance "
        "`friction`), as ratios to the design values Fc = "
        f"{fmt(FC)} N and Fs = {fmt(FS)} N [paper Table 1]; the compensator keeps its band "
        f"e_s = Fs/(k_t k1) = {fmt(E_S / TRACK)} tracks from the design Fs, delta = "
        f"{fmt(DELTA / TRACK)} track, k1, beta0 and beta1, and PTOS and observer keep their "
        f"gains. Map: Fc and Fs ratios {fmt(s[0])}-{fmt(s[-1])} in {len(s)} steps each "
        f"({len(s) ** 2} points), four loops (PTOS alone and PTOS + compensator, with the "
        "observer and with ideal state feedback). Band: delta x "
        f"{', '.join(fmt(d) for d in deltas)} at Fc x {', '.join(fmt(x) for x in fc)} "
        f"(Fs at design). Monte Carlo: Fc and Fs uniform on 0.5-1.5 times the design "
        f"values, {draws(run.quick)} independent draws (seed {SEED}), the same draws for "
        "every loop [choice].\n\n"
        f"Horizon: {HORIZON * 1e3:g} ms, the paper's Fig. 7 seek from -5000 to +5000 "
        "tracks; in the scenario's run the seek itself ends after about 6 ms, so the last "
        "10% (the steady-state window) lies well after it, where the scenario finds PTOS "
        "alone at rest and the ideal compensated loop settled; there the compensated "
        "observer loop keeps creeping towards the target on the bristle-relaxation time "
        "scale (its 0.2 s run): its error here is the one the paper's horizon sees, not "
        "its final value. "
        "The quick variant has the same horizon and a coarser grid, so it judges every "
        "finding. Figures: `figures/`."
    )


def sections(run: StudyRun, m: dict[bool, dict[str, MismatchMap]], figs: list[Path]) -> list[str]:
    rows = []
    for observer in (False, True):
        for p in m[observer]["sse"].points.values():
            if p.scales in ((1.0, 1.0), (0.5, 0.5), (1.5, 1.5), (0.5, 1.5), (1.5, 0.5)):
                rows.append((FEEDBACK[observer], fmt(p.scales[0]), fmt(p.scales[1]),
                             p.base / TRACK, p.scheme / TRACK, p.verdict))
    return [
        "## Maps over Fc and Fs\n\n![maps](figures/" + figs[0].name + ")\n\n"
        f"{MARK_NOTE}; the design point is framed in red.\n\n"
        "The corners and the design point:\n\n"
        + table(["feedback", "Fc ratio", "Fs ratio", "PTOS alone [tracks]",
                 "PTOS + compensator [tracks]", "verdict"], rows) + "\n",
        "## Band widening delta\n\n![band](figures/" + figs[1].name + ")\n",
        "## Monte Carlo\n\n![draws](figures/" + figs[2].name + ")\n",
    ]
