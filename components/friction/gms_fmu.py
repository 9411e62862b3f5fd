"""FMU adapter of the Generalized Maxwell-slip friction model."""

from ..fmu import KernelSlave
from .gms import GMS


class GMSFMU(KernelSlave):
    kernel_class = GMS
