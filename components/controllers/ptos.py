"""Proximate time-optimal servomechanism (PTOS; Franklin, Powell & Workman; Lou et al. eqs. 1-3).

With the plant gain a = k_t k_v [m/(s^2 A)] and e = r - y_hat:

    i_PTOS = k2 (f(e) - v_hat),
    f(e) = (k1 / k2) e                                  for |e| <= y_l,
    f(e) = sign(e) (sqrt(2 alpha a I_m |e|) - I_m / k2) otherwise,
    y_l = I_m / k1,   k2 = sqrt(2 k1 / (alpha a))        (f and f' continuous at y_l).

Far from the target f is the braking curve of a deceleration alpha a I_m, so the amplifier
saturates (the seek); near it the law is the linear PD i = k1 e - k2 v_hat (the track
following). The output is the unsaturated command: the amplifier is the one saturation.
A digital controller: outputs are sampled at each communication point and held.
"""

from __future__ import annotations

import math

from ..kernel import Kernel, Parameter, Port

# Plant gain of the hard-disk VCM, a = k_t k_v [Lou et al. Table 1].
PLANT_GAIN = 0.1134 * 3.852e4


def ptos_f(e: float, k1: float, k2: float, alpha: float, a: float, I_m: float) -> float:
    """The PTOS velocity profile f(e) [m/s] (linear inside y_l, braking curve outside)."""
    y_l = I_m / k1
    if abs(e) <= y_l:
        return k1 / k2 * e
    return math.copysign(math.sqrt(2.0 * alpha * a * I_m * abs(e)) - I_m / k2, e)


class PTOS(Kernel):
    """PTOS position controller on the controller contract (r, y, r_dot, y_dot -> u, e)."""

    name = "PTOS"
    description = (
        "Proximate time-optimal servomechanism, u = k2 (f(r - y) - y_dot), k2 and y_l "
        "derived from k1, alpha, a, I_m; unsaturated current command"
    )
    max_step = 1.0
    default_step = 1e-5
    default_stop = 0.1
    time_behaviour = "sampled"
    parameters = (
        Parameter("k1", 2.59e3, "A/m", "Position gain of the linear region", "k_1",
                  min=1e-12, max=1e15),
        Parameter("alpha", 0.7, "1", "Deceleration factor of the braking curve, in (0, 1]",
                  "alpha", min=1e-6, max=1.0),
        Parameter("I_m", 0.55, "A", "Amplifier saturation the braking curve is designed for",
                  "I_m", min=1e-12, max=1e6),
        Parameter("a", PLANT_GAIN, "m/(s2.A)", "Plant gain k_t k_v", "a", min=1e-12, max=1e15),
    )
    inputs = (
        Port("r", "m", "Reference position", symbol="y*"),
        Port("y", "m", "Position (estimate or measurement)", symbol="y_hat"),
        Port("r_dot", "m/s", "Reference derivative (unused: a regulator of set-points)",
             symbol="y*'"),
        Port("y_dot", "m/s", "Velocity (estimate or measurement)", symbol="v_hat"),
    )
    outputs = (
        Port("u", "A", "Unsaturated current command k2 (f(e) - y_dot)", symbol="i_PTOS",
             depends_on=("r", "y", "y_dot")),
        Port("e", "m", "Control error r - y", symbol="y_e", depends_on=("r", "y")),
    )

    def reset(self) -> None:
        self.state = {}

    @property
    def k2(self) -> float:
        """Velocity gain k2 = sqrt(2 k1 / (alpha a)) [A s/m]."""
        return math.sqrt(2.0 * self.p["k1"] / (self.p["alpha"] * self.p["a"]))

    @property
    def y_l(self) -> float:
        """Half-width of the linear region, y_l = I_m / k1 [m]."""
        return self.p["I_m"] / self.p["k1"]

    def compute_outputs(self, t: float) -> None:
        p = self.p
        e = self.u["r"] - self.u["y"]
        k2 = self.k2
        self.y["u"] = k2 * (ptos_f(e, p["k1"], k2, p["alpha"], p["a"], p["I_m"])
                            - self.u["y_dot"])
        self.y["e"] = e

    def advance(self, t: float, h: float) -> None:
        pass
