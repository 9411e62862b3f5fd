"""LuGre dynamic friction (Canudas de Wit, Olsson, Astrom & Lischinsky 1995; Lou et al. eq. 17).

    z' = v - sigma0 |v| z / g(v),   g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2),
    F  = sigma0 z + sigma1 z' + sigma2 v.

z is the mean bristle deflection. The bristle ODE is stiff (time constant g / (sigma0 |v|),
about 1 us at 5 m/s with the hard-disk values), but with v held over a step it is linear in z,
so ``advance`` integrates it exactly:

    z(h) = z_ss + (z0 - z_ss) exp(-sigma0 |v| h / g(v)),   z_ss = sign(v) g(v) / sigma0,

stable and exact for any step. z(h) is a convex combination of z0 and z_ss, so once
|z| <= Fs / sigma0 it stays there. The output F at a communication point is evaluated from the
state z there and the velocity input v there, with z' = v - sigma0 |v| z / g(v) at that point
(the same expression the monolithic reference integrates), so F is consistent with the state.
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Contract, Parameter, Port
from .deflection import DeflectionKernel


def stribeck(v: float, Fc: float, Fs: float, vs: float) -> float:
    """g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2): the Stribeck curve (steady-state level)."""
    return Fc + (Fs - Fc) * math.exp(-((v / vs) ** 2))


class LuGre(DeflectionKernel):
    """LuGre friction on the shared friction contract (inputs x, v, F_applied; output F)."""

    name = "LuGre"
    description = (
        "LuGre dynamic friction: bristle state z' = v - sigma0 |v| z / g(v), "
        "F = sigma0 z + sigma1 z' + sigma2 v, bristle ODE integrated exactly for held v"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0  # exact for held v at any step
    time_behaviour = "continuous"
    # |z| <= Z / sigma0 with Z = max(sigma0 |z0|, Fc, Fs) (z(h) is a convex combination of z
    # and z_ss, |z_ss| = g / sigma0 <= max(Fc, Fs) / sigma0), so |z'| <= |v| (1 + Z / min(Fc,
    # Fs)) and |F| <= Z + sigma1 |z'| + sigma2 |v|. Passive where sigma1 |v| <= 4 g(v), so for
    # |v| <= 4 min(Fc, Fs) / sigma1 (tests/test_fuzz_friction.py): then the work over a closed
    # path from z = 0 is at least sigma0 z_end^2 / 2 >= 0.
    contract = Contract(
        "friction",
        force_bound="max(sigma0 * abs(z0), Fc, Fs) * (1 + sigma1 * abs(v) / min(Fc, Fs)) "
                    "+ (sigma1 + sigma2) * abs(v)",
        passive_speed="4 * min(Fc, Fs) / sigma1", passive_hold=(("F_applied", 0.0),),
        odd=True)
    default_step = 1e-5
    default_stop = 0.1
    parameters = (
        Parameter("sigma0", 1e2, "{stiffness}", "Bristle stiffness", "sigma_0",
                  min=1e-12, max=1e15),
        Parameter("sigma1", 5e-4, "{damping}", "Bristle damping", "sigma_1", min=0.0, max=1e12),
        Parameter("sigma2", 1e-3, "{damping}", "Viscous friction coefficient", "sigma_2",
                  min=0.0, max=1e12),
        Parameter("Fc", 5e-4, "{force}", "Coulomb friction level", "F_c", min=1e-15, max=1e12),
        Parameter("Fs", 7.25e-4, "{force}", "Stiction (static friction) level", "F_s",
                  min=1e-15, max=1e12),
        Parameter("vs", 1e-4, "{velocity}", "Stribeck velocity", "v_s", min=1e-15, max=1e12),
        Parameter("z0", 0.0, "{position}", "Initial bristle deflection", "z(0)",
                  min=-1e12, max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is driven by v)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}",
             "Other forces on the body (unused: LuGre needs no stiction logic)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force sigma0 z + sigma1 z' + sigma2 v", symbol="F",
             depends_on=("v",)),
        Port("z", "{position}", "Mean bristle deflection", symbol="z"),
    )

    def g(self, v: float) -> float:
        p = self.p
        return stribeck(v, p["Fc"], p["Fs"], p["vs"])

    def z_dot(self, z: float, v: float) -> float:
        """z' = v - sigma0 |v| z / g(v)."""
        return v - self.p["sigma0"] * abs(v) * z / self.g(v)

    def force(self, z: float, v: float) -> float:
        p = self.p
        return p["sigma0"] * z + p["sigma1"] * self.z_dot(z, v) + p["sigma2"] * v

    def compute_outputs(self, t: float) -> None:
        z, v = self.state["z"], self.u["v"]
        self.y["F"] = self.force(z, v)
        self.y["z"] = z

    def advance(self, t: float, h: float) -> None:
        v = self.u["v"]
        if h <= 0.0 or v == 0.0:
            return  # z' = 0 at rest
        g = self.g(v)
        z_ss = math.copysign(g, v) / self.p["sigma0"]
        decay = math.exp(-self.p["sigma0"] * abs(v) * h / g)
        self.state["z"] = z_ss + (self.state["z"] - z_ss) * decay
