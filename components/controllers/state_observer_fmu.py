"""FMU adapter of the Luenberger state observer."""

from ..fmu import KernelSlave
from .state_observer import StateObserver


class StateObserverFMU(KernelSlave):
    kernel_class = StateObserver
