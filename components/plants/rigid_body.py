"""Rigid body on one axis: m x'' = u - F (unit mass of Ruderman eq. 1; a shaft J v' = u - T_f).

With the inputs held over a step (zero-order hold) the motion has constant acceleration, so
``advance`` is exact for any step: x += v h + a h^2 / 2, v += a h. Position and velocity are
accumulated with compensated sums so increments below one ulp are not lost.
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port, neumaier_add


class RigidBody(Kernel):
    """Inertia driven by an actuation force u against a friction force F."""

    name = "RigidBody"
    description = "Rigid body on one axis, m x'' = u - F, integrated exactly for held inputs"
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    default_stop = 1.0
    parameters = (
        Parameter("m", 1.0, "{inertia}", "Mass (or moment of inertia)", "m", min=1e-12, max=1e12),
        Parameter("x0", 0.0, "{position}", "Initial position", "x(0)", min=-1e12, max=1e12),
        Parameter("v0", 0.0, "{velocity}", "Initial velocity", "x'(0)", min=-1e12, max=1e12),
    )
    inputs = (
        Port("u", "{force}", "Actuation force (torque)", symbol="u"),
        Port("F", "{force}", "Friction force (torque) acting against the motion", symbol="F"),
    )
    outputs = (
        Port("x", "{position}", "Position (angle)", symbol="x"),
        Port("v", "{velocity}", "Velocity", symbol="x'"),
        Port("a", "{acceleration}", "Acceleration (u - F) / m", symbol="x''",
             depends_on=("u", "F")),
    )

    def reset(self) -> None:
        self.state = {"x": self.p["x0"], "xc": 0.0, "v": self.p["v0"], "vc": 0.0}

    def acceleration(self) -> float:
        return (self.u["u"] - self.u["F"]) / self.p["m"]

    def compute_outputs(self, t: float) -> None:
        s = self.state
        self.y["x"] = s["x"] + s["xc"]
        self.y["v"] = s["v"] + s["vc"]
        self.y["a"] = self.acceleration()

    def advance(self, t: float, h: float) -> None:
        s = self.state
        a = self.acceleration()
        v = s["v"] + s["vc"]
        s["x"], s["xc"] = neumaier_add(s["x"], s["xc"], v * h + 0.5 * a * h * h)
        s["v"], s["vc"] = neumaier_add(s["v"], s["vc"], a * h)

    def continuous_state(self) -> list[float]:
        s = self.state
        return [s["x"] + s["xc"], s["v"] + s["vc"]]

    def set_continuous_state(self, x: list[float]) -> None:
        self.state.update(x=float(x[0]), xc=0.0, v=float(x[1]), vc=0.0)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return [x[1], self.acceleration()]
