"""Dahl friction (Dahl 1968, "A solid friction model", Aerospace Corp. TOR-0158; the form of
Armstrong-Hélouvry, Dupont & Canudas de Wit 1994, Automatica 30(7)).

    dF/dx = sigma0 sgn(w) |w|^alpha,   w = 1 - sgn(v) F / Fc,   F = sigma0 z,

so z' = v sgn(w) |w|^alpha. The force depends on the path of x only (rate independent):
along a monotone path of length xi in the direction s = sgn(v), w obeys
dw/dxi = -(sigma0 / Fc) sgn(w) |w|^alpha, which has a closed form, so ``advance`` is exact for
a held v at any step (no stiffness limit, sigma0 = 1e5 N/m at 1 ms included):

    alpha = 1:  |w| = |w0| exp(-sigma0 xi / Fc);
    alpha != 1: |w|^(1 - alpha) = |w0|^(1 - alpha) - (1 - alpha) sigma0 xi / Fc
                (for alpha < 1, w reaches 0 in a finite distance and stays).

|w| only shrinks, so |F| <= max(sigma0 |z0|, Fc). With storage sigma0 z^2 / 2 the power
F v - V' = sigma0 z v (1 - sgn(w) |w|^alpha) >= 0 for every alpha > 0: passive at any speed.
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Contract, Parameter, Port
from .deflection import DeflectionKernel


def dahl_drop(w0: float, xi: float, alpha: float) -> float:
    """|w0| - |w| after the normalised distance ``xi`` = sigma0 distance / Fc (w0 != 0),
    computed without cancellation (expm1/log1p) so that deep presliding keeps its digits."""
    a = abs(w0)
    if alpha == 1.0:
        return -a * math.expm1(-xi)
    try:
        r = (1.0 - alpha) * xi * a ** (alpha - 1.0)
    except OverflowError:  # a^(alpha - 1) beyond the double range: r is +-inf
        r = math.copysign(math.inf, 1.0 - alpha)
    if r >= 1.0:  # alpha < 1: w reaches 0 within the distance
        return a
    if math.isinf(r):  # alpha > 1 and |w0| ~ inf: |w|^(1 - alpha) = (alpha - 1) xi
        base = (alpha - 1.0) * xi
        return a - base ** (1.0 / (1.0 - alpha)) if base > 0.0 else 0.0
    return -a * math.expm1(math.log1p(-r) / (1.0 - alpha))


class Dahl(DeflectionKernel):
    """Dahl friction on the shared friction contract (inputs x, v, F_applied; output F)."""

    name = "Dahl"
    description = (
        "Dahl friction dF/dx = sigma0 sgn(w) |w|^alpha, w = 1 - sgn(v) F / Fc, rate "
        "independent, integrated exactly for held v"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0  # exact for held v at any step
    time_behaviour = "continuous"
    contract = Contract("friction", force_bound="max(sigma0 * abs(z0), Fc)",
                        passive_hold=(("F_applied", 0.0),), odd=True)
    default_stop = 0.1
    parameters = (
        Parameter("sigma0", 1e5, "{stiffness}", "Rest stiffness dF/dx at F = 0", "sigma_0",
                  min=1e-12, max=1e15),
        Parameter("Fc", 1.0, "{force}", "Coulomb friction level", "F_c", min=1e-15, max=1e12),
        Parameter("alpha", 1.0, "1", "Shape exponent (1: exponential approach to Fc)",
                  "alpha", min=0.1, max=10.0),
        Parameter("z0", 0.0, "{position}", "Initial deflection F(0) / sigma0", "z(0)",
                  min=-1e3, max=1e3),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is driven by v)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}", "Other forces on the body (unused)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force sigma0 z", symbol="F"),
        Port("z", "{position}", "Deflection F / sigma0", symbol="z"),
    )

    def compute_outputs(self, t: float) -> None:
        z = self.state["z"]
        self.y["F"] = self.p["sigma0"] * z
        self.y["z"] = z

    def advance(self, t: float, h: float) -> None:
        v = self.u["v"]
        if h <= 0.0 or v == 0.0:
            return
        p = self.p
        s = math.copysign(1.0, v)
        u0 = p["sigma0"] * s * self.state["z"] / p["Fc"]  # F / Fc in the direction of motion
        w0 = 1.0 - u0
        if w0 == 0.0:
            return
        drop = dahl_drop(w0, p["sigma0"] * abs(v) * h / p["Fc"], p["alpha"])
        u = u0 + math.copysign(drop, w0)  # |w| shrinks toward 0: u moves toward 1
        self.state["z"] = s * u * p["Fc"] / p["sigma0"]

    def z_dot(self, z: float, v: float) -> float:
        """z' = v sgn(w) |w|^alpha."""
        if v == 0.0:
            return 0.0
        p = self.p
        w = 1.0 - math.copysign(1.0, v) * p["sigma0"] * z / p["Fc"]
        return v * math.copysign(abs(w) ** p["alpha"], w)
