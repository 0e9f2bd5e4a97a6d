"""Geomagnetic main field: WMM2025 (default), WMM2020/2015/2010, IGRF-14 and a tilted dipole.

Coefficients are read from files shipped in installed packages (pygeomag, ppigrf); outputs
are in tesla, in ECEF, ECI (GCRF) or NED components. See docs/magnetic.md.
"""

from bench.geomag.models import (
    MODEL_NAMES,
    FieldAtYear,
    FieldModel,
    OutsideValidity,
    load_field_model,
)

DEFAULT_MODEL = "WMM2025"

__all__ = [
    "DEFAULT_MODEL",
    "MODEL_NAMES",
    "FieldAtYear",
    "FieldModel",
    "OutsideValidity",
    "load_field_model",
]
