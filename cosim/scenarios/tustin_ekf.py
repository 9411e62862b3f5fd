"""Scenario: rotating shaft with modified Tustin friction, PID and EKF friction compensation.

Paper: "Evaluation of the Modified Tustin Friction Compensation in Simulation of the PID
Controller System for Rotating-Shaft Dynamic", described with its equations and parameters in
``docs/scenarios/tustin_ekf.md``. Six loops (NFC and WFC for sine, triangle, square),
figures like the paper's Figs. 5-10, RMD and peak error beside both versions of the paper's
numbers (Tables 1-2 and the figure captions), the static friction curve, the EKF's
convergence on a constant friction, the seed and noise sensitivity, and the coupling error
against the monolithic reference.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from components.estimators.ekf_friction import SIGMA_W, EKFFriction
from components.friction.tustin import TustinFriction
from components.sensors.velocity_sensor import normal_sample

from ..accuracy.coupling_error import StudyCase, report_section
from ..accuracy.reference import MonolithicReference, coupling_error
from ..atomic import write_text
from ..engine.master import simulate
from ..engine.recorder import Result
from ..reporting import metrics
from ..reporting.report import (
    CSV_POINTS,
    OPEN,
    Claim,
    Outcome,
    claims_section,
    doc_link,
    figure,
    fmt,
    log_floor,
    percent,
    positive,
    relation,
    save,
    table,
    write_metrics,
    zeros_note,
)
from ..studies import study_link
from ..topologies.tustin import (
    AMPLITUDE,
    FREQUENCY,
    KD,
    KI,
    KP,
    SEED,
    SIGMA_N,
    STEP,
    TF,
    TUSTIN,
    V_STICK,
    WAVEFORMS,
    J,
    shaft_loop,
)

NAME = "tustin_ekf"
TITLE = "Modified Tustin friction, PID and EKF compensation on a rotating shaft"
DEFAULT_STEP_WHY = (
    "1 ms, the PID's, sensor's and EKF's sample time [choice]; the shaft is integrated "
    "exactly for a held torque, so the step sets only the coupling with the friction FMU. In "
    "the study the sampled FMUs keep 1 ms and the shaft, friction and summing junction step "
    "at h.")
STUDY = (
    StudyCase("tustin_sine_wfc_moving", "tustin_sine_wfc", "shaft.v", 1.0, True,
              "The WFC loop with the reference's phase pi/2 (a cosine) and the shaft started "
              "at v(0) = 1 rad/s: it stays far outside the Karnopp stick band for the first "
              "1 s, so the friction torque is smooth in time. Changed parameters, for this "
              "study only.",
              parameters=(("reference", "phase", 1.5707963267948966), ("shaft", "v0", 1.0))),
    StudyCase("tustin_sine_wfc_from_rest", "tustin_sine_wfc", "shaft.v", 0.5, False,
              "The paper's start from rest: the shaft leaves the Karnopp stick band inside a "
              "step, a switch that costs O(h) whatever the algorithm, so no algorithm can do "
              "better than first order here; the iterative step may not converge at the "
              "switch (the iterates flip between stick and slip)."),
)
SIGNALS = tuple(WAVEFORMS)
CASES = ("NFC", "WFC")
# Paper Tables 1-2 and the figure captions (Figs. 5-10): (RMD, PE) per signal and case.
PAPER_TABLES = {
    ("sine", "NFC"): (0.065, 0.197), ("sine", "WFC"): (0.009, 0.052),
    ("triangle", "NFC"): (0.094, 0.198), ("triangle", "WFC"): (0.066, 0.235),
    ("square", "NFC"): (0.196, 2.002), ("square", "WFC"): (0.157, 2.002),
}
PAPER_CAPTIONS = {
    ("sine", "NFC"): (0.081, 0.254), ("sine", "WFC"): (0.009, 0.055),
    ("triangle", "NFC"): (0.109, 0.242), ("triangle", "WFC"): (0.066, 0.236),
    ("square", "NFC"): (0.211, 2.002), ("square", "WFC"): (0.157, 2.022),
}
PAPER_GAINS = {"sine": (86.05, 73.51), "triangle": (30.20, -18.53), "square": (19.88, 0.00)}
FIGURE_NUMBER = {("sine", "NFC"): 5, ("sine", "WFC"): 6, ("triangle", "NFC"): 7,
                 ("triangle", "WFC"): 8, ("square", "NFC"): 9, ("square", "WFC"): 10}
REST = 1e-9  # rad/s: the shaft counts as at rest (stuck) below this
START_UP = 2.0  # s: the start-up transient, left out of the 'later' peak error [choice]
RECORD = ["reference.r", "shaft.v", "sensor.v_m", "pid.u", "sum.u", "friction.F"]


@dataclass
class Settings:
    """Horizons of one reproduction (full, or --quick for a smoke run)."""

    horizon: float = 20.0  # [choice]
    coupling_horizon: float = 20.0
    coupling_signals: tuple[str, ...] = SIGNALS
    sensitivity: bool = True

    @classmethod
    def quick(cls) -> Settings:
        return cls(horizon=6.0, coupling_horizon=6.0, coupling_signals=("sine",),
                   sensitivity=False)


def gain(nfc: float, wfc: float) -> float:
    """Improvement of WFC over NFC in percent, (NFC - WFC) / NFC (the paper's tables)."""
    return 100.0 * (nfc - wfc) / nfc


def run_loop(signal: str, case: str, horizon: float, seed: int = SEED,
             sigma: float = SIGMA_N, csv: Path | None = None) -> Result:
    record = RECORD + (["ekf.T_f_hat", "ekf.a_hat"] if case == "WFC" else [])
    return simulate(shaft_loop(signal, case == "WFC", seed, sigma), horizon, STEP,
                    record=record, csv=csv, progress=f"{signal} {case}",
                    csv_points=CSV_POINTS)


def loop_metrics(res: Result) -> dict[str, float]:
    """RMD and peak error of e = r - v (true shaft velocity), time at rest."""
    e = res["reference.r"] - res["shaft.v"]
    em = res["reference.r"] - res["sensor.v_m"]
    late = res.time >= START_UP
    return {"rmd": metrics.rmd(e), "pe": metrics.peak_error(e), "rmd_measured": metrics.rmd(em),
            "t_pe": float(res.time[int(np.argmax(np.abs(e)))]),
            "pe_late": metrics.peak_error(e[late]) if np.any(late) else float("nan"),
            "rmd_open": metrics.rmd(e[:-1]),
            "rest": float(np.sum(np.abs(res["shaft.v"]) < REST) * STEP)}


# --- static curve -----------------------------------------------------------------------
def curve_extrema() -> dict[str, float]:
    """Local maximum and minimum of the slip curve for v > 0 (root of dT_f/dv)."""
    c0, c1, c2, c3, c4 = (TUSTIN[k] for k in ("c0", "c1", "c2", "c3", "c4"))

    def slope(v: float) -> float:
        return c1 - c2 * c4 * v ** (c4 - 1.0) / c3 ** c4 * np.exp(-((v / c3) ** c4))

    k = TustinFriction(**TUSTIN)
    peak = minimize_scalar(slope, bounds=(1e-6, 0.3), method="bounded").x
    v_max = brentq(slope, 1e-9, peak)
    v_min = brentq(slope, peak, 1.0)
    return {"F0": k.slip(1e-300), "v_max": v_max, "F_max": k.slip(v_max), "v_min": v_min,
            "F_min": k.slip(v_min)}


def static_curve(out: Path, o: Outcome) -> str:
    ex = curve_extrema()
    k = TustinFriction(**TUSTIN)
    v = np.linspace(-0.6, 0.6, 4001)
    fig, ax = figure(size=(6.0, 4.0))
    ax.plot(v, [k.slip(float(x)) for x in v], label="modified Tustin T_f(v), c0..c4 [paper]")
    ax.plot([0, 0], [-k.breakaway(), k.breakaway()], "C3", lw=2,
            label=f"stiction at v = 0: |T_f| <= c0 + c2 = {k.breakaway():.3g} N.m")
    ax.plot([ex["v_max"], ex["v_min"]], [ex["F_max"], ex["F_min"]], "ko", ms=4,
            label="local max / min")
    ax.set(xlabel="v [rad/s]", ylabel="T_f [N.m]", title="Modified Tustin friction (eq. 4)")
    ax.legend(loc="upper left")
    save(fig, out / "friction_curve.png")
    o.add("curve", "T_f(0+)", ex["F0"], "N.m", paper="0.2 (documented curve)")
    o.add("curve", "local max", ex["F_max"], "N.m",
          paper="0.2065 at 0.027 rad/s (documented curve)", note=f"at {ex['v_max']:.4f} rad/s")
    o.add("curve", "local min", ex["F_min"], "N.m",
          paper="0.1834 at 0.128 rad/s (documented curve)", note=f"at {ex['v_min']:.4f} rad/s")
    return (
        "## Friction curve and stiction\n\n"
        f"T_f(0+) = {ex['F0']:.4f} N.m; local maximum {ex['F_max']:.4f} N.m at "
        f"{ex['v_max']:.4f} rad/s; local minimum {ex['F_min']:.4f} N.m at {ex['v_min']:.4f} "
        "rad/s (`docs/scenarios/tustin_ekf.md` gives 0.2, 0.2065 at 0.027 and 0.1834 at "
        f"0.128). A torque between {ex['F0']:.4g} and {ex['F_max']:.4g} N.m breaks the shaft "
        f"away and it creeps on the rising branch below {ex['v_max']:.3g} rad/s.\n\n"
        "Stiction method [choice]: Karnopp stick band |v| <= "
        f"{V_STICK:g} rad/s. Inside it the friction balances the applied torque, "
        "T_f = u + d_s v with d_s = J / h (100 N.m.s/rad), up to the breakaway c0 + c2 = "
        "0.2 N.m; beyond it T_f = 0.2 sign(u + d_s v). With T_f held over the 1 ms step the "
        "restoring term d_s v cancels the residual velocity in one step, so a stuck shaft stays "
        "at v = 0 exactly (no creep) and an arriving shaft stops without crossing zero back and "
        "forth (no chatter). The friction FMU therefore takes the applied torque as an input "
        "and declares F dependent on v and F_applied. `tests/test_tustin_friction.py` checks "
        "through the FMUs that 0.95 x 0.2 N.m holds the shaft at |v| < 1e-9 rad/s for 10 s "
        "and that 1.05 x 0.2065 N.m moves it.\n\n"
        "![friction curve](friction_curve.png)\n"
    )


# --- EKF on a constant friction -----------------------------------------------------------
def ekf_convergence(v0: float = 0.5, seed: int = 7, horizon: float = 2.0) -> dict:
    """EKF from a(0) = 0 on a shaft held at v0 by u = T_f(v0) (constant true friction)."""
    k = EKFFriction(J=J, Ts=STEP)
    true = TustinFriction(**TUSTIN).slip(v0)
    n = round(horizon / STEP)
    est = np.empty(n)
    for i in range(n):
        k.u["z"] = v0 + SIGMA_N * normal_sample(seed, i)
        k.u["u"] = true
        k.compute_outputs(i * STEP)
        est[i] = k.y["T_f_hat"]
        k.advance(i * STEP, STEP)
    t = np.arange(n) * STEP
    outside = np.nonzero(np.abs(est - true) > 0.05 * abs(true))[0]
    t5 = float(t[outside[-1] + 1]) if len(outside) else 0.0
    return {"t": t, "est": est, "true": true, "t5": t5}


def ekf_section(out: Path, o: Outcome) -> str:
    c = ekf_convergence()
    o.add("EKF constant friction", "time to within 5% for good", c["t5"], "s",
          note=f"true T_f = {c['true']:.4f} N.m at v = 0.5 rad/s, a(0) = 0")
    fig, ax = figure(size=(6.0, 3.4))
    ax.plot(c["t"], c["est"], lw=0.8, label="EKF T_f_hat")
    ax.axhline(c["true"], color="k", ls=":", label="true T_f")
    ax.axvline(c["t5"], color="C3", ls="--", lw=0.8, label="within 5% from here")
    ax.set(xlabel="t [s]", ylabel="T_f [N.m]", xlim=(0, 0.3),
           title="EKF on a constant friction, a(0) = 0")
    ax.legend(loc="lower right")
    save(fig, out / "ekf_convergence.png")
    return (
        "## EKF on a constant friction\n\n"
        f"Filter [choices]: X = [v, a], Ts = {STEP * 1e3:g} ms, R = ({SIGMA_N:g})^2, "
        f"Q_a = ({SIGMA_W:.3g} N.m)^2 per step, Q_v = 0, P0 = diag(1e-2, 1e-2), a(0) = 0. "
        f"Shaft held at 0.5 rad/s by u = T_f(0.5) = {c['true']:.4f} N.m, measured with the "
        f"sensor's noise: the estimate is within 5% for good after {c['t5'] * 1e3:.0f} ms "
        "(the test requires 0.1 s).\n\n![EKF convergence](ekf_convergence.png)\n"
    )


# --- the six loops ------------------------------------------------------------------------
def case_figure(out: Path, signal: str, case: str, res: Result) -> Path:
    n = FIGURE_NUMBER[(signal, case)]
    fig, axes = figure(3, 1, size=(6.4, 7.0), sharex=True)
    t = res.time
    axes[0].plot(t, res["reference.r"], "k--", lw=1.0, label="reference r")
    axes[0].plot(t, res["shaft.v"], "C0", lw=0.9, label="output v (shaft)")
    axes[0].set(ylabel="v [rad/s]")
    axes[1].plot(t, res["reference.r"] - res["shaft.v"], "C3", lw=0.7, label="error r - v")
    axes[1].set(ylabel="e [rad/s]")
    axes[2].plot(t, res["friction.F"], "C2", lw=0.8, label="true friction T_f")
    if case == "WFC":
        axes[2].plot(t, res["ekf.T_f_hat"], "C1", lw=0.6, alpha=0.8,
                     label="EKF estimate T_f_hat")
    axes[2].set(ylabel="T_f [N.m]", xlabel="t [s]")
    if signal == "square":
        axes[1].set_ylim(-0.3, 0.3)
        axes[1].set_title("(clipped at +-0.3 rad/s; peaks +-2 at the jumps)", fontsize=8)
    for ax in axes:
        ax.legend(loc="upper right")
    axes[0].set_title(f"Fig. {n}: {signal}, {case} "
                      f"({'PID + EKF compensation' if case == 'WFC' else 'PID only'})")
    return save(fig, out / f"fig{n}_{signal}_{case.lower()}.png")


def loops(out: Path, st: Settings, o: Outcome) -> tuple[str, dict]:
    m: dict[tuple[str, str], dict[str, float]] = {}
    results: dict[tuple[str, str], Result] = {}
    for signal in SIGNALS:
        for case in CASES:
            res = run_loop(signal, case, st.horizon, csv=out / f"{signal}_{case.lower()}.csv")
            results[(signal, case)] = res
            m[(signal, case)] = loop_metrics(res)
            case_figure(out, signal, case, res)
            tab, cap = PAPER_TABLES[(signal, case)], PAPER_CAPTIONS[(signal, case)]
            o.add(f"{signal} {case}", "RMD", m[(signal, case)]["rmd"], "rad/s",
                  paper=f"table {tab[0]}, caption {cap[0]}")
            o.add(f"{signal} {case}", "peak error", m[(signal, case)]["pe"], "rad/s",
                  paper=f"table {tab[1]}, caption {cap[1]}",
                  note=f"at t = {m[(signal, case)]['t_pe']:.3f} s")
            o.add(f"{signal} {case}", "RMD without the final sample",
                  m[(signal, case)]["rmd_open"], "rad/s", note="grid [0, T) instead of [0, T]")
            o.add(f"{signal} {case}", "RMD against the measured velocity",
                  m[(signal, case)]["rmd_measured"], "rad/s")
            o.add(f"{signal} {case}", "time at rest (|v| < 1e-9 rad/s)",
                  m[(signal, case)]["rest"], "s")
        nfc, wfc = m[(signal, "NFC")], m[(signal, "WFC")]
        o.add(signal, "RMD improvement", gain(nfc["rmd"], wfc["rmd"]), "%",
              paper=f"{PAPER_GAINS[signal][0]:.2f}%")
        o.add(signal, "peak error improvement", gain(nfc["pe"], wfc["pe"]), "%",
              paper=f"{PAPER_GAINS[signal][1]:.2f}%")
    rows = []
    for signal in SIGNALS:
        for case in CASES:
            tab, cap = PAPER_TABLES[(signal, case)], PAPER_CAPTIONS[(signal, case)]
            mm = m[(signal, case)]
            rows.append((signal, case, tab[0], cap[0], mm["rmd"], tab[1], cap[1], mm["pe"],
                         mm["t_pe"], mm["rest"]))
    gains = []
    for signal in SIGNALS:
        nfc, wfc = m[(signal, "NFC")], m[(signal, "WFC")]
        cap_r = gain(PAPER_CAPTIONS[(signal, "NFC")][0], PAPER_CAPTIONS[(signal, "WFC")][0])
        cap_p = gain(PAPER_CAPTIONS[(signal, "NFC")][1], PAPER_CAPTIONS[(signal, "WFC")][1])
        gains.append((signal, PAPER_GAINS[signal][0], cap_r, gain(nfc["rmd"], wfc["rmd"]),
                      PAPER_GAINS[signal][1], cap_p, gain(nfc["pe"], wfc["pe"])))
    figs = "\n\n".join(
        f"![Fig. {FIGURE_NUMBER[k]}](fig{FIGURE_NUMBER[k]}_{k[0]}_{k[1].lower()}.png)"
        for k in FIGURE_NUMBER)
    text = (
        "## RMD and peak error (Tables 1-2, Figs. 5-10)\n\n"
        f"{st.horizon:g} s at {STEP * 1e3:g} ms, e = r - v with v the true shaft velocity "
        "(the paper's output y_i; the RMD against the noisy measurement is in metrics.csv). "
        "Paper columns: Tables 1-2 and the figure captions, which disagree.\n\n"
        + table(["signal", "case", "RMD table", "RMD caption", "RMD measured", "PE table",
                 "PE caption", "PE measured", "PE at t [s]", "time at rest [s]"], rows)
        + "\n\n" + _end_note(st.horizon, m) + "Improvements (NFC - WFC) / NFC in %:\n\n"
        + table(["signal", "RMD table", "RMD captions", "RMD measured", "PE table",
                 "PE captions", "PE measured"], gains)
        + "\n\n" + figs + "\n"
    )
    return text, {"m": m, "results": results}


def _end_note(horizon: float, m: dict) -> str:
    """Whether the square jumps at the last recorded sample, and what that sample weighs."""
    halves = horizon * 2.0 * FREQUENCY
    if abs(halves - round(halves)) > 1e-9:
        return ""
    return ("The grid includes both ends and the square jumps again exactly at the last "
            f"sample t = {horizon:g} s (e = 2 there). Without that sample the square's RMD is "
            f"{m[('square', 'NFC')]['rmd_open']:.4g} (NFC) and "
            f"{m[('square', 'WFC')]['rmd_open']:.4g} (WFC) rad/s.\n\n")


def sensitivity(out: Path, st: Settings, o: Outcome) -> str:
    """The same loops with other noise seeds and without noise (the seed is a choice)."""
    if not st.sensitivity:
        return ("## Noise sensitivity\n\nSkipped in the quick run.\n")
    variants = [("seed 2", 2, SIGMA_N), ("seed 3", 3, SIGMA_N), ("no noise", SEED, 0.0)]
    rows = []
    for signal in SIGNALS:
        for case in CASES:
            row: list[str | float] = [signal, case]
            for label, seed, sigma in variants:
                mm = loop_metrics(run_loop(signal, case, st.horizon, seed, sigma))
                row += [mm["rmd"], mm["pe"]]
                o.add(f"{signal} {case} {label}", "RMD", mm["rmd"], "rad/s")
                o.add(f"{signal} {case} {label}", "peak error", mm["pe"], "rad/s")
            rows.append(row)
    headers = ["signal", "case"] + [f"{w} {lab}" for lab, _, _ in variants
                                    for w in ("RMD", "PE")]
    return ("## Noise sensitivity\n\nThe seed is a choice; the loops rerun with two other "
            "seeds and with a noise-free sensor:\n\n" + table(headers, rows) + "\n")


def coupling(out: Path, st: Settings, o: Outcome) -> str:
    rows = []
    fig, ax = figure(size=(6.4, 3.6))
    for signal in st.coupling_signals:
        for case in CASES:
            system = shaft_loop(signal, case == "WFC")
            t0 = time.perf_counter()
            ref = MonolithicReference(system).run(st.coupling_horizon, STEP)
            t_ref = time.perf_counter() - t0
            res = simulate(system, st.coupling_horizon, STEP)
            ce = coupling_error(res, ref, "shaft.v")
            er = metrics.rmd(ref["reference.r"] - ref["shaft.v"])
            ec = metrics.rmd(res["reference.r"] - res["shaft.v"])
            rows.append((signal, case, ce["max_abs"], ce["at_time"], ce["relative"], ec, er,
                         t_ref))
            o.add(f"{signal} {case}", f"coupling error shaft.v over {st.coupling_horizon:g} s",
                  ce["max_abs"], "rad/s",
                  note=f"relative {ce['relative']:.2e} at t = {ce['at_time']:.3f} s")
            o.add(f"{signal} {case}", "RMD of the monolithic reference", er, "rad/s")
            d, zeros = positive(np.abs(res["shaft.v"] - ref["shaft.v"]))
            ax.semilogy(res.time, d, lw=0.6, label=f"{signal} {case}{zeros_note(zeros)}")
    cut = log_floor(ax, 8)
    ax.set(xlabel="t [s]", ylabel="|v_cosim - v_ref| [rad/s]",
           title="Coupling error against the monolithic reference"
           + (f"\n({cut})" if cut else ""))
    ax.legend(loc="lower right", ncol=2)
    save(fig, out / "coupling_error.png")
    return (
        "## Coupling error (co-simulation vs monolithic reference)\n\n"
        "Reference: the same kernels in one solve_ivp run (DOP853, rtol 1e-11); the sampled "
        "kernels (sensor, PID, EKF) at the same 1 ms instants with the same noise samples, the "
        "friction force following v(t) continuously inside each step (the co-simulation holds "
        "it over the step).\n\n"
        + table(["signal", "case", "max abs(v_cosim - v_ref) [rad/s]", "at t [s]", "relative",
                 "RMD cosim", "RMD reference", "reference run [s]"], rows)
        + "\n\n![coupling](coupling_error.png)\n"
    )


def run(out: Path, quick: bool = False) -> Outcome:
    """Run every study of the scenario, write figures, CSVs, metrics and the report."""
    st = Settings.quick() if quick else Settings()
    out.mkdir(parents=True, exist_ok=True)
    o = Outcome(NAME)
    t0 = time.perf_counter()
    curve = static_curve(out, o)
    ekf = ekf_section(out, o)
    loop_text, data = loops(out, st, o)
    sections = [loop_text, curve, ekf, sensitivity(out, st, o), coupling(out, st, o),
                report_section(out, NAME, DEFAULT_STEP_WHY, STUDY)]
    o.seconds = time.perf_counter() - t0
    claim_list = _claims(st, data["m"])
    o.add_claims(claim_list)
    write_metrics(out / "metrics.csv", o.rows)
    run_kind = "quick" if quick else "full"
    header = (
        f"# {TITLE}\n\n"
        f"The paper, its equations and every parameter with its provenance: "
        f"{doc_link('scenarios/tustin_ekf.md', out)}; figures of merit: "
        f"{doc_link('scenarios/metrics.md', out)}.\n"
        f"{study_link(NAME, out)}\n"
        f"Run: {run_kind}, {o.seconds:.0f} s.\n\n"
        "Setup: shaft J v' = u - T_f, J = 0.1 kg.m2, at rest at t = 0 [paper]; modified Tustin "
        "friction c0 = 0.1, c1 = 0.5, c2 = 0.1, c3 = 0.1, c4 = 2 [paper] with the exponential "
        "reconstructed [std]; PID in the ideal Ziegler-Nichols form Kp = 1.2, 1/Ti = 3.14 1/s, "
        f"Td = 0.0796 s [paper; form: std], i.e. Kp = {KP:g}, Ki = {KI:.4g}, Kd = "
        f"{KD:.4g}, P and D on the error, derivative filter Tf = Td/10 = {TF:.3g} s [choice].\n\n"
        "Choices [choice]: reference amplitude "
        f"{AMPLITUDE:g} rad/s, frequency {FREQUENCY:g} Hz, offset and phase 0 (square: +A for "
        "the first half period), 20 s; communication step and PID/EKF sample time 1 ms; "
        f"sensor noise std {SIGMA_N:g} rad/s, seed {SEED}, the same sensor for PID "
        "and EKF in NFC and WFC; EKF X = [v, a], R = (1e-3)^2, Q_a = (3.1e-4 N.m)^2 per step, "
        "Q_v = 0, P0 = diag(1e-2, 1e-2), a(0) = 0; Karnopp stick band 1e-3 rad/s with "
        "restoring damping J/h; compensation u = u_PID + T_f_hat in a summing-junction "
        "FMU; signal-generator derivatives without the impulses at corners and jumps "
        "(unused here). All fixed before the runs.\n\n"
    )
    claims = (claims_section(claim_list, run_kind) + "\n"
              + _differences(o, data["m"], st))
    write_text(out / "report.md", header + claims + "\n" + "\n".join(sections))
    o.report = out / "report.md"
    return o


FULL = Settings()
RANGE_SLACK = 10.0  # percentage points around the paper's range of a reduction [choice]
VALUE_SLACK = 0.15  # relative slack around the paper's range of an RMD or PE [choice]


def paper_range(signal: str, i: int) -> tuple[float, float]:
    """The improvement (i = 0 RMD, 1 PE) the paper gives, as the range table..captions."""
    caption = gain(PAPER_CAPTIONS[(signal, "NFC")][i], PAPER_CAPTIONS[(signal, "WFC")][i])
    return min(PAPER_GAINS[signal][i], caption), max(PAPER_GAINS[signal][i], caption)


TRIANGLE_OPEN = ("the paper gives neither the triangle's amplitude and frequency nor the "
                 "EKF's Q, R and P0, and its table and captions disagree; tried: the sine's "
                 "1 rad/s and 0.1 Hz, Q from the sine's largest slope, fixed before the runs "
                 "and never tuned")
VALUES_OPEN = ("each absolute RMD and peak error depends on the reference amplitude and "
               "frequency and on the EKF's Q, R and P0, which the paper does not give; tried: "
               "one set of choices (1 rad/s, 0.1 Hz, R from the sensor, Q from the sine's "
               "slope), fixed before the runs and never tuned")


def _claims(st: Settings, m: dict) -> list[Claim]:
    """The paper's claims (abstract, Tables 1-2, conclusion), judged on the full 20 s runs."""
    full = st.horizon >= FULL.horizon
    short = f"quick run: {st.horizon:g} s of the {FULL.horizon:g} s runs"
    crit_gain = (f"measured improvement within {RANGE_SLACK:g} percentage points of the "
                 "range spanned by the table and the figure captions")
    crit_all = "RMD(WFC) < RMD(NFC) for sine, triangle and square"
    crit_values = (f"every measured value within {100 * VALUE_SLACK:g}% of the range "
                   "spanned by the table and the caption")
    wording = {("sine", 0): "WFC's change of the sine's RMD", ("triangle", 0):
               "WFC's change of the triangle's RMD", ("square", 0):
               "WFC's change of the square's RMD", ("sine", 1):
               "WFC's change of the sine's peak error (lowered)", ("triangle", 1):
               "WFC's change of the triangle's peak error (raised)", ("square", 1):
               "WFC's change of the square's peak error (none: set by the 2A jump)"}
    out = []
    if not full:
        out.append(Claim.not_judged("WFC lowers the RMD for all three signals (conclusion)",
                                    "86.1%, 30.2%, 20.0%", crit_all, short))
    else:
        g = {sig: gain(m[(sig, "NFC")]["rmd"], m[(sig, "WFC")]["rmd"]) for sig in SIGNALS}
        out.append(Claim.judged(
            "WFC lowers the RMD for all three signals (conclusion)", "86.1%, 30.2%, 20.0%",
            ", ".join(f"{sig} {g[sig]:.3g}%" for sig in SIGNALS), crit_all,
            all(m[(sig, "WFC")]["rmd"] < m[(sig, "NFC")]["rmd"] for sig in SIGNALS)))
    for i, metric in ((0, "rmd"), (1, "pe")):
        for sig in SIGNALS:
            lo, hi = paper_range(sig, i)
            paper = (f"{PAPER_GAINS[sig][i]:.2f}% (table), "
                     f"{gain(*(PAPER_CAPTIONS[(sig, c)][i] for c in CASES)):.2f}% (captions)")
            claim = f"{wording[(sig, i)]} (Table {i + 1})"
            if not full:
                out.append(Claim.not_judgeable(OPEN, claim, paper, "—", crit_gain,
                                               TRIANGLE_OPEN) if sig == "triangle" else
                           Claim.not_judged(claim, paper, crit_gain, short))
                continue
            nfc, wfc = m[(sig, "NFC")][metric], m[(sig, "WFC")][metric]
            measured = gain(nfc, wfc)
            text = f"{fmt(nfc)} -> {fmt(wfc)} rad/s ({measured:.3g}%)"
            holds = lo - RANGE_SLACK <= measured <= hi + RANGE_SLACK
            if sig == "triangle":
                out.append(Claim.not_judgeable(OPEN, claim, paper, text, crit_gain,
                                               TRIANGLE_OPEN, holds))
            else:
                out.append(Claim.judged(claim, paper, text, crit_gain, holds))
    for i, metric, name in ((0, "rmd", "RMD"), (1, "pe", "peak error")):
        claim = f"The {name} of each of the six loops (Table {i + 1}, captions)"
        if not full:
            out.append(Claim.not_judgeable(OPEN, claim, "Table " + str(i + 1), "—",
                                           crit_values, VALUES_OPEN))
            continue
        inside = [k for k in PAPER_TABLES if _within(m[k][metric], *_value_range(k, i))]
        out.append(Claim.not_judgeable(
            OPEN, claim, "Table " + str(i + 1), f"{len(inside)} of 6 within "
            f"{100 * VALUE_SLACK:g}% of the paper's range", crit_values, VALUES_OPEN,
            len(inside) == 6))
    return out


def _value_range(key: tuple[str, str], i: int) -> tuple[float, float]:
    tab, cap = PAPER_TABLES[key][i], PAPER_CAPTIONS[key][i]
    return min(tab, cap), max(tab, cap)


def _within(x: float, lo: float, hi: float) -> bool:
    return (1.0 - VALUE_SLACK) * lo <= x <= (1.0 + VALUE_SLACK) * hi


def _differences(o: Outcome, m: dict, st: Settings) -> str:
    """Every measured number more than 15% outside the paper's range (tables to captions),
    with what the run shows about it; generated from the numbers."""
    head = "## Differences that are not small\n\n"
    if st.horizon < FULL.horizon:
        return (head + f"Not judged in this run: the quick run covers {st.horizon:g} s of "
                f"the {FULL.horizon:g} s runs, so its RMD and peak errors are not comparable "
                "with the paper's.\n\n")
    lines, notes, gaps = [], [], []
    for key in PAPER_TABLES:
        for i, metric in enumerate(("RMD", "PE")):
            mm = m[key]
            val = mm["rmd" if i == 0 else "pe"]
            lo, hi = _value_range(key, i)
            if _within(val, lo, hi):
                continue
            where = relation(val, lo, hi)
            lines.append((f"{key[0]} {key[1]}", metric, f"{lo:g} - {hi:g}", val,
                          val / (lo if val < lo else hi)))
            gaps.append(lo - val if val < lo else val - hi)
            notes.append(f"- {key[0]} {key[1]} {metric}: {where} the paper's range. "
                         + _explain(key, metric, where, m, st.horizon))
    general = _general(o, m, gaps)
    if not lines:
        return (head + f"Every measured number lies within {100 * VALUE_SLACK:g}% of the "
                "paper's range.\n\n" + general)
    return (head + f"Measured values more than {100 * VALUE_SLACK:g}% outside the range "
            "spanned by the paper's table and caption:\n\n"
            + table(["case", "metric", "paper range", "measured", "ratio to nearest"], lines)
            + "\n\n" + "\n".join(notes) + "\n\n" + general)


def _explain(key: tuple[str, str], metric: str, where: str, m: dict, horizon: float) -> str:
    """What the run shows about one difference; each statement conditioned on the numbers
    that support it (an explanation written for the other direction is not used)."""
    signal, case = key
    mm, nfc = m[key], m[(signal, "NFC")]
    if (signal, case, metric, where) == ("sine", "WFC", "PE", "below"):
        text = (f"Here the peak error is at t = {mm['t_pe']:.3f} s, ")
        if mm["t_pe"] < START_UP:
            text += ("in the start-up transient: the loop starts at rest with an empty "
                     "integrator while the reference ramps up at 0.63 rad/s2, and the shaft "
                     "must first break away while the EKF converges from a(0) = 0 (section "
                     "'EKF on a constant friction'); after the first "
                     f"{START_UP:g} s |e| stays below {mm['pe_late']:.2g} rad/s, the PID's lag "
                     "on the sine. ")
        return text + ("The paper's start-up (initial PID state, filter start, signal phase) "
                       "is not given; no choice was varied after the results.")
    if (signal, metric, where) == ("triangle", "RMD", "below") and case == "NFC":
        sine = m[("sine", "NFC")]["rmd"]
        return (f"Without compensation the error is set by the stick at each velocity reversal "
                f"(here {mm['rest']:.2f} s at rest in {horizon:g} s) and by the lag on the "
                "slopes; with the same amplitude and frequency as the sine the triangle's "
                f"slope (4 A f = {4 * AMPLITUDE * FREQUENCY:.2g} rad/s2) is smaller than the "
                f"sine's largest ({2 * np.pi * FREQUENCY * AMPLITUDE:.2g} rad/s2), and its "
                f"RMD ({fmt(mm['rmd'])}) is {relation(mm['rmd'], sine)} the sine's "
                f"({fmt(sine)}); the paper has it above (0.094 vs 0.065). The paper's "
                "triangle amplitude and frequency are lost.")
    if signal == "triangle" and case == "WFC" and where == "below":
        ratio = mm["rest"] / nfc["rest"] if nfc["rest"] > 0 else float("nan")
        g_tri = gain(nfc["rmd"], mm["rmd"])
        g_sine = gain(m[("sine", "NFC")]["rmd"], m[("sine", "WFC")]["rmd"])
        text = (f"With the EKF compensation the shaft rests {mm['rest']:.3f} s in "
                f"{horizon:g} s against {nfc['rest']:.2f} s without "
                f"({percent(100 * (1 - ratio))} less stick at the reversals); the peak is at "
                f"t = {mm['t_pe']:.3f} s. The paper's compensation improves the triangle's "
                "RMD by 30% only and raises its peak error, i.e. it worked much worse on the "
                f"triangle than on the sine; here the triangle's RMD improves by {g_tri:.3g}% "
                f"against the sine's {g_sine:.3g}% ")
        text += ("(no such degradation, with Q fixed from the sine's slope for all signals "
                 "[choice])." if g_tri >= 0.5 * g_sine else "(a degradation like the paper's).")
        if metric == "PE":
            pe_change = gain(nfc["pe"], mm["pe"])
            text += (f" The peak error changes by {-pe_change:+.3g}% against NFC (the paper: "
                     "+18.5%).")
        return text + " The paper's filter matrices are lost, so its cause is not located."
    if (signal, case, metric) == ("square", "WFC", "RMD"):
        return ("The square's RMD is dominated by the transients after the 2 rad/s jumps, "
                "whose length depends on the derivative filter and on how fast the estimate "
                "follows the friction's sign change, both choices here; the improvement over "
                f"NFC ({gain(nfc['rmd'], mm['rmd']):.3g}%) is judged in the claims table.")
    return "Its cause is among the open choices listed below."


def _general(o: Outcome, m: dict, gaps: list[float]) -> str:
    """The open choices, and how the NFC sine (independent of every EKF choice), the seeds
    and the coupling error compare with the differences; from the numbers."""
    get = {(r["case"], r["metric"]): r["value"] for r in o.rows}
    sine = m[("sine", "NFC")]
    kind = (_within(sine["rmd"], *_value_range(("sine", "NFC"), 0))
            and _within(sine["pe"], *_value_range(("sine", "NFC"), 1)))
    text = (
        "What the paper leaves open and this run had to choose [choice]: the reference "
        "amplitude and frequency (1 rad/s, 0.1 Hz), the EKF's matrices Q, R, P0 and its "
        "state, the sensor noise, the PID form and derivative filter, the stiction treatment "
        "at v = 0 and the solver step. None of them was adjusted after seeing a result. The "
        f"NFC sine depends on none of the EKF choices: RMD {sine['rmd']:.3g} rad/s against "
        f"the paper's 0.065 (table) and 0.081 (caption), peak error {sine['pe']:.3g} against "
        "0.197 and 0.254, " + ("within 15% of the paper's range: the plant, friction, PID and "
                               "signal choices are of the paper's kind; " if kind else
                               "outside 15% of the paper's range: even the plant, friction, "
                               "PID and signal choices differ from the paper's; ")
        + "the WFC numbers depend on the filter, which the paper does not give.")
    seeds = [abs(get[(f"{sig} {c} {v}", "RMD")] - m[(sig, c)]["rmd"]) for sig in SIGNALS
             for c in CASES for v in ("seed 2", "seed 3", "no noise")
             if (f"{sig} {c} {v}", "RMD") in get]
    coupling = [v for (c, metric), v in get.items() if metric.startswith("coupling error")]
    smallest = min(gaps, default=float("nan"))
    if seeds and coupling and np.isfinite(smallest):
        text += (f" Other seeds and a noise-free sensor change an RMD by at most "
                 f"{max(seeds):.2g} rad/s, the coupling error of the shaft velocity is at most "
                 f"{max(coupling):.2g} rad/s, and the smallest difference listed here is "
                 f"{smallest:.2g} rad/s: the differences are "
                 + ("far (more than tenfold) above both." if smallest > 10 * max(max(seeds),
                                                                                  max(coupling))
                    else "not far above them."))
    return text + "\n"
