"""FMU adapter of the signal generator."""

from ..fmu import KernelSlave
from .signal_generator import SignalGenerator


class SignalGeneratorFMU(KernelSlave):
    kernel_class = SignalGenerator
