"""The DDVC steering-gear loops as data (``docs/scenarios/ddvc_steering.md``).

command source -> prefilter 1/(tau s + 1)^3 -> controller -> omega_cmd -> DDVC plant
(motor, pump, hydraulics, vane, rudder) with LuGre friction on the rudder shaft and on the
motor-pump shaft (two instances of ``LuGreRotational``). Controllers: proportional (no
compensation), I-PD with filtered derivative, ARC; each samples at Ts = 1 ms and holds its
output, the loop runs at one 1e-4 s communication step [spec choices].
"""

from __future__ import annotations

import math

from components.plants.ddvc import DDVCSteeringGear

from ..engine.system import Connection, Instance, System
from ..errors import OptionError

PLANT = {q.name: q.default for q in DDVCSteeringGear.parameters}  # spec values [choice]
J, J_M, D_P, D_M = PLANT["J"], PLANT["J_m"], PLANT["D_p"], PLANT["D_m"]
K_G = D_P / D_M  # design model theta / omega_cmd = k_g / s [spec]
STEP = 1e-4  # communication step [spec choice]
TS = 1e-3  # controller sample time [spec choice]
TAU = 0.02  # prefilter time constant [spec choice]
OMEGA_MAX = 314.0  # motor speed limit [spec]

# LuGre, rudder shaft and motor-pump shaft [spec choices]
LUGRE_RUDDER = {"Fc": 20.0, "Fs": 30.0, "vs": 0.01, "sigma0": 1e5,
                "sigma1": 2.0 * math.sqrt(1e5 * J), "sigma2": 2.0}
LUGRE_MOTOR = {"Fc": 0.3, "Fs": 0.45, "vs": 0.5, "sigma0": 1e3,
               "sigma1": 2.0 * math.sqrt(1e3 * J_M), "sigma2": 1e-3}

# Lost-motion coupling between motor and pump (a variant) [choices, docs/scenarios/
# ddvc_steering.md "Lost motion"]: the motor-pump inertia split evenly between the rotors
# (no data on either); a total play of 1 degree; the contact of an elastomer jaw coupling,
# stiffness and damping below
J_MOTOR = J_PUMP = J_M / 2.0
GAP = 1.0 * math.pi / 180.0
K_CONTACT = 1e3  # [N.m/rad]
ZETA_CONTACT = 0.5
D_CONTACT = 2.0 * ZETA_CONTACT * math.sqrt(K_CONTACT * J_MOTOR * J_PUMP / (J_MOTOR + J_PUMP))
LOST_MOTION = {"gap": GAP, "k": K_CONTACT, "d": D_CONTACT}

# 1. no compensation: omega_cmd = K0 (theta_d - theta), 0.2 s first order [spec]
K0 = D_M / (0.2 * D_P)
# 2. I-PD: double real pole at -15 rad/s on k_g / s [spec]; D [choice, see ipd_poles]
POLE = 15.0
KP = 2.0 * POLE / K_G
KI = POLE ** 2 / K_G
KD = 0.1 / K_G  # [choice] k_g Kd = 0.1
TF = 2e-3  # [choice] derivative filter pole at 500 rad/s, below the hydraulic mode
# 3. ARC [choices; the tuning procedure is in arc_tuning()]
X_TRUE = {"sigma0": LUGRE_RUDDER["sigma0"], "sigma1": LUGRE_RUDDER["sigma1"],
          "beta": LUGRE_RUDDER["sigma2"] + PLANT["B"]}
NOMINAL_FACTOR = 0.7  # nominal estimates 30% below the true values [spec choice]
BOUND_FACTORS = (0.5, 1.5)  # known bounds [choice]
K1 = POLE  # error dynamics e' = -k1 e on the surface: the I-PD's pole [choice]
K_PRESSURE = 60.0  # pressure loop gain [1/s] [choice, see arc_tuning]
OMEGA_SURF = POLE  # p-loop k_s / J at the I-PD's pole: same friction-free bandwidth [choice]
K_S = J * OMEGA_SURF
T_ADAPT = 1.0  # adaptation time scale [s] [choice]
G_C, G_S = LUGRE_RUDDER["Fc"] / LUGRE_RUDDER["sigma0"], LUGRE_RUDDER["Fs"] / LUGRE_RUDDER[
    "sigma0"]  # known bristle deflection curve [choice]

# references [spec choices]
DEG = math.pi / 180.0
AMPLITUDE = 5.0 * DEG
T_STEP = 0.2
PERIOD = 4.0
SIGNALS = {"positive step": 3.0, "negative step": 3.0, "triangle": 8.0, "sine": 8.0}
CONTROLLERS = ("none", "I-PD", "ARC")


def arc_tuning() -> dict[str, float]:
    """ARC parameters from the stated criteria (no paper number involved).

    - k1 = 15 1/s: the error dynamics on the surface at the I-PD's pole;
    - k_s = J k1: the p-loop J p' = -k_s p at the same 15 rad/s (friction-free, the double
      pole of the I-PD);
    - pressure loop: proportional, k_P = 60 1/s, k_I = 0: the friction-free loop must be
      stable; measured: k_P = 150 1/s (and any pressure integral) makes it oscillate
      (``pressure_loop_gain`` gives the loop gain at the oil-spring mode);
    - Gamma_i = (X_max,i - X_min,i) / (T_a phi_typ,i p_typ): each estimate can cross its
      range in T_a = 1 s at typical regressor and sliding values, phi_typ = [g_s, w, w] with
      w the sine reference's peak speed, p_typ = k1 times 1% of the amplitude;
    - eps = h_typ^2 / (4 k_s): at typical values the robust term adds as much gain as u_s1;
    - gamma0 = 0.1, gamma1 = 1e-3 s: observer corrections small against the bristle rate.
    """
    lo, hi = BOUND_FACTORS
    w = AMPLITUDE * 2.0 * math.pi / PERIOD
    p_typ = K1 * 0.01 * AMPLITUDE
    phi_typ = {"sigma0": G_S, "sigma1": w, "beta": w}
    par: dict[str, float] = {
        "Ts": TS, "J": J, "k1": K1, "k_s": K_S, "g_c": G_C, "g_s": G_S,
        "v_s": LUGRE_RUDDER["vs"], "z_max": G_S, "k_P": K_PRESSURE, "k_I": 0.0,
        "gamma0": 0.1, "gamma1": 1e-3, "d_max": 0.0, "omega_max": OMEGA_MAX,
        "D_p": D_P, "D_m": D_M, "C_t": PLANT["C_t"], "V_t": PLANT["V_t"],
        "beta_e": PLANT["beta_e"],
    }
    h_typ = 0.0
    for n, x in X_TRUE.items():
        par[f"{n}_0"] = NOMINAL_FACTOR * x
        par[f"{n}_min"], par[f"{n}_max"] = lo * x, hi * x
        par[f"Gamma_{n}"] = (hi - lo) * x / (T_ADAPT * phi_typ[n] * p_typ)
        h_typ += (hi - lo) * x * phi_typ[n]
    par["eps"] = h_typ ** 2 / (4.0 * K_S)
    return par


def source(signal: str) -> Instance:
    """The raw command of one reference signal."""
    if signal in ("positive step", "negative step"):
        h = AMPLITUDE if signal == "positive step" else -AMPLITUDE
        return Instance("command", "StepRotational", {"height": h, "t_step": T_STEP})
    wave = {"sine": 0, "triangle": 1}[signal]
    return Instance("command", "SignalGeneratorAngle",
                    {"waveform": wave, "amplitude": AMPLITUDE, "frequency": 1.0 / PERIOD})


def controller(kind: str, **overrides: float) -> Instance:
    """The controller instance of ``kind`` (none, I-PD, ARC)."""
    base = {"Ts": TS, "u_min": -OMEGA_MAX, "u_max": OMEGA_MAX, "Kd": 0.0, "Ki": 0.0}
    if kind == "none":
        par = {**base, "Kp": K0, "b": 1.0, "c": 1.0, "Tf": 0.0}
        model = "SampledPIDAngleToSpeed"
    elif kind == "I-PD":
        par = {**base, "Kp": KP, "Ki": KI, "Kd": KD, "b": 0.0, "c": 0.0, "Tf": TF}
        model = "SampledPIDAngleToSpeed"
    elif kind == "ARC":
        par, model = arc_tuning(), "AdaptiveRobustController"
    else:
        raise OptionError(f"unknown steering-gear controller {kind!r}")
    par.update(overrides)
    return Instance("controller", model, par)


def ddvc_loop(kind: str, signal: str, friction: bool = True, lost_motion: bool = False,
              lost_motion_gap: float = GAP, **overrides: float) -> System:
    """One controller against the plant and both frictions for one reference signal;
    ``lost_motion``: the motor and the pump as two rotors joined by the lost-motion
    coupling (``LOST_MOTION``, total play ``lost_motion_gap``) instead of one rigid
    shaft."""
    plant = {"omega_max": OMEGA_MAX} if friction else {"omega_max": OMEGA_MAX, "T_f": 0.0,
                                                        "T_fm": 0.0}  # the frictionless twin
    instances = [
        source(signal),
        Instance("prefilter", "ReferencePrefilter", {"tau": TAU}),
        controller(kind, **overrides),
        Instance("plant", "DDVCLostMotionGear", {**plant, "J_m": J_MOTOR, "J_p": J_PUMP})
        if lost_motion else Instance("plant", "DDVCSteeringGear", plant),
    ]
    if lost_motion:
        instances.append(Instance("coupling", "LostMotionRotational",
                                  {**LOST_MOTION, "gap": lost_motion_gap}))
    pairs = [("command.r", "prefilter.r"), ("controller.omega_cmd" if kind == "ARC"
                                            else "controller.u", "plant.omega_cmd")]
    if kind == "ARC":
        pairs += [("plant.theta", "controller.theta"), ("plant.theta_dot",
                                                        "controller.theta_dot"),
                  ("plant.P_L", "controller.P_L"), ("prefilter.r_f", "controller.theta_d"),
                  ("prefilter.r_f_dot", "controller.theta_d_dot"),
                  ("prefilter.r_f_ddot", "controller.theta_d_ddot")]
    else:
        pairs += [("prefilter.r_f", "controller.r"), ("plant.theta", "controller.y"),
                  ("prefilter.r_f_dot", "controller.r_dot"),
                  ("plant.theta_dot", "controller.y_dot")]
    if lost_motion:
        pairs += [("plant.dphi", "coupling.x"), ("plant.domega", "coupling.v"),
                  ("coupling.F", "plant.T_c")]
    if friction:
        # LuGre uses neither the applied torque nor, on the motor, the angle
        instances += [Instance("friction_rudder", "LuGreRotational",
                               {**LUGRE_RUDDER, "F_applied": 0.0}),
                      Instance("friction_motor", "LuGreRotational",
                               {**LUGRE_MOTOR, "x": 0.0, "F_applied": 0.0})]
        pairs += [("plant.theta", "friction_rudder.x"), ("plant.theta_dot", "friction_rudder.v"),
                  ("friction_rudder.F", "plant.T_f"), ("plant.omega", "friction_motor.v"),
                  ("friction_motor.F", "plant.T_fm")]
    return System(tuple(instances), tuple(Connection(a, b) for a, b in pairs))
