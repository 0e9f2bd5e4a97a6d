"""Cost of one geomagnetic-field evaluation along a LEO orbit, against existing libraries.

Run: .venv/bin/python benchmarks/bench_field.py [--points 2000] [--repeats 7]

Samples a circular 500 km, 97.4 deg orbit (one revolution, Earth rotating underneath) and
prints the median over repeats of the cost per call (µs) of:

- ``FieldModel.b_ecef_T(decimal_year, r_ecef_m)`` — WMM2025, full degree 12 (the hot path);
- ``FieldAtYear.b_ecef_T(r_ecef_m)`` — the same with the date frozen by ``at_year``;
- ``FieldModel.b_eci_T(epoch, r_eci_m, R_ecef_eci=R)`` with a precomputed rotation;
- ``FieldModel.b_ned_geodetic_T`` (adds the WGS-84 geodetic -> ECEF conversion);
- IGRF-14 (degree 13) ``b_ecef_T``;
- for comparison, pygeomag ``GeoMag.calculate`` (WMM2025) and ppigrf ``igrf`` (IGRF-14) for
  one point per call — each skipped with a note if the package is missing.
"""

import argparse
import datetime
import math
import statistics
import time

import numpy as np

from bench.astro.frames import ecef_to_geodetic
from bench.astro.time import Epoch
from bench.geomag import load_field_model

YEAR = 2026.25
R_ORBIT_M = 6378137.0 + 500e3
INC_RAD = math.radians(97.4)
PERIOD_S = 2.0 * math.pi * math.sqrt(R_ORBIT_M**3 / 3.986004418e14)
W_EARTH_RADPS = 7.2921150e-5


def leo_ecef_points(n: int) -> list[np.ndarray]:
    """ECEF positions (m) along one revolution of the orbit, Earth rotation included."""
    pts = []
    for k in range(n):
        t = PERIOD_S * k / n
        u = 2.0 * math.pi * t / PERIOD_S
        x, y, z = math.cos(u), math.sin(u) * math.cos(INC_RAD), math.sin(u) * math.sin(INC_RAD)
        th = W_EARTH_RADPS * t
        c, s = math.cos(th), math.sin(th)
        pts.append(R_ORBIT_M * np.array([c * x + s * y, -s * x + c * y, z]))
    return pts


def per_call_us(fn, args_list, repeats: int) -> float:
    """Median over ``repeats`` of the mean wall time of ``fn(*args)`` over ``args_list``."""
    for a in args_list[:10]:
        fn(*a)  # warm up (JIT, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for a in args_list:
            fn(*a)
        times.append((time.perf_counter() - t0) / len(args_list))
    return 1e6 * statistics.median(times)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    wmm = load_field_model("WMM2025")
    wmm.b_ecef_T(YEAR, np.array([7e6, 0.0, 0.0]))
    print(f"load WMM2025 + first call (numba cache warm if run before): "
          f"{time.perf_counter() - t0:.2f} s")
    igrf = load_field_model("IGRF14")
    pts = leo_ecef_points(args.points)
    geo = [ecef_to_geodetic(p) for p in pts]
    frozen = wmm.at_year(YEAR)
    epoch = Epoch.from_iso("2026-04-02T00:00:00Z")
    R = np.eye(3)
    rows = [
        ("WMM2025 n=12  FieldModel.b_ecef_T(year, r)", wmm.b_ecef_T, [(YEAR, p) for p in pts]),
        ("WMM2025 n=12  FieldAtYear.b_ecef_T(r)", frozen.b_ecef_T, [(p,) for p in pts]),
        ("WMM2025 n=12  b_eci_T(epoch, r, R_ecef_eci=R)", wmm.b_eci_T,
         [(epoch, p, R) for p in pts]),
        ("WMM2025 n=12  b_ned_geodetic_T(year, lat, lon, h)", wmm.b_ned_geodetic_T,
         [(YEAR, *g) for g in geo]),
        ("IGRF14  n=13  FieldModel.b_ecef_T(year, r)", igrf.b_ecef_T, [(YEAR, p) for p in pts]),
    ]
    n_lib = min(args.points, 300)
    geo_deg = [(math.degrees(la), math.degrees(lo), h / 1e3) for la, lo, h in geo[:n_lib]]
    try:
        from pygeomag import GeoMag

        gm = GeoMag(coefficients_file="wmm/WMM_2025.COF")
        rows.append(("pygeomag GeoMag.calculate (WMM2025, 1 point)",
                     lambda la, lo, h: gm.calculate(glat=la, glon=lo, alt=h, time=YEAR),
                     geo_deg))
    except ImportError:
        print("pygeomag not installed: skipped")
    try:
        import ppigrf

        date = datetime.datetime(2026, 4, 2)
        rows.append(("ppigrf igrf (IGRF-14, 1 point)",
                     lambda la, lo, h: ppigrf.igrf(lo, la, h, date), geo_deg[:50]))
    except ImportError:
        print("ppigrf not installed: skipped")
    print(f"cost per call, median of {args.repeats} passes over a 500 km, 97.4 deg orbit:")
    for label, fn, a in rows:
        reps = args.repeats if len(a) > 100 else max(3, args.repeats // 2)
        print(f"  {label:52s} {per_call_us(fn, a, reps):9.2f} µs")


if __name__ == "__main__":
    main()
