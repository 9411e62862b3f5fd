"""The foundation PID sampled at its own sample time Ts and held in between.

``PID`` (``pid.py``) samples at every communication point. Here it samples at t = k Ts only:
at a sample instant its output is computed from the inputs there and held until the next
one, and its state (error integral, derivative filter) advances over one Ts with the sampled
inputs held, so a communication step shorter than Ts leaves the controller untouched. The
error output e = r - y is not held (a monitor).

Built for a rudder-angle loop whose actuation is a servo-motor speed command (the PID's
domain ``angle_to_speed``: y in rad, u in rad/s).
"""

from __future__ import annotations

from typing import ClassVar

from ..kernel import Parameter
from .pid import PID

TOL = 1e-9  # relative tolerance on sample instants (fraction of Ts)


class SampledPID(PID):
    """PID / I-PD with sample-and-hold at its sample time Ts."""

    name = "SampledPID"
    description = (PID.description + "; sampled at its own sample time Ts, output held "
                   "between samples")
    default_step = 1e-4
    parameters: ClassVar[tuple[Parameter, ...]] = PID.parameters + (
        Parameter("Ts", 1e-3, "s", "Sample time [choice: 1 kHz]", "T_s", min=1e-9, max=1e3),
    )

    def reset(self) -> None:
        super().reset()
        self.state.update({"next": 0.0, "held": 0.0})

    def _at_sample(self) -> bool:
        return self.state["next"] <= TOL * self.p["Ts"]

    def compute_outputs(self, t: float) -> None:
        if self._at_sample():
            super().compute_outputs(t)
            self.state["held"] = self.y["u"]
        self.y["u"] = self.state["held"]
        self.y["e"] = self.u["r"] - self.u["y"]

    def advance(self, t: float, h: float) -> None:
        Ts, tol = self.p["Ts"], TOL * self.p["Ts"]
        nxt = self.state["next"]
        while nxt < h - tol:  # every sample instant in [t, t + h)
            if nxt > tol:  # inside the step: inputs held since the last communication point
                self.state["next"] = 0.0
                self.compute_outputs(t + nxt)
            super().advance(t + nxt, Ts)
            nxt += Ts
        nxt -= h
        self.state["next"] = 0.0 if abs(nxt) <= tol else nxt
