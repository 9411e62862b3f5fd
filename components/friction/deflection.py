"""The friction kernels whose one continuous state is a deflection z (LuGre, Dahl,
elasto-plastic): the state's start and the monolithic reference's hooks, in one place."""

from __future__ import annotations

from ..kernel import Kernel


class DeflectionKernel(Kernel):
    """A friction kernel with the single state ``z`` (from parameter ``z0``) evolving as
    z' = ``z_dot(z, v)`` at the held velocity input ``v``."""

    def z_dot(self, z: float, v: float) -> float:
        """The deflection's rate at deflection ``z`` and velocity ``v``."""
        raise NotImplementedError

    def reset(self) -> None:
        self.state = {"z": self.p["z0"]}

    def continuous_state(self) -> list[float]:
        return [self.state["z"]]

    def set_continuous_state(self, x: list[float]) -> None:
        self.state["z"] = float(x[0])

    def derivatives(self, t: float, x: list[float]) -> list[float]:
        return [self.z_dot(x[0], self.u["v"])]
