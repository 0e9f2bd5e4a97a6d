"""bench.astro.time and bench.astro.gmst against published values.

Sources of expected values (none computed with this code):
- Vallado, Fundamentals of Astrodynamics and Applications, 4th ed. (2013):
  Example 3-4 (Julian date), Example 3-5 (GMST), Example 3-7 (time scales).
- Meeus, Astronomical Algorithms, 2nd ed. (1998), Examples 12.a and 12.b (GMST).
- IERS Bulletin C (leap seconds): TAI-UTC = 32 s from 1999-01-01, 36 s from 2015-07-01,
  37 s from 2017-01-01 (the last one inserted at 2016-12-31T23:59:60).
- TT = TAI + 32.184 s exactly (IAU 1991 Resolution A4); J2000.0 = JD 2451545.0 TT =
  2000-01-01T12:00:00 TT (IAU 1976/1994).
- POSIX time: 2000-01-01T00:00:00Z = 946684800 s, 2017-01-01T00:00:00Z = 1483228800 s.
"""

import math

import erfa
import pytest

from bench.astro import erfa_kernels
from bench.astro.gmst import gmst82_rad, gmst_paper_after_rad, gmst_paper_rad
from bench.astro.time import Epoch, erfa_call

DAY_S = 86400.0


def jd_sum(pair):
    return pair[0] + pair[1]


def diff_s(a, b):
    """(a - b) in seconds for split Julian dates, without losing the fraction."""
    return ((a[0] - b[0]) + (a[1] - b[1])) * DAY_S


# ---- Julian date, constructors -------------------------------------------------------


def test_julian_date_vallado_example_3_4():
    # Vallado Ex. 3-4: 1996 October 26, 14:20 UT -> JD 2,450,383.09722222 (printed to 1e-8 d)
    ep = Epoch.from_utc(1996, 10, 26, 14, 20, 0.0)
    assert ep.jd_utc == pytest.approx(2450383.09722222, abs=1e-8)


def test_from_iso_matches_from_utc_and_formats_back():
    a = Epoch.from_iso("2026-03-20T12:00:00Z")
    b = Epoch.from_utc(2026, 3, 20, 12)
    assert a == b
    assert a.iso() == "2026-03-20T12:00:00.000Z"
    assert Epoch.from_iso("2026-03-20 12:00:00.25").iso(decimals=2) == "2026-03-20T12:00:00.25Z"
    assert Epoch.from_iso("2026-03-20").iso(0) == "2026-03-20T00:00:00Z"
    assert Epoch.from_iso("2026-03-20T12:00:00+00:00") == b


@pytest.mark.parametrize(
    "text",
    [
        "2026-03-20T12:00:00+02:00",  # not UTC
        "2026-13-01T00:00:00Z",  # month 13
        "2026-02-30T00:00:00Z",  # no 30 Feb
        "2026-02-30T23:59:60Z",  # no 30 Feb, leap-second branch
        "2026-03-20T24:00:00Z",  # hour 24
        "2026-03-20T12:60:00Z",  # minute 60
        "2017-12-31T23:59:60Z",  # no leap second at the end of 2017 (IERS Bulletin C)
        "2016-12-31T12:00:60Z",  # a leap second only at 23:59:60
        "20 March 2026",
        "",
    ],
)
def test_from_iso_rejects_bad_strings(text):
    with pytest.raises(ValueError, match="bad UTC time string"):
        Epoch.from_iso(text)


def test_leap_second_is_representable():
    # IERS Bulletin C 52: positive leap second 2016-12-31T23:59:60 UTC.
    ep = Epoch.from_iso("2016-12-31T23:59:60.5Z")
    assert ep.iso() == "2016-12-31T23:59:60.500Z"


# ---- time scales ---------------------------------------------------------------------


def test_tt_minus_utc_2026():
    # 37 leap seconds (Bulletin C, since 2017-01-01) + 32.184 s = 69.184 s.
    ep = Epoch.from_iso("2026-03-20T12:00:00Z")
    assert diff_s(ep.tt(), (ep.jd1_utc, ep.jd2_utc)) == pytest.approx(69.184, abs=1e-6)
    assert diff_s(ep.tai(), (ep.jd1_utc, ep.jd2_utc)) == pytest.approx(37.0, abs=1e-6)


def test_tt_minus_utc_before_and_after_2017_leap_second():
    # 36 s before 2017-01-01 and 37 s after (Bulletin C). (Not on 2016-12-31 itself: on a
    # leap-second day the UTC quasi-JD fraction spans 86401 s, so diff_s would not apply.)
    before = Epoch.from_iso("2016-12-30T12:00:00Z")
    after = Epoch.from_iso("2017-01-01T12:00:00Z")
    assert diff_s(before.tt(), (before.jd1_utc, before.jd2_utc)) == pytest.approx(68.184, abs=1e-6)
    assert diff_s(after.tt(), (after.jd1_utc, after.jd2_utc)) == pytest.approx(69.184, abs=1e-6)


def test_j2000_tt():
    # J2000.0 = 2000-01-01 12:00:00 TT = JD 2451545.0 TT. With TAI-UTC = 32 s (Bulletin C),
    # that instant is 12:00:00 - 64.184 s = 11:58:55.816 UTC.
    ep = Epoch.from_utc(2000, 1, 1, 11, 58, 55.816)
    t1, t2 = ep.tt()
    assert ((t1 - 2451545.0) + t2) * DAY_S == pytest.approx(0.0, abs=1e-6)


def test_time_scales_vallado_example_3_7():
    # Vallado Ex. 3-7: 2004 May 14, 10:43 MDT = 16:43:00 UTC, ΔAT = 32 s, ΔUT1 = -0.463326 s
    # -> JD_UT1 = 2453140.196522415, JD_TT = 2453140.19727065,
    #    T_TT = 0.043674121031 (Julian centuries from J2000), and T_UT1 = 0.043674100545
    #    (= (JD_UT1 - 2451545) / 36525 from the printed JD_UT1).
    ep = Epoch.from_utc(2004, 5, 14, 16, 43, 0.0, dut1_s=-0.463326)
    assert jd_sum(ep.ut1()) == pytest.approx(2453140.196522415, abs=1e-9)
    assert jd_sum(ep.tt()) == pytest.approx(2453140.19727065, abs=1e-8)
    t_tt = ((ep.tt()[0] - 2451545.0) + ep.tt()[1]) / 36525.0
    t_ut1 = ((ep.ut1()[0] - 2451545.0) + ep.ut1()[1]) / 36525.0
    assert t_tt == pytest.approx(0.043674121031, abs=1e-12)
    assert t_ut1 == pytest.approx(0.043674100545, abs=1e-12)


def test_dut1_bounds():
    with pytest.raises(ValueError):
        Epoch.from_utc(2026, 1, 1, dut1_s=1.5)


# ---- arithmetic ----------------------------------------------------------------------


def test_plus_seconds_across_leap_second():
    # Bulletin C 52: 23:59:59, 23:59:60, then 2017-01-01T00:00:00.
    ep = Epoch.from_iso("2016-12-31T23:59:59Z")
    assert ep.plus_seconds(1.0).iso() == "2016-12-31T23:59:60.000Z"
    assert ep.plus_seconds(2.0).iso() == "2017-01-01T00:00:00.000Z"
    later = Epoch.from_iso("2017-01-01T00:00:00Z")
    assert later.seconds_since(ep) == pytest.approx(2.0, abs=1e-6)


def test_plus_seconds_ordinary_day_and_back():
    ep = Epoch.from_iso("2026-03-20T12:00:00Z", dut1_s=0.1)
    later = ep.plus_seconds(3 * 3600 + 0.125)
    assert later.iso() == "2026-03-20T15:00:00.125Z"
    assert later.dut1_s == 0.1
    assert later.plus_seconds(-(3 * 3600 + 0.125)).iso(6) == "2026-03-20T12:00:00.000000Z"
    # one day of 86400 s, to well below a microsecond
    assert ep.plus_seconds(86400.0).seconds_since(ep) == pytest.approx(86400.0, abs=1e-6)


def test_decimal_year():
    # WMM/IGRF convention: year + (day_of_year - 1 + fraction) / days_in_year.
    # 2025-07-02T12:00 is day 183 (181 days in Jan-Jun) + 0.5 -> (182.5)/365 = 0.5 exactly.
    assert Epoch.from_iso("2025-07-02T12:00:00Z").decimal_year == pytest.approx(2025.5, abs=1e-12)
    assert Epoch.from_iso("2024-01-01T00:00:00Z").decimal_year == pytest.approx(2024.0, abs=1e-12)
    # 2024 is a leap year: 2024-12-31T12:00 = day 366 -> 2024 + 365.5/366.
    assert Epoch.from_iso("2024-12-31T12:00:00Z").decimal_year == pytest.approx(
        2024 + 365.5 / 366, abs=1e-12
    )


def test_unix_ns():
    # POSIX: 2000-01-01T00:00:00Z = 946684800 s; 2017-01-01T00:00:00Z = 1483228800 s.
    assert Epoch.from_iso("2000-01-01T00:00:00Z").unix_ns() == 946_684_800 * 10**9
    assert Epoch.from_iso("2017-01-01T00:00:00Z").unix_ns() == 1_483_228_800 * 10**9
    assert Epoch.from_iso("2017-01-01T00:00:00.123456789Z").unix_ns() == 1_483_228_800_123_456_789
    # The leap second 23:59:60.5 has no POSIX value of its own; it maps to 00:00:00.5.
    assert Epoch.from_iso("2016-12-31T23:59:60.5Z").unix_ns() == 1_483_228_800_500_000_000


# ---- GMST ----------------------------------------------------------------------------


def test_gmst82_vallado_example_3_5():
    # Vallado Ex. 3-5: 1992 August 20, 12:14 UT1 -> θ_GMST = 152.578787810 deg.
    ep = Epoch.from_utc(1992, 8, 20, 12, 14, 0.0)  # dut1 = 0 so UT1 = the given time
    assert math.degrees(gmst82_rad(ep)) == pytest.approx(152.578787810, abs=1e-6)


def test_gmst_paper_vallado_example_3_5():
    # Same reference. The corrected Eqs. 41-43 agree with IAU-82 to < 1e-8 deg (docstring);
    # the textbook's 9 decimals leave 1e-6 deg for its own rounding.
    ep = Epoch.from_utc(1992, 8, 20, 12, 14, 0.0)
    assert math.degrees(gmst_paper_rad(ep)) == pytest.approx(152.578787810, abs=1e-6)
    assert gmst_paper_rad(ep) == pytest.approx(gmst82_rad(ep), abs=math.radians(1e-8))


@pytest.mark.parametrize("gmst", [gmst82_rad, gmst_paper_rad])
def test_gmst_meeus_examples_12a_12b(gmst):
    # Meeus Ex. 12.a: 1987 April 10, 0h UT -> 13h10m46.3668s = 197.693195 deg.
    # Meeus Ex. 12.b: 1987 April 10, 19:21:00 UT -> 128.7378734 deg.
    a = Epoch.from_utc(1987, 4, 10, 0, 0, 0.0)
    b = Epoch.from_utc(1987, 4, 10, 19, 21, 0.0)
    theta_a = (13 + 10 / 60 + 46.3668 / 3600) * 15.0
    assert math.degrees(gmst(a)) == pytest.approx(theta_a, abs=2e-6)  # 0.0001 s of time
    assert math.degrees(gmst(b)) == pytest.approx(128.7378734, abs=1e-6)


def test_gmst82_at_j2000():
    # GMST at JD 2451545.0 UT1 = 67310.54841 s of time = 280.46061837504 deg
    # (Meeus Eq. 12.4 constant term; Vallado's θ_GMST constant).
    ep = Epoch.from_utc(2000, 1, 1, 12, 0, 0.0)
    assert math.degrees(gmst82_rad(ep)) == pytest.approx(280.46061837504, abs=1e-9)


def test_erfa_call_is_the_wrapper():
    """The ufunc path returns the wrapper's values exactly and leaves a bad status to it:
    ERFA's own warning for a dubious year (utctai's status +1)."""
    import erfa

    for name, args in [("utctai", (2461119.5, 0.25)), ("taiutc", (2461119.5, 0.75)),
                       ("taitt", (2451544.5, 0.5)), ("utcut1", (2457753.5, 0.9, -0.4)),
                       ("jd2cal", (2461119.5, 0.3)), ("cal2jd", (2026, 3, 20))]:
        assert tuple(erfa_call(name, *args)) == tuple(getattr(erfa, name)(*args)), name
    with pytest.warns(erfa.ErfaWarning, match="dubious year"):
        erfa_call("utctai", 2.0e6, 0.5)


def test_erfa_kernels_are_the_wrapper():
    """The compiled entry points (`erfa_kernels`) call the same C routines: the wrapper's
    values exactly, and its status (+1, dubious year) as a number."""
    assert erfa_kernels.taiutc(2461119.5, 0.75) == (*erfa.taiutc(2461119.5, 0.75), 0)
    assert erfa_kernels.utcut1(2457753.5, 0.9, -0.4) == (*erfa.utcut1(2457753.5, 0.9, -0.4), 0)
    assert erfa_kernels.jd2cal(2461119.5, 0.3) == (*erfa.jd2cal(2461119.5, 0.3), 0)
    assert erfa_kernels.cal2jd(2026, 3, 20) == (*erfa.cal2jd(2026, 3, 20), 0)
    assert erfa_kernels.taiutc(2.0e6, 0.5)[2] == 1


def test_erfa_kernels_refuse_a_library_without_the_routines():
    """A library that does not export the ERFA routines stops the import with a clear error
    (a compiled call to an unresolved symbol would crash the process instead)."""
    import ctypes.util

    with pytest.raises(ImportError, match="does not export eraTaiutc"):
        erfa_kernels._register(ctypes.util.find_library("m"))


def test_compiled_onboard_gmst_is_the_python_chain():
    """`gmst_paper_after_rad(e, dt)` is `gmst_paper_rad(e.plus_seconds(dt))` bit for bit:
    random epochs 1990-2028 (ERFA's quiet range, so the compiled path: its `ok` checked)
    with DUT1 and offsets of either sign up to 30 days, across the leap second of
    2016-12-31, and (through the Python path, with ERFA's warning) in a dubious year."""
    import numpy as np

    from bench.astro.gmst import _gmst_after

    rng = np.random.default_rng(7)
    for _ in range(2000):
        e = Epoch.from_utc(int(rng.integers(1990, 2029)), int(rng.integers(1, 13)),
                           int(rng.integers(1, 29)), int(rng.integers(0, 24)),
                           int(rng.integers(0, 60)), float(rng.uniform(0, 60)),
                           dut1_s=float(rng.uniform(-0.9, 0.9)))
        dt = float(rng.choice([rng.uniform(-30 * DAY_S, 30 * DAY_S), rng.integers(0, 20000)]))
        assert _gmst_after(*e.tai(), dt, e.dut1_s)[1]
        assert gmst_paper_after_rad(e, dt) == gmst_paper_rad(e.plus_seconds(dt))
    leap = Epoch.from_iso("2016-12-31T23:59:55Z")
    for dt in np.arange(0.0, 10.0, 0.25):
        assert gmst_paper_after_rad(leap, dt) == gmst_paper_rad(leap.plus_seconds(dt))
    old = Epoch(2.0e6, 0.5)
    with pytest.warns(erfa.ErfaWarning, match="dubious year"):
        assert gmst_paper_after_rad(old, 10.0) == gmst_paper_rad(old.plus_seconds(10.0))


def test_tai_is_kept_on_the_instance_without_changing_equality():
    """`Epoch.tai` is ERFA's utctai, computed once per instance; the cache is no field, so
    an epoch that has converted equals (and hashes like) one that has not."""
    a, b = Epoch.from_iso("2016-12-31T23:59:59.5Z"), Epoch.from_iso("2016-12-31T23:59:59.5Z")
    t1, t2 = erfa.utctai(a.jd1_utc, a.jd2_utc)
    assert a.tai() == (float(t1), float(t2)) and a.tai() is a.tai()
    assert a == b and hash(a) == hash(b) and repr(a) == repr(b)


def test_after_the_leap_second_table_one_note_and_erfas_values(monkeypatch, caplog):
    """From 2029 ERFA calls pyerfa 2.0.1's leap-second table "dubious" (status +1) and warns
    at every call site; the bench takes ERFA's own values and notes it once: no
    ErfaWarning, the wrapper's numbers (TAI - UTC = 37 s, the table's last step of
    2017-01-01, IERS Bulletin C), and one log line. Before 1960 the warning stays
    (`test_erfa_call_is_the_wrapper`)."""
    import logging
    import warnings

    import bench.astro.time as time_module

    monkeypatch.setattr(time_module, "_noted_horizon", False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", erfa.ErfaWarning)
        want_utc = erfa.dtf2d("UTC", 2029, 6, 1, 0, 0, 0.0)
        want_tai = erfa.utctai(*want_utc)
        want_ut1 = erfa.utcut1(*want_utc, 0.2)
    with warnings.catch_warnings(record=True) as seen, \
            caplog.at_level(logging.WARNING, logger="bench.astro.time"):
        warnings.simplefilter("always")
        inside = Epoch.from_iso("2026-03-20T12:00:00Z")  # inside the table: nothing to note
        assert inside.plus_seconds(60.0).iso() == "2026-03-20T12:01:00.000Z" and not caplog.records
        e = Epoch.from_iso("2029-06-01T00:00:00Z", dut1_s=0.2)
        later = e.plus_seconds(3600.5)
        got = ((e.jd1_utc, e.jd2_utc), e.tai(), e.ut1(), later.iso())
    assert not [w for w in seen if issubclass(w.category, erfa.ErfaWarning)]
    assert got[:3] == (want_utc, want_tai, want_ut1)
    assert got[3] == "2029-06-01T01:00:00.500Z"  # no leap second in the hour, by the table
    assert (e.tai()[0] - e.jd1_utc + e.tai()[1] - e.jd2_utc) * DAY_S == pytest.approx(37.0)
    notes = [r for r in caplog.records if "leap-second table" in r.getMessage()]
    assert len(notes) == 1 and "2029-06-01" in notes[0].getMessage()
