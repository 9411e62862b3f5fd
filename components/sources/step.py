"""Step source: r(t) = offset + height for t >= t_step, else offset."""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port


class Step(Kernel):
    """Reference step (Ruderman Fig. 4: a unity step at t = 0)."""

    name = "Step"
    description = "Step reference r(t) = offset + height * [t >= t_step]"
    domains = MECHANICAL_DOMAINS
    max_step = 1e6
    time_behaviour = "algebraic"
    parameters = (
        Parameter("height", 1.0, "{position}", "Step height", "", min=-1e12, max=1e12),
        Parameter("offset", 0.0, "{position}", "Value before the step", "", min=-1e12,
                  max=1e12),
        Parameter("t_step", 0.0, "s", "Time of the step", "", min=-1e12, max=1e12),
    )
    outputs = (Port("r", "{position}", "Reference signal", symbol="x_ref", discrete=True),)

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        p = self.p
        self.y["r"] = p["offset"] + (p["height"] if t >= p["t_step"] else 0.0)

    def advance(self, t: float, h: float) -> None:
        pass
