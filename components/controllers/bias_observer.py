"""Luenberger observer of the VCM double integrator with a bias (disturbance) state.

The other reading of Lou et al.'s "a state observer is used" (§2): beside y and v the observer
estimates a constant acceleration bias d (friction seen as k_v F), the textbook disturbance
observer [std: Franklin, Powell & Workman, Digital Control of Dynamic Systems, §8.5]:

    y_hat' = v_hat + l1 (y - y_hat),  v_hat' = a i + d_hat + l2 (y - y_hat),
    d_hat' = l3 (y - y_hat),

with a triple real pole at -omega_o: l1 = 3 omega_o, l2 = 3 omega_o^2, l3 = omega_o^3. The
estimate d_hat is an output only; it is not fed forward to the current (the paper argues
against observer-based friction compensation, §3). At rest with a friction force held, the
bias state absorbs it: y_hat = y, v_hat = 0, d_hat = -a i, so the observer leaves no rest
bias (unlike ``StateObserver``).

Digital, as ``StateObserver``: exact zero-order-hold discretisation. In innovation coordinates
x = (y - y_hat, v_hat, d_hat) with y and i held, x' = M x + g a i with
M = [[-l1, -1, 0], [l2, 0, 1], [l3, 0, 0]], g = (0, 1, 0); N = M + omega_o I is nilpotent
(N^3 = 0), so exp(M h) = exp(-omega_o h) (I + N h + N^2 h^2 / 2) and the input integral is
sum_k N^k / k! int_0^h s^k exp(-omega_o s) ds, both in closed form.
"""

from __future__ import annotations

import math

from ..kernel import Kernel, Parameter, Port
from .state_observer import OMEGA_O, StateObserver

Matrix = list[list[float]]


def _mul(a: Matrix, b: Matrix) -> Matrix:
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def zoh_matrices(omega_o: float, h: float) -> tuple[Matrix, list[float]]:
    """(Phi, gamma): x(t + h) = Phi x(t) + gamma a i for the innovation state above."""
    w = omega_o
    l1, l2, l3 = 3.0 * w, 3.0 * w * w, w ** 3
    n1 = [[-l1 + w, -1.0, 0.0], [l2, w, 1.0], [l3, 0.0, w]]
    n2 = _mul(n1, n1)
    eye = [[float(i == j) for j in range(3)] for i in range(3)]
    wh = w * h
    e = math.exp(-wh)
    i0 = -math.expm1(-wh) / w  # int_0^h exp(-w s) ds
    i1 = (i0 - h * e) / w  # int_0^h s exp(-w s) ds
    i2 = (2.0 * i1 - h * h * e) / w  # int_0^h s^2 exp(-w s) ds
    phi = [[e * (eye[i][j] + n1[i][j] * h + n2[i][j] * h * h / 2.0) for j in range(3)]
           for i in range(3)]
    gamma = [eye[i][1] * i0 + n1[i][1] * i1 + n2[i][1] * i2 / 2.0 for i in range(3)]
    return phi, gamma


class BiasStateObserver(Kernel):
    """Position-only observer with a bias state: y and i in, y_hat, v_hat, d_hat out."""

    name = "BiasStateObserver"
    description = (
        "Luenberger observer of y'' = a i + d with a constant bias d, from the measured "
        "position; triple pole at -omega_o, exact zero-order-hold discretisation; the bias "
        "estimate is an output only"
    )
    max_step = 1.0
    default_step = 1e-5
    default_stop = 0.1
    time_behaviour = "sampled"
    # StateObserver's plant gain a, start y0 and ports, with a triple pole and the bias
    parameters = (
        StateObserver.parameters[0],
        Parameter("omega_o", OMEGA_O, "1/s", "Magnitude of the observer's triple real pole",
                  "omega_o", min=1e-9, max=1e12),
        StateObserver.parameters[2],
    )
    inputs = StateObserver.inputs
    outputs = StateObserver.outputs + (
        Port("d_hat", "m/s2", "Estimated acceleration bias (-k_v F at rest)", symbol="d_hat"),
    )

    def reset(self) -> None:
        self.state = {"y_hat": self.p["y0"], "v_hat": 0.0, "d_hat": 0.0}
        self._zoh: tuple[tuple[float, float], Matrix, list[float]] | None = None

    def compute_outputs(self, t: float) -> None:
        for k in ("y_hat", "v_hat", "d_hat"):
            self.y[k] = self.state[k]

    def advance(self, t: float, h: float) -> None:
        if h <= 0.0:
            return
        key = (self.p["omega_o"], h)
        if self._zoh is None or self._zoh[0] != key:  # the matrices once per pole and step
            self._zoh = (key, *zoh_matrices(*key))
        _, phi, gamma = self._zoh
        s = self.state
        y = self.u["y"]
        x = (y - s["y_hat"], s["v_hat"], s["d_hat"])
        b = self.p["a"] * self.u["i"]
        new = [sum(phi[i][j] * x[j] for j in range(3)) + gamma[i] * b for i in range(3)]
        s["y_hat"], s["v_hat"], s["d_hat"] = y - new[0], new[1], new[2]
