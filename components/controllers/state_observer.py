"""Full-order Luenberger state observer of the VCM double integrator (Lou et al. §2).

Only the head position y is measured; the observer reconstructs y and v from y and the
amplifier's output current i, ignoring friction [spec choice: no bias state]:

    y_hat' = v_hat + l1 (y - y_hat),   v_hat' = a i + l2 (y - y_hat),

with a = k_t k_v and a double real pole at -omega_o: l1 = 2 omega_o, l2 = omega_o^2. It runs as a
digital observer: the continuous design discretised exactly for inputs held over the step
(zero-order hold). In innovation coordinates (eta = y - y_hat, v_hat) with y held the system
matrix M = [[-l1, -1], [l2, 0]] has (M + omega_o I)^2 = 0, so
exp(M h) = exp(-omega_o h) (I + (M + omega_o I) h) in closed form. At rest with a friction
force F balanced by the current, the estimate is biased: y - y_hat = a i / l2,
v_hat = l1 a i / l2.
"""

from __future__ import annotations

import math

from ..kernel import Kernel, Parameter, Port
from .ptos import PLANT_GAIN

# Default observer pole: 4x the PTOS linear-region bandwidth sqrt(a k1), k1 = 2590 A/m [spec].
OMEGA_O = 4.0 * math.sqrt(PLANT_GAIN * 2.59e3)


class StateObserver(Kernel):
    """Position-only Luenberger observer, y and i in, y_hat and v_hat out."""

    name = "StateObserver"
    description = (
        "Full-order Luenberger observer of the double integrator y'' = a i from the measured "
        "position, double pole at -omega_o, exact zero-order-hold discretisation"
    )
    max_step = 1.0
    default_step = 1e-5
    default_stop = 0.1
    time_behaviour = "sampled"
    parameters = (
        Parameter("a", PLANT_GAIN, "m/(s2.A)", "Plant gain k_t k_v of the model", "a",
                  min=0.0, max=1e15),
        Parameter("omega_o", OMEGA_O, "1/s", "Magnitude of the observer's double real pole",
                  "omega_o", min=1e-9, max=1e12),
        Parameter("y0", 0.0, "m", "Initial position estimate (the estimate starts at rest)",
                  "y_hat(0)", min=-1e3, max=1e3),
    )
    inputs = (
        Port("y", "m", "Measured position", symbol="y"),
        Port("i", "A", "Amplifier output current", symbol="i"),
    )
    outputs = (
        Port("y_hat", "m", "Estimated position", symbol="y_hat"),
        Port("v_hat", "m/s", "Estimated velocity", symbol="v_hat"),
    )

    def reset(self) -> None:
        self.state = {"y_hat": self.p["y0"], "v_hat": 0.0}

    @property
    def gains(self) -> tuple[float, float]:
        """(l1, l2) = (2 omega_o, omega_o^2)."""
        w = self.p["omega_o"]
        return 2.0 * w, w * w

    def compute_outputs(self, t: float) -> None:
        self.y["y_hat"] = self.state["y_hat"]
        self.y["v_hat"] = self.state["v_hat"]

    def advance(self, t: float, h: float) -> None:
        if h <= 0.0:
            return
        s = self.state
        w = self.p["omega_o"]
        y = self.u["y"]
        b = self.p["a"] * self.u["i"]
        eta, vh = y - s["y_hat"], s["v_hat"]
        wh = w * h
        E = math.exp(-wh)
        phi0 = -math.expm1(-wh) / w  # int_0^h exp(-w s) ds
        phi1 = (-math.expm1(-wh) - wh * E) / (w * w)  # int_0^h s exp(-w s) ds
        eta1 = E * ((1.0 - wh) * eta - h * vh) - phi1 * b
        vh1 = E * (w * w * h * eta + (1.0 + wh) * vh) + (phi0 + w * phi1) * b
        s["y_hat"] = y - eta1
        s["v_hat"] = vh1
