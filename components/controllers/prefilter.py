"""Reference prefilter: critically damped third order 1 / (tau s + 1)^3 with r_f' and r_f''.

State x = [x1, x2, x3] of three equal first-order lags in series:
x1' = (r - x1) / tau, x2' = (x1 - x2) / tau, x3' = (x2 - x3) / tau; r_f = x3,
r_f' = (x2 - x3) / tau, r_f'' = ((x1 - x2) - (x2 - x3)) / tau^2. No output depends directly
on r, so the derivatives are exact for the filter and bounded for a step command.
"""

from __future__ import annotations

from ..kernel import ContinuousKernel, Parameter, Port


class ReferencePrefilter(ContinuousKernel):
    """Third-order critically damped prefilter of an angle command."""

    name = "ReferencePrefilter"
    description = ("Critically damped third-order reference prefilter 1/(tau s + 1)^3 with "
                   "its first and second derivatives; RK4 with sub-steps of tau / 50")
    max_step = 1.0
    default_step = 1e-4
    parameters = (
        Parameter("tau", 0.02, "s", "Time constant of each of the three lags [choice]", "tau",
                  min=1e-6, max=1e6),
        Parameter("r0", 0.0, "rad", "Initial (rest) value", "", min=-1e6, max=1e6),
    )
    inputs = (Port("r", "rad", "Raw command", symbol="theta_c"),)
    outputs = (
        Port("r_f", "rad", "Filtered command", symbol="theta_d"),
        Port("r_f_dot", "rad/s", "Its first derivative", symbol="theta_d'"),
        Port("r_f_ddot", "rad/s2", "Its second derivative", symbol="theta_d''"),
    )

    def reset(self) -> None:
        r0 = self.p["r0"]
        self.state = {"x": [r0, r0, r0], "c": [0.0, 0.0, 0.0]}

    @property
    def internal_step(self) -> float:  # type: ignore[override]
        return self.p["tau"] / 50.0

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        tau = self.p["tau"]
        return [(self.u["r"] - x[0]) / tau, (x[0] - x[1]) / tau, (x[1] - x[2]) / tau]

    def compute_outputs(self, t: float) -> None:
        x1, x2, x3 = self.continuous_state()
        tau = self.p["tau"]
        self.y["r_f"] = x3
        self.y["r_f_dot"] = (x2 - x3) / tau
        self.y["r_f_ddot"] = ((x1 - x2) - (x2 - x3)) / tau ** 2
