"""FMU adapter of the DDVC rotary-vane steering gear."""

from ..fmu import KernelSlave
from .ddvc import DDVCSteeringGear


class DDVCSteeringGearFMU(KernelSlave):
    kernel_class = DDVCSteeringGear
