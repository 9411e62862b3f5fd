"""Reduced first-order model of the PID loop in presliding (Ruderman eqs. 11-12).

    eps(|x_ref - x|) x' + x = x_ref,     eps = (Kp + B / |x_ref - x|) / Ki,

i.e. x' = Ki e |e| / (Kp |e| + B) with e = x_ref - x: a state-varying inertia eps that grows
without bound as e -> 0, so x never reaches x_ref in finite time. From x(0) = 0, x_ref = 1 the
exact solution is B/e - Kp ln e = Ki t + B. Non-stiff (|df/dx| <= Ki / Kp), so classical RK4
with sub-steps of 1 ms integrates it.
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, ContinuousKernel, Parameter, Port


class FirstOrderPresliding(ContinuousKernel):
    """eps(|e|) x' + x = x_ref with eps = (Kp + B/|e|) / Ki."""

    name = "FirstOrderPresliding"
    description = "Reduced first-order model eps(|x_ref - x|) x' + x = x_ref (Ruderman eqs. 11-12)"
    domains = {"translational": MECHANICAL_DOMAINS["translational"]}
    internal_step = 1e-3
    max_step = 10.0
    default_stop = 200.0
    parameters = (
        Parameter("Kp", 2600.0, "N/m", "Proportional gain", "K_p", min=0.0, max=1e12),
        Parameter("Ki", 24000.0, "N/(m.s)", "Integral gain", "K_i", min=1e-12, max=1e12),
        Parameter("B", 1.0, "N", "Scaling factor of the presliding stiffness progress", "B",
                  min=0.0, max=1e12),
        Parameter("x0", 0.0, "m", "Initial position", "x(0)", min=-1e12, max=1e12),
    )
    inputs = (Port("x_ref", "m", "Reference position", symbol="x_r"),)
    outputs = (
        Port("x", "m", "Position", symbol="x"),
        Port("e", "m", "Positioning error x_ref - x", symbol="x_r - x", depends_on=("x_ref",)),
    )

    def reset(self) -> None:
        self.state = {"x": [self.p["x0"]], "c": [0.0]}

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        e = self.u["x_ref"] - x[0]
        den = self.p["Kp"] * abs(e) + self.p["B"]
        return [self.p["Ki"] * e * abs(e) / den if den > 0.0 else 0.0]

    def compute_outputs(self, t: float) -> None:
        x = self.state["x"][0] + self.state["c"][0]
        self.y["x"] = x
        self.y["e"] = self.u["x_ref"] - x
