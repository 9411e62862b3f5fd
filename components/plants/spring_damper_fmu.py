"""FMU adapter of the linear spring-damper."""

from ..fmu import KernelSlave
from .spring_damper import SpringDamper


class SpringDamperFMU(KernelSlave):
    kernel_class = SpringDamper
