"""Static affine gain y = K u + y0, with direct feedthrough.

A generic signal block (dimensionless). Two of them fed back onto each other form an
algebraic loop with a known fixed point: with A: y_A = a (u_A + u0) and B: y_B = -b u_B,
connected y_B -> u_A and y_A -> u_B, y_A = a (u0 - b y_A), so y_A = a u0 / (1 + a b); plain
fixed-point iteration converges only for |a b| < 1.
"""

from __future__ import annotations

from ..kernel import Kernel, Parameter, Port


class Gain(Kernel):
    """y = K u + y0."""

    name = "Gain"
    description = "Static affine gain y = K u + y0 (dimensionless, direct feedthrough)"
    max_step = 1e6
    time_behaviour = "algebraic"
    parameters = (
        Parameter("K", 1.0, "1", "Gain", "K", min=-1e12, max=1e12),
        Parameter("y0", 0.0, "1", "Output offset", "y_0", min=-1e12, max=1e12),
    )
    inputs = (Port("u", "1", "Input", symbol="u"),)
    outputs = (Port("y", "1", "Output K u + y0", symbol="y", depends_on=("u",)),)

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        self.y["y"] = self.p["K"] * self.u["u"] + self.p["y0"]

    def advance(self, t: float, h: float) -> None:
        pass
