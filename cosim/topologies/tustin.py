"""The rotating-shaft loops of the modified Tustin / EKF paper as data
(``docs/scenarios/tustin_ekf.md``).

Shaft J v' = u - T_f with J = 0.1 kg.m2 [paper], modified Tustin friction c0..c4 [paper] with a
Karnopp stick band (v_s = 1e-3 rad/s, restoring damping d_s = J / h) [choice], one velocity
sensor (white noise 1e-3 rad/s, seed 1) [spec choice] feeding the PID and, in WFC, the EKF.

PID [paper eq. 6, form from the spec]: the Ziegler-Nichols numbers are the ideal form
u = Kp (e + (1/Ti) int e + Td e') with Kp = 1.2, 1/Ti = 3.14 1/s, Td = 0.0796 s, i.e. the
parallel gains of the foundation PID Kp = 1.2, Ki = Kp / Ti = 3.768, Kd = Kp Td = 0.0955,
P and D on the error (b = c = 1), derivative filtered with Tf = Td / 10 [spec choice]. The PID
samples at the 1 ms communication step.

NFC: u = u_PID. WFC: u = u_PID + T_f_hat (the EKF's a_hat sign(v_hat)) through the summing
junction; the EKF sees the measured velocity and the total torque u. Both loops have the same
instances except the EKF, so they differ only by the compensation.
"""

from __future__ import annotations

from ..engine.system import Connection, Instance, System

J = 0.1  # kg.m2 [paper]
TUSTIN = {"c0": 0.1, "c1": 0.5, "c2": 0.1, "c3": 0.1, "c4": 2.0}  # [paper]
STEP = 1e-3  # communication step and PID sample time [spec choice]
V_STICK = 1e-3  # Karnopp band half-width [choice]
KP, INV_TI, TD = 1.2, 3.14, 0.0796  # Ziegler-Nichols, ideal form [paper, spec]
KI, KD = KP * INV_TI, KP * TD
TF = TD / 10.0  # derivative filter [spec choice]
AMPLITUDE, FREQUENCY = 1.0, 0.1  # rad/s, Hz [spec choice]
SIGMA_N, SEED = 1e-3, 1  # sensor noise [spec choice]
WAVEFORMS = {"sine": 0, "triangle": 1, "square": 2}


def shaft_loop(signal: str, compensated: bool, seed: int = SEED,
               sigma: float = SIGMA_N) -> System:
    """NFC (``compensated=False``) or WFC loop tracking the ``signal`` velocity reference."""
    instances = [
        Instance("reference", "SignalGeneratorAngularVelocity",
                 {"waveform": WAVEFORMS[signal], "amplitude": AMPLITUDE,
                  "frequency": FREQUENCY}),
        Instance("sensor", "VelocitySensorRotational", {"sigma": sigma, "seed": seed}),
        Instance("pid", "PIDAngularVelocity",
                 {"Kp": KP, "Ki": KI, "Kd": KD, "b": 1.0, "c": 1.0, "Tf": TF,
                  "r_dot": 0.0, "y_dot": 0.0}),  # D acts through its filter on r and y
        Instance("sum", "SumRotational", {} if compensated else {"u_ff": 0.0}),  # NFC: none
        Instance("shaft", "RotatingShaft", {"m": J, "x0": 0.0, "v0": 0.0}),
        Instance("friction", "TustinFrictionRotational",
                 {**TUSTIN, "v_s": V_STICK, "d_s": J / STEP}),
    ]
    pairs = [
        ("reference.r", "pid.r"),
        ("shaft.v", "sensor.v"),
        ("sensor.v_m", "pid.y"),
        ("pid.u", "sum.u_c"),
        ("sum.u", "shaft.u"),
        ("sum.u", "friction.F_applied"),
        ("shaft.x", "friction.x"),
        ("shaft.v", "friction.v"),
        ("friction.F", "shaft.F"),
    ]
    if compensated:
        instances.append(Instance("ekf", "EKFFrictionRotational", {"J": J, "Ts": STEP}))
        pairs += [
            ("sensor.v_m", "ekf.z"),
            ("sum.u", "ekf.u"),
            ("ekf.T_f_hat", "sum.u_ff"),
        ]
    return System(tuple(instances), tuple(Connection(a, b) for a, b in pairs))
