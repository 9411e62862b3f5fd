"""Summing junction: u = u_c + u_ff, the controller output plus a compensation torque.

A separate FMU rather than a PID option [choice]: the PID of the foundation stays unchanged,
the compensation source (EKF estimate, a model-based feedforward, nothing) is a data change in
the topology, and NFC and WFC loops have the same structure, differing only in whether u_ff is
connected (an unconnected u_ff stays at its start value 0).
"""

from __future__ import annotations

from ..kernel import MECHANICAL_DOMAINS, Kernel, Port


class SummingJunction(Kernel):
    """Two-input adder with direct feedthrough."""

    name = "SummingJunction"
    description = "Summing junction u = u_c + u_ff (controller output plus compensation)"
    domains = MECHANICAL_DOMAINS
    max_step = 1e6
    time_behaviour = "algebraic"
    inputs = (
        Port("u_c", "{force}", "Controller output", symbol="u_PID"),
        Port("u_ff", "{force}", "Compensation (e.g. the estimated friction torque)",
             symbol="T_f_hat"),
    )
    outputs = (
        Port("u", "{force}", "Sum u_c + u_ff", symbol="u", depends_on=("u_c", "u_ff")),
    )

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        self.y["u"] = self.u["u_c"] + self.u["u_ff"]

    def advance(self, t: float, h: float) -> None:
        pass
