"""FMU adapter of the reference prefilter."""

from ..fmu import KernelSlave
from .prefilter import ReferencePrefilter


class ReferencePrefilterFMU(KernelSlave):
    kernel_class = ReferencePrefilter
