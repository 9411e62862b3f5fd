"""FMU adapter of the lost-motion coupling."""

from ..fmu import KernelSlave
from .lost_motion import LostMotion


class LostMotionFMU(KernelSlave):
    kernel_class = LostMotion
