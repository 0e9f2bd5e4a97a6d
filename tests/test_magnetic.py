"""Geomagnetic field models (bench/geomag) against published test values.

Authorities (verbatim copies in tests/authorities/, see its README.md; originals in
../shared/reference/authorities/). Each row's `source` column, copied here:

- wmm2025_test_values.csv, table wmm2025_highprec100:
  "CIRES-Geomagnetism/wmm@ed8bc33bd29e:tests/WMM2025_FINAL_TEST_VALUES_HIGHPREC.txt
  (identical: boxpet/pygeomag:test/test_values/WMM2025_TEST_VALUES.txt)"
  — NOAA's 100-point high-precision table, X/Y/Z/H/F printed to 1e-6 nT, I/D to 0.01 deg.
- wmm2025_test_values.csv, table wmm2025_report12:
  "CIRES-Geomagnetism/wmm@ed8bc33bd29e:tests/WMM2025_TEST_VALUE_TABLE_FOR_REPORT.txt
  (identical: Mayitzin/ahrs:ahrs/utils/WMM2025/WMM2025_TEST_VALUES.txt)"
  — the WMM2025 Technical Report's 12-point table, 0.1 nT and 0.01 deg.
- igrf14_noaa_test_values.csv, table noaa_geomaglib16:
  "CIRES-Geomagnetism/geomaglib@ac89f4d057d6:tests/IGRF14_TEST_VALUES.txt (NOAA/CIRES
  geomaglib test file; retrieved via the code index)" — 0.1 nT, 0.001 deg.

Tolerances: a table printed to a step q is matched to q/2 (its rounding) plus 1e-6; the
high-precision X/Y/Z/H/F to 1e-3 nT as the issue asks; IGRF-14 X/Y/Z/H/F to 0.1 nT.
"""

import argparse
import csv
import logging
import math
from pathlib import Path

import numpy as np
import pytest

from bench.astro.frames import R_ecef_eci, R_ned_ecef, geodetic_to_ecef
from bench.astro.time import Epoch
from bench.geomag import OutsideValidity, load_field_model, models
from bench.geomag.cli import OUTPUT_COLUMNS, add_field_parser
from bench.geomag.coefficients import load_igrf14, load_wmm
from bench.geomag.dipole import MU0_NPA2, dipole_b_T

AUTH = Path(__file__).parent / "authorities"
EPS = 1e-6


def _rows(name: str, table: str) -> list[dict]:
    with open(AUTH / name, newline="") as f:
        return [r for r in csv.DictReader(f) if r["table"] == table]


WMM_HIGHPREC = _rows("wmm2025_test_values.csv", "wmm2025_highprec100")
WMM_REPORT = _rows("wmm2025_test_values.csv", "wmm2025_report12")
IGRF_NOAA = _rows("igrf14_noaa_test_values.csv", "noaa_geomaglib16")


@pytest.fixture(scope="module")
def wmm():
    return load_field_model("WMM2025")


@pytest.fixture(scope="module")
def igrf():
    return load_field_model("IGRF14")


def _xyz_nT(model, year, lat_deg, lon_deg, h_km):
    b = model.b_ned_geodetic_T(year, math.radians(lat_deg), math.radians(lon_deg), h_km * 1e3)
    return 1e9 * b


def _elements(xyz):
    x, y, z = xyz
    h = math.hypot(x, y)
    return {"X": x, "Y": y, "Z": z, "H": h, "F": math.hypot(h, z),
            "I": math.degrees(math.atan2(z, h)), "D": math.degrees(math.atan2(y, x))}


def _sv(model, year, lat_deg, lon_deg, h_km, step_yr=0.1):
    """Secular variation: X/Y/Z rates by a difference inside the validity interval (the
    models are linear in time on each piece, so this is exact to rounding; forward where
    possible, i.e. the slope of the piece that starts at `year` — for IGRF the 5 years after
    an epoch), and H/F/I/D rates from them as NOAA computes them (WMM2025 Technical Report
    section 1.2): Hdot = (X Xdot + Y Ydot)/H, Fdot = (X Xdot + Y Ydot + Z Zdot)/F,
    Ddot = (X Ydot - Y Xdot)/H², Idot = (H Zdot - Z Hdot)/F² (I, D rates in deg/yr)."""
    lo, hi = model.valid_years
    t0, t1 = (year, year + step_yr) if year + step_yr <= hi else (year - step_yr, year)
    assert lo <= t0
    x, y, z = _xyz_nT(model, year, lat_deg, lon_deg, h_km)
    xd, yd, zd = (_xyz_nT(model, t1, lat_deg, lon_deg, h_km)
                  - _xyz_nT(model, t0, lat_deg, lon_deg, h_km)) / (t1 - t0)
    h = math.hypot(x, y)
    f = math.hypot(h, z)
    hd = (x * xd + y * yd) / h
    return {"X": xd, "Y": yd, "Z": zd, "H": hd, "F": (x * xd + y * yd + z * zd) / f,
            "D": math.degrees((x * yd - y * xd) / h**2),
            "I": math.degrees((h * zd - z * hd) / f**2)}


# ---- coefficient files --------------------------------------------------------------------
def test_wmm_cof_files_read_as_published():
    m = load_wmm("WMM2025")
    assert (m.name, m.epoch_year, m.valid_to_year, m.nmax) == ("WMM-2025", 2025.0, 2030.0, 12)
    # First and last rows of NOAA's WMM_2025.COF.
    assert (m.g_nT[1, 0], m.gdot_nT_yr[1, 0]) == (-29351.8, 12.0)
    assert (m.g_nT[1, 1], m.h_nT[1, 1], m.gdot_nT_yr[1, 1], m.hdot_nT_yr[1, 1]) == \
        (-1410.8, 4545.4, 9.7, -21.5)
    assert (m.g_nT[12, 12], m.h_nT[12, 12], m.hdot_nT_yr[12, 12]) == (-0.7, 0.2, -0.1)
    for key, epoch in (("WMM2010", 2010.0), ("WMM2015", 2015.0), ("WMM2020", 2020.0)):
        assert load_wmm(key).epoch_year == epoch


def test_igrf14_shc_read_as_published():
    shc = load_igrf14()
    assert shc.valid_years == (1900.0, 2030.0) and shc.nmax == 13 and len(shc.epochs_year) == 27
    k2025 = shc.epochs_year.index(2025.0)
    assert shc.g_nT[0, 1, 0] == -31543.0 and shc.h_nT[0, 1, 1] == 5922.0
    assert (shc.g_nT[k2025, 1, 0], shc.h_nT[k2025, 1, 1]) == (-29350.0, 4545.5)
    # Degree 11..13 are zero before 2000 (IGRF is degree 10 up to 1995).
    assert not shc.g_nT[:20, 11:].any() and shc.g_nT[20, 13, 13] != 0.0
    # The last segment's slope is IGRF-14's 2025-2030 secular variation (g10: +12.6 nT/yr).
    assert shc.segment(2027.0).gdot_nT_yr[1, 0] == pytest.approx(12.6, abs=1e-9)
    assert shc.at(2022.5).g_nT[1, 0] == pytest.approx((-29403.41 - 29350.0) / 2, abs=1e-9)


# ---- WMM2025 --------------------------------------------------------------------------------
def test_wmm2025_high_precision_table(wmm):
    """NOAA's 100 high-precision points: X/Y/Z/H/F within 1e-3 nT, their secular variation
    within 1e-3 nT/yr, I/D within the 0.01 deg printing."""
    assert len(WMM_HIGHPREC) == 100
    worst = dict.fromkeys("XYZHF", 0.0)
    for r in WMM_HIGHPREC:
        args = (float(r["date_decyear"]), float(r["lat_deg"]), float(r["lon_deg"]),
                float(r["height_km"]))
        e = _elements(_xyz_nT(wmm, *args))
        for c in "XYZHF":
            err = abs(e[c] - float(r[f"{c}_nT"]))
            worst[c] = max(worst[c], err)
            assert err <= 1e-3, (c, r)
        assert abs(e["I"] - float(r["I_deg"])) <= 0.005 + EPS, r
        assert abs(e["D"] - float(r["D_deg"])) <= 0.005 + EPS, r
        sv = _sv(wmm, *args)
        for c in "XYZHF":
            assert abs(sv[c] - float(r[f"{c}dot_nT_yr"])) <= 1e-3, (c, r)
        for c in "ID":
            assert abs(sv[c] - float(r[f"{c}dot_deg_yr"])) <= 1e-5, (c, r)
    # Measured: X 7.2e-4 nT, H 7.0e-4, F 4.3e-4, Y and Z 2e-6 nT. The X residual is in the
    # table: pygeomag (a port of NOAA's legacy C code) reproduces it to 5e-7 nT, while an
    # independent extended-precision (80-bit) spherical-form evaluation agrees with this
    # kernel to 1e-11 nT (docs/magnetic.md).
    assert max(worst["Y"], worst["Z"]) < 1e-5


def test_wmm2025_report_table(wmm):
    """The Technical Report's 12 points to their printed precision (0.1 nT, 0.01 deg)."""
    assert len(WMM_REPORT) == 12
    for r in WMM_REPORT:
        args = (float(r["date_decyear"]), float(r["lat_deg"]), float(r["lon_deg"]),
                float(r["height_km"]))
        e = _elements(_xyz_nT(wmm, *args))
        for c in "XYZHF":
            assert abs(e[c] - float(r[f"{c}_nT"])) <= 0.05 + EPS, (c, r)
        for c in "ID":
            assert abs(e[c] - float(r[f"{c}_deg"])) <= 0.005 + EPS, (c, r)
        sv = _sv(wmm, *args)
        for c in "XYZHF":
            assert abs(sv[c] - float(r[f"{c}dot_nT_yr"])) <= 0.05 + EPS, (c, r)
        for c in "ID":
            assert abs(sv[c] - float(r[f"{c}dot_deg_yr"])) <= 0.005 + EPS, (c, r)


# ---- IGRF-14 --------------------------------------------------------------------------------
def test_igrf14_noaa_values(igrf):
    """NOAA's IGRF-14 values (4 sites x 1900/1980/2020/2025): X/Y/Z/H/F within 0.1 nT, I/D
    within their 0.001 deg printing, X/Y/Z/H/F secular variation within its 0.1 nT/yr."""
    assert len(IGRF_NOAA) == 16
    for r in IGRF_NOAA:
        assert r["coord"] == "geodetic"  # heights above WGS-84, geodetic latitudes
        args = (float(r["date_decyear"]), float(r["lat_deg"]), float(r["lon_deg"]),
                float(r["height_km"]))
        e = _elements(_xyz_nT(igrf, *args))
        for c in "XYZHF":
            assert abs(e[c] - float(r[f"{c}_nT"])) <= 0.05 + EPS, (c, r)  # issue: <= 0.1
        for c in "ID":
            assert abs(e[c] - float(r[f"{c}_deg"])) <= 0.0005 + EPS, (c, r)
        sv = _sv(igrf, *args)
        for c in "XYZHF":
            assert abs(sv[c] - float(r[f"{c}dot_nT_yr"])) <= 0.05 + EPS, (c, r)
        for c in "ID":
            assert abs(60.0 * sv[c] - float(r[f"{c}dot_arcmin_yr"])) <= 0.005 + EPS, (c, r)


def test_igrf14_matches_ppigrf_spherical_implementation(igrf):
    """Cross-check of the Cartesian kernel against ppigrf's independent spherical-form code
    (same coefficient file), at an IGRF epoch where both use the file's values directly."""
    ppigrf = pytest.importorskip("ppigrf")
    import datetime

    rng = np.random.default_rng(1)
    r_km = rng.uniform(6371.2, 7500.0, 20)
    colat = rng.uniform(1.0, 179.0, 20)
    lon = rng.uniform(-180.0, 180.0, 20)
    date = datetime.datetime(2020, 1, 1)
    br, bt, bp = (np.ravel(a) for a in ppigrf.igrf_gc(r_km, colat, lon, date))
    for k in range(20):
        b = 1e9 * igrf.b_ned_geocentric_T(2020.0, math.radians(90.0 - colat[k]),
                                           math.radians(lon[k]), r_km[k] * 1e3)
        np.testing.assert_allclose(b, [-bt[k], bp[k], -br[k]], rtol=0, atol=1e-6)


# ---- poles, frames, truncation --------------------------------------------------------------
@pytest.mark.parametrize("name", ["WMM2025", "IGRF14", "dipole"])
@pytest.mark.parametrize("pole", [90.0, -90.0])
def test_geographic_poles_finite_and_continuous(name, pole):
    model = load_field_model(name)
    s = math.copysign(1.0, pole)
    for h_km in (0.0, 500.0):
        b_ecef = []
        for lon in (-180.0, -45.0, 0.0, 90.0):
            at = _xyz_nT(model, 2026.0, pole, lon, h_km)
            near = _xyz_nT(model, 2026.0, pole - s * 1e-4, lon, h_km)
            assert np.all(np.isfinite(at))
            np.testing.assert_allclose(at, near, atol=0.1)  # 11 m away: < 0.1 nT change
            b_ecef.append(R_ned_ecef(math.radians(pole), math.radians(lon)).T @ at)
        # One point, one vector: the ECEF field at the pole does not depend on longitude.
        np.testing.assert_allclose(b_ecef, [b_ecef[0]] * 4, rtol=0, atol=1e-6)


def test_frames_are_consistent(wmm):
    lat, lon, h = math.radians(-33.0), math.radians(151.0), 550e3
    r_ecef = geodetic_to_ecef(lat, lon, h)
    b_ecef = wmm.b_ecef_T(2026.3, r_ecef)
    b_ned = wmm.b_ned_geodetic_T(2026.3, lat, lon, h)
    np.testing.assert_allclose(R_ned_ecef(lat, lon).T @ b_ned, b_ecef, rtol=0, atol=1e-15)
    # Geocentric NED at the same point; WMM Technical Report Eq. 17 rotates it to geodetic.
    r = float(np.linalg.norm(r_ecef))
    lat_gc = math.asin(r_ecef[2] / r)
    xp, yp, zp = wmm.b_ned_geocentric_T(2026.3, lat_gc, lon, r)
    psi = lat_gc - lat
    np.testing.assert_allclose(
        b_ned, [xp * math.cos(psi) - zp * math.sin(psi), yp,
                xp * math.sin(psi) + zp * math.cos(psi)], rtol=0, atol=1e-15)
    # ECI: the truth rotation by default, or the one passed in.
    epoch = Epoch.from_iso("2026-04-20T06:00:00Z")
    R = R_ecef_eci(epoch)
    r_eci = R.T @ r_ecef
    b_eci = wmm.b_eci_T(epoch, r_eci)
    np.testing.assert_allclose(b_eci, R.T @ wmm.b_ecef_T(epoch.decimal_year, r_ecef),
                               rtol=0, atol=1e-15)
    np.testing.assert_allclose(wmm.b_eci_T(epoch, r_ecef, R_ecef_eci=np.eye(3)),
                               wmm.b_ecef_T(epoch.decimal_year, r_ecef), rtol=0, atol=1e-15)
    # The frozen-year object is the same function.
    np.testing.assert_array_equal(wmm.at_year(2026.3).b_ecef_T(r_ecef), b_ecef)


def test_degree_truncation():
    full = load_field_model("WMM2025")
    r = geodetic_to_ecef(0.3, 1.2, 500e3)
    np.testing.assert_array_equal(load_field_model("WMM2025", nmax=12).b_ecef_T(2026.0, r),
                                  full.b_ecef_T(2026.0, r))
    b8 = load_field_model("WMM2025", nmax=8).b_ecef_T(2026.0, r)
    assert 1e-9 < np.linalg.norm(b8 - full.b_ecef_T(2026.0, r)) < 1e-6  # 1-1000 nT at LEO
    for bad in (0, 13):
        with pytest.raises(ValueError, match="nmax"):
            load_field_model("WMM2025", nmax=bad)
    assert load_field_model("IGRF14", nmax=13).nmax == 13


# ---- validity -------------------------------------------------------------------------------
def test_validity_errors(wmm, igrf, caplog):
    assert wmm.valid_years == (2025.0, 2030.0) and igrf.valid_years == (1900.0, 2030.0)
    for y in (2025.0, 2030.0):
        wmm.check_epoch(y)
    r = geodetic_to_ecef(0.0, 0.0, 0.0)
    for y in (2024.999, 2030.001):
        with pytest.raises(OutsideValidity, match=r"WMM2025 is valid 2025-2030"):
            wmm.check_epoch(y)
        with pytest.raises(OutsideValidity):
            wmm.b_ecef_T(y, r)
        with pytest.raises(OutsideValidity):
            wmm.at_year(y)
    with pytest.raises(OutsideValidity, match="not finite"):
        wmm.check_epoch(float("nan"), allow_extrapolation=True)
    with pytest.raises(OutsideValidity, match="IGRF14 is valid 1900-2030"):
        igrf.b_ned_geodetic_T(1899.5, 0.0, 0.0, 0.0)
    assert issubclass(OutsideValidity, ValueError)
    for name, y in (("WMM2020", 2025.5), ("WMM2015", 2020.5), ("WMM2010", 2015.5)):
        with pytest.raises(OutsideValidity):
            load_field_model(name).check_epoch(y)
    # Extrapolation only when asked for, and logged: once per process for a model and year
    # (a Monte Carlo campaign's runs each build their onboard model)
    models._EXTRAPOLATION_NOTED.clear()
    with caplog.at_level(logging.WARNING, logger="bench.geomag.models"):
        b = wmm.b_ecef_T(2030.5, r, allow_extrapolation=True)
        load_field_model("WMM2025").at_year(2030.7, allow_extrapolation=True)
        assert len(caplog.records) == 1
        wmm.at_year(2031.2, allow_extrapolation=True)  # another year: noted again
        load_field_model("WMM2020").at_year(2030.9, allow_extrapolation=True)  # another model
    assert np.all(np.isfinite(b)) and "extrapolating" in caplog.text and "2030.5" in caplog.text
    assert [m for m in caplog.messages if "extrapolating" in m] == [
        "WMM2025 is valid 2025-2030; epoch 2030.500000 is outside: extrapolating as asked",
        "WMM2025 is valid 2025-2030; epoch 2031.200000 is outside: extrapolating as asked",
        "WMM2020 is valid 2020-2025; epoch 2030.900000 is outside: extrapolating as asked"]


def test_unknown_model_name():
    with pytest.raises(ValueError, match="unknown field model 'WMM2035'"):
        load_field_model("WMM2035")


# ---- dipole ---------------------------------------------------------------------------------
def test_dipole_closed_form_and_ratio():
    dip = load_field_model("dipole")
    assert dip.valid_years == (2025.0, 2030.0) and dip.nmax == 1
    # Degree-1 IGRF-14 at 2025.0 evaluated by the spherical-harmonic kernel = the closed form.
    sh1 = load_field_model("IGRF14", nmax=1)
    rng = np.random.default_rng(7)
    for _ in range(10):
        r = rng.normal(size=3)
        r *= rng.uniform(6.4e6, 4.2e7) / np.linalg.norm(r)
        np.testing.assert_allclose(dip.b_ecef_T(2027.0, r), sh1.b_ecef_T(2025.0, r),
                                   rtol=1e-12, atol=1e-20)
    # Closed form on the axis and in the magnetic equator of an aligned dipole
    # (Griffiths Eq. 5.89): B_axis = 2 μ0 m/(4π r³), B_equator = -μ0 m/(4π r³); ratio 2.
    m = np.array([0.0, 0.0, -8.0e22])
    r0 = 7.0e6
    k = MU0_NPA2 / (4.0 * math.pi) / r0**3
    b_pole = dipole_b_T(m, np.array([0.0, 0.0, r0]))
    b_eq = dipole_b_T(m, np.array([r0 / math.sqrt(2), r0 / math.sqrt(2), 0.0]))
    np.testing.assert_allclose(b_pole, 2.0 * k * m, rtol=1e-14)
    np.testing.assert_allclose(b_eq, -k * m, rtol=1e-14)
    assert np.linalg.norm(b_pole) / np.linalg.norm(b_eq) == pytest.approx(2.0, rel=1e-14)
    # The IGRF-14 2025 dipole field at the equator is ~30 µT (|g| = 29716 nT at r = a).
    b0 = dip.b_ecef_T(2025.0, np.array([6371.2e3, 0.0, 0.0]))
    assert 2.9e-5 < np.linalg.norm(b0) < 3.1e-5


# ---- bench field ----------------------------------------------------------------------------
def _cli(argv, capsys):
    parser = argparse.ArgumentParser(prog="bench")
    add_field_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["field", *argv])
    rc = args.func(args)
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_points(capsys):
    rc, out, err = _cli(["--point", "2025.0,80,0,0", "--point", "2027.5, -80, 240, 100"], capsys)
    assert rc == 0 and err == ""
    rows = list(csv.DictReader(out.splitlines()))
    assert list(rows[0]) == ["decimal_year", "lat_deg", "lon_deg", "height_km", *OUTPUT_COLUMNS]
    # Report table rows 1 and 12 (0.1 nT / 0.01 deg).
    for row, ref in ((rows[0], WMM_REPORT[0]), (rows[1], WMM_REPORT[11])):
        for c in "XYZHF":
            assert abs(float(row[f"{c}_nT"]) - float(ref[f"{c}_nT"])) <= 0.05 + EPS
        for c in "ID":
            assert abs(float(row[f"{c}_deg"]) - float(ref[f"{c}_deg"])) <= 0.005 + EPS


def test_cli_csv_in_out(tmp_path, capsys):
    src = tmp_path / "in.csv"
    with open(src, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["site", "decimal_year", "lat_deg", "lon_deg", "height_km"])
        for k, r in enumerate(IGRF_NOAA):
            w.writerow([f"s{k}", r["date_decyear"], r["lat_deg"], r["lon_deg"], r["height_km"]])
    dst = tmp_path / "out.csv"
    rc, out, err = _cli(["--model", "IGRF14", "--csv", str(src), "--out", str(dst)], capsys)
    assert rc == 0 and out == "" and err == ""
    with open(dst, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(IGRF_NOAA) and rows[3]["site"] == "s3"
    for row, ref in zip(rows, IGRF_NOAA, strict=True):
        for c in "XYZHF":
            assert abs(float(row[f"{c}_nT"]) - float(ref[f"{c}_nT"])) <= 0.1


def test_cli_geocentric(capsys, igrf):
    rc, out, _ = _cli(["--model", "IGRF14", "--geocentric", "--point", "2020.0,30,40,6771.2"],
                      capsys)
    assert rc == 0
    row = next(csv.DictReader(out.splitlines()))
    assert "radius_km" in row
    b = 1e9 * igrf.b_ned_geocentric_T(2020.0, math.radians(30), math.radians(40), 6771.2e3)
    np.testing.assert_allclose([float(row[c]) for c in ("X_nT", "Y_nT", "Z_nT")], b, atol=1e-6)


@pytest.mark.parametrize(
    ("content", "extra", "message"),
    [
        (None, [], "cannot read"),
        ("decimal_year,lat_deg,lon_deg\n2025,0,0\n", [], "missing column(s) height_km"),
        ("decimal_year,lat_deg,lon_deg,height_km\n2025,abc,0,0\n", [], "in.csv:2: lat_deg 'abc'"),
        ("decimal_year,lat_deg,lon_deg,height_km\n2031,0,0,0\n", [], "use --extrapolate"),
        ("decimal_year,lat_deg,lon_deg,height_km\n2025,95,0,0\n", [], "outside [-90, 90]"),
        ("decimal_year,lat_deg,lon_deg,height_km\n2025,0,0,0\n", ["--geocentric"],
         "missing column(s) radius_km"),
        ("", [], "empty file"),
    ],
)
def test_cli_bad_input_exits_2(tmp_path, capsys, content, extra, message):
    src = tmp_path / "in.csv"
    if content is not None:
        src.write_text(content)
    rc, out, err = _cli(["--csv", str(src), *extra], capsys)
    assert rc == 2 and out == ""
    assert err.startswith(f"error: {src}") and message in err and err.count("\n") == 1


def test_cli_extrapolate_and_bad_point(capsys):
    rc, out, _ = _cli(["--point", "2031,0,0,0", "--extrapolate"], capsys)
    assert rc == 0 and len(out.splitlines()) == 2
    rc, _, err = _cli(["--point", "2025,0,0"], capsys)
    assert rc == 2 and err.startswith("error: --point #1")
