"""Coulomb + viscous + Stribeck static friction with Karnopp's stick band.

Slip curve (the generalised Stribeck map, Armstrong-Hélouvry, Dupont & Canudas de Wit 1994):

    F(v) = (Fc + (Fs - Fc) exp(-(|v| / vs)^delta)) sign(v) + sigma2 v

Stick band (Karnopp 1985, "Computer simulation of stick-slip friction in mechanical dynamic
systems"): for |v| <= DV the friction is the force that holds the body, F_applied + d_s v,
limited to the breakaway level Fs. With d_s = 0 it is Karnopp's original band (the body keeps
the small velocity it entered the band with); d_s = m / h removes that velocity within one
step of a held-force plant (as ``TustinFriction`` does). The map is the one of
``TustinFriction`` (c0 = Fc, c1 = sigma2, c2 = Fs - Fc, c3 = vs, c4 = delta) in the
parametrisation LuGre, GMS and the elasto-plastic model share, and Fs < Fc is allowed.
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Contract, Kernel, Parameter, Port
from .tustin import stick_band_force, tustin_curve


class KarnoppFriction(Kernel):
    """Stribeck static map with a Karnopp stick band (inputs x, v, F_applied; output F)."""

    name = "KarnoppFriction"
    description = (
        "Coulomb + viscous + Stribeck static friction (Fc + (Fs - Fc) exp(-(|v|/vs)^delta)) "
        "sign(v) + sigma2 v with a Karnopp stick band |v| <= DV holding up to Fs"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "algebraic"
    # slip: |F| <= max(Fc, Fs) + sigma2 |v|; stick: |F| <= Fs. F v >= 0 on the slip curve and,
    # in the band, when F_applied v >= -d_s v^2: with F_applied = 0 (the declared region).
    contract = Contract("friction", force_bound="max(Fc, Fs) + sigma2 * abs(v)",
                        passive_hold=(("F_applied", 0.0),), odd=True)
    default_stop = 1.0
    parameters = (
        Parameter("Fc", 1.0, "{force}", "Coulomb friction level", "F_c", min=0.0, max=1e12),
        Parameter("Fs", 1.2, "{force}", "Static (breakaway) friction level", "F_s",
                  min=0.0, max=1e12),
        Parameter("vs", 1e-2, "{velocity}", "Stribeck velocity", "v_s", min=1e-15, max=1e12),
        Parameter("delta", 2.0, "1", "Stribeck exponent", "delta", min=0.1, max=100.0),
        Parameter("sigma2", 0.0, "{damping}", "Viscous friction coefficient", "sigma_2",
                  min=0.0, max=1e12),
        Parameter("DV", 1e-4, "{velocity}", "Half-width of the Karnopp stick band", "DV",
                  min=0.0, max=1e12),
        Parameter("d_s", 0.0, "{damping}",
                  "Restoring damping inside the band (0: Karnopp's original; m / h removes "
                  "the residual velocity in one step)", "d_s", min=0.0, max=1e15),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is velocity-based)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}", "Other forces on the body (for the stick balance)",
             symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force, opposing the relative motion", symbol="F",
             depends_on=("v", "F_applied")),
    )

    def reset(self) -> None:
        self.state = {}

    def slip(self, v: float) -> float:
        """The slip curve F(v)."""
        p = self.p
        return tustin_curve(v, p["Fc"], p["sigma2"], p["Fs"] - p["Fc"], p["vs"], p["delta"])

    def force(self, v: float, F_applied: float) -> float:
        """Friction force at velocity ``v`` under the other forces ``F_applied``."""
        p = self.p
        return stick_band_force(v, F_applied, self.slip, p["DV"], p["d_s"], p["Fs"])

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = self.force(self.u["v"], self.u["F_applied"])

    def advance(self, t: float, h: float) -> None:
        pass
