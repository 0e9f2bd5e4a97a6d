"""Earth constants, SI units.

Sources:
- WGS-84: NIMA TR8350.2, "Department of Defense World Geodetic System 1984", 3rd ed.
  (2000), Tables 3.1 and 3.3.
- EGM96 / EGM2008 degree-2 zonal: NIMA TR8350.2 Table 5.1 (EGM96 C20-bar) and Pavlis et
  al. (2012), "The development and evaluation of the Earth Gravitational Model 2008".
- Earth rotation rates: Vallado, "Fundamentals of Astrodynamics and Applications", 4th ed.
  (2013), section 3.5 (sidereal time); IERS Conventions (2010), TN 36, Eq. 5.15 (ERA rate).
"""

import math

# Geocentric gravitational constant including the atmosphere, m^3/s^2
# (WGS-84, TR8350.2 Table 3.1; identical to the EGM96/EGM2008 GM).
MU_EARTH_M3PS2 = 3.986004418e14

# WGS-84 semi-major axis, m (TR8350.2 Table 3.1). Also used here as the reference radius
# for J2: EGM96 quotes its coefficients for a = 6378136.3 m; the 0.7 m difference changes
# the J2 acceleration by 2e-7 relative, far below anything the bench resolves.
R_EARTH_M = 6378137.0

# WGS-84 flattening (TR8350.2 Table 3.1).
F_EARTH = 1.0 / 298.257223563

# Unnormalised degree-2 zonal harmonic J2 = -C20 = -sqrt(5) * C20-bar with the EGM96
# fully normalised C20-bar = -0.484165371736e-3 (TR8350.2 Table 5.1), i.e. 1.08262668e-3.
# (EGM2008's C20-bar = -0.484165143790815e-3 gives 1.08263582e-3, within 1e-5 relative.)
J2_EARTH = -math.sqrt(5.0) * -0.484165371736e-3

# Mean sidereal rotation rate of the Earth relative to the mean equinox of date, rad/s:
# the GMST rate 1.002737909350795 rev per UT1 day (IAU-82; Vallado's ω⊕ for GMST). This is the rate
# of the onboard (paper Eq. 43, corrected) GMST-only Earth model. DESIGN §5.
W_EARTH_RADPS = 7.2921158553e-5

# Earth rotation angle rate: the inertial spin of the ITRS about the CIP relative to the
# GCRS (non-rotating origin), 2*pi*1.00273781191135448 / 86400 rad/s (IERS Conventions
# 2010, Eq. 5.15; SOFA iauEra00). Used for the truth ECI<->ECEF velocity transform.
W_EARTH_ERA_RADPS = 2.0 * math.pi * 1.00273781191135448 / 86400.0

# Seconds per day and Julian century, and the J2000.0 epoch (2000-01-01 12:00 TT),
# SOFA sofam.h: ERFA_DAYSEC, ERFA_DJC, ERFA_DJ00.
SECONDS_PER_DAY = 86400.0
DAYS_PER_JULIAN_CENTURY = 36525.0
JD_J2000 = 2451545.0
