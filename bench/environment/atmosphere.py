"""Exponential atmosphere (truth side): neutral density versus altitude, kg/m^3.

Vallado, *Fundamentals of Astrodynamics and Applications*, 4th ed. (2013), §8.6.2,
Table 8-4 "Exponential atmospheric model" (per Vallado's notes: the U.S. Standard
Atmosphere 1976 at 0 km, CIRA-72 above). Within each band [h0, h1) ::

    ρ(h) = ρ0 exp(-(h - h0) / H)

with the band's base altitude h0, nominal density ρ0 and scale height H. The scale heights
make the density continuous at the band edges: to 0.14 % at 25 km and 0.02 % elsewhere
(a test checks this, which also guards the transcription of the table). Above 1000 km the
last band is extended, as Vallado does. The model depends on altitude only: no solar
activity, no day/night bulge, no season. At 500 km the real density changes by an order of
magnitude or more between solar minimum and maximum; ``ExponentialAtmosphereConfig.
density_scale`` lets a scenario disperse it.

The altitude is the height above the WGS-84 ellipsoid (``frames.ecef_to_geodetic``).
"""

import math
from dataclasses import dataclass

import numpy as np

from bench.jit import njit

# Vallado 4th ed. Table 8-4: base altitude h0 (km), nominal density ρ0 (kg/m^3), scale
# height H (km). Data in the table's own units; converted to SI once, below.
_TABLE_8_4_KM = (
    (0.0, 1.225, 7.249),
    (25.0, 3.899e-2, 6.349),
    (30.0, 1.774e-2, 6.682),
    (40.0, 3.972e-3, 7.554),
    (50.0, 1.057e-3, 8.382),
    (60.0, 3.206e-4, 7.714),
    (70.0, 8.770e-5, 6.549),
    (80.0, 1.905e-5, 5.799),
    (90.0, 3.396e-6, 5.382),
    (100.0, 5.297e-7, 5.877),
    (110.0, 9.661e-8, 7.263),
    (120.0, 2.438e-8, 9.473),
    (130.0, 8.484e-9, 12.636),
    (140.0, 3.845e-9, 16.149),
    (150.0, 2.070e-9, 22.523),
    (180.0, 5.464e-10, 29.740),
    (200.0, 2.789e-10, 37.105),
    (250.0, 7.248e-11, 45.546),
    (300.0, 2.418e-11, 53.628),
    (350.0, 9.518e-12, 53.298),
    (400.0, 3.725e-12, 58.515),
    (450.0, 1.585e-12, 60.828),
    (500.0, 6.967e-13, 63.822),
    (600.0, 1.454e-13, 71.835),
    (700.0, 3.614e-14, 88.667),
    (800.0, 1.170e-14, 124.64),
    (900.0, 5.245e-15, 181.05),
    (1000.0, 3.019e-15, 268.00),
)

# (h0_m, rho0_kgpm3, H_m) per band, ascending.
BANDS_SI = tuple((h0 * 1e3, rho0, H * 1e3) for h0, rho0, H in _TABLE_8_4_KM)


@dataclass(frozen=True)
class ExponentialAtmosphereConfig:
    """``density_scale`` multiplies the table density (1 = Vallado's nominal atmosphere)."""

    density_scale: float = 1.0

    def __post_init__(self):
        if not (self.density_scale >= 0.0 and math.isfinite(self.density_scale)):
            raise ValueError(f"density_scale must be finite and >= 0, got {self.density_scale}")


DEFAULT_ATMOSPHERE = ExponentialAtmosphereConfig()


def density_kgpm3(h_m: float, config: ExponentialAtmosphereConfig = DEFAULT_ATMOSPHERE) -> float:
    """Neutral density (kg/m^3) at height ``h_m`` (m) above the ellipsoid, Vallado Table 8-4.

    >>> density_kgpm3(500e3)  # the table's 500 km base value
    6.967e-13
    """
    h = float(h_m)
    if not (h >= 0.0 and math.isfinite(h)):
        raise ValueError(f"altitude must be finite and >= 0 m, got {h_m!r}")
    return band_density(h, config.density_scale, BANDS_ARRAY)


# BANDS_SI as a (bands, 3) array for the compiled evaluation.
BANDS_ARRAY = np.array(BANDS_SI)
BANDS_ARRAY.flags.writeable = False


@njit(cache=True)
def band_density(h, density_scale, bands):
    """``density_scale ρ0 exp(-(h - h0)/H)`` in the band of ``bands`` (rows h0, ρ0, H,
    ascending) that holds h >= 0 (the last band above its base); compiled."""
    i = bands.shape[0] - 1
    while bands[i, 0] > h:
        i -= 1
    return density_scale * bands[i, 1] * math.exp(-(h - bands[i, 0]) / bands[i, 2])
