"""FMU adapter of the modified Tustin friction model."""

from ..fmu import KernelSlave
from .tustin import TustinFriction


class TustinFrictionFMU(KernelSlave):
    kernel_class = TustinFriction
