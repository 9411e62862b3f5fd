"""Direct-drive volume-control (DDVC) rotary-vane steering gear [liang2018 Fig. 2; std: Merritt].

Servo motor with driver, fixed-displacement pump, closed hydraulic circuit, rotary vane and
rudder (the paper's assumptions 1-3: no pipe dynamics, equal chamber volumes, constant bulk
modulus, rigid structure). State x = [i, omega, P_L, theta', theta]:

    driver:      u = K_e sat(omega_cmd, +-omega_max)              (no-load speed = command)
    armature:    L_a i' = u - R_a i - K_e omega                    [paper eq. 4]
    motor-pump:  J_m omega' = K_t i - B_m omega - D_p P_L - T_fm   [paper eq. 5]
    continuity:  (V_t / (4 beta_e)) P_L' = D_p omega - D_m theta' - C_t P_L  [paper eqs. 1-2]
    rudder:      J theta'' = D_m P_L - B theta' - T_f              [paper eq. 3]

T_f (rudder shaft) and T_fm (motor-pump shaft) are friction torques from outside. The
fastest modes (pressure mode about 930 rad/s, lightly damped; electromechanical about
630 rad/s) are far from stiff at the 50 us RK4 sub-step used in ``advance`` (|lambda| dt
below 0.05); the stiff bristle dynamics live in the friction FMUs.
"""

from __future__ import annotations

import math

import numpy as np

from ..kernel import ContinuousKernel, Parameter, Port

STATE = ("i", "omega", "P_L", "theta_dot", "theta")


class DDVCSteeringGear(ContinuousKernel):
    """DDVC plant: omega_cmd and friction torques in; angle, speeds and load pressure out."""

    name = "DDVCSteeringGear"
    description = ("DDVC rotary-vane steering gear: servo motor and driver (declared speed "
                   "limit), fixed-displacement pump, compressible leaking closed circuit, "
                   "rotary vane and rudder inertia; RK4 with 50 us sub-steps")
    internal_step = 5e-5
    max_step = 1e-2
    default_step = 1e-4
    default_stop = 1.0
    parameters = (
        Parameter("K_t", 0.6, "N.m/A", "Motor torque constant [choice]", "K_t", min=1e-9,
                  max=1e6),
        Parameter("K_e", 0.6, "V.s/rad", "Motor back-emf constant [choice]", "K_e", min=1e-9,
                  max=1e6),
        Parameter("R_a", 1.0, "Ohm", "Armature resistance [choice]", "R_a", min=1e-9, max=1e6),
        Parameter("L_a", 3e-3, "H", "Armature inductance [choice]", "L_a", min=1e-12, max=1e3),
        Parameter("J_m", 3e-4, "kg.m2", "Motor-pump inertia [choice]", "J_m", min=1e-12,
                  max=1e6),
        Parameter("B_m", 1e-3, "N.m.s/rad", "Motor-pump viscous coefficient [choice]", "B_m",
                  min=0.0, max=1e6),
        Parameter("D_p", 0.8e-6, "m3/rad", "Pump displacement [choice]", "D_p", min=1e-15,
                  max=1.0),
        Parameter("D_m", 1.35e-4, "m3/rad", "Rotary vane displacement [choice]", "D_m",
                  min=1e-15, max=1.0),
        Parameter("V_t", 3e-4, "m3", "Total volume of the closed circuit [choice]", "V_t",
                  min=1e-12, max=1e3),
        Parameter("beta_e", 7e8, "Pa", "Effective bulk modulus [choice]", "beta_e", min=1.0,
                  max=1e12),
        Parameter("C_t", 2e-12, "m3/(s.Pa)", "Total leakage coefficient [choice]", "C_t",
                  min=0.0, max=1.0),
        Parameter("J", 0.2, "kg.m2", "Rudder and vane inertia [choice]", "J", min=1e-12,
                  max=1e9),
        Parameter("B", 5.0, "N.m.s/rad", "Rudder viscous coefficient [choice]", "B", min=0.0,
                  max=1e9),
        Parameter("omega_max", 314.0, "rad/s",
                  "Servo motor speed limit: |omega_cmd| saturates here (declared saturation)",
                  "omega_max", min=1e-9, max=1e6),
        Parameter("theta0", 0.0, "rad", "Initial rudder angle", "theta(0)", min=-10.0,
                  max=10.0),
    )
    inputs = (
        Port("omega_cmd", "rad/s", "Servo motor speed command", symbol="omega_cmd"),
        Port("T_f", "N.m", "Friction torque on the rudder shaft", symbol="T_f"),
        Port("T_fm", "N.m", "Friction torque on the motor-pump shaft", symbol="T_fm"),
    )
    outputs = (
        Port("theta", "rad", "Rudder angle", symbol="theta"),
        Port("theta_dot", "rad/s", "Rudder angular speed", symbol="theta'"),
        Port("P_L", "Pa", "Load pressure (chamber pressure difference)", symbol="P_L"),
        Port("omega", "rad/s", "Motor (pump) speed", symbol="omega"),
        Port("i", "A", "Armature current", symbol="i"),
    )

    def reset(self) -> None:
        self.state = {"x": [0.0, 0.0, 0.0, 0.0, self.p["theta0"]], "c": [0.0] * 5}

    def omega_drive(self) -> float:
        """The command after the declared speed limit."""
        w = self.p["omega_max"]
        return min(max(self.u["omega_cmd"], -w), w)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        p, u = self.p, self.u
        i, w, P, th_d = x[0], x[1], x[2], x[3]
        v = p["K_e"] * self.omega_drive()
        kh = 4.0 * p["beta_e"] / p["V_t"]
        return [
            (v - p["R_a"] * i - p["K_e"] * w) / p["L_a"],
            (p["K_t"] * i - p["B_m"] * w - p["D_p"] * P - u["T_fm"]) / p["J_m"],
            kh * (p["D_p"] * w - p["D_m"] * th_d - p["C_t"] * P),
            (p["D_m"] * P - p["B"] * th_d - u["T_f"]) / p["J"],
            th_d,
        ]

    def compute_outputs(self, t: float) -> None:
        for name, value in zip(STATE, self.continuous_state()):
            self.y[name] = value


def linearisation(p: dict[str, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of the unsaturated plant from omega_cmd to theta, friction inputs at zero."""
    kh = 4.0 * p["beta_e"] / p["V_t"]
    A = np.array([
        [-p["R_a"] / p["L_a"], -p["K_e"] / p["L_a"], 0.0, 0.0, 0.0],
        [p["K_t"] / p["J_m"], -p["B_m"] / p["J_m"], -p["D_p"] / p["J_m"], 0.0, 0.0],
        [0.0, kh * p["D_p"], -kh * p["C_t"], -kh * p["D_m"], 0.0],
        [0.0, 0.0, p["D_m"] / p["J"], -p["B"] / p["J"], 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0],
    ])
    B = np.array([[p["K_e"] / p["L_a"]], [0.0], [0.0], [0.0], [0.0]])
    C = np.array([[0.0, 0.0, 0.0, 0.0, 1.0]])
    return A, B, C


def hydraulic_frequency(p: dict[str, float]) -> float:
    """Undamped oil-spring frequency sqrt(4 beta_e D_m^2 / (V_t J)) [rad/s] [std: Merritt]."""
    return math.sqrt(4.0 * p["beta_e"] * p["D_m"] ** 2 / (p["V_t"] * p["J"]))


def pressure_mode(p: dict[str, float]) -> tuple[float, float]:
    """(damped frequency [rad/s], damping ratio) of the linearisation's pressure mode.

    The pressure mode is the complex pair whose natural frequency is nearest the oil-spring
    frequency (the other pair is the electromechanical mode of the motor and its driver).
    """
    A, _, _ = linearisation(p)
    lam = [v for v in np.linalg.eigvals(A) if v.imag > 0]
    wh = hydraulic_frequency(p)
    best = min(lam, key=lambda v: abs(abs(v) - wh))
    return float(best.imag), float(-best.real / abs(best))


def natural(lam: complex) -> tuple[float, float]:
    """(natural frequency, damping ratio) of an eigenvalue."""
    wn = abs(lam)
    return wn, (-lam.real / wn if wn > 0 else math.nan)
