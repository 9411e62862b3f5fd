"""FMU adapter of the PTOS controller."""

from ..fmu import KernelSlave
from .ptos import PTOS


class PTOSFMU(KernelSlave):
    kernel_class = PTOS
