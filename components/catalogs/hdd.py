"""FMUs of the hard-disk positioning loop (Lou et al. 1998: LuGre, PTOS, bang-bang)."""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("LuGreTranslational", "friction.lugre_fmu:LuGreFMU", "translational"),
    FmuSpec("LuGreRotational", "friction.lugre_fmu:LuGreFMU", "rotational"),
    FmuSpec("VCM", "plants.vcm_fmu:VCMFMU"),
    FmuSpec("CurrentAmplifier", "plants.amplifier_fmu:CurrentAmplifierFMU"),
    FmuSpec("StateObserver", "controllers.state_observer_fmu:StateObserverFMU"),
    FmuSpec("BiasStateObserver", "controllers.bias_observer_fmu:BiasStateObserverFMU"),
    FmuSpec("PTOS", "controllers.ptos_fmu:PTOSFMU"),
    FmuSpec("BangBangCompensator", "controllers.bang_bang_fmu:BangBangCompensatorFMU"),
    FmuSpec("SquareWaveTranslational", "sources.square_wave_fmu:SquareWaveFMU",
            "translational"),
)
