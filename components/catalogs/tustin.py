"""FMUs of the rotating shaft with modified Tustin friction, PID and EKF compensation."""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("RotatingShaft", "plants.rigid_body_fmu:RigidBodyFMU", "rotational"),
    FmuSpec("TustinFrictionRotational", "friction.tustin_fmu:TustinFrictionFMU", "rotational"),
    FmuSpec("TustinFrictionTranslational", "friction.tustin_fmu:TustinFrictionFMU",
            "translational"),
    FmuSpec("VelocitySensorRotational", "sensors.velocity_sensor_fmu:VelocitySensorFMU",
            "rotational"),
    FmuSpec("SignalGeneratorAngularVelocity", "sources.signal_generator_fmu:SignalGeneratorFMU",
            "angular_velocity"),
    FmuSpec("SignalGeneratorAngle", "sources.signal_generator_fmu:SignalGeneratorFMU", "angle"),
    FmuSpec("EKFFrictionRotational", "estimators.ekf_friction_fmu:EKFFrictionFMU", "rotational"),
    FmuSpec("PIDAngularVelocity", "controllers.pid_fmu:PIDFMU", "angular_velocity"),
    FmuSpec("SumRotational", "controllers.summing_junction_fmu:SummingJunctionFMU",
            "rotational"),
)
