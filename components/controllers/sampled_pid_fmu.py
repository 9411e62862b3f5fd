"""FMU adapter of the sampled PID (own sample time, output held between samples)."""

from ..fmu import KernelSlave
from .sampled_pid import SampledPID


class SampledPIDFMU(KernelSlave):
    kernel_class = SampledPID
