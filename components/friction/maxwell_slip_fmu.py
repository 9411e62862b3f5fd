"""FMU adapter of the Maxwell-slip friction model."""

from ..fmu import KernelSlave
from .maxwell_slip import MaxwellSlip


class MaxwellSlipFMU(KernelSlave):
    kernel_class = MaxwellSlip
