"""Two-degree-of-freedom PID controller with filtered derivative, anti-windup and limits.

    u = sat( Kp (b r - y) + Ki * integral(r - y) dt + D ),
    D = Kd (c r' - y')                                   if Tf = 0 (derivative inputs),
    D = Kd s / (Tf s + 1) (c r - y)                      if Tf > 0 (filtered derivative).

The setpoint weights b and c put P and D on the error (1) or on the measurement (0): b = c = 0
is the I-PD of Ruderman's loop, u = Ki int(x_ref - x) - Kp x - Kd x'. The integral always acts
on the error (an integral on the measurement alone would leave a steady-state error). Anti-windup
is conditional integration: while the output is held at a limit, the integrator stops
accumulating errors that push further into it. u_min/u_max are the declared saturation.

The controller samples its inputs at each communication point and holds u over the step; the
integral is the exact integral of the held error (forward rectangle) accumulated with a
compensated sum, and the derivative filter state is propagated exactly for the held input.
"""

from __future__ import annotations

import math
from typing import ClassVar

from ..kernel import Kernel, Parameter, Port, neumaier_add

# Signal pairs (measurement -> actuation) a PID FMU is built for.
PID_DOMAINS: dict[str, dict[str, str]] = {
    "translational": {
        "y": "m", "ydot": "m/s", "u": "N", "Kp": "N/m", "Ki": "N/(m.s)", "Kd": "N.s/m",
        "int": "m.s",
    },
    "rotational": {
        "y": "rad", "ydot": "rad/s", "u": "N.m", "Kp": "N.m/rad", "Ki": "N.m/(rad.s)",
        "Kd": "N.m.s/rad", "int": "rad.s",
    },
    # rudder-angle loop actuated by a servo-motor speed command: angle -> speed
    "angle_to_speed": {
        "y": "rad", "ydot": "rad/s", "u": "rad/s", "Kp": "1/s", "Ki": "1/s2", "Kd": "1",
        "int": "rad.s",
    },
    # velocity loop of a shaft: measured angular velocity -> torque
    "angular_velocity": {
        "y": "rad/s", "ydot": "rad/s2", "u": "N.m", "Kp": "N.m.s/rad", "Ki": "N.m/rad",
        "Kd": "N.m.s2/rad", "int": "rad",
    },
}


class PID(Kernel):
    """PID / I-PD on a measured signal y tracking r."""

    name = "PID"
    description = (
        "Two-degree-of-freedom PID: setpoint weights b (P) and c (D), filtered derivative, "
        "conditional-integration anti-windup, declared output limits"
    )
    domains = PID_DOMAINS
    max_step = 1.0
    default_stop = 1.0
    time_behaviour = "sampled"
    parameters: ClassVar[tuple[Parameter, ...]] = (
        Parameter("Kp", 1.0, "{Kp}", "Proportional gain", "K_p", min=0.0, max=1e15),
        Parameter("Ki", 0.0, "{Ki}", "Integral gain", "K_i", min=0.0, max=1e15),
        Parameter("Kd", 0.0, "{Kd}", "Derivative gain", "K_d", min=0.0, max=1e15),
        Parameter("b", 1.0, "1", "Setpoint weight of P: 1 on the error, 0 on the measurement",
                  "b", min=0.0, max=1.0),
        Parameter("c", 1.0, "1", "Setpoint weight of D: 1 on the error, 0 on the measurement",
                  "c", min=0.0, max=1.0),
        Parameter("Tf", 0.0, "s",
                  "Derivative filter time constant; 0 takes D from the inputs r_dot, y_dot",
                  "T_f", min=0.0, max=1e6),
        Parameter("u_min", -1e12, "{u}", "Lower output limit (declared saturation)", "u_min",
                  min=-1e300, max=1e300),
        Parameter("u_max", 1e12, "{u}", "Upper output limit (declared saturation)", "u_max",
                  min=-1e300, max=1e300),
        Parameter("I0", 0.0, "{int}", "Initial value of the error integral", "", min=-1e12,
                  max=1e12),
    )
    inputs = (
        Port("r", "{y}", "Reference", symbol="r"),
        Port("y", "{y}", "Measurement", symbol="y"),
        Port("r_dot", "{ydot}", "Reference derivative (used when Tf = 0)", symbol="r'"),
        Port("y_dot", "{ydot}", "Measured derivative (used when Tf = 0)", symbol="y'"),
    )
    outputs = (
        Port("u", "{u}", "Actuation after the output limits", symbol="u",
             depends_on=("r", "y", "r_dot", "y_dot")),
        Port("e", "{y}", "Control error r - y", symbol="e", depends_on=("r", "y")),
    )

    def reset(self) -> None:
        if self.p["u_min"] > self.p["u_max"]:
            raise ValueError(f"u_min = {self.p['u_min']!r} > u_max = {self.p['u_max']!r}")
        # z: error integral (compensated: z + zc); xf: derivative filter state.
        self.state = {"z": self.p["I0"], "zc": 0.0, "xf": None}

    def _derivative_signal(self) -> float:
        return self.p["c"] * self.u["r"] - self.u["y"]

    def unsaturated(self) -> float:
        p, u, s = self.p, self.u, self.state
        P = p["Kp"] * (p["b"] * u["r"] - u["y"])
        I = p["Ki"] * (s["z"] + s["zc"])
        if p["Tf"] == 0.0:
            D = p["Kd"] * (p["c"] * u["r_dot"] - u["y_dot"])
        else:
            xf = s["xf"] if s["xf"] is not None else self._derivative_signal()
            D = p["Kd"] / p["Tf"] * (self._derivative_signal() - xf)
        return P + I + D

    def compute_outputs(self, t: float) -> None:
        v = self.unsaturated()
        self.y["u"] = min(max(v, self.p["u_min"]), self.p["u_max"])
        self.y["e"] = self.u["r"] - self.u["y"]

    def advance(self, t: float, h: float) -> None:
        s = self.state
        e = self.u["r"] - self.u["y"]
        v = self.unsaturated()
        winding_up = (v > self.p["u_max"] and e > 0.0) or (v < self.p["u_min"] and e < 0.0)
        if not winding_up:
            s["z"], s["zc"] = neumaier_add(s["z"], s["zc"], e * h)
        if self.p["Tf"] > 0.0:
            ed = self._derivative_signal()
            xf = s["xf"] if s["xf"] is not None else ed
            s["xf"] = ed + (xf - ed) * math.exp(-h / self.p["Tf"])
