"""FMU adapter of the elasto-plastic friction model."""

from ..fmu import KernelSlave
from .elastoplastic import ElastoPlastic


class ElastoPlasticFMU(KernelSlave):
    kernel_class = ElastoPlastic
