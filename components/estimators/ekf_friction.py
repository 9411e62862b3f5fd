"""Extended Kalman filter estimating the friction of a rotating shaft [modified_tustin_pid_ekf
eqs. 7-17; matrices chosen in ``docs/scenarios/tustin_ekf.md``].

Discrete model at the filter's own sample time Ts, state X = [v, a] (the paper's x1, x3):

    v(k+1) = v(k) + Ts / J (u(k) - a(k) sign(v(k)))      (J v' = u - T_f, forward Euler)
    a(k+1) = a(k) + w(k),        w ~ N(0, Q_a)            (eq. 8, random walk; G = [0, 1]^T)
    z(k)   = v(k) + n(k),        n ~ N(0, R)              (eq. 10, velocity measurement)
    T_f(k) = a(k) sign(v(k))                              (eq. 7)

Jacobian A = [[1, -Ts/J sign(v)], [0, 1]] (sign' = 0 almost everywhere), C = [1, 0].
Eqs. 11-15: predict P- = A P A^T + G Q G^T (+ Q_v on v), X- = f(X, u); update
K = P- C^T (C P- C^T + R)^-1, X = X- + K (z - v-), P = (I - K C) P-. Estimate (eqs. 16-17):
T_f_hat = a_hat sign(v_hat).

At a sample instant the outputs are the posterior after the current measurement z (so they
depend on z directly, never on u: the compensated torque may feed u back without an algebraic
loop); ``advance`` commits that posterior and predicts with the held u for every Ts that the
step covers. Between sample instants (a communication step below Ts) the outputs are held.
State and covariance live in ``self.state`` (saved, restored and serialized with the FMU).
"""

from __future__ import annotations

import math

from ..kernel import MECHANICAL_DOMAINS, Kernel, Parameter, Port

SIGMA_W = 0.5 * 2.0 * math.pi * 0.1 * 1.0 * 1e-3  # c1 2 pi f A Ts [spec choice], N.m per step


# Mechanical units plus the squares the covariances need (a template "{force}2" would read
# N.m2 for a torque squared).
EKF_DOMAINS: dict[str, dict[str, str]] = {
    "rotational": {**MECHANICAL_DOMAINS["rotational"], "force2": "N2.m2",
                   "velocity2": "rad2/s2"},
    "translational": {**MECHANICAL_DOMAINS["translational"], "force2": "N2",
                      "velocity2": "m2/s2"},
}


def _sign(x: float) -> float:
    return 0.0 if x == 0.0 else math.copysign(1.0, x)


class EKFFriction(Kernel):
    """EKF on X = [v, a] with T_f = a sign(v); discrete at sample time Ts."""

    name = "EKFFriction"
    description = ("Extended Kalman filter of shaft velocity and friction level, X = [v, a], "
                   "T_f = a sign(v), random-walk a, discrete at sample time Ts")
    domains = EKF_DOMAINS
    max_step = 1.0
    time_behaviour = "sampled"
    parameters = (
        Parameter("J", 0.1, "{inertia}", "Moment of inertia in the filter model [paper]", "J",
                  min=1e-12, max=1e12),
        Parameter("Ts", 1e-3, "s", "Filter sample time [spec choice]", "T_s", min=1e-9,
                  max=1e3),
        Parameter("Q_a", SIGMA_W ** 2, "{force2}",
                  "Variance of the random walk of a per sample, (c1 2 pi f A Ts)^2 [spec choice]",
                  "Q", min=0.0, max=1e12),
        Parameter("Q_v", 0.0, "{velocity2}", "Process noise variance on v per sample [choice]",
                  "", min=0.0, max=1e12),
        Parameter("R", 1e-6, "{velocity2}", "Measurement noise variance, (1e-3)^2 [spec]", "R",
                  min=1e-300, max=1e12),
        Parameter("P0_v", 1e-2, "{velocity2}", "Initial variance of v [spec choice]", "P_0",
                  min=0.0, max=1e12),
        Parameter("P0_a", 1e-2, "{force2}", "Initial variance of a [spec choice]", "P_0",
                  min=0.0, max=1e12),
        Parameter("v0", 0.0, "{velocity}", "Initial estimate of v", "x1(0)", min=-1e12,
                  max=1e12),
        Parameter("a0", 0.0, "{force}", "Initial estimate of a [spec choice]", "x3(0)",
                  min=-1e12, max=1e12),
    )
    inputs = (
        Port("z", "{velocity}", "Measured velocity", symbol="z"),
        Port("u", "{force}", "Torque applied to the shaft (controller plus compensation)",
             symbol="u"),
    )
    outputs = (
        Port("v_hat", "{velocity}", "Estimated velocity", symbol="x1_hat",
             depends_on=("z",)),
        Port("a_hat", "{force}", "Estimated friction level", symbol="x3_hat",
             depends_on=("z",)),
        Port("T_f_hat", "{force}", "Estimated friction torque a_hat sign(v_hat)",
             symbol="T_f_hat", depends_on=("z",)),
        Port("P_aa", "{force2}", "Posterior variance of a", symbol="P_33",
             depends_on=("z",)),
    )

    def reset(self) -> None:
        p = self.p
        # xp, Pp: prior at the next sample (awaiting its measurement when ``fresh``);
        # xo, Po: the last posterior; tau: time since the last prediction instant.
        self.state = {
            "xp": [p["v0"], p["a0"]], "Pp": [p["P0_v"], 0.0, 0.0, p["P0_a"]],
            "xo": [p["v0"], p["a0"]], "Po": [p["P0_v"], 0.0, 0.0, p["P0_a"]],
            "fresh": True, "tau": 0.0,
        }

    def update(self, x: list[float], P: list[float], z: float) -> tuple[list[float], list[float]]:
        """Measurement update (eqs. 13-15) with C = [1, 0]."""
        S = P[0] + self.p["R"]
        k0, k1 = P[0] / S, P[2] / S
        innov = z - x[0]
        xn = [x[0] + k0 * innov, x[1] + k1 * innov]
        Pn = [(1.0 - k0) * P[0], (1.0 - k0) * P[1], P[2] - k1 * P[0], P[3] - k1 * P[1]]
        return xn, Pn

    def predict(self, x: list[float], P: list[float], u: float) -> tuple[list[float], list[float]]:
        """Time update over Ts (eqs. 11-12)."""
        p = self.p
        s = _sign(x[0])
        g = -p["Ts"] / p["J"] * s  # A = [[1, g], [0, 1]]
        xn = [x[0] + p["Ts"] / p["J"] * (u - x[1] * s), x[1]]
        P00 = P[0] + g * (P[2] + P[1]) + g * g * P[3] + p["Q_v"]
        P01 = P[1] + g * P[3]
        P10 = P[2] + g * P[3]
        P11 = P[3] + p["Q_a"]
        return xn, [P00, P01, P10, P11]

    def posterior(self) -> tuple[list[float], list[float]]:
        s = self.state
        if s["fresh"]:
            return self.update(s["xp"], s["Pp"], self.u["z"])
        return s["xo"], s["Po"]

    def compute_outputs(self, t: float) -> None:
        x, P = self.posterior()
        self.y["v_hat"], self.y["a_hat"] = x
        self.y["T_f_hat"] = x[1] * _sign(x[0])
        self.y["P_aa"] = P[3]

    def advance(self, t: float, h: float) -> None:
        s = self.state
        x, P = self.posterior()
        s["xo"], s["Po"], s["fresh"] = x, P, False
        Ts = self.p["Ts"]
        tau = s["tau"] + h
        while tau >= Ts * (1.0 - 1e-9):
            x, P = self.predict(x, P, self.u["u"])
            tau -= Ts
            s["fresh"] = True
        s["tau"] = 0.0 if abs(tau) <= 1e-9 * Ts else tau
        if s["fresh"]:
            s["xp"], s["Pp"] = x, P
