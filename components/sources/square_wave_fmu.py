"""FMU adapter of the square-wave source."""

from ..fmu import KernelSlave
from .square_wave import SquareWave


class SquareWaveFMU(KernelSlave):
    kernel_class = SquareWave
