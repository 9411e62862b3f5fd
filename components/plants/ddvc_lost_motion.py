"""The DDVC steering gear with lost motion between motor and pump (liang2018: the coupling's
phase difference between the motor shaft and the pump, a cause of dead zone and flat tops).

``DDVCSteeringGear`` with its one motor-pump inertia split into two rotors, joined by a
coupling torque from outside (``LostMotionRotational``, ``cosim/topologies/ddvc.py``).
"""

from __future__ import annotations

from typing import cast

from ..kernel import ContinuousKernel, Parameter, Port
from .ddvc import STATE, DDVCSteeringGear

SPLIT_STATE = ("omega_p", "dphi")


class DDVCLostMotionGear(ContinuousKernel):
    """The DDVC plant with the motor and the pump as two rotors joined by a coupling from
    outside (``LostMotionRotational``): the coupling torque T_c in, the rotors' relative
    angle and speed out. State x = [i, omega, P_L, theta', theta, omega_p, dphi]:

        motor:  J_m omega' = K_t i - B_m omega - T_c - T_fm     (omega: the motor rotor)
        pump:   J_p omega_p' = T_c - D_p P_L
        continuity with the pump speed: (V_t / (4 beta_e)) P_L' = D_p omega_p - D_m theta'
                - C_t P_L;  dphi' = omega - omega_p.

    The motor-pump friction T_fm stays on the motor rotor (its bearings) [choice]."""

    name = "DDVCLostMotionGear"
    internal_step = DDVCSteeringGear.internal_step
    max_step = DDVCSteeringGear.max_step
    default_step = DDVCSteeringGear.default_step
    default_stop = DDVCSteeringGear.default_stop
    description = ("DDVC rotary-vane steering gear with the motor and the pump as two "
                   "rotors joined by an outside coupling torque (lost motion)")
    parameters = DDVCSteeringGear.parameters + (
        Parameter("J_p", 1.5e-4, "kg.m2", "Pump rotor inertia (J_m is then the motor "
                  "rotor's) [choice]", "J_p", min=1e-12, max=1e6),
    )
    inputs = DDVCSteeringGear.inputs + (
        Port("T_c", "N.m", "Coupling torque of the motor rotor on the pump rotor",
             symbol="T_c"),
    )
    outputs = DDVCSteeringGear.outputs + (
        Port("omega_p", "rad/s", "Pump rotor speed", symbol="omega_p"),
        Port("dphi", "rad", "Motor minus pump rotor angle", symbol="dphi"),
        Port("domega", "rad/s", "Motor minus pump rotor speed", symbol="dphi'"),
    )

    def omega_drive(self) -> float:
        """The command after the declared speed limit (the rigid plant's definition)."""
        return DDVCSteeringGear.omega_drive(cast(DDVCSteeringGear, self))

    def reset(self) -> None:
        self.state = {"x": [0.0, 0.0, 0.0, 0.0, self.p["theta0"], 0.0, 0.0], "c": [0.0] * 7}

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        p, u = self.p, self.u
        i, w, P, th_d, w_p = x[0], x[1], x[2], x[3], x[5]
        v = p["K_e"] * self.omega_drive()
        kh = 4.0 * p["beta_e"] / p["V_t"]
        return [
            (v - p["R_a"] * i - p["K_e"] * w) / p["L_a"],
            (p["K_t"] * i - p["B_m"] * w - u["T_c"] - u["T_fm"]) / p["J_m"],
            kh * (p["D_p"] * w_p - p["D_m"] * th_d - p["C_t"] * P),
            (p["D_m"] * P - p["B"] * th_d - u["T_f"]) / p["J"],
            th_d,
            (u["T_c"] - p["D_p"] * P) / p["J_p"],
            w - w_p,
        ]

    def compute_outputs(self, t: float) -> None:
        x = self.continuous_state()
        for name, value in zip(STATE + SPLIT_STATE, x):
            self.y[name] = value
        self.y["domega"] = x[1] - x[5]
