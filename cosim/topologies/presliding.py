"""Ruderman's loops as data (``docs/scenarios/presliding_pid.md``).

Gains from the closed-loop poles [-20, -30, -40]: Kd = 90, Kp = 2600, Ki = 24000 [paper
Sec. 3.2]. I-PD form [spec choice]: the integral acts on the error, P and D on the measured
position and velocity (b = c = 0). Fc = 1 N [paper]. Shifted coordinates [spec]: the step is
from x = -1 m to x_ref = 0 m so that |x_ref - x| is resolved by doubles far below 1e-16. The
I-PD's -Kp x is not shift-invariant: the original loop u = Ki int(e) - Kp x_o with
x_o = x - x_start equals u = Ki (int(e) + I0) - Kp x with I0 = Kp x_start / Ki, so the shifted
loop starts its integral there and has the same dynamics (and its integral still ends small,
near F / Ki, where doubles resolve it finely).
"""

from __future__ import annotations

from ..engine.system import Connection, Instance, System

KP, KI, KD = 2600.0, 24000.0, 90.0
FC = 1.0
X_START, X_REF = -1.0, 0.0


def connections(pairs: list[tuple[str, str]]) -> tuple[Connection, ...]:
    return tuple(Connection(a, b) for a, b in pairs)


def presliding_loop(S: float = 1e3, friction_fmu: str = "PreslidingFrictionTranslational",
                    friction_parameters: dict[str, float] | None = None,
                    x_start: float = X_START, x_ref: float = X_REF) -> System:
    """Unit mass + presliding friction + I-PD, unit step from ``x_start`` to ``x_ref``."""
    friction = {"Fc": FC, "S": S, "x0": x_start} if friction_parameters is None \
        else friction_parameters
    return System(
        instances=(
            Instance("reference", "StepTranslational",
                     {"height": x_ref - x_start, "offset": x_start, "t_step": 0.0}),
            Instance("pid", "PIDTranslational",
                     {"Kp": KP, "Ki": KI, "Kd": KD, "b": 0.0, "c": 0.0, "Tf": 0.0,
                      "I0": KP * x_start / KI,
                      "r_dot": 0.0}),  # a step reference: no derivative is fed
            Instance("mass", "UnitMass", {"m": 1.0, "x0": x_start, "v0": 0.0}),
            Instance("friction", friction_fmu, friction),
        ),
        connections=connections([
            ("reference.r", "pid.r"),
            ("mass.x", "pid.y"),
            ("mass.v", "pid.y_dot"),
            ("pid.u", "mass.u"),
            ("mass.x", "friction.x"),
            ("mass.v", "friction.v"),
            ("pid.u", "friction.F_applied"),
            ("friction.F", "mass.F"),
        ]),
    )


def reduced_loop(B: float) -> System:
    """Step source + reduced first-order model of eqs. 11-12, same shifted step."""
    return System(
        instances=(
            Instance("reference", "StepTranslational",
                     {"height": X_REF - X_START, "offset": X_START, "t_step": 0.0}),
            Instance("reduced", "FirstOrderPresliding",
                     {"Kp": KP, "Ki": KI, "B": B, "x0": X_START}),
        ),
        connections=connections([("reference.r", "reduced.x_ref")]),
    )
