"""FMU adapter of the velocity sensor."""

from ..fmu import KernelSlave
from .velocity_sensor import VelocitySensor


class VelocitySensorFMU(KernelSlave):
    kernel_class = VelocitySensor
