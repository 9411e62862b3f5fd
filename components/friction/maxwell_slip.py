"""Maxwell-slip friction: N elasto-slide elements in parallel (Lampaert, Al-Bender & Swevers
2003; the rate-independent limit of the GMS model of Al-Bender, Lampaert & Swevers 2005).

Element i is a spring k_i whose end block slides at the force W_i: F_i = k_i (x - b_i) while
|F_i| < W_i (the block b_i sticks), and the block slides with the contact once |F_i| = W_i.
The friction is F = sum of F_i over the N active elements. Along a monotone path from the
committed point x_c each element is exactly

    F_i(x) = clamp(F_i(x_c) + k_i (x - x_c), -W_i, W_i),

so the force is exact for any step (no integration, stiffness any). From the unloaded start
x0 the virgin curve is piecewise linear, F(x) = sum_i min(k_i |x - x0|, W_i) sign(x - x0),
with kinks where element i breaks loose (|x - x0| = W_i / k_i); after a reversal the
elements reload from their own forces, which gives hysteresis with nonlocal memory.

N is a fixed Integer parameter, 1..N_MAX [choice]: FMI 2.0 fixes an FMU's variables (and
this project's state shape) when it is built, so the FMU carries N_MAX element slots
(parameters k_i, W_i) and the first N are active; N_MAX = 10 covers the usual fits and is the
size the benchmark bounds.
"""

from __future__ import annotations

from typing import Any

from ..kernel import MECHANICAL_DOMAINS, Contract, Kernel, Parameter, Port

N_MAX = 10


def element_parameters(stem: str, defaults: list[float], unit: str, description: str,
                       symbol: str, lo: float, hi: float) -> tuple[Parameter, ...]:
    """One parameter ``<stem>_<i>`` per element slot i = 1..N_MAX."""
    return tuple(Parameter(f"{stem}_{i}", defaults[i - 1], unit,
                           f"{description} of element {i}", f"{symbol}_{i}", min=lo, max=hi)
                 for i in range(1, N_MAX + 1))


def element_count() -> Parameter:
    """The structural parameter N: the number of active element slots."""
    return Parameter("N", float(N_MAX), "1", f"Number of active elements (1..{N_MAX})", "N",
                     min=1, max=N_MAX, kind="integer")


def slots(p: dict[str, float], stem: str) -> list[float]:
    """The values of the active slots of ``stem`` (the first N)."""
    return [p[f"{stem}_{i}"] for i in range(1, int(p["N"]) + 1)]


class ElementKernel(Kernel):
    """A kernel of N element slots: the active slots' parameters are read once per
    parameter set (at ``reset`` and ``set_state``, where an FMU's parameters can change),
    not at every call."""

    def elements_changed(self) -> None:
        """Re-read the active slots from ``self.p``."""
        raise NotImplementedError

    def set_state(self, saved: dict[str, Any]) -> None:
        super().set_state(saved)
        self.elements_changed()


class MaxwellSlip(ElementKernel):
    """Maxwell-slip friction on the shared friction contract (inputs x, v, F_applied; F)."""

    name = "MaxwellSlip"
    description = (
        "Maxwell-slip friction: N spring-block elements (k_i, W_i) in parallel, exact "
        "piecewise-linear presliding with nonlocal memory, rate independent"
    )
    domains = MECHANICAL_DOMAINS
    max_step = 1.0
    time_behaviour = "path-dependent"
    reversal_input = "v"
    # |F_i| <= W_i; a Maxwell-slip element dissipates on every closed path (stored
    # F_i^2 / (2 k_i), the rest is slip work W_i |db_i|); odd about x0.
    contract = Contract("friction",
                        force_bound=" + ".join(f"W_{i}" for i in range(1, N_MAX + 1)),
                        passive_hold=(("F_applied", 0.0),), odd=True)
    default_stop = 1.0
    parameters = (
        element_count(),
        *element_parameters("k", [1e4] * N_MAX, "{stiffness}", "Stiffness", "k", 0.0, 1e15),
        *element_parameters("W", [0.01 * (2 * i - 1) for i in range(1, N_MAX + 1)],
                            "{force}", "Slip force", "W", 0.0, 1e12),
        Parameter("x0", 0.0, "{position}", "Position at which the contact is unloaded (F = 0)",
                  "x_0", min=-1e12, max=1e12),
    )
    inputs = (
        Port("x", "{position}", "Relative position of the contact", symbol="x"),
        Port("v", "{velocity}", "Relative velocity (unused: the model is rate-independent)",
             symbol="x'"),
        Port("F_applied", "{force}", "Other forces on the body (unused)", symbol="F_a"),
    )
    outputs = (
        Port("F", "{force}", "Friction force, the sum of the element forces", symbol="F",
             depends_on=("x",)),
    )

    def reset(self) -> None:
        self.state = {"x_c": self.p["x0"], "F": [0.0] * N_MAX}
        self.elements_changed()

    def elements_changed(self) -> None:
        self.k, self.W = slots(self.p, "k"), slots(self.p, "W")
        self.memo: tuple[float, list[float]] | None = None  # (x, elements(x))

    def elements(self, x: float) -> list[float]:
        """The active element forces at ``x`` reached monotonically from the committed point
        (the last one remembered: a step commits where its inputs were evaluated)."""
        if self.memo is not None and self.memo[0] == x:
            return self.memo[1]
        dx = x - self.state["x_c"]
        forces = self.state["F"]
        if dx == 0.0:
            out = forces[:len(self.k)]
        else:
            out = [min(max(F + k * dx, -W), W) for F, k, W in zip(forces, self.k, self.W)]
        self.memo = (x, out)
        return out

    def compute_outputs(self, t: float) -> None:
        self.y["F"] = sum(self.elements(self.u["x"]))

    def commit(self, x: float) -> None:
        """Move the committed point of the path to ``x``."""
        forces = self.elements(x)
        self.state["F"][:len(forces)] = forces
        self.state["x_c"] = x
        self.memo = None

    def advance(self, t: float, h: float) -> None:
        self.commit(self.u["x"])

    def commit_path(self) -> None:
        self.commit(self.u["x"])
