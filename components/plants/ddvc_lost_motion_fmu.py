"""FMU adapter of the DDVC steering gear with two rotors joined by an outside coupling."""

from ..fmu import KernelSlave
from .ddvc_lost_motion import DDVCLostMotionGear


class DDVCLostMotionGearFMU(KernelSlave):
    kernel_class = DDVCLostMotionGear
