"""Robust bang-bang friction compensator (Lou et al. §3, eqs. 7-13; after Southward et al.).

Composite error eps = beta0 e - beta1 v_hat [eq. 8], e = r - y_hat. Active band [eq. 13]:
e+ = e_s+ + delta, e- = e_s- - delta, e_s+- the steady-state errors of the uncompensated
PTOS [eq. 11]. Output [spec's reading of Fig. 5 and remark 1, a choice]:

    i_c = k1 (e+ - eps)   for 0 < eps <= e+,
    i_c = k1 (e- - eps)   for e- <= eps < 0,
    i_c = 0               otherwise (and at eps = 0),

so inside the band the PTOS's proportional action plus i_c is +-k1 e+-, above static friction
for any delta > 0, with an infinite gain at eps = 0 and no jump at the band's edges. A digital
controller: outputs are sampled at each communication point and held.
"""

from __future__ import annotations

from ..kernel import Kernel, Parameter, Port

# Defaults: the hard-disk values of docs/scenarios/hdd_ptos.md (k1, e_s = Fs / (k_t k1),
# beta1 = 1 / omega_n with omega_n = sqrt(k_t k_v k1)).
_K1, _FS, _KT, _KV = 2.59e3, 7.25e-4, 0.1134, 3.852e4
_E_S = _FS / (_KT * _K1)
_BETA1 = 1.0 / (_KT * _KV * _K1) ** 0.5


class BangBangCompensator(Kernel):
    """Friction compensator i_c(eps) on the controller inputs (r, y, y_dot -> u, eps)."""

    name = "BangBangCompensator"
    description = (
        "Robust bang-bang friction compensator: composite error eps = beta0 (r - y) - "
        "beta1 y_dot, i_c = k1 (e+- - eps) inside the band [e-, e+], 0 outside"
    )
    max_step = 1.0
    default_step = 1e-5
    default_stop = 0.1
    time_behaviour = "sampled"
    parameters = (
        Parameter("k1", _K1, "A/m", "Position gain of the PTOS linear region", "k_1",
                  min=0.0, max=1e15),
        Parameter("beta0", 1.0, "1", "Weight of the position error in eps", "beta_0",
                  min=1e-12, max=1e12),
        Parameter("beta1", _BETA1, "s", "Weight of the velocity in eps", "beta_1",
                  min=0.0, max=1e12),
        Parameter("e_s_plus", _E_S, "m", "Positive steady-state error of the PTOS loop",
                  "e_s+", min=0.0, max=1e3),
        Parameter("e_s_minus", -_E_S, "m", "Negative steady-state error of the PTOS loop",
                  "e_s-", min=-1e3, max=0.0),
        Parameter("delta", 1e-6, "m", "Widening of the band beyond e_s+-", "delta",
                  min=0.0, max=1e3),
    )
    inputs = (
        Port("r", "m", "Reference position", symbol="y*"),
        Port("y", "m", "Position (estimate or measurement)", symbol="y_hat"),
        Port("y_dot", "m/s", "Velocity (estimate or measurement)", symbol="v_hat"),
    )
    outputs = (
        Port("u", "A", "Compensator current i_c, added before the amplifier", symbol="i_c",
             depends_on=("r", "y", "y_dot")),
        Port("eps", "m", "Composite error beta0 (r - y) - beta1 y_dot", symbol="epsilon",
             depends_on=("r", "y", "y_dot")),
    )

    def reset(self) -> None:
        self.state = {}

    def band(self) -> tuple[float, float]:
        """(e-, e+) = (e_s- - delta, e_s+ + delta) [eq. 13]."""
        p = self.p
        return p["e_s_minus"] - p["delta"], p["e_s_plus"] + p["delta"]

    def output(self, eps: float) -> float:
        """i_c(eps) of the band reading above."""
        e_minus, e_plus = self.band()
        k1 = self.p["k1"]
        if 0.0 < eps <= e_plus:
            return k1 * (e_plus - eps)
        if e_minus <= eps < 0.0:
            return k1 * (e_minus - eps)
        return 0.0

    def compute_outputs(self, t: float) -> None:
        p, u = self.p, self.u
        eps = p["beta0"] * (u["r"] - u["y"]) - p["beta1"] * u["y_dot"]
        self.y["eps"] = eps
        self.y["u"] = self.output(eps)

    def advance(self, t: float, h: float) -> None:
        pass
