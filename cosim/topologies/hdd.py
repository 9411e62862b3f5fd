"""Hard-disk positioning loops as data (``docs/scenarios/hdd_ptos.md``, Lou et al. Figs. 2, 4).

reference -> PTOS (+ bang-bang compensator) -> current amplifier (+-I_m) -> VCM with LuGre
friction -> position y -> state observer (position only) -> y_hat, v_hat -> controllers; or,
with ``observer=False``, the controllers read the true y and v (ideal state feedback).

Values: actuator and friction [paper Table 1]; alpha = 0.7 [paper]; k1 = 2590 A/m [spec
choice: 535 Hz linear-region bandwidth]; k2 and y_l derived [paper eqs. 2-3]; beta0 = 1,
beta1 = 1 / omega_n [spec choice, remark 5]; delta = 1 track [spec choice] or 10 tracks
[paper Table 1, a variant]; observer double pole at 4 omega_n [spec choice], or with a bias
state a triple pole there [choice, a variant]; band from e_s+- = +-Fs / (k_t k1) [paper
eq. 11] in both the ideal and the observer loop [choice: the paper's design rule, which
ignores the observer];
communication step 10 us [spec choice]; k_y = 1 [spec choice: SI interfaces].
"""

from __future__ import annotations

import math

from ..engine.system import Connection, Instance, System

# Actuator [paper Table 1]
K_T, K_V, I_M = 0.1134, 3.852e4, 0.55
A_GAIN = K_T * K_V  # plant gain a = k_t k_v [m/(s^2 A)]
# LuGre friction [paper Table 1]
LUGRE = {"sigma0": 1e2, "sigma1": 5e-4, "sigma2": 1e-3, "Fc": 5e-4, "Fs": 7.25e-4,
         "vs": 1e-4, "z0": 0.0}
FS = LUGRE["Fs"]
# PTOS
ALPHA = 0.7  # [paper]
K1 = 2.59e3  # [choice]
K2 = math.sqrt(2.0 * K1 / (ALPHA * A_GAIN))  # [paper eq. 2]
Y_L = I_M / K1  # [paper eq. 3]
OMEGA_N = math.sqrt(A_GAIN * K1)  # linear-region natural frequency [rad/s]
ZETA = A_GAIN * K2 / (2.0 * OMEGA_N)  # = 1 / sqrt(2 alpha)
# Compensator
E_S = FS / (K_T * K1)  # e_s+ = -e_s- [paper eq. 11]
BETA0, BETA1 = 1.0, 1.0 / OMEGA_N  # [choice, remark 5]
DELTA = 1e-6  # [choice: one track; default]
DELTA_TABLE1 = 1e-5  # [paper Table 1, the value legible in the delta column; a variant]
# Observer
OMEGA_O = 4.0 * OMEGA_N  # [choice]
# Observer structures [choice: the paper leaves it open]: position and speed (default), or
# with a bias (disturbance) state, triple pole at the same omega_o, the estimate not fed
# forward (the paper argues against observer-based friction compensation, §3)
OBSERVERS = {"plain": "StateObserver", "bias": "BiasStateObserver"}
# Normalisation [paper Table 1] and numerics
TRACK = 1e-6  # y_0 [m]
V0, I0, Z0 = 1.0, 0.55, 2e-5
STEP = 1e-5  # [choice]
Y_FROM, Y_TO = -5e-3, 5e-3  # -5000 to +5000 tracks
PROFILES = {
    # Fig. 6: alternating seeks every 25 ms for 0.1 s [spec choice]
    "fig6": (Instance("reference", "SquareWaveTranslational",
                      {"low": Y_FROM, "high": Y_TO, "half_period": 0.025, "t_start": 0.0}),
             0.1),
    # Fig. 7: one seek over 0.02 s
    "fig7": (Instance("reference", "StepTranslational",
                      {"height": Y_TO - Y_FROM, "offset": Y_FROM, "t_step": 0.0}), 0.02),
}


def observer_bias_bound() -> float:
    """Bound of the uncompensated steady-state error with the observer in the loop [m].

    At rest k_t i = F and the observer (no friction in its model) settles at
    y - y_hat = a i / l2, v_hat = l1 a i / l2; the linear PTOS i = k1 (r - y_hat) - k2 v_hat
    then gives r - y = i (1 + a (k1 + k2 l1) / l2) / k1, with |F| <= Fs at rest.
    """
    l1, l2 = 2.0 * OMEGA_O, OMEGA_O ** 2
    return E_S * (1.0 + A_GAIN * (K1 + K2 * l1) / l2)


def compensated_observer_bound() -> float:
    """Bound of the rest error with the compensator and the observer [m].

    The compensator's infinite gain holds eps = (r - y_hat) - beta1 v_hat at zero; with the
    rest bias above that is r - y = a i (1 + beta1 l1) / l2 = k_v F (1 + beta1 l1) / l2.
    """
    l1, l2 = 2.0 * OMEGA_O, OMEGA_O ** 2
    return K_V * FS * (1.0 + BETA1 * l1) / l2


def hdd_loop(profile: str = "fig7", compensator: bool = False, observer: bool = True,
             friction_fmu: str = "LuGreTranslational", structure: str = "plain",
             delta: float = DELTA) -> System:
    """The PTOS loop (optionally + compensator, + observer of ``structure``, one of
    OBSERVERS) for one seek profile; ``delta`` the compensator's band margin [m]."""
    source, _ = PROFILES[profile]
    instances = [
        source,
        # open inputs at 0: the seek references are piecewise constant (no r_dot); without
        # the compensator the amplifier has no auxiliary current; LuGre ignores F_applied
        Instance("ptos", "PTOS", {"k1": K1, "alpha": ALPHA, "I_m": I_M, "a": A_GAIN,
                                  "r_dot": 0.0}),
        Instance("amplifier", "CurrentAmplifier",
                 {"I_m": I_M} if compensator else {"I_m": I_M, "i_aux": 0.0}),
        Instance("vcm", "VCM", {"k_t": K_T, "k_v": K_V, "y0": Y_FROM, "v0": 0.0}),
        Instance("friction", friction_fmu, {**LUGRE, "F_applied": 0.0}),
    ]
    pairs = [
        ("reference.r", "ptos.r"),
        ("ptos.u", "amplifier.i_cmd"),
        ("amplifier.i", "vcm.i"),
        ("vcm.y", "friction.x"),
        ("vcm.v", "friction.v"),
        ("friction.F", "vcm.F"),
    ]
    if observer:
        instances.append(Instance("observer", OBSERVERS[structure],
                                  {"a": A_GAIN, "omega_o": OMEGA_O, "y0": Y_FROM}))
        pairs += [("vcm.y", "observer.y"), ("amplifier.i", "observer.i")]
        y_src, v_src = "observer.y_hat", "observer.v_hat"
    else:
        y_src, v_src = "vcm.y", "vcm.v"
    pairs += [(y_src, "ptos.y"), (v_src, "ptos.y_dot")]
    if compensator:
        instances.append(Instance("compensator", "BangBangCompensator",
                                  {"k1": K1, "beta0": BETA0, "beta1": BETA1,
                                   "e_s_plus": E_S, "e_s_minus": -E_S, "delta": delta}))
        pairs += [("reference.r", "compensator.r"), (y_src, "compensator.y"),
                  (v_src, "compensator.y_dot"), ("compensator.u", "amplifier.i_aux")]
    return System(tuple(instances), tuple(Connection(a, b) for a, b in pairs))


def horizon(profile: str) -> float:
    """The profile's run length [s]."""
    return PROFILES[profile][1]
