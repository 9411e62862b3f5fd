"""Scenario: DDVC rotary-vane steering gear, no compensation, I-PD and ARC (Liang et al. 2018).

Systems (``cosim/topologies/ddvc.py``): each controller against the same plant and the two
LuGre frictions, for a positive and a negative 5 deg step and a 5 deg triangle and sine
(4 s period), at the 1e-4 s communication step with the controllers sampling at 1 kHz.
Figures like the paper's Figs. 5-6, ARC adaptation traces, coupling error. Numbers: starting
dead zone, stick-slip duration, chattering amplitude, flat-top durations, RMD and peak error
beside the paper's, with reductions in percent; the linearised transfer function; the I-PD
poles and zeros; the ARC tuning; coupling error and chattering against the monolithic
reference.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import signal

from components.plants.ddvc import hydraulic_frequency, linearisation, natural, pressure_mode

from ..accuracy.coupling_error import StudyCase, report_section
from ..accuracy.reference import MonolithicReference, coupling_error
from ..atomic import write_text
from ..engine.master import simulate
from ..reporting import metrics
from ..reporting.report import (
    BENCH,
    CSV_POINTS,
    OPEN,
    Claim,
    Outcome,
    claims_section,
    doc_link,
    figure,
    fmt,
    log_floor,
    ordered,
    percent,
    positive,
    ranking,
    reduction,
    relation,
    save,
    table,
    tie,
    write_metrics,
    zeros_note,
)
from ..studies import study_link
from ..topologies.ddvc import (
    AMPLITUDE,
    CONTROLLERS,
    DEG,
    GAP,
    K0,
    K_G,
    K_PRESSURE,
    K_S,
    KD,
    KI,
    KP,
    LOST_MOTION,
    LUGRE_MOTOR,
    LUGRE_RUDDER,
    PERIOD,
    PLANT,
    POLE,
    SIGNALS,
    STEP,
    T_STEP,
    TAU,
    TF,
    TS,
    X_TRUE,
    arc_tuning,
    ddvc_loop,
)

NAME = "ddvc_steering"
TITLE = "DDVC rotary-vane steering gear: LuGre friction, no compensation, I-PD and ARC (Liang)"
DEFAULT_STEP_WHY = (
    "100 us [choice]: ten communication points per 1 kHz controller sample, and 15 per "
    "period of the 940 rad/s pressure mode, which the plant integrates internally in 50 us "
    "RK4 sub-steps. In the study the controller keeps 100 us and the plant, prefilter and "
    "LuGre FMUs step at h.")
STUDY = (
    StudyCase("ddvc_ipd_step_early", "ddvc_ipd_step", "plant.theta", 0.1, True,
              "The I-PD loop with the 5 deg step moved to t = 0 (the documented 0.2 s of rest "
              "would only add zeros), first 0.1 s: rudder and motor move one way (no LuGre "
              "reversal), so the couplings are smooth.", refinements=3, method="Radau",
              parameters=(("command", "t_step", 0.0),)),
)
BAND = 0.02 * AMPLITUDE  # settling band: 2% of the change [docs/scenarios/metrics.md]
# Resolution of the figures of merit [choice]: durations are read on the 1e-4 s grid (one
# communication step per duration, per reversal for a sum of flat tops); angles below 1e-4
# of the commanded change (0.0005 deg) are not resolved, the angle sensor's resolution
# taken here (the paper gives no sensor). Values closer than that are ties; a percentage
# is only formed over a base above the resolution and above 1% of the largest value compared.
ANGLE_RES = 1e-4 * AMPLITUDE
# Stuck [choice, one threshold for every controller and run]: a rudder that moves less than
# one sensor count per controller sample is standing still for the controller, so
# v_stuck = ANGLE_RES / Ts (8.7e-3 rad/s, next to the rudder's Stribeck speed 0.01 rad/s).
V_STUCK = ANGLE_RES / TS
RECORD = ["command.r", "prefilter.r_f", "plant.theta", "plant.theta_dot",
          "plant.P_L", "plant.omega", "friction_rudder.F", "friction_motor.F"]
ARC_RECORD = ["controller.omega_cmd", "controller.T_d", "controller.sigma0_hat",
              "controller.sigma1_hat", "controller.beta_hat", "controller.F_hat"]
PID_RECORD = ["controller.u"]
LABEL = {"none": "no compensation (P)", "I-PD": "high-gain I-PD", "ARC": "ARC"}
# The paper's numbers (text of Tables 3-5): positive step values, negative step reductions.
PAPER_POS = {"starting dead zone": (0.25, 0.15, 0.072),
             "stick-slip duration": (1.81, 1.03, 0.728)}
PAPER_NEG = {"starting dead zone": (40.0, 72.7), "chattering phenomenon": (43.3, 86.5),
             "stick-slip duration": (37.9, 59.2)}
PAPER_CHATTER_AMPLITUDE_PID = 85.7  # "the amplitude of chattering reduced by 85.7%" (Table 4)


@dataclass
class Settings:
    """What a reproduction runs (full, or --quick for a smoke run)."""

    signals: dict[str, float]
    reference_cases: tuple[tuple[str, str, float], ...]  # kind, signal, horizon
    refine: bool = False  # the first reference case also at h / 2

    @classmethod
    def full(cls) -> Settings:
        return cls(dict(SIGNALS), tuple((k, "positive step", 1.5) for k in CONTROLLERS),
                   refine=True)

    @classmethod
    def quick(cls) -> Settings:
        return cls({"positive step": 1.0, "negative step": 1.0},
                   (("none", "positive step", 0.4),))

    def lost_motion(self) -> Settings:
        """The lost-motion variant's runs: these signals but the negative step (the loop
        with the coupling is odd-symmetric too, so it would repeat the positive one)."""
        return Settings({s: T for s, T in self.signals.items() if s != "negative step"}, ())


def _record(kind: str, sig: str, lost_motion: bool = False) -> list[str]:
    extra = [] if sig.endswith("step") else ["command.r_dot"]
    lost = ["plant.omega_p", "plant.dphi", "coupling.F"] if lost_motion else []
    return RECORD + extra + lost + (ARC_RECORD if kind == "ARC" else PID_RECORD)


def command_signal(res: Any) -> np.ndarray:
    return res["command.r"]


def step_metrics(res: Any, change: float, n: int | None = None) -> dict[str, Any]:
    """Every liang2018 figure of merit of a step run (first ``n`` samples), as the paper
    defines them: the dead zone is the time the rudder stays stuck after the raw command
    changes, the stick-slip is searched from its end on without a band, the chattering
    amplitude is measured over the stick-slip intervals (nan: none found; inside the dead
    zone the rudder is stuck by definition, and its start of motion is travel, not
    oscillation), all with the one threshold V_STUCK."""
    t, y, v = res.time[:n], res["plant.theta"][:n], res["plant.theta_dot"][:n]
    e = command_signal(res)[:n] - y
    dz = metrics.dead_zone(t, v, T_STEP, V_STUCK)
    after = T_STEP + (dz if np.isfinite(dz) else 0.0)
    iv = metrics.stick_slip_intervals(t, v, after, V_STUCK)
    m = t >= T_STEP
    ss = metrics.steady_state_error(e[m])
    return {"starting dead zone": dz, "stick-slip duration": sum(b - a for a, b in iv),
            "chattering amplitude": metrics.chattering_amplitude(t, y, iv),
            "intervals": iv, SS_SENSITIVITY: metrics.stick_slip_duration(t, v, after,
                                                                         0.1 * V_STUCK),
            "RMD": metrics.rmd(e[m]),
            "RMD vs prefiltered": metrics.rmd(res["prefilter.r_f"][:n][m] - y[m]),
            "peak error 0.5 s after the step":
            metrics.peak_error(late) if len(late := e[t >= T_STEP + 0.5]) else float("nan"),
            "steady-state error": ss["mean"], "settling time":
            metrics.settling_time(t[m], e[m], BAND) - T_STEP}


def periodic_metrics(res: Any) -> dict[str, Any]:
    t, y, v = res.time, res["plant.theta"], res["plant.theta_dot"]
    e = command_signal(res) - y
    rev = t[metrics.reversals(res["command.r_dot"])]
    ft = metrics.flat_top_durations(t, v, rev, V_STUCK)
    ft2 = metrics.flat_top_durations(t, v, rev, 10.0 * V_STUCK)
    return {"flat-top durations": ft, "flat-top duration (sum)": float(sum(ft)),
            "flat-top (sum), 10 v_stuck [sensitivity]": float(sum(ft2)),
            "flat-top durations, 1e-2": ft2,
            "RMD": metrics.rmd(e), "peak error": metrics.peak_error(e),
            "RMD vs prefiltered": metrics.rmd(res["prefilter.r_f"] - y)}


# --- design numbers -----------------------------------------------------------------------
def transfer_function(o: Outcome) -> str:
    A, B, C = linearisation(PLANT)
    with warnings.catch_warnings():  # ss2tf warns about its tiny numerator round-off terms
        warnings.simplefilter("ignore", signal.BadCoefficients)
        num, den = signal.ss2tf(A, B, C, np.zeros((1, 1)))
    num = np.trim_zeros(np.where(np.abs(num[0]) < 1e-12 * np.max(np.abs(num[0])), 0.0,
                                 num[0]), "f")
    poles = np.linalg.eigvals(A)
    gain_lf = float(num[-1] / den[-2])  # lim s->0 of s G(s)
    wd, zeta = pressure_mode(PLANT)
    rows = []
    for lam in sorted(poles, key=lambda v: abs(v)):
        if lam.imag < 0:
            continue
        wn, z = natural(lam)
        rows.append((f"{lam.real:.4g} {'+' if lam.imag >= 0 else '-'} {abs(lam.imag):.4g} j",
                     wn, z))
    slowest = min(wn for _, wn, _ in rows if wn > 0)
    o.add("linearisation", "k_g = lim s G(s)", gain_lf, "1", note=f"design D_p/D_m = {K_G:.5g}")
    o.add("linearisation", "pressure mode damped frequency", wd, "rad/s",
          note=f"zeta {zeta:.3g}; oil spring sqrt(4 beta_e D_m^2/(V_t J)) = "
               f"{hydraulic_frequency(PLANT):.4g} rad/s")
    coeff = " ".join(f"{c:+.5g}" for c in den)
    return (
        "## Linearised transfer function omega_cmd -> theta (paper eq. 6, rebuilt)\n\n"
        "Linearised about rest with the friction inputs held (the plant's own A, B, C in "
        "`components/plants/ddvc.py`), no speed saturation:\n\n"
        f"    G(s) = theta(s)/omega_cmd(s) = {num[-1]:.5g} / (s^5 ... ), denominator "
        f"coefficients (s^5 .. s^0): {coeff}\n\n"
        f"i.e. G(s) = k_g / s x (motor-driver pair) x (oil-spring pair) x (rudder lag), "
        f"k_g = lim s G(s) = {gain_lf:.5g} (D_p/D_m = {K_G:.5g}; the difference is leakage "
        "and the motor's droop). Poles:\n\n"
        + table(["pole [1/s]", "natural frequency [rad/s]", "damping ratio"], rows)
        + f"\n\nThe pressure (oil-spring) mode: {wd:.4g} rad/s damped, zeta = {zeta:.3g} "
          f"({relation(wd, 920.0, 940.0)} the 920-940 rad/s and zeta about 0.03 the plant's "
          f"values lead one to expect). The slowest motor or hydraulic mode is at "
          f"{slowest:.3g} rad/s, so the design model k_g/s holds below about "
          f"{slowest / 10:.2g} rad/s. "
          f"Orders of magnitude: rudder breakaway T_s/D_m = "
          f"{LUGRE_RUDDER['Fs'] / PLANT['D_m'] / 1e5:.3g} bar, oil spring 4 beta_e D_m^2/V_t "
          f"= {4 * PLANT['beta_e'] * PLANT['D_m'] ** 2 / PLANT['V_t']:.3g} N.m/rad, motor "
          f"breakaway command T_sm R_a/(K_t K_e) = "
          f"{LUGRE_MOTOR['Fs'] * PLANT['R_a'] / (PLANT['K_t'] * PLANT['K_e']):.3g} rad/s, "
          f"leakage at breakaway C_t T_s/D_m = "
          f"{PLANT['C_t'] * LUGRE_RUDDER['Fs'] / PLANT['D_m'] / PLANT['D_p']:.3g} rad/s of "
          "pump speed.\n"
    )


def ipd_design(o: Outcome) -> str:
    char = [TF, 1.0 + K_G * KP * TF + K_G * KD, K_G * KP + K_G * KI * TF, K_G * KI]
    roots = np.roots(char)
    base = -POLE
    dom = sorted(roots, key=lambda v: abs(v))[:2]
    shift = max(abs(abs(r) - abs(base)) / abs(base) for r in dom)
    # full linearised plant + continuous I-PD: friction torque -> angle
    A, B, C = linearisation(PLANT)
    Bf = np.array([[0.0], [0.0], [0.0], [-1.0 / PLANT["J"]], [0.0]])
    n = A.shape[0]
    Acl = np.zeros((n + 2, n + 2))
    Acl[:n, :n] = A
    # states: plant, z (error integral), xf (derivative filter of -theta)
    # u = Ki z - Kp theta + Kd/Tf (-theta - xf)
    k_theta = -KP - KD / TF
    Acl[:n, n - 1] += B[:, 0] * k_theta
    Acl[:n, n] += B[:, 0] * KI
    Acl[:n, n + 1] += B[:, 0] * (-KD / TF)
    Acl[n, n - 1] = -1.0
    Acl[n + 1, n - 1] = -1.0 / TF
    Acl[n + 1, n + 1] = -1.0 / TF
    Bcl = np.vstack([Bf, [[0.0], [0.0]]])
    Ccl = np.hstack([C, [[0.0, 0.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", signal.BadCoefficients)
        z, p, _ = signal.ss2zpk(Acl, Bcl, Ccl, np.zeros((1, 1)))
    dom_full = sorted(p, key=lambda v: abs(v))[:3]
    o.add("I-PD design", "dominant pole shift by D and its filter", 100 * shift, "%",
          note="design model k_g/s; required <= 10%")
    scale = float(np.max(np.abs(p)))
    finite_z = [v for v in z if abs(v) < 1e6 * scale]  # ss2zpk returns far-off round-off zeros
    zs = ", ".join("0 (integral action: no offset from a constant friction torque)"
                   if abs(v) < 1e-6 * POLE else f"{v.real:.4g}{v.imag:+.4g}j"
                   for v in sorted(finite_z, key=abs))
    ps = ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" for v in dom_full)
    rs = ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" for v in sorted(roots, key=abs))
    return (
        "## Controller design\n\n"
        f"- No compensation [choice]: omega_cmd = K0 (theta_d - theta), K0 = D_m/(0.2 "
        f"D_p) = {K0:.4g} (rad/s)/rad (0.2 s first order without friction).\n"
        f"- I-PD [paper Fig. 4; gains: choice]: design model k_g/s, k_g = D_p/D_m = "
        f"{K_G:.5g}; double "
        f"real pole at -{POLE:g} rad/s: Kp = 2*15/k_g = {KP:.4g} (rad/s)/rad ({KP / K0:.2f} "
        f"K0), Ki = 15^2/k_g = {KI:.4g} (rad/s)/(rad s). D on the measurement through a "
        f"first-order filter [choice]: Kd = 0.1/k_g = {KD:.4g} (k_g Kd = 0.1), Tf = "
        f"{TF * 1e3:g} ms (filter pole at {1 / TF:g} rad/s, below the oil-spring mode). "
        f"Closed-loop roots on the design model: {rs}; the dominant pair moves by "
        f"{100 * shift:.2f}% (limit 10%). P, I and D are limited at +-314 rad/s with "
        "conditional integration (the foundation PID, sampled at 1 kHz: "
        "`components/controllers/sampled_pid.py`).\n"
        f"- Zeros of the friction-torque -> angle path (full linearised plant + continuous "
        f"I-PD): {zs} ({len(z) - len(finite_z)} numerical zero(s) beyond 1e6 x the fastest "
        f"pole dropped); its slowest poles: {ps}. With I-PD there is no zero from theta_d to "
        "theta (P and D act on the measurement); the paper's eq. 14 (zero at five times the "
        "pole) is lost in the extraction and is not used.\n"
    )


def arc_design(o: Outcome) -> str:
    par = arc_tuning()
    ch = PLANT["V_t"] / (4.0 * PLANT["beta_e"])
    gain_res = ch * K_PRESSURE * PLANT["J"] / (ch * PLANT["B"] + PLANT["C_t"] * PLANT["J"])
    o.add("ARC design", "pressure-loop gain at the oil-spring mode", gain_res, "1",
          note="c_h k_P J / (c_h B + C_t J), c_h = V_t/(4 beta_e)")
    names = ("k1", "k_s", "eps", "k_P", "k_I", "gamma0", "gamma1", "Gamma_sigma0",
             "Gamma_sigma1", "Gamma_beta", "g_c", "g_s", "z_max")
    rows: list[tuple[str, Any]] = [(k, par[k]) for k in names]
    rows += [(f"{n}: true / initial (30% off) / bounds", f"{X_TRUE[n]:.4g} / "
              f"{par[f'{n}_0']:.4g} / [{par[f'{n}_min']:.4g}, {par[f'{n}_max']:.4g}]")
             for n in X_TRUE]
    return (
        "## ARC (Xu & Yao 2008) and its tuning procedure\n\n"
        "e = theta - theta_d inside the ARC (Xu & Yao's sign), p = e' + k1 e, T_d = u_a + "
        "u_s1 + u_s2 with the LuGre dual observer and projection adaptation of X = [sigma0, "
        "sigma1, beta], beta = sigma2 + B (`components/controllers/arc.py`). Inputs: theta, "
        "theta' (measured), P_L (measured), theta_d, theta_d', theta_d'' from the prefilter. "
        "The inner pressure loop inverts the continuity equation with the measured "
        "pressure: omega_cmd = (D_m theta_r' + C_t P_L + (V_t/(4 beta_e)) k_P (T_d/D_m - "
        "P_L))/D_p, theta_r' = theta_d' - k1 e. The hydraulic constants and J are known "
        "[choice]; the bristle deflection curve g(v) = (T_c + (T_s - T_c) exp(-(v/w_s)^2))"
        "/sigma0 is Xu & Yao's known function [choice].\n\n"
        "Tuning procedure (criteria fixed before comparing with the paper; values below):\n"
        "1. k1 = 15 1/s: the error dynamics on the surface at the I-PD's double pole; k_s = "
        f"J k1 = {K_S:.3g} N.m.s/rad: J p' = -k_s p at the same 15 rad/s (friction-free "
        "bandwidth equal to the I-PD's).\n"
        "2. Adaptation rates Gamma_i = (X_max,i - X_min,i)/(T_a phi_typ,i p_typ) with T_a = "
        "1 s, phi_typ = [g_s, w, w] (w = the sine's peak speed), p_typ = k1 x 1% of the "
        "amplitude: each estimate can cross its range in about 1 s. eps = h_typ^2/(4 k_s): "
        "at typical regressor values u_s2 adds as much gain as u_s1. gamma0 = 0.1, gamma1 = "
        "1e-3 s: small observer corrections.\n"
        "3. Inner loop, iterated on stability only (no paper number involved), recorded "
        "here: the first design (measured theta' in the inversion, PI pressure loop with a "
        "double pole at 150 rad/s, k_s for a p-loop at 50 rad/s) oscillated even without "
        "friction: the measured-speed term, delayed by the 1 ms sampling and the motor lag, "
        "destabilised the oil-spring mode. Replacing theta' by theta_r' and dropping the "
        "pressure integral (the velocity-source plant cannot hold a pressure without moving "
        "the rudder: the integral drove a slow oscillation) gave a stable friction-free "
        "loop at k_P = 20 and 60 1/s, not at 150 1/s; k_P = 60 1/s was kept (loop gain of "
        f"the pressure feedback at the oil-spring mode {gain_res:.3g}).\n\n"
        + table(["parameter", "value"], rows) + "\n"
    )


# --- figures ------------------------------------------------------------------------------
def fig5(out: Path, runs: dict) -> str:
    steps = [s for s in ("positive step", "negative step") if ("none", s) in runs]
    fig, axes = figure(2, len(steps), size=(6.0 * len(steps), 7.0), squeeze=False)
    for col, sig in enumerate(steps):
        for row, zoom in enumerate((False, True)):
            ax = axes[row, col]
            r0 = runs[("none", sig)]
            ax.plot(r0.time, r0["command.r"] / DEG, "k:", lw=0.8, label="command")
            for kind in CONTROLLERS:
                r = runs[(kind, sig)]
                ax.plot(r.time, r["plant.theta"] / DEG, lw=0.9, label=LABEL[kind])
            if zoom:
                sgn = 1.0 if sig == "positive step" else -1.0
                ax.set(xlim=(0.15, r0.time[-1]), ylim=sorted((sgn * 4.6, sgn * 5.2)))
            ax.set(xlabel="t [s]", ylabel="rudder angle [deg]",
                   title=f"Fig. 5 ({sig}){' zoomed' if zoom else ''}")
            ax.legend(loc="lower right" if sig == "positive step" else "upper right")
    save(fig, out / "fig5_steps.png")
    return "![Fig. 5](fig5_steps.png)\n"


def fig6(out: Path, runs: dict) -> str:
    sigs = [s for s in ("triangle", "sine") if ("none", s) in runs]
    if not sigs:
        return ""
    fig, axes = figure(2, len(sigs), size=(6.0 * len(sigs), 7.0), squeeze=False)
    for col, sig in enumerate(sigs):
        r0 = runs[("none", sig)]
        for row in (0, 1):
            ax = axes[row, col]
            ax.plot(r0.time, r0["command.r"] / DEG, "k:", lw=0.8, label="command")
            for kind in CONTROLLERS:
                r = runs[(kind, sig)]
                ax.plot(r.time, r["plant.theta"] / DEG, lw=0.9, label=LABEL[kind])
            if row == 1:
                ax.set(xlim=(0.8, 1.4), ylim=(4.0, 5.2))
            ax.set(xlabel="t [s]", ylabel="rudder angle [deg]",
                   title=f"Fig. 6 ({sig}){' zoomed at the first reversal' if row else ''}")
            ax.legend(loc="lower left")
    save(fig, out / "fig6_periodic.png")
    return "![Fig. 6](fig6_periodic.png)\n"


ESTIMATE_UNIT = {"sigma0": "N.m/rad", "sigma1": "N.m.s/rad", "beta": "N.m.s/rad"}


def adaptation(out: Path, runs: dict, o: Outcome) -> str:
    sig = "sine" if ("ARC", "sine") in runs else "positive step"
    r = runs[("ARC", sig)]
    par = arc_tuning()
    fig, axes = figure(1, 3, size=(13.0, 3.6))
    rows, at_bound = [], []
    for ax, n in zip(axes, ("sigma0", "sigma1", "beta")):
        x = r[f"controller.{n}_hat"]
        ax.plot(r.time, x, label=f"{n}_hat")
        ax.axhline(X_TRUE[n], color="k", ls=":", label="true")
        for b in ("min", "max"):
            ax.axhline(par[f"{n}_{b}"], color="C3", ls="--", lw=0.8,
                       label="projection bounds" if b == "min" else None)
        ax.set(xlabel="t [s]", ylabel=f"{n}_hat [{ESTIMATE_UNIT[n]}]",
               title=f"ARC adaptation of {n} ({sig})")
        ax.legend(loc="best")
        inside = bool(np.all((x >= par[f"{n}_min"]) & (x <= par[f"{n}_max"])))
        o.add(f"ARC {sig}", f"{n}_hat within bounds", float(inside), "",
              note=f"range [{x.min():.4g}, {x.max():.4g}], end {x[-1]:.4g}, true "
                   f"{X_TRUE[n]:.4g}")
        rows.append((n, X_TRUE[n], par[f"{n}_0"], x.min(), x.max(), x[-1],
                     "yes" if inside else "NO"))
        span = par[f"{n}_max"] - par[f"{n}_min"]
        for b in ("min", "max"):
            if abs(x[-1] - par[f"{n}_{b}"]) <= 1e-3 * span:
                at_bound.append(f"{n}_hat at its {'upper' if b == 'max' else 'lower'} bound")
    err = {n: abs(rw[5] - rw[1]) / rw[1] for n, rw in zip(("sigma0", "sigma1", "beta"), rows)}
    save(fig, out / "arc_adaptation.png")
    ends = ("At the end of the " + sig + " run: " + (", ".join(at_bound) if at_bound else
            "no estimate at a bound") + "; distance from the true values "
            + ", ".join(f"{n} {100 * e:.0f}%" for n, e in err.items()) + ".")
    outside = [rw[0] for rw in rows if rw[6] == "NO"]
    return ("## ARC adaptation traces\n\n![adaptation](arc_adaptation.png)\n\n"
            + table(["parameter", "true", "initial", "min reached", "max reached", "final",
                     "within bounds"], rows)
            + f"\n\n{ends} The estimates need not converge to the true values (no "
              "persistent excitation); the projection keeps them within their bounds: "
            + ("every estimate stayed inside." if not outside else
               f"{', '.join(outside)} left its bounds.") + "\n")


# --- comparison ---------------------------------------------------------------------------
TWIN = "dead zone, friction removed (twin run)"
SS_SENSITIVITY = "stick-slip duration, v_stuck / 10 [sensitivity]"
FRICTION_DZ = "dead zone caused by friction"
STEP_KEYS = ("starting dead zone", TWIN, FRICTION_DZ, "stick-slip duration", SS_SENSITIVITY,
             "chattering amplitude", "RMD", "RMD vs prefiltered", "steady-state error",
             "settling time")
DURATIONS = ("starting dead zone", TWIN, FRICTION_DZ, "stick-slip duration", SS_SENSITIVITY,
             "settling time")
PERIODIC_KEYS = ("flat-top duration (sum)", "flat-top (sum), 10 v_stuck [sensitivity]",
                 "RMD", "peak error", "RMD vs prefiltered")


def resolution(key: str, reversals: int = 1) -> float:
    """The resolution of a figure of merit in SI units (rad or s)."""
    if "flat-top" in key:
        return STEP * max(1, reversals)
    return STEP if key in DURATIONS else ANGLE_RES


def versus(values: list[float], base: int, other: int, res: float) -> str | float:
    """The reduction of ``other`` against ``base`` in percent for a table cell: 'tie' when
    they are equal within ``res``, nan (shown '—') when the base is near zero."""
    a, b = values[base], values[other]
    if np.isfinite(a) and np.isfinite(b) and tie(a, b, res):
        return "tie"
    floor = max(res, 0.01 * max((abs(v) for v in values if np.isfinite(v)), default=0.0))
    return reduction(a, b, floor)


def comparison(o: Outcome, met: dict) -> str:
    out = ["## Three-controller comparison (paper numbers beside measured ones)\n"]
    rows: list[tuple]
    for sig in ("positive step", "negative step"):
        if ("none", sig) not in met:
            continue
        rows = []
        for key in STEP_KEYS:
            v = [met[(k, sig)][key] for k in CONTROLLERS]
            scale, unit = (1.0, "s") if key in DURATIONS else (1.0 / DEG, "deg")
            paper = ""
            if sig == "positive step" and key in PAPER_POS:
                pp = PAPER_POS[key]
                paper = f"{pp[0]:g} / {pp[1]:g} / {pp[2]:g} s"
            if sig == "negative step" and key in PAPER_NEG:
                pn = PAPER_NEG[key]
                paper = f"-{pn[0]:g}% / -{pn[1]:g}% vs none"
            res = resolution(key)
            rows.append((f"{key} [{unit}]", v[0] * scale, v[1] * scale, v[2] * scale,
                         versus(v, 0, 1, res), versus(v, 0, 2, res), versus(v, 1, 2, res),
                         paper))
            for k, x in zip(CONTROLLERS, v):
                o.add(f"{k} {sig}", key, x * scale, unit, paper=paper)
        out.append(f"### {sig} (5 deg at t = {T_STEP:g} s)\n\n" + table(
            ["metric", "none", "I-PD", "ARC", "I-PD vs none [%]", "ARC vs none [%]",
             "ARC vs I-PD [%]", "paper (none / PID / ARC)"], rows) + "\n")
    for sig in ("triangle", "sine"):
        if ("none", sig) not in met:
            continue
        rows = []
        n_rev = len(met[("none", sig)]["flat-top durations"])
        for key in PERIODIC_KEYS:
            v = [met[(k, sig)][key] for k in CONTROLLERS]
            scale, unit = (1.0, "s") if "flat" in key else (1.0 / DEG, "deg")
            res = resolution(key, n_rev)
            rows.append((f"{key} [{unit}]", v[0] * scale, v[1] * scale, v[2] * scale,
                         versus(v, 0, 1, res), versus(v, 0, 2, res), versus(v, 1, 2, res)))
            for k, x in zip(CONTROLLERS, v):
                o.add(f"{k} {sig}", key, x * scale, unit, paper="flat tops reduced (Fig. 6)")
        each = "; ".join(f"{k}: " + ", ".join(f"{x * 1e3:.1f}" for x in
                                               met[(k, sig)]["flat-top durations"])
                         for k in CONTROLLERS)
        each2 = "; ".join(f"{k}: " + ", ".join(f"{x * 1e3:.1f}" for x in
                                                met[(k, sig)]["flat-top durations, 1e-2"])
                          for k in CONTROLLERS)
        out.append(f"### {sig} (5 deg, {PERIOD:g} s period)\n\n" + table(
            ["metric", "none", "I-PD", "ARC", "I-PD vs none [%]", "ARC vs none [%]",
             "ARC vs I-PD [%]"], rows) + f"\n\nFlat tops per reversal [ms]: {each}. With "
            f"10 v_stuck [sensitivity only]: {each2}.\n")
    out.append(
        "Reductions are (base - x)/base in percent (positive: smaller than the base); 'tie': "
        "equal within the resolution (one communication step, 0.1 ms, per duration and per "
        f"reversal of a flat-top sum; {ANGLE_RES / DEG:.1e} deg, 1e-4 of the change, per "
        "angle); '—': no percentage, the base is near zero (below the resolution or 1% of "
        "the largest value compared) or not measured. The paper's numbers are bench "
        "measurements, which contain effects this model does not (driver dead band; "
        "backlash only in the lost-motion variant). Band for settling: 2% of the change "
        f"({BAND / DEG:.2g} deg); stick-slip is searched without a band; stuck: |theta'| "
        f"below v_stuck = {V_STUCK:.3g} rad/s for every controller (one sensor count, "
        f"{ANGLE_RES / DEG:.1e} deg, per {TS * 1e3:g} ms sample; the stick-slip at v_stuck / "
        "10 shows how much of it moves slower than that, a sensitivity only); chattering "
        "window 50 ms, over the stick-slip intervals ('—' where none is found; the figures of "
        "merit: `docs/scenarios/metrics.md`). Stick-slip and "
        "chattering are step metrics (the paper's Tables 3-4); on the periodic references the "
        "paper's figure is the flat top. The negative step is the positive one mirrored "
        "(plant, frictions and controllers are odd-symmetric and start at rest at zero): "
        + _mirror_note(met) + "\n")
    return "\n".join(out)


def _mirror_note(met: dict) -> str:
    """Whether the negative step's figures of merit equal the positive step's (computed)."""
    if ("none", "negative step") not in met:
        return "no negative step in this run."
    pairs = [(met[(k, "positive step")][key], met[(k, "negative step")][key])
             for k in CONTROLLERS for key in ("starting dead zone", "stick-slip duration",
                                               "chattering amplitude", "RMD")]
    unpaired = sum(np.isfinite(a) != np.isfinite(b) for a, b in pairs)
    worst = max((abs(a - b) for a, b in pairs if np.isfinite(a) and np.isfinite(b)),
                default=0.0)
    return (f"its figures of merit differ from the positive step's by at most {worst:.1e} "
            "(s or rad)" + (f"; {unpaired} measured on one side only." if unpaired else "."))


def _same(a: float, b: float, res: float) -> bool:
    """Equal within ``res``, or both not measured (nan)."""
    return bool(np.isnan(a) and np.isnan(b)) or tie(a, b, res)


def control_runs(met: dict, lost_motion: bool = False) -> None:
    """Each step run's twin with both frictions removed: the dead zone the prefilter and the
    loop's own lag (and the lost motion, if in the loop) make without friction, and so the
    part friction causes (the total minus the twin's), both into ``met``."""
    horizon = T_STEP + 0.2
    for (kind, sig), m in met.items():
        if not sig.endswith("step"):
            continue
        res = simulate(ddvc_loop(kind, sig, friction=False, lost_motion=lost_motion),
                       horizon, STEP, record=["command.r", "plant.theta", "plant.theta_dot"])
        free = metrics.dead_zone(res.time, res["plant.theta_dot"], T_STEP, V_STUCK)
        m[TWIN] = free
        m[FRICTION_DZ] = m["starting dead zone"] - free


def cross_check(out: Path, st: Settings, o: Outcome, runs: dict) -> str:
    rows = []
    fig, ax = figure(size=(7.0, 4.0))
    cases = [(k, s, t1, STEP) for k, s, t1 in st.reference_cases]
    if st.refine:
        cases.insert(1, (*st.reference_cases[0], STEP / 2))
    for kind, sig, t1, h in cases:
        system = ddvc_loop(kind, sig)
        t_a = time.perf_counter()
        ref = MonolithicReference(system, rtol=1e-9, atol=1e-12, method="Radau").run(t1, h)
        t_ref = time.perf_counter() - t_a
        co = runs.get((kind, sig)) if h == STEP else None
        if co is None or co.time[-1] < t1 - 1e-9:
            co = simulate(system, t1, h, record=_record(kind, sig))
        n = len(ref.time)
        co_cut = co.time[:n]
        ce = coupling_error(co, ref, "plant.theta")
        cp = coupling_error(co, ref, "plant.P_L")
        c = f"{kind} {sig} 0-{t1:g} s h={h:g}"
        o.add(c, "coupling error plant.theta", ce["max_abs"], "rad",
              note=f"relative {ce['relative']:.2e} at t = {ce['at_time']:.4g} s")
        o.add(c, "coupling error plant.P_L", cp["max_abs"], "Pa",
              note=f"relative {cp['relative']:.2e} at t = {cp['at_time']:.4g} s")
        change = AMPLITUDE if sig.startswith("pos") else -AMPLITUDE
        chat = [(m["chattering amplitude"], m["stick-slip duration"]) for m in
                (step_metrics(co, change, n), step_metrics(ref, change, n))]
        o.add(c, "chattering amplitude co-sim / reference", chat[0][0] / DEG, "deg",
              note=f"reference {chat[1][0] / DEG:.3g} deg")
        rows.append((c, ce["max_abs"] / DEG, ce["relative"], ce["at_time"],
                     cp["max_abs"] / 1e5, cp["relative"], cp["at_time"],
                     chat[0][0] / DEG, chat[1][0] / DEG, chat[0][1], chat[1][1], t_ref))
        d, zeros = positive(np.abs(co["plant.theta"][:n] - ref["plant.theta"]) / DEG)
        ax.semilogy(co_cut, d, lw=0.7, label=c + zeros_note(zeros))
    cut = log_floor(ax, 8)
    ax.set(xlabel="t [s]", ylabel="|theta_cosim - theta_ref| [deg]",
           title="Coupling error against the monolithic reference" + (f"\n({cut})" if cut
                                                                      else ""))
    ax.legend(loc="lower right", fontsize=7)
    save(fig, out / "coupling_error.png")
    return (
        "## Coupling error and chattering against the monolithic reference\n\n"
        "Reference: the same kernels in one solve_ivp run (Radau, rtol 1e-9, atol 1e-12), "
        "the controllers sampled at the same instants, the plant, both bristle states and the "
        "prefilter integrated together with the friction torques following the state within "
        "the step. Numerical chatter would show as chattering in the co-simulation that the "
        "reference does not have.\n\n"
        + table(["case", "max |d theta| [deg]", "relative", "at t [s]", "max |d P_L| [bar]",
                 "relative", "at t [s]",
                 "chattering co-sim [deg]", "chattering reference [deg]",
                 "stick-slip co-sim [s]", "stick-slip reference [s]", "reference run [s]"],
                rows)
        + "\n\nThe co-simulation holds each friction torque over the 1e-4 s step (the "
          "reference lets it follow the state). " + _cross_check_reading(rows)
        + "\n\n![coupling](coupling_error.png)\n"
    )


def _cross_check_reading(rows: list[tuple]) -> str:
    """What the cross-check rows show, computed: the step scaling (where an h/2 row was
    run) and whether the chattering and stick-slip agree with the reference."""
    text = ""
    if len(rows) > 1 and rows[1][0].endswith(f"h={STEP / 2:g}") and rows[1][1] > 0:
        text += (f"Halving the step divides the angle difference by {rows[0][1] / rows[1][1]:.3g}"
                 f" and the pressure difference by {rows[0][4] / rows[1][4]:.3g} (2 for first "
                 "order). ")
    agree: list[str] = []
    differ: list[str] = []
    for r in rows:
        same_chat = _same(r[7] * DEG, r[8] * DEG, ANGLE_RES)
        same_ss = tie(r[9], r[10], STEP)
        (agree if same_chat and same_ss else differ).append(r[0])
    if not differ:
        text += ("In every case the chattering amplitude and the stick-slip duration of the "
                 "co-simulation equal the reference's within the resolution (one step, "
                 f"{ANGLE_RES / DEG:.1e} deg): what the metrics count is the model's friction, "
                 "not numerical chatter.")
    else:
        text += ("The chattering amplitude or the stick-slip duration differs from the "
                 f"reference's beyond the resolution in: {', '.join(differ)}; there the "
                 "co-simulation's coupling adds to what the metric counts.")
    return text


def run_signals(signals: dict[str, float], out: Path, lost_motion: bool = False
                ) -> tuple[dict, dict]:
    """Every controller against each signal (horizon in ``signals``): the runs and their
    figures of merit, keyed (controller, signal); CSVs into ``out``."""
    runs, met = {}, {}
    tag = "_lost_motion" if lost_motion else ""
    for sig, T in signals.items():
        for kind in CONTROLLERS:
            res = simulate(ddvc_loop(kind, sig, lost_motion=lost_motion), T, STEP,
                           record=_record(kind, sig, lost_motion),
                           csv=out / f"{kind}_{sig.replace(' ', '_')}{tag}.csv",
                           csv_points=CSV_POINTS)
            runs[(kind, sig)] = res
            if sig.endswith("step"):
                met[(kind, sig)] = step_metrics(res, AMPLITUDE if sig.startswith("pos")
                                                else -AMPLITUDE)
            else:
                met[(kind, sig)] = periodic_metrics(res)
    return runs, met


# --- variant: lost motion between motor and pump ------------------------------------------
LOST = "lost motion"
LOST_DZ = "dead zone caused by the lost motion"


def lost_motion_section(met: dict, met_lm: dict) -> str:
    """The figures of merit with and without the lost-motion coupling, side by side, and
    the dead zone the play itself adds (its frictionless twin against the rigid one)."""
    for (kind, sig), m in met_lm.items():
        if sig.endswith("step") and (kind, sig) in met:
            m[LOST_DZ] = m[TWIN] - met[(kind, sig)][TWIN]
    rows = []
    keys = [("positive step", k) for k in ("starting dead zone", TWIN, FRICTION_DZ, LOST_DZ,
                                           "stick-slip duration", "chattering amplitude")]
    keys += [(s, "flat-top duration (sum)") for s in ("triangle", "sine")]
    for sig, key in keys:
        if ("none", sig) not in met_lm:
            continue
        scale, unit = (1.0 / DEG, "deg") if key == "chattering amplitude" else (1e3, "ms")
        row: list[Any] = [f"{sig}: {key} [{unit}]"]
        for k in CONTROLLERS:
            base = met[(k, sig)].get(key, float("nan")) * scale
            row += [base, met_lm[(k, sig)][key] * scale]
        rows.append(row)
    pos = "positive step"
    added = {k: met_lm[(k, pos)]["starting dead zone"] - met[(k, pos)]["starting dead zone"]
             for k in CONTROLLERS}
    play = {k: met_lm[(k, pos)][LOST_DZ] for k in CONTROLLERS}
    text = ("The loop with the lost-motion coupling between motor and pump (the cause the "
            "paper names for part of the dead zone and of the flat tops): the motor and the "
            "pump are two rotors joined by `LostMotionRotational`, a play of "
            f"{GAP / DEG:g} deg with a contact spring-damper "
            f"(k = {LOST_MOTION['k']:g} N.m/rad, d = {LOST_MOTION['d']:.3g} N.m.s/rad; "
            "choices, docs/scenarios/ddvc_steering.md, 'Lost motion'). The negative step is "
            "not run with it (the loop stays odd-symmetric). Each cell: without / with the "
            "lost motion.\n\n"
            + table(["metric"] + [f"{k} {w}" for k in CONTROLLERS for w in
                                  ("without", "with")], rows)
            + "\n\nThe lost motion lengthens the total dead zone by "
            + ", ".join(f"{k} {fmt(added[k] * 1e3)} ms" for k in CONTROLLERS)
            + "; without friction the play alone adds "
            + ", ".join(f"{k} {fmt(play[k] * 1e3)} ms" for k in CONTROLLERS)
            + " (the twin with the play against the rigid twin). The friction-attributable "
              "part is the total minus the twin with the same coupling.\n")
    return "## Variant: lost motion between motor and pump\n\n" + text


def run(out: Path, quick: bool = False) -> Outcome:
    """Every controller against every reference; figures, metrics and the report."""
    st = Settings.quick() if quick else Settings.full()
    out.mkdir(parents=True, exist_ok=True)
    o = Outcome(NAME)
    t0 = time.perf_counter()
    runs, met = run_signals(st.signals, out)
    control_runs(met)
    st_lm = st.lost_motion()
    runs_lm, met_lm = run_signals(st_lm.signals, out, lost_motion=True)
    control_runs(met_lm, lost_motion=True)
    t_runs = time.perf_counter() - t0
    sections = [transfer_function(o), ipd_design(o), arc_design(o),
                comparison(o, met), lost_motion_section(met, met_lm),
                "## Figures like the paper's Figs. 5-6\n\n" + fig5(out, runs) + "\n"
                + fig6(out, runs), adaptation(out, runs, o)]
    t_c = time.perf_counter()
    sections.append(cross_check(out, st, o, runs))
    sections.append(report_section(out, NAME, DEFAULT_STEP_WHY, STUDY))
    t_ref = time.perf_counter() - t_c
    o.seconds = time.perf_counter() - t0
    claims = _claims(st, met) + lost_motion_claims(st_lm, met_lm)
    o.add_claims(claims)
    for (kind, sig), m in met_lm.items():
        for key in (STEP_KEYS + (LOST_DZ,) if sig.endswith("step") else PERIODIC_KEYS):
            if key in m:
                scale, unit = ((1.0, "s") if key in DURATIONS + (LOST_DZ,) or "flat" in key
                               else (1.0 / DEG, "deg"))
                o.add(f"{kind} {sig} [{LOST}]", key, m[key] * scale, unit)
    write_metrics(out / "metrics.csv", o.rows)
    run_kind = "quick" if quick else "full"
    n_twins = len(CONTROLLERS) * sum(sig.endswith("step") for sig in st.signals)
    header = (
        f"# {TITLE}\n\n"
        f"The paper, its equations and every parameter with its provenance: "
        f"{doc_link('scenarios/ddvc_steering.md', out)}; figures of merit: "
        f"{doc_link('scenarios/metrics.md', out)}.\n"
        f"{study_link(NAME, out)}\n"
        f"Run: {run_kind}, {o.seconds:.1f} s ({len(runs) + n_twins} co-simulations "
        f"{t_runs:.1f} s, monolithic references {t_ref:.1f} s). Communication step "
        f"{STEP * 1e6:g} us, controllers sampled at {1 / TS:g} Hz [choice].\n\n"
        "Values: plant and friction [choice, std: Merritt]; references 5 deg step at "
        f"t = {T_STEP:g} s (3 s), triangle and sine 5 deg, {PERIOD:g} s period, 8 s "
        f"[choice]; prefilter 1/({TAU * 1e3:g} ms s + 1)^3 for every controller [choice]. "
        "Further [choice]: the periodic references start at t = 0 from zero (the "
        "signal generator has no start time; the plant is at rest at zero, so it is the "
        "documented experiment shifted by 0.2 s); the foundation PID samples at 1 kHz through "
        "`SampledPID` (sample-and-hold over it); the I-PD's Kd, Tf and the ARC's gains as "
        f"below; stuck: |theta'| < v_stuck = {V_STUCK:.3g} rad/s, one angle-sensor count "
        f"({ANGLE_RES / DEG:.1e} deg) per {TS * 1e3:g} ms controller sample, the same for "
        "every controller and run; the dead zone is the time the rudder stays stuck after "
        "the raw command changes; stick-slip intervals, searched from the end of the dead "
        "zone without a band, go from the first stuck phase to the end of the last slip "
        "after a stuck phase (a final stuck phase is rest, reported as steady-state error); "
        "the flat-top is the first stuck phase after a reference reversal (its part after "
        "the reversal).\n\n"
    )
    write_text(out / "report.md", header + claims_section(claims, run_kind) + "\n"
               + _dead_zone_note(met) + "\n" + "\n".join(sections) + "\n" + _closing(met))
    o.report = out / "report.md"
    return o


# --- claims ---------------------------------------------------------------------------------
CRITERIA = {
    "order": "ARC < PID < none, each step by more than the resolution",
    "value": "each measured value within 25% of the paper's",
    "reduction": "each measured reduction within 10 percentage points of the paper's",
    "amplitude": "the I-PD's reduction within 10 percentage points of the paper's",
}
BENCH_WHY = ("the paper's number is measured on its bench (no simulation section), whose "
             "driver, coupling and sensor it does not give; this plant's values are chosen, "
             "so its durations need not be the bench's")


def _complete(st: Settings, *signals: str) -> bool:
    """Every one of ``signals`` was run over its whole documented horizon."""
    return all(st.signals.get(s, 0.0) >= SIGNALS[s] for s in signals)


def _three(met: dict, sig: str, key: str, scale: float = 1.0) -> dict[str, float]:
    return {k: met[(k, sig)][key] * scale for k in CONTROLLERS}


def _by(v: dict[str, float], unit: str, scale: float = 1.0) -> str:
    return " / ".join(fmt(v[k] * scale) for k in CONTROLLERS) + f" {unit} (none / I-PD / ARC)"


def order_holds(v: dict[str, float], res: float) -> bool:
    """The ordering criterion: ARC < I-PD < none, each step by more than ``res``."""
    return ordered(v, ("ARC", "I-PD", "none"), res)


def within_value(v: dict[str, float], paper: dict[str, float]) -> bool:
    """The value criterion: each measured value within 25% of the paper's."""
    return all(abs(v[k] - paper[k]) <= 0.25 * paper[k] for k in paper)


def within_reduction(red: dict[str, float], paper: dict[str, float]) -> bool:
    """The reduction criterion: each reduction within 10 percentage points of the paper's."""
    return all(np.isfinite(red[k]) and abs(red[k] - paper[k]) <= 10.0 for k in paper)


def _order_claim(claim: str, paper: str, v: dict[str, float], res: float, unit: str,
                 scale: float, extra: str = "") -> Claim:
    return Claim.judged(claim, paper, f"{_by(v, unit, scale)}: {ranking(v, res)}{extra}",
                        CRITERIA["order"], order_holds(v, res))


def _reductions(v: dict[str, float], key: str) -> dict[str, float]:
    floor = max(resolution(key), 0.01 * max((abs(x) for x in v.values() if np.isfinite(x)),
                                            default=0.0))
    return {k: reduction(v["none"], v[k], floor) for k in ("I-PD", "ARC")}


def _claims(st: Settings, met: dict) -> list[Claim]:
    """The paper's claims (Figs. 5-6, Tables 3-5, abstract): its orderings judged as
    results, its bench numbers beside the measured ones as not judgeable (bench), the
    chattering phenomenon's quantity as open; a row the run is too short for left out."""
    out: list[Claim] = []
    pos, neg = "positive step", "negative step"
    short = f"quick run: {st.signals.get(pos, 0):g} s of the 3 s step run"
    dz = _three(met, pos, "starting dead zone")
    fdz = _three(met, pos, FRICTION_DZ)
    out.append(_order_claim(
        "Compensation shortens the starting dead zone (positive step, Fig. 5A), on its part "
        "caused by friction", "0.072 < 0.15 < 0.25 s", fdz, STEP, "ms", 1e3,
        f"; total (from the raw command) {_by(dz, 'ms', 1e3)}"))
    paper = dict(zip(CONTROLLERS, PAPER_POS["starting dead zone"]))
    out.append(Claim.not_judgeable(
        BENCH, "Starting dead zone durations (positive step)", "0.25 / 0.15 / 0.072 s",
        "total " + _by(dz, "ms", 1e3) + "; caused by friction " + _by(fdz, "ms", 1e3),
        CRITERIA["value"] + " (on the total)", BENCH_WHY, within_value(dz, paper)))
    neg_rows = (("starting dead zone", "how much I-PD and ARC reduce the starting dead zone",
                 FRICTION_DZ), ("stick-slip duration", "how much I-PD and ARC reduce the "
                                "stick-slip", "stick-slip duration"))
    for key, label, measure in neg_rows:
        if ("none", neg) not in met:  # a run without the negative step (the variant)
            continue
        pn = dict(zip(("I-PD", "ARC"), PAPER_NEG[key]))
        claim = f"Negative step: {label} (Fig. 5B, Table 4)"
        paper_text = f"-{pn['I-PD']:g}% (PID), -{pn['ARC']:g}% (ARC) vs none"
        if key != "starting dead zone" and not _complete(st, neg):
            out.append(Claim.not_judgeable(BENCH, claim, paper_text, "—",
                                           CRITERIA["reduction"], BENCH_WHY))
            continue
        v = _three(met, neg, measure)
        red = _reductions(v, measure)
        scale, unit = (1e3, "ms") if key == "starting dead zone" else (1.0, "s")
        out.append(Claim.not_judgeable(
            BENCH, claim, paper_text, f"{measure}: {_by(v, unit, scale)}; reductions "
            + ", ".join(f"{k} {percent(red[k])}" for k in red), CRITERIA["reduction"],
            BENCH_WHY, within_reduction(red, pn)))
    chat = "Negative step: the chattering amplitude falls with the PID (Table 4)"
    chat_paper = f"-{PAPER_CHATTER_AMPLITUDE_PID:g}% (PID) vs none"
    chat_pheno = "Negative step: the chattering phenomenon falls with I-PD and ARC (Table 4)"
    pheno_paper = (f"-{PAPER_NEG['chattering phenomenon'][0]:g}% (PID), "
                   f"-{PAPER_NEG['chattering phenomenon'][1]:g}% (ARC) vs none")
    pheno_why = ("the paper does not say which quantity of the chattering phenomenon its "
                 "percentages measure (its amplitude has its own number, the row above); "
                 "tried: the amplitude, which is not the same quantity, so no comparison")
    if _complete(st, neg):
        v = _three(met, neg, "chattering amplitude")
        red = _reductions(v, "chattering amplitude")
        amp = f"{_by(v, 'deg', 1.0 / DEG)}; reductions " + ", ".join(
            f"{k} {percent(red[k])}" for k in red)
        out.append(Claim.not_judgeable(
            BENCH, chat, chat_paper, amp, CRITERIA["amplitude"], BENCH_WHY,
            within_reduction(red, {"I-PD": PAPER_CHATTER_AMPLITUDE_PID})))
        out.append(Claim.not_judgeable(OPEN, chat_pheno, pheno_paper, "amplitude " + amp,
                                       "none (the quantity is not named)", pheno_why))
    else:
        out.append(Claim.not_judgeable(BENCH, chat, chat_paper, "—", CRITERIA["amplitude"],
                                       BENCH_WHY))
        out.append(Claim.not_judgeable(OPEN, chat_pheno, pheno_paper, "—",
                                       "none (the quantity is not named)", pheno_why))
    order_ss = "Compensation shortens the stick-slip (positive step, Fig. 5A)"
    value_ss = "Stick-slip durations (positive step)"
    if _complete(st, pos):
        ss = _three(met, pos, "stick-slip duration")
        out.append(_order_claim(order_ss, "0.728 < 1.03 < 1.81 s", ss, STEP, "s", 1.0))
        paper = dict(zip(CONTROLLERS, PAPER_POS["stick-slip duration"]))
        out.append(Claim.not_judgeable(BENCH, value_ss, "1.81 / 1.03 / 0.728 s", _by(ss, "s"),
                                       CRITERIA["value"], BENCH_WHY, within_value(ss, paper)))
    else:
        out.append(Claim.not_judged(order_ss, "0.728 < 1.03 < 1.81 s", CRITERIA["order"],
                                    short))
        out.append(Claim.not_judgeable(BENCH, value_ss, "1.81 / 1.03 / 0.728 s", "—",
                                       CRITERIA["value"], BENCH_WHY))
    flat = "Flat tops at direction changes: shorter with the PID, almost gone with ARC (Fig. 6)"
    if _complete(st, "triangle", "sine"):
        parts, holds = [], True
        for sig in ("triangle", "sine"):
            v = _three(met, sig, "flat-top duration (sum)")
            res = resolution("flat-top", len(met[("none", sig)]["flat-top durations"]))
            holds &= order_holds(v, res)
            parts.append(f"{sig}: {_by(v, 'ms', 1e3)}, {ranking(v, res)}")
        out.append(Claim.judged(flat, "Table 5 (numbers lost in the text)", "; ".join(parts),
                                CRITERIA["order"] + ", on the triangle and on the sine",
                                holds))
    else:
        out.append(Claim.not_judged(flat, "Table 5 (numbers lost in the text)",
                                    CRITERIA["order"], "quick run: no triangle or sine run"))
    head = "ARC better than the high-gain PID, both better than none (abstract)"
    head_paper = "up to 78.85% (ARC) and 41.65% (PID) better than none"
    if _complete(st, *SIGNALS):
        held, total = _headline(met)
        out.append(Claim.judged(head, head_paper, f"the order holds on {len(held)} of {total} "
                                "figures of merit" + (f" ({', '.join(held)})" if held else ""),
                                CRITERIA["order"] + ", on every figure of merit of every run "
                                "(the percentages are the bench's)", len(held) == total))
    else:
        out.append(Claim.not_judged(head, head_paper, CRITERIA["order"] + ", on every figure "
                                    "of merit of every run", "quick run: not every signal "
                                    "over its whole horizon"))
    return out


def lost_motion_claims(st: Settings, met: dict) -> list[Claim]:
    """The claims rows of the lost-motion variant: the positive-step and periodic rows of
    ``_claims`` from the variant's own runs (the negative-step rows and the headline, which
    need the negative step, are not repeated)."""
    rows = [c for c in _claims(st, met) if not c.claim.startswith("Negative step")
            and "(abstract)" not in c.claim]
    return [replace(c, variant=LOST) for c in rows]


def _headline(met: dict) -> tuple[list[str], int]:
    """The figures of merit (per signal) on which ARC < I-PD < none holds, and how many."""
    held, total = [], 0
    merits = {"positive step": (FRICTION_DZ, "stick-slip duration", "chattering amplitude",
                                "RMD"),
              "triangle": ("flat-top duration (sum)", "RMD", "peak error"),
              "sine": ("flat-top duration (sum)", "RMD", "peak error")}
    for sig, keys in merits.items():
        for key in keys:
            n_rev = len(met[("none", sig)].get("flat-top durations", ()))
            v = _three(met, sig, key)
            total += 1
            if order_holds(v, resolution(key, n_rev)):
                held.append(f"{sig} {key}")
    return held, total


def _dead_zone_note(met: dict) -> str:
    """What the dead zone is made of, measured: the same step with both frictions removed."""
    sig = "positive step"
    dz, free, part = (_three(met, sig, k) for k in ("starting dead zone", TWIN, FRICTION_DZ))
    same_order = sorted(CONTROLLERS, key=dz.__getitem__) == sorted(CONTROLLERS,
                                                                     key=part.__getitem__)
    return (
        "### What the starting dead zone is made of (twin runs)\n\n"
        "The dead zone is the time the rudder stays stuck (|theta'| < v_stuck) after the raw "
        "command changes. The same step with both LuGre frictions removed (the twin run) "
        "still takes " + _by(free, "ms", 1e3) + " to leave the stuck band: the lag of the "
        f"{TAU * 1e3:g} ms third-order reference prefilter and of each loop. Of the total "
        + _by(dz, "ms", 1e3) + ", friction causes " + _by(part, "ms", 1e3) + " ("
        + ", ".join(f"{k} {100 * part[k] / dz[k]:.0f}%" for k in CONTROLLERS if dz[k] > 0)
        + " of each). The claims use the part caused by friction: the paper attributes the "
        "dead zone to the static friction the rudder must overcome (Sec. 4, Fig. 3a), while "
        "the prefilter and the loop lag are this project's choices. Ranked by friction's part: "
        f"{ranking(part, STEP)}; by the total: {ranking(dz, STEP)} ("
        + ("the same order" if same_order else "a different order") + ").\n"
    )


def _closing(met: dict) -> str:
    lines = ["## Closing note: ranking and reductions measured\n"]
    for sig in ("positive step", "negative step", "triangle", "sine"):
        if ("none", sig) not in met:
            continue
        v = _three(met, sig, "RMD")
        floor = max(ANGLE_RES, 0.01 * max(v.values()))
        extra = ""
        if sig.endswith("step"):
            dz = _three(met, sig, "starting dead zone", 1e3)
            ss = _three(met, sig, "stick-slip duration")
            extra = (f"; dead zone {', '.join(f'{k} {fmt(dz[k])} ms' for k in dz)}"
                     f"; stick-slip {', '.join(f'{k} {fmt(ss[k])} s' for k in ss)}")
        else:
            ft = _three(met, sig, "flat-top duration (sum)", 1e3)
            extra = f"; flat tops (sum) {', '.join(f'{k} {fmt(ft[k])} ms' for k in ft)}"
        lines.append(
            f"- {sig}: RMD ranking {ranking(v, ANGLE_RES)} (RMD "
            f"{', '.join(f'{k} {fmt(v[k] / DEG)} deg' for k in v)}; against none: I-PD "
            f"{percent(reduction(v['none'], v['I-PD'], floor))}, ARC "
            f"{percent(reduction(v['none'], v['ARC'], floor))} lower; ARC "
            f"{percent(reduction(v['I-PD'], v['ARC'], floor))} lower than the I-PD){extra}.")
    sig = "positive step"
    for key in (FRICTION_DZ, "starting dead zone", "stick-slip duration",
                "chattering amplitude"):
        v = _three(met, sig, key)
        lines.append(f"- {sig}, {key}: {ranking(v, resolution(key))} (paper: ARC < PID < "
                     "none; '=' a tie within the resolution)")
    return "\n".join(lines) + "\n"
