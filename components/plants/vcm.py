"""Voice-coil motor (VCM) actuator of a hard-disk head, linearised at the head (Lou et al. §2).

    y' = v,   v' = k_v (k_t i - F),

i the amplifier's output current, F the friction force at the head. With i and F held over a
step (zero-order hold) the acceleration is constant, so ``advance`` is exact for any step:
y += v h + a h^2 / 2, v += a h, accumulated with compensated sums.
"""

from __future__ import annotations

from ..kernel import Kernel, Parameter, Port, neumaier_add


class VCM(Kernel):
    """Double integrator driven by a coil current against a friction force."""

    name = "VCM"
    description = (
        "Voice-coil motor of a hard-disk actuator, y' = v, v' = k_v (k_t i - F), "
        "integrated exactly for held inputs"
    )
    max_step = 1.0
    default_step = 1e-5
    default_stop = 0.1
    parameters = (
        Parameter("k_t", 0.1134, "N/A", "Torque (force) constant", "k_t", min=1e-12, max=1e12),
        Parameter("k_v", 3.852e4, "1/kg", "Inertia equivalent gain (1 / moving mass)", "k_v",
                  min=1e-12, max=1e15),
        Parameter("y0", 0.0, "m", "Initial head position", "y(0)", min=-1e3, max=1e3),
        Parameter("v0", 0.0, "m/s", "Initial head velocity", "v(0)", min=-1e6, max=1e6),
    )
    inputs = (
        Port("i", "A", "Coil current (amplifier output)", symbol="i"),
        Port("F", "N", "Friction force at the head, opposing the motion", symbol="F"),
    )
    outputs = (
        Port("y", "m", "Head position", symbol="y"),
        Port("v", "m/s", "Head velocity", symbol="v"),
        Port("a", "m/s2", "Head acceleration k_v (k_t i - F)", symbol="y''",
             depends_on=("i", "F")),
    )

    def reset(self) -> None:
        self.state = {"y": self.p["y0"], "yc": 0.0, "v": self.p["v0"], "vc": 0.0}

    def acceleration(self) -> float:
        return self.p["k_v"] * (self.p["k_t"] * self.u["i"] - self.u["F"])

    def compute_outputs(self, t: float) -> None:
        s = self.state
        self.y["y"] = s["y"] + s["yc"]
        self.y["v"] = s["v"] + s["vc"]
        self.y["a"] = self.acceleration()

    def advance(self, t: float, h: float) -> None:
        s = self.state
        a = self.acceleration()
        v = s["v"] + s["vc"]
        s["y"], s["yc"] = neumaier_add(s["y"], s["yc"], v * h + 0.5 * a * h * h)
        s["v"], s["vc"] = neumaier_add(s["v"], s["vc"], a * h)

    def continuous_state(self) -> list[float]:
        s = self.state
        return [s["y"] + s["yc"], s["v"] + s["vc"]]

    def set_continuous_state(self, x: list[float]) -> None:
        self.state.update(y=float(x[0]), yc=0.0, v=float(x[1]), vc=0.0)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return [x[1], self.acceleration()]
