"""FMU adapter of the rigid body (the unit mass of the presliding scenario)."""

from ..fmu import KernelSlave
from .rigid_body import RigidBody


class RigidBodyFMU(KernelSlave):
    kernel_class = RigidBody
