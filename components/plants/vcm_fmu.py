"""FMU adapter of the voice-coil motor actuator."""

from ..fmu import KernelSlave
from .vcm import VCM


class VCMFMU(KernelSlave):
    kernel_class = VCM
