"""FMU adapter of the EKF friction estimator."""

from ..fmu import KernelSlave
from .ekf_friction import EKFFriction


class EKFFrictionFMU(KernelSlave):
    kernel_class = EKFFriction
