"""FMU adapter of the step source."""

from ..fmu import KernelSlave
from .step import Step


class StepFMU(KernelSlave):
    kernel_class = Step
