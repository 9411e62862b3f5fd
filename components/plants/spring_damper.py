"""Linear spring-damper to ground: F = k (x - x_s) + d v, acting against the motion.

A smooth, memoryless element with direct feedthrough from x and v. On a rigid body (its F
input) it makes the damped oscillator m x'' + d x' + k (x - x_s) = 0, whose closed-form
solution is what the master's coupling algorithms are tested against.
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port


class SpringDamper(Kernel):
    """F = k (x - x_s) + d v."""

    name = "SpringDamper"
    description = "Linear spring-damper to ground, F = k (x - x_s) + d v"
    domains = MECHANICAL_DOMAINS
    max_step = 1e6
    time_behaviour = "algebraic"
    parameters = (
        Parameter("k", 1.0, "{stiffness}", "Stiffness", "k", min=0.0, max=1e12),
        Parameter("d", 0.0, "{damping}", "Viscous damping", "d", min=0.0, max=1e12),
        Parameter("x_s", 0.0, "{position}", "Spring rest position", "x_s", min=-1e12,
                  max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Position", symbol="x"),
        Port("v", "{velocity}", "Velocity", symbol="x'"),
    )
    outputs = (
        Port("F", "{force}", "Spring-damper force k (x - x_s) + d v", symbol="F",
             depends_on=("x", "v")),
    )

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        p = self.p
        self.y["F"] = p["k"] * (self.u["x"] - p["x_s"]) + p["d"] * self.u["v"]

    def advance(self, t: float, h: float) -> None:
        pass
