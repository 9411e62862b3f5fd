"""Modified Tustin friction with Karnopp stiction, on the shared friction contract.

Slip curve [modified_tustin_pid_ekf eq. 4, exponential reconstructed in
``docs/scenarios/tustin_ekf.md``; generalised Tustin form, Armstrong-Hélouvry et al. 1994]:

    T_f(v) = (c0 + c1 |v| + c2 exp(-(|v| / c3)^c4)) sign(v)

Stiction [choice]: a Karnopp band |v| <= v_s around rest. Inside it the friction is the force
that holds the body, F_stick = F_applied + d_s v: it balances the applied force and, with
d_s = m / h (inertia over the communication step), the restoring term d_s v removes the
residual velocity within one step of the held-force plant (RigidBody.advance is exact for
held inputs), so a body at rest stays at v = 0 exactly and a body that enters the band stops
without chattering across zero. The hold is limited to the breakaway level
Fs = c0 + c2 = T_f(0+); beyond it the body breaks away with F = Fs sign(F_stick). F therefore
depends directly on v and F_applied (declared).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..kernel import MECHANICAL_DOMAINS, Contract, Kernel, Parameter, Port


def tustin_curve(v: float, c0: float, c1: float, c2: float, c3: float, c4: float) -> float:
    """Slip friction T_f(v) of the modified Tustin model (0 at v = 0)."""
    if v == 0.0:
        return 0.0
    s = abs(v)
    try:
        stribeck = math.exp(-((s / c3) ** c4))
    except OverflowError:  # (s / c3) ** c4 beyond the double range: the term is 0
        stribeck = 0.0
    return math.copysign(c0 + c1 * s + c2 * stribeck, v)


def stick_band_force(v: float, F_applied: float, slip: Callable[[float], float], band: float,
                     d_s: float, F_break: float) -> float:
    """Karnopp's stick band: outside |v| <= ``band`` the slip curve ``slip(v)``; inside it
    the force that holds the body, F_applied + d_s v, limited to the breakaway ``F_break``."""
    if abs(v) > band:
        return slip(v)
    stick = F_applied + d_s * v
    if abs(stick) <= F_break:
        return stick
    return math.copysign(F_break, stick)


class TustinFriction(Kernel):
    """Modified Tustin slip curve with a Karnopp stick band (inputs x, v, F_applied; output F)."""

    name = "TustinFriction"
    description = (
        "Modified Tustin friction (c0 + c1|v| + c2 exp(-(|v|/c3)^c4)) sign(v) with a Karnopp "
        "stick band that balances the applied force up to breakaway c0 + c2"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "algebraic"
    # slip: |F| <= c0 + c1 |v| + c2; stick: |F| <= Fs = c0 + c2. F v >= 0 on the slip curve
    # and, in the band, when F_applied v >= -d_s v^2: with F_applied = 0 (the region).
    contract = Contract("friction", force_bound="c0 + c2 + c1 * abs(v)",
                        passive_hold=(("F_applied", 0.0),), odd=True)
    default_stop = 1.0
    parameters = (
        Parameter("c0", 0.1, "{force}", "Coulomb friction level", "c_0", min=0.0, max=1e9),
        Parameter("c1", 0.5, "{damping}", "Viscous coefficient", "c_1", min=0.0, max=1e9),
        Parameter("c2", 0.1, "{force}", "Static excess over Coulomb (Stribeck amplitude)",
                  "c_2", min=0.0, max=1e9),
        Parameter("c3", 0.1, "{velocity}", "Stribeck velocity", "c_3", min=1e-12, max=1e9),
        Parameter("c4", 2.0, "1", "Stribeck exponent", "c_4", min=0.1, max=100.0),
        Parameter("v_s", 1e-3, "{velocity}",
                  "Half-width of the Karnopp stick band around v = 0 [choice]", "v_s",
                  min=0.0, max=1e9),
        Parameter("d_s", 100.0, "{damping}",
                  "Restoring damping inside the stick band; m / h removes the residual "
                  "velocity in one step (0.1 kg.m2 / 1 ms) [choice]", "d_s",
                  min=0.0, max=1e15),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is velocity-based)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}", "Other forces on the body (for the stick balance)",
             symbol="u"),
    )
    outputs = (
        Port("F", "{force}", "Friction force (torque), opposing the relative motion",
             symbol="T_f", depends_on=("v", "F_applied")),
    )

    def reset(self) -> None:
        self.state = {}

    def breakaway(self) -> float:
        """Fs = T_f(0+) = c0 + c2, the largest force the stick band holds."""
        return self.p["c0"] + self.p["c2"]

    def slip(self, v: float) -> float:
        """The slip curve T_f(v) with this instance's coefficients."""
        p = self.p
        return tustin_curve(v, p["c0"], p["c1"], p["c2"], p["c3"], p["c4"])

    def force(self, v: float, F_applied: float) -> float:
        """Friction force at velocity ``v`` under the other forces ``F_applied``."""
        return stick_band_force(v, F_applied, self.slip, self.p["v_s"], self.p["d_s"],
                                self.breakaway())

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = self.force(self.u["v"], self.u["F_applied"])

    def advance(self, t: float, h: float) -> None:
        pass
