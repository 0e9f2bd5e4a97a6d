"""Astronomical time: an immutable UTC epoch with TAI, TT and UT1 views.

The ``Epoch`` is for astronomy (frames, ephemerides, field-model dates). The simulation
clock that schedules tasks and stamps logs is an integer count of nanoseconds from the
scenario epoch (bench/sim); ``epoch0.plus_seconds(t_ns * 1e-9)`` converts one to the other.

Time scales (SOFA "Time Scale and Calendar Tools", 2021; Vallado 4th ed. section 3.5):
- UTC is stored as a SOFA *quasi* Julian date split in two doubles (``jd1_utc`` = the
  preceding 0h, ``jd2_utc`` = fraction of the UTC day, which on a leap-second day spans
  86401 s). All conversions go through ERFA (``dtf2d``, ``utctai``, ``taitt``, ``utcut1``).
- TAI = UTC + ΔAT (leap seconds from ERFA's built-in table; 37 s since 2017-01-01).
- TT = TAI + 32.184 s.
- UT1 = UTC + DUT1, with DUT1 = UT1 − UTC given by the caller (IERS Bulletin A); 0 by
  default, i.e. UT1 ≈ UTC within 0.9 s (an Earth-rotation error of up to 14 arcsec).
"""

import contextlib
import datetime as _dt
import logging
import math
import re
import warnings
from dataclasses import dataclass

import erfa

from bench.astro.constants import SECONDS_PER_DAY

log = logging.getLogger(__name__)

J2000_JD = 2451545.0
# the routines whose status +1 is ERFA's "dubious year", their date (UTC or TAI) first
_DUBIOUS_YEAR = frozenset({"utctai", "utcut1", "taiutc"})
_noted_horizon = False


def past_leap_second_table(jd: float) -> bool:
    """Whether ERFA's "dubious year" (a status +1 it gave) at this UTC or TAI Julian date is
    the one after its leap-second table: ERFA flags dates more than five years past the
    table's release (from 2029 with pyerfa 2.0.1), and before 1960, where UTC had no leap
    seconds. After the table, ΔAT is its last value (37 s since 2017-01-01): noted once a
    process through the log (`_note_after_table`), not as one ERFA warning per call site."""
    if jd <= J2000_JD:
        return False
    if not _noted_horizon:  # the date worked out only for the note: this is per call
        _note_after_table(*erfa.ufunc.jd2cal(jd, 0.0)[:3])
    return True


def _note_after_table(year: int, month: int, day: int) -> None:
    global _noted_horizon
    if not _noted_horizon:
        _noted_horizon = True
        log.warning("UTC %04d-%02d-%02d is after ERFA's leap-second table (its \"dubious "
                    "year\"): TAI - UTC taken as the table's last value, %.0f s (a newer "
                    "pyerfa carries a newer table)", year, month, day,
                    erfa.ufunc.dat(year, month, day, 0.0)[0])


def erfa_call(name: str, *args):
    """``erfa.<name>(*args)`` through its ufunc: the same C routine without the wrapper's
    broadcasting and status checks (~4 us a call; the loop converts times every cycle). A
    non-zero status goes through the wrapper, which raises or warns as it always did, but
    for a dubious year after the leap-second table (`past_leap_second_table`)."""
    *out, status = getattr(erfa.ufunc, name)(*args)
    if status:
        if status == 1 and name in _DUBIOUS_YEAR and past_leap_second_table(args[0] + args[1]):
            return out
        return getattr(erfa, name)(*args)
    return out


@contextlib.contextmanager
def _quiet_after_table(year: int, month: int, day: int):
    """ERFA's dubious-year warning silenced (and noted once) on a UTC date it flags after
    its leap-second table (``erfa.dat``'s status +1 from 2000 on): the wrapper calls of
    parsing and formatting."""
    _, status = erfa.ufunc.dat(year, month, day, 0.0)
    if status != 1 or year < 2000:
        yield
        return
    _note_after_table(year, month, day)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*dubious year", category=erfa.ErfaWarning)
        yield


_ISO_RE = re.compile(
    r"^\s*(\d{4})-(\d{2})-(\d{2})"
    r"(?:[T ](\d{2}):(\d{2})(?::(\d{2}(?:\.\d+)?))?)?"
    r"\s*(Z|z|UTC|[+-]00:?00)?\s*$"
)


def _normalize(jd1: float, jd2: float) -> tuple[float, float]:
    """Shift whole days so that jd1 is a 0h epoch (x.5) and 0 <= jd2 < 1."""
    base = math.floor(jd1 - 0.5) + 0.5
    jd2 = (jd1 - base) + jd2
    n = math.floor(jd2)
    return base + n, jd2 - n


def _dtf2d_utc(year: int, month: int, day: int, hour: int, minute: int, second: float):
    """erfa.dtf2d on UTC, with erfa's errors and 'after end of day' turned into ValueError."""
    where = f"{year:04d}-{month:02d}-{day:02d} {hour:02d}:{minute:02d}:{second!r}"
    if not (0 <= hour <= 23 and 0 <= minute <= 59 and 0.0 <= second < 61.0):
        raise ValueError(f"invalid UTC time of day {where}")
    try:
        with _quiet_after_table(year, month, day):
            if second >= 60.0:
                # Only inside a positive leap second: 23:59:60.x on a day 86401 s long.
                d0, _ = erfa.dtf2d("UTC", year, month, day, 0, 0, 0.0)
                leap_s = erfa.dat(*erfa.jd2cal(d0, 1.0)[:3], 0.0) - \
                    erfa.dat(year, month, day, 0.0)
                if not (hour == 23 and minute == 59 and second < 60.0 + leap_s):
                    raise ValueError(f"second >= 60 outside a leap second in UTC {where}")
            d1, d2 = erfa.dtf2d("UTC", year, month, day, hour, minute, second)
    except erfa.ErfaError as exc:
        raise ValueError(f"invalid UTC date {where}: {exc}") from None
    return float(d1), float(d2)


@dataclass(frozen=True)
class Epoch:
    """A UTC instant as a split quasi Julian date, plus DUT1 = UT1 − UTC (s)."""

    jd1_utc: float
    jd2_utc: float
    dut1_s: float = 0.0

    def __post_init__(self):
        if not all(math.isfinite(x) for x in (self.jd1_utc, self.jd2_utc, self.dut1_s)):
            raise ValueError(f"non-finite Epoch {self!r}")
        if abs(self.dut1_s) > 1.0:
            raise ValueError(f"|UT1-UTC| must be <= 1 s (IERS keeps it < 0.9 s), got {self.dut1_s}")

    # ---- constructors -------------------------------------------------------------
    @classmethod
    def from_utc(
        cls,
        year: int,
        month: int,
        day: int,
        hour: int = 0,
        minute: int = 0,
        second: float = 0.0,
        dut1_s: float = 0.0,
    ) -> "Epoch":
        """Epoch from a UTC calendar date and time (``erfa.dtf2d``; leap second 23:59:60 ok).

        >>> Epoch.from_utc(2000, 1, 1, 12).jd_utc
        2451545.0
        """
        d1, d2 = _dtf2d_utc(int(year), int(month), int(day), int(hour), int(minute), second)
        return cls(*_normalize(d1, d2), float(dut1_s))

    @classmethod
    def from_iso(cls, text: str, dut1_s: float = 0.0) -> "Epoch":
        """Epoch from an ISO 8601 UTC string, e.g. ``"2026-03-20T12:00:00Z"``.

        Accepts ``YYYY-MM-DD[THH:MM[:SS[.fff]]]`` with an optional ``Z``/``UTC``/``+00:00``
        suffix; any other time zone or format raises ValueError.

        >>> Epoch.from_iso("2026-03-20T12:00:00Z").iso()
        '2026-03-20T12:00:00.000Z'
        """
        m = _ISO_RE.match(text) if isinstance(text, str) else None
        if m is None:
            raise ValueError(
                f"bad UTC time string {text!r}: expected ISO 8601 like "
                "'2026-03-20T12:00:00Z' (UTC only; 'Z' or '+00:00' suffix optional)"
            )
        y, mo, d, h, mi, s, _ = m.groups()
        try:
            return cls.from_utc(
                int(y), int(mo), int(d), int(h or 0), int(mi or 0), float(s or 0.0), dut1_s
            )
        except ValueError as exc:
            raise ValueError(f"bad UTC time string {text!r}: {exc}") from None

    # ---- arithmetic ---------------------------------------------------------------
    def plus_seconds(self, dt_s: float) -> "Epoch":
        """The epoch ``dt_s`` SI seconds later (negative for earlier).

        Elapsed time is counted in TAI, so leap seconds are respected: 2016-12-31T23:59:59
        plus 2 s is 2017-01-01T00:00:00 (23:59:60 in between). DUT1 is kept unchanged.
        For a sim clock, add to a fixed start epoch rather than chaining small steps.
        """
        t1, t2 = self.tai()
        t1, t2 = _normalize(t1, t2 + dt_s / SECONDS_PER_DAY)
        u1, u2 = erfa_call("taiutc", t1, t2)
        return Epoch(*_normalize(float(u1), float(u2)), self.dut1_s)

    def seconds_since(self, other: "Epoch") -> float:
        """Elapsed SI seconds from ``other`` to ``self`` (via TAI, leap seconds counted)."""
        a1, a2 = self.tai()
        b1, b2 = other.tai()
        return ((a1 - b1) + (a2 - b2)) * SECONDS_PER_DAY

    # ---- time scales --------------------------------------------------------------
    def tai(self) -> tuple[float, float]:
        """TAI as a split Julian date (``erfa.utctai``; kept on the instance: a run's start
        epoch is converted at every `plus_seconds`)."""
        tai = self.__dict__.get("_tai")
        if tai is None:
            t1, t2 = erfa_call("utctai", self.jd1_utc, self.jd2_utc)
            tai = (float(t1), float(t2))
            object.__setattr__(self, "_tai", tai)  # a cache, not a field: eq and hash ignore it
        return tai

    def tt(self) -> tuple[float, float]:
        """TT as a split Julian date (``erfa.utctai`` then ``erfa.taitt``)."""
        t1, t2 = erfa_call("taitt", *self.tai())
        return float(t1), float(t2)

    def ut1(self) -> tuple[float, float]:
        """UT1 as a split Julian date (``erfa.utcut1`` with ``dut1_s``)."""
        u1, u2 = erfa_call("utcut1", self.jd1_utc, self.jd2_utc, self.dut1_s)
        return float(u1), float(u2)

    @property
    def jd_utc(self) -> float:
        """UTC quasi Julian date as one float (~40 µs resolution; use the split for precision)."""
        return self.jd1_utc + self.jd2_utc

    @property
    def decimal_year(self) -> float:
        """UTC decimal year as the WMM/IGRF software uses it:
        ``year + (day_of_year - 1 + fraction_of_day) / days_in_year`` (365 or 366).

        >>> round(Epoch.from_iso("2025-07-02T12:00:00Z").decimal_year, 12)
        2025.5
        """
        iy, im, iday, fd = erfa.jd2cal(self.jd1_utc, self.jd2_utc)
        iy, im, iday = int(iy), int(im), int(iday)
        doy = _dt.date(iy, im, iday).timetuple().tm_yday
        ndays = 366 if _dt.date(iy, 12, 31).timetuple().tm_yday == 366 else 365
        return iy + (doy - 1 + float(fd)) / ndays

    # ---- output -------------------------------------------------------------------
    def _fields(self, decimals: int):
        with _quiet_after_table(*erfa.ufunc.jd2cal(self.jd1_utc, self.jd2_utc)[:3]):
            iy, im, iday, hmsf = erfa.d2dtf("UTC", decimals, self.jd1_utc, self.jd2_utc)
        hms = tuple(int(hmsf[k]) for k in ("h", "m", "s", "f"))
        return (int(iy), int(im), int(iday), *hms)

    def iso(self, decimals: int = 3) -> str:
        """ISO 8601 UTC string with ``decimals`` digits of seconds (0-9), e.g.
        ``'2016-12-31T23:59:60.500Z'`` inside a leap second (``erfa.d2dtf``)."""
        if not 0 <= decimals <= 9:
            raise ValueError(f"decimals must be 0..9, got {decimals}")
        y, mo, d, h, mi, s, f = self._fields(decimals)
        frac = f".{f:0{decimals}d}" if decimals else ""
        return f"{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}{frac}Z"

    def unix_ns(self) -> int:
        """Integer nanoseconds since 1970-01-01T00:00:00 UTC, POSIX style (every day is
        86400 s; a leap second 23:59:60.x maps onto the next day's 00:00:00.x)."""
        y, mo, d, h, mi, s, f = self._fields(9)
        days = (_dt.date(y, mo, d) - _dt.date(1970, 1, 1)).days
        return ((days * 86400 + h * 3600 + mi * 60 + s) * 1_000_000_000) + f

    def __str__(self) -> str:
        return self.iso()
