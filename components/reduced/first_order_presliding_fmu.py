"""FMU adapter of the reduced first-order presliding model."""

from ..fmu import KernelSlave
from .first_order_presliding import FirstOrderPresliding


class FirstOrderPreslidingFMU(KernelSlave):
    kernel_class = FirstOrderPresliding
