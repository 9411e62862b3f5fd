"""FMUs of the further friction models (``docs/friction_models.md``): Karnopp static map, Dahl,
elasto-plastic, Maxwell-slip and Generalized Maxwell-slip, translational; the Karnopp map also
rotational (it takes the modified Tustin map's place on the shaft)."""

from ..catalog_types import FmuSpec

ENTRIES = (
    FmuSpec("KarnoppFrictionTranslational", "friction.karnopp_fmu:KarnoppFrictionFMU",
            "translational"),
    FmuSpec("KarnoppFrictionRotational", "friction.karnopp_fmu:KarnoppFrictionFMU",
            "rotational"),
    FmuSpec("DahlTranslational", "friction.dahl_fmu:DahlFMU", "translational"),
    FmuSpec("ElastoPlasticTranslational", "friction.elastoplastic_fmu:ElastoPlasticFMU",
            "translational"),
    FmuSpec("MaxwellSlipTranslational", "friction.maxwell_slip_fmu:MaxwellSlipFMU",
            "translational"),
    FmuSpec("GMSTranslational", "friction.gms_fmu:GMSFMU", "translational"),
)
