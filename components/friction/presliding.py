"""Rate-independent presliding friction with infinite initial stiffness.

Ruderman, "Integral control action in precise positioning systems with friction", Sec. 3.3
(model of Ruderman & Iwasaki 2014; form reconstructed in ``docs/scenarios/presliding_pid.md``):

- shape  phi(w) = w (1 - ln w) for 0 < w < 1, phi(w) = 1 for w >= 1, phi(0) = 0, so that
  dF/dz = Fc S phi'(w) = -Fc S ln w -> inf at every onset and reversal (w -> 0);
- virgin curve from the unloaded start:  F = d Fc phi(S |x - x0|);
- branch after a reversal (x_r, F_r), Masing rule:  F = F_r + d 2 Fc phi(S |x - x_r| / 2);
- wiping-out memory: a branch that reaches the reversal point below the top of the stack closes
  that minor loop (both points are popped, motion continues on the outer branch); a branch
  from a reversal on the virgin curve meets it again at the mirror point 2 x0 - x_r; reaching
  +-Fc (gross sliding) clears the stack.

The force depends on the path of x only, never on the speed along it. Between two samples
the path is taken as monotone: a reversal is detected when x moves the other way and is
placed at the last sample. At standstill the force keeps its last value.
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Contract, Kernel, Parameter, Port


def phi(w: float) -> float:
    """Normalised presliding shape phi(w) = w (1 - ln w), saturated at 1 for w >= 1."""
    if w <= 0.0:
        return 0.0
    if w >= 1.0:
        return 1.0
    return w * (1.0 - math.log(w))


class PreslidingFriction(Kernel):
    """Presliding friction on the shared friction contract (inputs x, v, F_applied; output F)."""

    name = "PreslidingFriction"
    description = (
        "Rate-independent presliding friction F(x) with infinite initial stiffness, "
        "Masing branches and wiping-out memory (Ruderman & Iwasaki 2014)"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "path-dependent"
    # |F| <= Fc on every branch (wiping-out memory); a Masing hysteresis is passive for any
    # path of x; the branches are odd about the unloaded position x0.
    contract = Contract("friction", force_bound="Fc", passive_hold=(("F_applied", 0.0),),
                        odd=True)
    default_stop = 1.0
    reversal_input = "v"
    parameters = (
        Parameter("Fc", 1.0, "{force}", "Coulomb friction level", "F_c", min=0.0, max=1e9),
        Parameter("S", 1e3, "{per_position}",
                  "Scaling factor: higher S means a shorter presliding distance (1/S)", "S",
                  min=1e-6, max=1e12),
        Parameter("x0", 0.0, "{position}", "Position at which the contact is unloaded (F = 0)",
                  "x_0", min=-1e12, max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Relative position of the contact", symbol="x"),
        Port("v", "{velocity}", "Relative velocity (unused: the model is rate-independent)",
             symbol="x'"),
        Port("F_applied", "{force}",
             "Other forces on the body (unused: not a stiction model)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force, opposing the relative motion", symbol="F",
             depends_on=("x",)),
    )

    def reset(self) -> None:
        x0 = self.p["x0"]
        # x_last/F_last: the committed point of the path; d: branch direction;
        # virgin: the stack rests on the virgin curve (else on gross sliding at d Fc).
        self.state = {"x_last": x0, "F_last": 0.0, "d": 1, "virgin": True, "stack": []}

    def evaluate(self, x: float) -> tuple[float, int, list[float] | None, int, bool]:
        """Force at ``x`` reached monotonically from the committed point, without committing.

        Returns ``(F, d, pushed, depth, virgin)``: the new direction, the reversal point to
        push (or None), and how many stack entries (counting the pushed one) remain.
        """
        s = self.state
        stack = s["stack"]
        x_last, F_last, d, virgin = s["x_last"], s["F_last"], s["d"], s["virgin"]
        if x == x_last:
            return F_last, d, None, len(stack), virgin
        Fc, S, x0 = self.p["Fc"], self.p["S"], self.p["x0"]
        d_new = 1 if x > x_last else -1
        n = len(stack)
        pushed = None
        unloaded = n == 0 and virgin and F_last == 0.0
        if d_new != d and not unloaded:
            pushed = [x_last, F_last]
        m = n + (pushed is not None)

        def point(i: int) -> list[float]:
            return pushed if (pushed is not None and i == n) else stack[i]

        while True:
            if m == 0:
                if virgin:
                    w = S * abs(x - x0)
                    F = math.copysign(Fc * phi(w), x - x0)
                    if w >= 1.0:
                        virgin = False
                else:
                    F = d_new * Fc
                return F, d_new, pushed, m, virgin
            x_r, F_r = point(m - 1)
            if m >= 2:
                if d_new * (x - point(m - 2)[0]) >= 0.0:
                    m -= 2  # minor loop closed: continue on the outer branch
                    continue
            elif virgin and d_new * (x - (2.0 * x0 - x_r)) >= 0.0:
                m -= 1  # branch meets the virgin curve: continue on it
                continue
            w = S * abs(x - x_r) / 2.0
            if w >= 1.0:
                return d_new * Fc, d_new, pushed, 0, False  # gross sliding clears the memory
            return F_r + d_new * 2.0 * Fc * phi(w), d_new, pushed, m, virgin

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = self.evaluate(self.u["x"])[0]

    def commit(self, x: float) -> float:
        """Move the committed point of the path to ``x``; return the force there."""
        F, d, pushed, depth, virgin = self.evaluate(x)
        s = self.state
        if pushed is not None:
            s["stack"].append(pushed)
        del s["stack"][depth:]
        s.update(x_last=x, F_last=F, d=d, virgin=virgin)
        return F

    def advance(self, t: float, h: float) -> None:
        self.commit(self.u["x"])

    def commit_path(self) -> None:
        self.commit(self.u["x"])

