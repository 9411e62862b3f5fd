"""FMU adapter of the LuGre friction model (translational and rotational builds)."""

from ..fmu import KernelSlave
from .lugre import LuGre


class LuGreFMU(KernelSlave):
    kernel_class = LuGre
