"""Voice-coil motor (VCM) actuator of a hard-disk head, linearised at the head (Lou et al. §2).

    y' = v,   v' = k_v (k_t i - F),

i the amplifier's output current, F the friction force at the head. With i and F held over a
step the acceleration is constant, so the motion is exact for any step (``DoubleIntegrator``).
"""

from __future__ import annotations

from ..kernel import Parameter, Port
from .double_integrator import DoubleIntegrator


class VCM(DoubleIntegrator):
    """Double integrator driven by a coil current against a friction force."""

    name = "VCM"
    description = (
        "Voice-coil motor of a hard-disk actuator, y' = v, v' = k_v (k_t i - F), "
        "integrated exactly for held inputs"
    )
    position = "y"
    initial = ("y0", "v0")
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

    def acceleration(self) -> float:
        return self.p["k_v"] * (self.p["k_t"] * self.u["i"] - self.u["F"])
