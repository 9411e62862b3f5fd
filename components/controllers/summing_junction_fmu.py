"""FMU adapter of the summing junction."""

from ..fmu import KernelSlave
from .summing_junction import SummingJunction


class SummingJunctionFMU(KernelSlave):
    kernel_class = SummingJunction
