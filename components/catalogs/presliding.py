"""FMUs of the presliding-friction PID loop (Ruderman)."""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("UnitMass", "plants.rigid_body_fmu:RigidBodyFMU", "translational"),
    FmuSpec("PreslidingFrictionTranslational", "friction.presliding_fmu:PreslidingFrictionFMU",
            "translational"),
    FmuSpec("PIDTranslational", "controllers.pid_fmu:PIDFMU", "translational"),
    FmuSpec("StepTranslational", "sources.step_fmu:StepFMU", "translational"),
    FmuSpec("FirstOrderPresliding",
            "reduced.first_order_presliding_fmu:FirstOrderPreslidingFMU", "translational"),
)
