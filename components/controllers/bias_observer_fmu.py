"""FMU adapter of the observer with a bias state."""

from ..fmu import KernelSlave
from .bias_observer import BiasStateObserver


class BiasStateObserverFMU(KernelSlave):
    kernel_class = BiasStateObserver
