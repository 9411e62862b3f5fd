"""FMU adapter of the Karnopp static friction model."""

from ..fmu import KernelSlave
from .karnopp import KarnoppFriction


class KarnoppFrictionFMU(KernelSlave):
    kernel_class = KarnoppFriction
