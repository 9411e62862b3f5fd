"""Generalized Maxwell-slip friction, GMS (Al-Bender, Lampaert & Swevers 2005, "The
generalized Maxwell-slip model: a novel model for friction simulation and compensation",
IEEE TAC 50(11)).

N elements in parallel, F = sum_i F_i + sigma2 v. Element i has stiffness k_i and a share
a_i of the Stribeck curve s(v) = Fc + (Fs - Fc) exp(-(|v| / vs)^delta); the shares are the
weights alpha_i normalised over the N active elements (so sum a_i = 1 and the sliding limit
is s(v) exactly, whatever the weights [choice]). Each element sticks or slips:

- stick: F_i' = k_i v, until s_v F_i reaches a_i s(v) (s_v = sgn v); then it slips;
- slip: the force is attracted to a_i s(v) s_v at the rate C (N/s):
  F_i' = C (a_i s_v - F_i / s(v)), limited to |F_i'| <= k_i |v| while |F_i| < a_i s(v)
  [choice: the block of a slipping element never moves against the motion, which keeps the
  model passive at any speed; the published law lets F_i grow faster than a stuck spring
  would after a speed drop]; the element slips until v changes sign, then it sticks.

For held v every phase is linear or exponential in time, so ``advance`` is exact at any step
(the stick-to-slip instant is computed, not stepped): stiff elements (k_i ~ 1e5 N/m) are
stable at 1 ms. At constant v all elements end in slip at a_i s(v): F = s(v) s_v + sigma2 v,
the Stribeck curve (the sliding limit); in presliding the elements reproduce the
Maxwell-slip hysteresis with nonlocal memory, and the attraction rate C gives the frictional
lag of the force behind a changing velocity.

The modes are a discrete memory; the monolithic reference integrates ``derivatives`` (a
stuck element at its limit counts as slipping) and commits the modes at every accepted solver
step (``accept_step``).
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Contract, Parameter, Port
from .maxwell_slip import N_MAX, ElementKernel, element_count, element_parameters, slots
from .tustin import tustin_curve

MODE_TOLERANCE = 1e-12  # relative: a stuck element this close to its limit slips (reference)


class GMS(ElementKernel):
    """Generalized Maxwell-slip friction on the shared friction contract."""

    name = "GMS"
    description = (
        "Generalized Maxwell-slip friction (Al-Bender et al. 2005): N stick/slip elements "
        "sharing the Stribeck curve, exact for held v"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "continuous"
    # |F_i| <= a_i max(Fc, Fs) (from F_i = 0), sum a_i = 1; each element is lossless in stick
    # and dissipative in slip (its block never moves against v): passive at any speed.
    contract = Contract("friction", force_bound="max(Fc, Fs) + sigma2 * abs(v)",
                        passive_hold=(("F_applied", 0.0),), odd=True)
    default_stop = 0.1
    parameters = (
        element_count(),
        *element_parameters("k", [1e4] * N_MAX, "{stiffness}", "Stiffness", "k", 0.0, 1e15),
        *element_parameters("alpha", [float(2 * i - 1) for i in range(1, N_MAX + 1)], "1",
                            "Weight (normalised over the active elements)", "alpha",
                            1e-12, 1e12),
        Parameter("Fc", 1.0, "{force}", "Coulomb friction level", "F_c", min=1e-15, max=1e12),
        Parameter("Fs", 1.2, "{force}", "Static friction level", "F_s", min=1e-15, max=1e12),
        Parameter("vs", 1e-2, "{velocity}", "Stribeck velocity", "v_s", min=1e-15, max=1e12),
        Parameter("delta", 2.0, "1", "Stribeck exponent", "delta", min=0.1, max=100.0),
        Parameter("C", 1e3, "{force}/s", "Attraction rate of a slipping element", "C",
                  min=1e-12, max=1e15),
        Parameter("sigma2", 0.1, "{damping}", "Viscous friction coefficient", "sigma_2",
                  min=0.0, max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Relative position (unused: the model is driven by v)",
             symbol="x"),
        Port("v", "{velocity}", "Relative velocity", symbol="v"),
        Port("F_applied", "{force}", "Other forces on the body (unused)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force sum F_i + sigma2 v", symbol="F",
             depends_on=("v",)),
    )

    def reset(self) -> None:
        # F: element forces; mode: 0 stuck, +-1 slipping in that direction
        self.state = {"F": [0.0] * N_MAX, "mode": [0] * N_MAX}
        self.elements_changed()

    def elements_changed(self) -> None:
        self.k = slots(self.p, "k")
        self.shares = self.weights()

    def stribeck(self, v: float) -> float:
        """s(v) > 0 (v != 0)."""
        p = self.p
        return abs(tustin_curve(v, p["Fc"], 0.0, p["Fs"] - p["Fc"], p["vs"], p["delta"]))

    def weights(self) -> list[float]:
        """a_i: the weights of the active elements normalised to sum 1."""
        w = slots(self.p, "alpha")
        total = sum(w)
        return [a / total for a in w]

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = sum(self.state["F"][:len(self.k)]) + self.p["sigma2"] * self.u["v"]

    def advance(self, t: float, h: float) -> None:
        v = self.u["v"]
        if h <= 0.0 or v == 0.0:
            return
        sv = math.copysign(1.0, v)
        speed, s, C = abs(v), self.stribeck(v), self.p["C"]
        forces, modes = self.state["F"], self.state["mode"]
        for i, (k, a) in enumerate(zip(self.k, self.shares)):
            limit, y, rest = a * s, sv * forces[i], h
            rate = k * speed  # of y while stuck
            if modes[i] != sv:  # stuck (or slipping the other way: a reversal sticks it)
                modes[i] = 0
                if y < limit:
                    if rate * rest <= limit - y:
                        forces[i] = sv * (y + rate * rest)
                        continue
                    rest -= (limit - y) / rate
                    y = limit
                modes[i] = int(sv)
            if y < limit:  # slipping below the limit: at most the stuck rate, then attracted
                y1 = limit - rate * s / C  # where C (limit - y) / s falls to the stuck rate
                if y < y1:
                    if rate * rest <= y1 - y:
                        forces[i] = sv * (y + rate * rest)
                        continue
                    rest -= (y1 - y) / rate
                    y = y1
            forces[i] = sv * (limit + (y - limit) * math.exp(-C * rest / s))

    def continuous_state(self) -> list[float]:
        return list(self.state["F"][:len(self.k)])

    def set_continuous_state(self, x: list[float]) -> None:
        self.state["F"][:len(x)] = [float(f) for f in x]

    def _slipping(self, i: int, y: float, limit: float, sv: float) -> bool:
        """Element i slips: committed to slip this way, or stuck but at its limit."""
        return self.state["mode"][i] == sv or y >= limit * (1.0 - MODE_TOLERANCE)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        v = self.u["v"]
        if v == 0.0:
            return [0.0] * len(x)
        sv = math.copysign(1.0, v)
        speed, s, C = abs(v), self.stribeck(v), self.p["C"]
        out = []
        for i, (F, k, a) in enumerate(zip(x, self.k, self.shares)):
            limit, y = a * s, sv * F
            if not self._slipping(i, y, limit, sv):
                out.append(k * v)
            elif y >= limit:
                out.append(sv * C * (limit - y) / s)
            else:
                out.append(sv * min(C * (limit - y) / s, k * speed))
        return out

    def accept_step(self) -> None:
        """Commit the modes at the reference's accepted point: a reversal sticks a slipping
        element, a stuck one at its limit slips."""
        v = self.u["v"]
        if v == 0.0:
            return
        sv = math.copysign(1.0, v)
        s, modes = self.stribeck(v), self.state["mode"]
        for i, (F, a) in enumerate(zip(self.state["F"], self.shares)):
            modes[i] = int(sv) if self._slipping(i, sv * F, a * s, sv) else 0
