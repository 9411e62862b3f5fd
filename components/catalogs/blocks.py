"""Generic blocks: a signal gain (algebraic loops) and a linear spring-damper (the smooth
loop the coupling algorithms are tested on)."""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("Gain", "blocks.gain_fmu:GainFMU", ""),
    FmuSpec("SpringDamperTranslational", "plants.spring_damper_fmu:SpringDamperFMU",
            "translational"),
)
