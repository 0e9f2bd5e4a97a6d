"""``bench field``: evaluate a field model at points, for checking against NOAA's calculators.

Points come from the command line (``--point YEAR,LAT,LON,H``, repeatable) or from a CSV file
(``--csv``) with the columns ``decimal_year, lat_deg, lon_deg, height_km`` (WGS-84 geodetic
latitude, height above the ellipsoid) or, with ``--geocentric``, ``decimal_year, lat_deg,
lon_deg, radius_km`` (geocentric latitude and radius). Output is CSV (stdout or ``--out``):
the input columns, then X_nT, Y_nT, Z_nT (north, east, down — geodetic NED, or geocentric
north/east/down with ``--geocentric``), H_nT, F_nT, I_deg (inclination, positive down) and
D_deg (declination, positive east). Bad input exits 2 with one line ``error: FILE: ...``.
"""

import argparse
import csv
import io
import math
import sys

from bench.geomag.models import MODEL_NAMES, OutsideValidity, load_field_model

EXIT_OK, EXIT_BAD_INPUT = 0, 2
OUTPUT_COLUMNS = ("X_nT", "Y_nT", "Z_nT", "H_nT", "F_nT", "I_deg", "D_deg")


class _BadInput(Exception):
    """Bad user input; the message is the one line printed after ``error: ``."""


def add_field_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``field`` sub-command to an argparse ``subparsers`` object (sets ``func``)."""
    p = subparsers.add_parser(
        "field", help="evaluate a geomagnetic field model at points (CSV out)",
        description=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--model", choices=MODEL_NAMES, default="WMM2025",
                   help="field model (default WMM2025)")
    p.add_argument("--nmax", type=int, default=None, help="truncate at this degree")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--point", action="append", metavar="YEAR,LAT,LON,H",
                     help="decimal year, latitude (deg), east longitude (deg), height above "
                          "WGS-84 (km) or, with --geocentric, radius (km); repeatable")
    src.add_argument("--csv", metavar="FILE", help="CSV file of points (see above)")
    p.add_argument("--geocentric", action="store_true",
                   help="inputs are geocentric latitude and radius_km; output geocentric NED")
    p.add_argument("--extrapolate", action="store_true",
                   help="allow dates outside the model's validity (logged)")
    p.add_argument("--out", metavar="FILE", help="write the CSV here instead of stdout")
    p.set_defaults(func=field_command)
    return p


def _columns(geocentric: bool) -> tuple[str, ...]:
    return ("decimal_year", "lat_deg", "lon_deg", "radius_km" if geocentric else "height_km")


def _number(text: str, where: str, col: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise _BadInput(f"{where}: {col} {text!r} is not a number") from None
    if not math.isfinite(v):
        raise _BadInput(f"{where}: {col} {text!r} is not finite")
    return v


def _points_from_args(points: list[str], cols) -> tuple[list[str], list[tuple[list[str], str]]]:
    rows = []
    for k, text in enumerate(points, start=1):
        parts = [s.strip() for s in text.split(",")]
        if len(parts) != 4:
            raise _BadInput(f"--point #{k} {text!r}: expected 4 values {','.join(cols)}")
        rows.append((parts, f"--point #{k}"))
    return list(cols), rows


def _points_from_csv(path: str, cols) -> tuple[list[str], list[tuple[list[str], str]]]:
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise _BadInput(f"{path}: cannot read: {getattr(exc, 'strerror', None) or exc}") from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        raise _BadInput(f"{path}: empty file (expected a header {','.join(cols)})")
    header = [h.strip() for h in header]
    missing = [c for c in cols if c not in header]
    if missing:
        raise _BadInput(f"{path}: missing column(s) {', '.join(missing)} "
                        f"(expected {','.join(cols)})")
    rows = []
    for line_no, row in enumerate(reader, start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise _BadInput(f"{path}:{line_no}: {len(row)} fields, header has {len(header)}")
        rows.append(([cell.strip() for cell in row], f"{path}:{line_no}"))
    return header, rows


def _evaluate(model, values, geocentric: bool, extrapolate: bool, where: str):
    year, lat_deg, lon_deg, hr_km = values
    if not -90.0 <= lat_deg <= 90.0:
        raise _BadInput(f"{where}: lat_deg {lat_deg:g} outside [-90, 90]")
    if geocentric and hr_km <= 0.0:
        raise _BadInput(f"{where}: radius_km {hr_km:g} must be > 0")
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    evaluate = model.b_ned_geocentric_T if geocentric else model.b_ned_geodetic_T
    try:
        b = evaluate(year, lat, lon, hr_km * 1e3, allow_extrapolation=extrapolate)
    except OutsideValidity as exc:
        lo, hi = model.valid_years
        raise _BadInput(f"{where}: {model.name} is valid {lo:g}-{hi:g}, decimal_year {year:g} "
                        "is outside (use --extrapolate to evaluate anyway)") from exc
    x, y, z = (1e9 * float(c) for c in b)
    h = math.hypot(x, y)
    f = math.sqrt(h * h + z * z)
    return (x, y, z, h, f, math.degrees(math.atan2(z, h)), math.degrees(math.atan2(y, x)))


def _run(args) -> str:
    cols = _columns(args.geocentric)
    if args.csv is not None:
        header, rows = _points_from_csv(args.csv, cols)
        index = [header.index(c) for c in cols]
    else:
        header, rows = _points_from_args(args.point, cols)
        index = [0, 1, 2, 3]
    try:
        model = load_field_model(args.model, args.nmax)
    except (ValueError, FileNotFoundError) as exc:
        raise _BadInput(f"--model {args.model}: {exc}") from None
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow([*header, *OUTPUT_COLUMNS])
    for cells, where in rows:
        values = [_number(cells[i], where, c) for i, c in zip(index, cols, strict=True)]
        res = _evaluate(model, values, args.geocentric, args.extrapolate, where)
        w.writerow([*cells, *(f"{v:.6f}" for v in res)])
    return out.getvalue()


def field_command(args) -> int:
    """Handler of ``bench field``: 0 on success, 2 (one ``error:`` line on stderr) on bad input."""
    try:
        text = _run(args)
        if args.out:
            try:
                with open(args.out, "w", encoding="utf-8", newline="") as f:
                    f.write(text)
            except OSError as exc:
                raise _BadInput(f"{args.out}: cannot write: {exc.strerror or exc}") from None
        else:
            sys.stdout.write(text)
    except _BadInput as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (``python -m bench.geomag.cli field ...``)."""
    parser = argparse.ArgumentParser(prog="bench")
    add_field_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
