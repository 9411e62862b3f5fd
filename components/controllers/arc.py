"""Adaptive robust control with LuGre dual-observer compensation [std: Xu & Yao 2008].

Rudder model for the design (J known): J theta'' = T - F - beta theta', with the LuGre
friction F = sigma0 z + sigma1 z' + sigma2 theta', z' = theta' - alpha z,
alpha = |theta'| / g(theta'), g the known bristle deflection curve (Xu & Yao's known g),
beta = sigma2 + B the total viscous coefficient [spec choice]. Unknown X = [sigma0, sigma1,
beta] within known bounds.

Xu & Yao's sign convention is kept here: e = theta - theta_d (not theta_d - theta).

    sliding surface   p = e' + k1 e
    regressor         phi = [z0_hat, theta' - alpha z1_hat, theta']
    model comp.       u_a = X_hat . phi + J (theta_d'' - k1 e')
    robust feedback   u_s1 = -k_s p
    robust term       u_s2 = -(h^2 / (4 eps)) p, h = sum_i (X_max,i - X_min,i) |phi_i| + d_max
                      (so p (u_s2 - phi . X_tilde - d) <= eps and p u_s2 <= 0: the two ARC
                      conditions)
    dual observer     z0_hat' = theta' - alpha z0_hat - gamma0 p
                      z1_hat' = theta' - alpha z1_hat + gamma1 alpha p
    adaptation        X_hat' = Proj(-Gamma phi p)   (discontinuous projection onto bounds)

These cancel the cross terms of V = J p^2 / 2 + X_tilde' Gamma^-1 X_tilde / 2
+ sigma0 z0_tilde^2 / (2 gamma0) + sigma1 z1_tilde^2 / (2 gamma1). The output T_d = u_a +
u_s1 + u_s2 is a rudder torque; the inner pressure loop [spec choice: invert the continuity
equation with the measured pressure] turns it into the motor speed command

    omega_cmd = (D_m theta_r' + C_t P_L + (V_t / (4 beta_e)) (k_P e_P + k_I int e_P)) / D_p,
    e_P = T_d / D_m - P_L,   theta_r' = theta_d' - k1 e   (theta' on the surface p = 0),

with P (k_I = 0 by default) on the pressure error [choice: measured, a pressure integral
makes the friction-free loop oscillate, since the velocity-source plant cannot hold a
pressure without moving the rudder] and the vane flow taken at the
surface's reference speed theta_r' rather than the measured theta' [choice: measured: the
measured-speed term, delayed by the 1 ms sampling and the motor lag, turned the
lightly damped oil-spring mode unstable even without friction]. omega_cmd is limited to
+-omega_max (declared saturation; the pressure integral stops while saturated).

Discrete at the sample time Ts: at each sample instant the outputs are computed from the
inputs there and held; the observer states advance exactly over Ts for the held inputs
(linear in z_hat), the estimates by one Euler step followed by clipping onto their bounds
(the discrete form of the discontinuous projection), |z_hat| clipped to z_max.
"""

from __future__ import annotations

import math

from ..kernel import Kernel, Parameter, Port, neumaier_add

TOL = 1e-9
X_NAMES = ("sigma0", "sigma1", "beta")


def _p(name: str, default: float, unit: str, text: str, symbol: str = "", lo: float = 0.0,
       hi: float = 1e15) -> Parameter:
    return Parameter(name, default, unit, text, symbol or name, min=lo, max=hi)


class AdaptiveRobustController(Kernel):
    """ARC of the rudder angle with LuGre dual observer, projection adaptation, pressure loop."""

    name = "AdaptiveRobustController"
    description = ("Adaptive robust control (Xu & Yao 2008): sliding surface, LuGre dual "
                   "observer, projection adaptation of sigma0, sigma1, beta, robust terms, "
                   "inner pressure loop to a motor speed command; sampled at Ts")
    max_step = 1.0
    default_step = 1e-4
    time_behaviour = "sampled"
    parameters = (
        _p("Ts", 1e-3, "s", "Sample time [choice: 1 kHz]", "T_s", 1e-9, 1e3),
        _p("J", 0.2, "kg.m2", "Rudder inertia (known) [choice]", "J", 1e-12),
        _p("k1", 15.0, "1/s", "Sliding surface gain p = e' + k1 e", "k_1"),
        _p("k_s", 3.0, "N.m.s/rad", "Robust feedback gain u_s1 = -k_s p", "k_s"),
        _p("eps", 400.0, "N.m.rad/s", "Robust term accuracy epsilon", "epsilon", 1e-12),
        _p("d_max", 0.0, "N.m", "Bound of the unstructured disturbance in h", "d_M"),
        _p("sigma0_0", 7e4, "N.m/rad", "Initial estimate of sigma0", "sigma0_hat(0)"),
        _p("sigma1_0", 198.0, "N.m.s/rad", "Initial estimate of sigma1", "sigma1_hat(0)"),
        _p("beta_0", 4.9, "N.m.s/rad", "Initial estimate of beta", "beta_hat(0)"),
        _p("sigma0_min", 5e4, "N.m/rad", "Lower bound of sigma0", "sigma0_min"),
        _p("sigma0_max", 1.5e5, "N.m/rad", "Upper bound of sigma0", "sigma0_max"),
        _p("sigma1_min", 141.0, "N.m.s/rad", "Lower bound of sigma1", "sigma1_min"),
        _p("sigma1_max", 424.0, "N.m.s/rad", "Upper bound of sigma1", "sigma1_max"),
        _p("beta_min", 3.5, "N.m.s/rad", "Lower bound of beta", "beta_min"),
        _p("beta_max", 10.5, "N.m.s/rad", "Upper bound of beta", "beta_max"),
        _p("Gamma_sigma0", 2.6e10, "N.m/rad3", "Adaptation rate of sigma0", "Gamma_1"),
        _p("Gamma_sigma1", 1.6e5, "N.m.s/rad3", "Adaptation rate of sigma1", "Gamma_2"),
        _p("Gamma_beta", 3.9e3, "N.m.s/rad3", "Adaptation rate of beta", "Gamma_3"),
        Parameter("adapt", 1, "1", "1: adapt X_hat; 0: hold it at the initial estimates", "",
                  min=0, max=1, kind="integer"),
        _p("gamma0", 0.1, "1", "Dual observer gain of z0_hat", "gamma_0"),
        _p("gamma1", 1e-3, "s", "Dual observer gain of z1_hat", "gamma_1"),
        _p("g_c", 2e-4, "rad", "Bristle deflection curve g: Coulomb level", "g_c", 1e-15),
        _p("g_s", 3e-4, "rad", "Bristle deflection curve g: static level", "g_s", 1e-15),
        _p("v_s", 0.01, "rad/s", "Bristle deflection curve g: Stribeck speed", "omega_s",
           1e-15),
        _p("z_max", 3e-4, "rad", "Bound of |z_hat| (projection)", "z_max", 1e-15),
        _p("k_P", 60.0, "1/s", "Pressure loop proportional gain", "k_P"),
        _p("k_I", 0.0, "1/s2", "Pressure loop integral gain", "k_I"),
        _p("D_p", 0.8e-6, "m3/rad", "Pump displacement (nominal)", "D_p", 1e-15),
        _p("D_m", 1.35e-4, "m3/rad", "Vane displacement (nominal)", "D_m", 1e-15),
        _p("C_t", 2e-12, "m3/(s.Pa)", "Leakage coefficient (nominal)", "C_t"),
        _p("V_t", 3e-4, "m3", "Circuit volume (nominal)", "V_t", 1e-15),
        _p("beta_e", 7e8, "Pa", "Bulk modulus (nominal)", "beta_e", 1.0),
        _p("omega_max", 314.0, "rad/s", "Output limit |omega_cmd| (declared saturation)",
           "omega_max", 1e-9),
    )
    inputs = (
        Port("theta", "rad", "Measured rudder angle", symbol="theta"),
        Port("theta_dot", "rad/s", "Measured rudder speed", symbol="theta'"),
        Port("P_L", "Pa", "Measured load pressure", symbol="P_L"),
        Port("theta_d", "rad", "Desired angle (prefiltered)", symbol="theta_d"),
        Port("theta_d_dot", "rad/s", "Its first derivative", symbol="theta_d'"),
        Port("theta_d_ddot", "rad/s2", "Its second derivative", symbol="theta_d''"),
    )
    _all = tuple(i.name for i in inputs)
    outputs = (
        Port("omega_cmd", "rad/s", "Motor speed command after the limit", symbol="omega_cmd",
             depends_on=_all),
        Port("T_d", "N.m", "Desired rudder torque u_a + u_s1 + u_s2", symbol="u",
             depends_on=_all),
        Port("p", "rad/s", "Sliding variable e' + k1 e (e = theta - theta_d)", symbol="p",
             depends_on=("theta", "theta_dot", "theta_d", "theta_d_dot")),
        Port("sigma0_hat", "N.m/rad", "Estimate of sigma0", symbol="sigma0_hat"),
        Port("sigma1_hat", "N.m.s/rad", "Estimate of sigma1", symbol="sigma1_hat"),
        Port("beta_hat", "N.m.s/rad", "Estimate of beta", symbol="beta_hat"),
        Port("z0_hat", "rad", "Observer state z0_hat", symbol="z0_hat"),
        Port("z1_hat", "rad", "Observer state z1_hat", symbol="z1_hat"),
        Port("F_hat", "N.m", "Friction estimate sigma0_hat z0_hat + sigma1_hat z1_hat' + "
             "beta_hat theta'", symbol="F_hat", depends_on=("theta_dot",)),
    )

    def reset(self) -> None:
        p = self.p
        if p["adapt"] not in (0.0, 1.0):
            raise ValueError(f"adapt = {p['adapt']!r} is neither 0 nor 1")
        for n in X_NAMES:
            if p[f"{n}_min"] > p[f"{n}_max"]:
                raise ValueError(f"{n}_min = {p[f'{n}_min']!r} > {n}_max = {p[f'{n}_max']!r}")
            if not p[f"{n}_min"] <= p[f"{n}_0"] <= p[f"{n}_max"]:
                raise ValueError(f"{n}_0 = {p[f'{n}_0']!r} outside its bounds")
        self.state = {"X": [p["sigma0_0"], p["sigma1_0"], p["beta_0"]], "z0": 0.0, "z1": 0.0,
                      "I": 0.0, "Ic": 0.0, "next": 0.0,
                      "held": {"omega_cmd": 0.0, "T_d": 0.0}}

    # --- the law ---------------------------------------------------------------------------
    def g(self, v: float) -> float:
        p = self.p
        return p["g_c"] + (p["g_s"] - p["g_c"]) * math.exp(-((v / p["v_s"]) ** 2))

    def alpha(self, v: float) -> float:
        return abs(v) / self.g(v)

    def law(self) -> dict[str, float]:
        """Everything the sample instant's inputs and the state give."""
        p, u, s = self.p, self.u, self.state
        th_d = u["theta_dot"]
        e = u["theta"] - u["theta_d"]
        e_dot = th_d - u["theta_d_dot"]
        sl = e_dot + p["k1"] * e
        a = self.alpha(th_d)
        phi = [s["z0"], th_d - a * s["z1"], th_d]
        X = s["X"]
        u_a = sum(x * f for x, f in zip(X, phi)) + p["J"] * (u["theta_d_ddot"] - p["k1"] * e_dot)
        h = sum((p[f"{n}_max"] - p[f"{n}_min"]) * abs(f) for n, f in zip(X_NAMES, phi))
        h += p["d_max"]
        u_s1 = -p["k_s"] * sl
        u_s2 = -(h * h / (4.0 * p["eps"])) * sl
        T_d = u_a + u_s1 + u_s2
        e_P = T_d / p["D_m"] - u["P_L"]
        ch = p["V_t"] / (4.0 * p["beta_e"])
        w = (p["D_m"] * (u["theta_d_dot"] - p["k1"] * e) + p["C_t"] * u["P_L"]
             + ch * (p["k_P"] * e_P + p["k_I"] * (s["I"] + s["Ic"]))) / p["D_p"]
        lim = p["omega_max"]
        return {"p": sl, "alpha": a, "phi0": phi[0], "phi1": phi[1], "phi2": phi[2],
                "T_d": T_d, "e_P": e_P, "omega_raw": w, "omega_cmd": min(max(w, -lim), lim),
                "F_hat": X[0] * s["z0"] + X[1] * phi[1] + X[2] * th_d}

    def _at_sample(self) -> bool:
        return self.state["next"] <= TOL * self.p["Ts"]

    def compute_outputs(self, t: float) -> None:
        s = self.state
        v = self.law()
        if self._at_sample():
            s["held"] = {"omega_cmd": v["omega_cmd"], "T_d": v["T_d"]}
        self.y.update(s["held"])
        self.y["p"] = v["p"]
        self.y["F_hat"] = v["F_hat"]
        for n, x in zip(X_NAMES, s["X"]):
            self.y[f"{n}_hat"] = x
        self.y["z0_hat"], self.y["z1_hat"] = s["z0"], s["z1"]

    def _update(self) -> None:
        """State over one Ts with the sample's inputs held."""
        p, s = self.p, self.state
        v = self.law()
        Ts, sl, a = p["Ts"], v["p"], v["alpha"]
        th_d = self.u["theta_dot"]
        if p["adapt"]:
            phi = (v["phi0"], v["phi1"], v["phi2"])
            X = s["X"]
            for k, n in enumerate(X_NAMES):
                x = X[k] - Ts * p[f"Gamma_{n}"] * phi[k] * sl
                X[k] = min(max(x, p[f"{n}_min"]), p[f"{n}_max"])
        zm = p["z_max"]
        for key, drive in (("z0", th_d - p["gamma0"] * sl), ("z1", th_d + p["gamma1"] * a * sl)):
            z = s[key]
            if a > 0.0:
                z_ss = drive / a
                z = z_ss + (z - z_ss) * math.exp(-a * Ts)
            else:
                z += Ts * drive
            s[key] = min(max(z, -zm), zm)
        winding_up = (v["omega_raw"] > p["omega_max"] and v["e_P"] > 0.0) or (
            v["omega_raw"] < -p["omega_max"] and v["e_P"] < 0.0)
        if not winding_up:
            s["I"], s["Ic"] = neumaier_add(s["I"], s["Ic"], v["e_P"] * Ts)

    def advance(self, t: float, h: float) -> None:
        Ts, tol = self.p["Ts"], TOL * self.p["Ts"]
        nxt = self.state["next"]
        while nxt < h - tol:
            if nxt > tol:
                self.state["next"] = 0.0
                self.compute_outputs(t + nxt)
            self._update()
            nxt += Ts
        nxt -= h
        self.state["next"] = 0.0 if abs(nxt) <= tol else nxt
