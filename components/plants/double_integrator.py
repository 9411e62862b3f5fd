"""A body on one axis whose acceleration is constant while its inputs are held.

x' = v, v' = a(u) with the inputs u held over a step (zero-order hold), so ``advance`` is exact
for any step: x += v h + a h^2 / 2, v += a h, accumulated with compensated sums so increments
below one ulp are not lost. Subclasses give ``acceleration()`` and name the position output
and the two initial-state parameters.
"""

from __future__ import annotations

from typing import ClassVar

from ..kernel import Kernel, neumaier_add


class DoubleIntegrator(Kernel):
    """Base of the rigid body and the voice-coil motor: exact motion for held inputs."""

    position: ClassVar[str] = "x"  # name of the position output
    initial: ClassVar[tuple[str, str]] = ("x0", "v0")  # initial position, velocity parameters
    time_behaviour = "continuous"

    def acceleration(self) -> float:
        """The acceleration for the current (held) inputs."""
        raise NotImplementedError

    def reset(self) -> None:
        x0, v0 = self.initial
        self.state = {"x": self.p[x0], "xc": 0.0, "v": self.p[v0], "vc": 0.0}

    def compute_outputs(self, t: float) -> None:
        s = self.state
        self.y[self.position] = s["x"] + s["xc"]
        self.y["v"] = s["v"] + s["vc"]
        self.y["a"] = self.acceleration()

    def advance(self, t: float, h: float) -> None:
        s = self.state
        a = self.acceleration()
        v = s["v"] + s["vc"]
        s["x"], s["xc"] = neumaier_add(s["x"], s["xc"], v * h + 0.5 * a * h * h)
        s["v"], s["vc"] = neumaier_add(s["v"], s["vc"], a * h)

    def continuous_state(self) -> list[float]:
        s = self.state
        return [s["x"] + s["xc"], s["v"] + s["vc"]]

    def set_continuous_state(self, x: list[float]) -> None:
        self.state.update(x=float(x[0]), xc=0.0, v=float(x[1]), vc=0.0)

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return [x[1], self.acceleration()]
