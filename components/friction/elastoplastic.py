"""Elasto-plastic friction (Dupont, Hayward, Armstrong & Altpeter 2002, "Single state
elastoplastic friction models", IEEE TAC 47(5)).

LuGre's bristle equation with an elastic range in which the contact does not creep:

    z' = v (1 - a(z, v) z / z_ss(v)),   z_ss = sgn(v) g(v) / sigma0,
    F  = sigma0 z + sigma1 z' + sigma2 v,   g(v) = Fc + (Fs - Fc) exp(-(v / vs)^2).

With zeta = sgn(v) z (the deflection in the direction of motion), z_max = g(v) / sigma0 and
the breakaway deflection z_ba = beta min(Fc, Fs) / sigma0 (0 <= beta < 1, so that
0 <= z_ba < z_max at every v [choice: a fraction, not a length, so no parameter pair can be
inconsistent]), a = 0 for zeta <= z_ba (elastic: z' = v, also whenever z opposes v),
a = 1 for zeta >= z_max (LuGre), and in between the smooth ramp
a = (1 + sin(pi (zeta - (z_max + z_ba) / 2) / (z_max - z_ba))) / 2.
Below z_ba a small oscillating force only deflects the contact elastically and returns:
no drift, unlike LuGre.

Integration over a step with v held, in the distance xi = |v| h: elastic part exact
(zeta grows by xi up to z_ba); above z_max exact (zeta relaxes to z_max as
exp(-xi / z_max), the stiff LuGre part: stable at any step); in the ramp
d zeta / d xi = f(zeta) = 1 - a zeta / z_max, with f decreasing to 0 at z_max, by
exponential-Euler sub-steps zeta += f phi1(f' d) d, phi1(y) = (e^y - 1) / y, each of length
d = RAMP_RESOLUTION (z_max - z_ba) / f: every sub-step moves zeta by about
RAMP_RESOLUTION of the ramp, so one breakaway costs at most ~1 / RAMP_RESOLUTION sub-steps
whatever the step and the stiffness, and the sub-steps lengthen without bound as zeta
approaches z_max (where the linearisation is exact). The scheme is second order in
RAMP_RESOLUTION (tests/test_friction_models.py measures it against a fine solution).
Passive where sigma1 |v| <= 4 min(Fc, Fs) (as LuGre: F v - d/dt sigma0 z^2 / 2 =
a g |v| q^2 + sigma1 v^2 (1 - a q) + sigma2 v^2, q = zeta / z_max).
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Contract, Parameter, Port
from .deflection import DeflectionKernel
from .lugre import stribeck

RAMP_RESOLUTION = 0.005  # fraction of the ramp z_ba..z_max one sub-step moves zeta [choice]


def phi1(y: float) -> float:
    """(e^y - 1) / y, 1 at y = 0."""
    return math.expm1(y) / y if y != 0.0 else 1.0


class ElastoPlastic(DeflectionKernel):
    """Elasto-plastic friction on the shared friction contract (inputs x, v, F_applied; F)."""

    name = "ElastoPlastic"
    description = (
        "Elasto-plastic friction (Dupont et al. 2002): LuGre with an elastic presliding range "
        "|z| <= z_ba free of drift, z' = v (1 - a(z, v) z / z_ss(v))"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "continuous"
    resolution = RAMP_RESOLUTION
    contract = Contract(
        "friction",
        force_bound="max(sigma0 * abs(z0), Fc, Fs) * (1 + sigma1 * abs(v) / min(Fc, Fs)) "
                    "+ (sigma1 + sigma2) * abs(v)",
        passive_speed="4 * min(Fc, Fs) / sigma1", passive_hold=(("F_applied", 0.0),),
        odd=True)
    default_stop = 0.1
    parameters = (
        Parameter("sigma0", 1e5, "{stiffness}", "Contact stiffness", "sigma_0",
                  min=1e-12, max=1e15),
        Parameter("sigma1", 300.0, "{damping}", "Micro-damping", "sigma_1", min=0.0, max=1e12),
        Parameter("sigma2", 0.0, "{damping}", "Viscous friction coefficient", "sigma_2",
                  min=0.0, max=1e12),
        Parameter("Fc", 1.0, "{force}", "Coulomb friction level", "F_c", min=1e-15, max=1e12),
        Parameter("Fs", 1.2, "{force}", "Static friction level", "F_s", min=1e-15, max=1e12),
        Parameter("vs", 1e-2, "{velocity}", "Stribeck velocity", "v_s", min=1e-15, max=1e12),
        Parameter("beta", 0.5, "1",
                  "Breakaway deflection z_ba as a fraction of min(Fc, Fs) / sigma0", "beta",
                  min=0.0, max=0.99),
        Parameter("z0", 0.0, "{position}", "Initial deflection", "z(0)", min=-1e3, max=1e3),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is driven by v)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}", "Other forces on the body (unused)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force sigma0 z + sigma1 z' + sigma2 v", symbol="F",
             depends_on=("v",)),
        Port("z", "{position}", "Deflection", symbol="z"),
    )

    def limits(self, v: float) -> tuple[float, float]:
        """(z_ba, z_max(v))."""
        p = self.p
        return (p["beta"] * min(p["Fc"], p["Fs"]) / p["sigma0"],
                stribeck(v, p["Fc"], p["Fs"], p["vs"]) / p["sigma0"])

    def ramp(self, zeta: float, z_ba: float, z_max: float) -> tuple[float, float]:
        """(a, da/dzeta) at the deflection ``zeta`` in the direction of motion."""
        if zeta <= z_ba:
            return 0.0, 0.0
        if zeta >= z_max:
            return 1.0, 0.0
        width = z_max - z_ba
        phase = math.pi * (zeta - 0.5 * (z_max + z_ba)) / width
        return 0.5 * (1.0 + math.sin(phase)), 0.5 * math.pi * math.cos(phase) / width

    def z_dot(self, z: float, v: float) -> float:
        if v == 0.0:
            return 0.0
        s = math.copysign(1.0, v)
        z_ba, z_max = self.limits(v)
        a = self.ramp(s * z, z_ba, z_max)[0]
        return v * (1.0 - a * s * z / z_max)

    def force(self, z: float, v: float) -> float:
        p = self.p
        return p["sigma0"] * z + p["sigma1"] * self.z_dot(z, v) + p["sigma2"] * v

    def compute_outputs(self, t: float) -> None:
        z = self.state["z"]
        self.y["F"] = self.force(z, self.u["v"])
        self.y["z"] = z

    def travel(self, zeta: float, xi: float, v: float) -> float:
        """zeta after the distance ``xi`` at the held velocity ``v``."""
        z_ba, z_max = self.limits(v)
        if zeta < z_ba:  # elastic
            if xi <= z_ba - zeta:
                return zeta + xi
            xi -= z_ba - zeta
            zeta = z_ba
        if zeta >= z_max:  # exact relaxation to the steady deflection
            return z_max + (zeta - z_max) * math.exp(-xi / z_max)
        width = z_max - z_ba
        while xi > 0.0 and zeta < z_max:
            a, da = self.ramp(zeta, z_ba, z_max)
            f = 1.0 - a * zeta / z_max
            if f <= 0.0:
                break
            df = -(da * zeta + a) / z_max
            d = min(xi, self.resolution * width / f)
            zeta = min(zeta + f * d * phi1(df * d), z_max)
            xi -= d
        return zeta

    def advance(self, t: float, h: float) -> None:
        v = self.u["v"]
        if h <= 0.0 or v == 0.0:
            return
        s = math.copysign(1.0, v)
        self.state["z"] = s * self.travel(s * self.state["z"], abs(v) * h, v)
