"""Current amplifier: the loop's one saturation, i = sat(i_cmd + i_aux, -I_m, I_m).

A separate block (not part of the VCM) because the state observer needs the same saturated
current the coil receives, and because the PTOS output and the friction compensator's output
are summed before the one saturation [Lou et al. Figs. 2 and 4]. Memoryless; the amplifier's
own bandwidth is neglected [choice: the paper models none].
"""

from __future__ import annotations

from ..kernel import Kernel, Parameter, Port


class CurrentAmplifier(Kernel):
    """Summing junction plus the declared saturation +-I_m."""

    name = "CurrentAmplifier"
    description = "Current amplifier i = sat(i_cmd + i_aux) at +-I_m (declared saturation)"
    max_step = 1e6
    time_behaviour = "algebraic"
    default_step = 1e-5
    default_stop = 0.1
    parameters = (
        Parameter("I_m", 0.55, "A", "Saturation limit of the output current (declared)", "I_m",
                  min=0.0, max=1e6),
    )
    inputs = (
        Port("i_cmd", "A", "Current command of the controller (PTOS)", symbol="i_PTOS"),
        Port("i_aux", "A", "Additional current command (friction compensator), added before "
             "the saturation", symbol="i_c"),
    )
    outputs = (
        Port("i", "A", "Output current, saturated at +-I_m", symbol="i",
             depends_on=("i_cmd", "i_aux")),
    )

    def reset(self) -> None:
        self.state = {}

    def compute_outputs(self, t: float) -> None:
        I_m = self.p["I_m"]
        self.y["i"] = min(max(self.u["i_cmd"] + self.u["i_aux"], -I_m), I_m)

    def advance(self, t: float, h: float) -> None:
        pass
