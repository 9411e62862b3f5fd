"""FMU adapter of the PID controller."""

from ..fmu import KernelSlave
from .pid import PID


class PIDFMU(KernelSlave):
    kernel_class = PID
