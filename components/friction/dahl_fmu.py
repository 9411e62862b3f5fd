"""FMU adapter of the Dahl friction model."""

from ..fmu import KernelSlave
from .dahl import Dahl


class DahlFMU(KernelSlave):
    kernel_class = Dahl
