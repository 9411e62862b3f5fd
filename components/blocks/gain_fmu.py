"""FMU adapter of the static gain."""

from ..fmu import KernelSlave
from .gain import Gain


class GainFMU(KernelSlave):
    kernel_class = Gain
