"""Every FMU this project builds: model name, adapter, domain (unit variant)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FmuSpec:
    """One FMU: ``adapter`` is ``"module:Class"`` under ``components``; ``domain`` picks units."""

    model_name: str
    adapter: str
    domain: str = ""


CATALOG: tuple[FmuSpec, ...] = (
    FmuSpec("UnitMass", "plants.rigid_body_fmu:RigidBodyFMU", "translational"),
    FmuSpec("PreslidingFrictionTranslational", "friction.presliding_fmu:PreslidingFrictionFMU",
            "translational"),
    FmuSpec("PIDTranslational", "controllers.pid_fmu:PIDFMU", "translational"),
    FmuSpec("StepTranslational", "sources.step_fmu:StepFMU", "translational"),
    FmuSpec("FirstOrderPresliding",
            "reduced.first_order_presliding_fmu:FirstOrderPreslidingFMU", "translational"),
)


def spec(model_name: str) -> FmuSpec:
    """The catalog entry of ``model_name``."""
    for s in CATALOG:
        if s.model_name == model_name:
            return s
    raise KeyError(f"no FMU named {model_name!r} in the catalog")
