"""Rigid body on one axis: m x'' = u - F (unit mass of Ruderman eq. 1; a shaft J v' = u - T_f).

With the inputs held over a step the acceleration is constant, so the motion is exact for any
step (``DoubleIntegrator``).
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Contract, Parameter, Port
from .double_integrator import DoubleIntegrator


class RigidBody(DoubleIntegrator):
    """Inertia driven by an actuation force u against a friction force F."""

    name = "RigidBody"
    description = "Rigid body on one axis, m x'' = u - F, integrated exactly for held inputs"
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    default_stop = 1.0
    contract = Contract("plant", derivatives=(("x", "v"), ("v", "(u - F) / m")),
                        algebraic=(("a", "(u - F) / m"),))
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

    def acceleration(self) -> float:
        return (self.u["u"] - self.u["F"]) / self.p["m"]
