"""FMU adapter of the bang-bang friction compensator."""

from ..fmu import KernelSlave
from .bang_bang import BangBangCompensator


class BangBangCompensatorFMU(KernelSlave):
    kernel_class = BangBangCompensator
