"""FMUs of the DDVC rotary-vane steering gear (Liang, Wang & Wang 2018).

The two LuGre instances reuse ``LuGreRotational`` (hdd catalog) and the periodic references
``SignalGeneratorAngle`` (tustin catalog).
"""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("DDVCSteeringGear", "plants.ddvc_fmu:DDVCSteeringGearFMU"),
    FmuSpec("DDVCLostMotionGear", "plants.ddvc_lost_motion_fmu:DDVCLostMotionGearFMU"),
    FmuSpec("SampledPIDAngleToSpeed", "controllers.sampled_pid_fmu:SampledPIDFMU",
            "angle_to_speed"),
    FmuSpec("AdaptiveRobustController", "controllers.arc_fmu:AdaptiveRobustControllerFMU"),
    FmuSpec("ReferencePrefilter", "controllers.prefilter_fmu:ReferencePrefilterFMU"),
    FmuSpec("StepRotational", "sources.step_fmu:StepFMU", "rotational"),
    FmuSpec("LostMotionRotational", "plants.lost_motion_fmu:LostMotionFMU", "rotational"),
)
