"""FMU adapter of the current amplifier (saturation +-I_m)."""

from ..fmu import KernelSlave
from .amplifier import CurrentAmplifier


class CurrentAmplifierFMU(KernelSlave):
    kernel_class = CurrentAmplifier
