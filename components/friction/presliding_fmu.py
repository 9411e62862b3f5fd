"""FMU adapter of the presliding friction model."""

from ..fmu import KernelSlave
from .presliding import PreslidingFriction


class PreslidingFrictionFMU(KernelSlave):
    kernel_class = PreslidingFriction
