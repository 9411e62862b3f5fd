"""Lost-motion (backlash) coupling: a dead band with contact stiffness and damping.

Two shafts joined with play (a jaw coupling, a key in a worn keyway): with the relative
angle x = phi_a - phi_b and speed v = phi_a' - phi_b', the coupling transmits nothing while
the play is open, |x| <= b (b half the total gap), and a spring-damper once a side is in
contact [std: the elasto-backlash element of Modelica.Mechanics.Rotational, in our words]:

    T = 0                                   |x| <= b
    T = max(0, k (x - b) + d v)             x > b
    T = min(0, k (x + b) + d v)             x < -b

T acts from shaft a on shaft b. The clipping keeps a contact from pulling (the damper cannot
make the sides stick as they separate), so the element only pushes, is passive (the spring
stores, the damper dissipates) and odd in (x, v). A shaft driven at a constant relative
speed v from one contact crosses the gap 2 b in 2 b / |v| before the other contact
transmits a torque.
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port


def lost_motion_torque(x: float, v: float, b: float, k: float, d: float) -> float:
    """The coupling torque for relative angle ``x`` and speed ``v`` (equations above)."""
    if x > b:
        return max(0.0, k * (x - b) + d * v)
    if x < -b:
        return min(0.0, k * (x + b) + d * v)
    return 0.0


class LostMotion(Kernel):
    """Dead band of total width ``gap`` with contact stiffness ``k`` and damping ``d``."""

    name = "LostMotion"
    description = ("Lost-motion (backlash) coupling: no torque inside the gap, a contact "
                   "spring-damper that only pushes outside it")
    domains = {"rotational": MECHANICAL_DOMAINS["rotational"]}
    max_step = 1e6
    time_behaviour = "algebraic"
    parameters = (
        Parameter("gap", 0.0, "{position}", "Total play 2 b between the contacts", "2 b",
                  min=0.0, max=1e3),
        Parameter("k", 1e3, "{stiffness}", "Contact stiffness", "k", min=0.0, max=1e12),
        Parameter("d", 0.0, "{damping}", "Contact damping", "d", min=0.0, max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Relative angle phi_a - phi_b", symbol="x"),
        Port("v", "{velocity}", "Relative speed phi_a' - phi_b'", symbol="x'"),
    )
    outputs = (
        Port("F", "{force}", "Torque of shaft a on shaft b", symbol="T",
             depends_on=("x", "v")),
    )

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        p = self.p
        self.y["F"] = lost_motion_torque(self.u["x"], self.u["v"], 0.5 * p["gap"], p["k"],
                                         p["d"])

    def advance(self, t: float, h: float) -> None:
        pass
