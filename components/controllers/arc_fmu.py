"""FMU adapter of the adaptive robust controller (Xu & Yao 2008)."""

from ..fmu import KernelSlave
from .arc import AdaptiveRobustController


class AdaptiveRobustControllerFMU(KernelSlave):
    kernel_class = AdaptiveRobustController
