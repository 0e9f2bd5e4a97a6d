"""``bench gains``: design the PD gains (paper Eqs 19-35) and print the loop's figures.

The lead wires it into ``bench/cli.py`` with ``add_gains_parser(sub)``. Units are converted
here, at the edge: the options take kg m², km, minutes, µN m, degrees and seconds; the
design and analysis (``bench.fsw.control.gains``) are SI.

Defaults, all from the paper:
- inertia: Table XVII, 3.78, 3.80, 1.21 kg m².
- orbit: 500 km circular (the paper's LEO is 90-97 min; 500 km is 94.6 min).
- disturbance: the sum of Table IX's worst-case torques, 0.4304 + 0.4374 + 50.0077 +
  15.8053 = 66.6808 µN m, on every axis (all four worst cases about one axis at once). The
  paper's Table X sizing used the magnetic term alone (50.0077 µN m): pass
  ``--disturbance-uNm 50.0077`` for that.
- allowed error: the paper prints no number for the allowed steady-state error θ_ss of
  Eqs 18-29; the coarse law's requirement is ADC-3, coarse control within [40] deg per
  axis (Table I), so 40 deg is the default. The fine law (ADC-4) would use 3 deg.
- control period 1 s with one period of computation delay, zero-order hold.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
from bench.fsw.control.gains import (
    AXES,
    DAMPING_SQRT2_2,
    closed_loop_eigen,
    design_pd_gains,
    linear_model,
    mean_motion_radps,
    orbit_coefficients,
    principal_moments,
    sampled_data_analysis,
)

DEFAULT_INERTIA = "3.78,3.80,1.21"  # Table XVII, kg m^2
DEFAULT_ALTITUDE_KM = 500.0
TABLE_IX_UNM = (0.4304, 0.4374, 50.0077, 15.8053)  # GG, SRP, magnetic, aero, µN m
DEFAULT_DISTURBANCE_UNM = sum(TABLE_IX_UNM)  # 66.6808 µN m
DEFAULT_ALLOWED_ERROR_DEG = 40.0  # ADC-3 (coarse control within [40] deg per axis)
DEFAULT_PERIOD_S = 1.0

EXIT_OK, EXIT_BAD_INPUT = 0, 2  # as bench.verify.results (fsw may not import it)


class _BadInput(ValueError):
    pass


def add_gains_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``gains`` sub-command to an argparse subparsers object; returns its parser."""
    p = subparsers.add_parser(
        "gains", help="design the PD attitude gains and show eigenvalues and margins",
        description="Design the PD gains of the paper's Eqs 19-35 (corrected, DESIGN §5) for "
        "a constant disturbance torque and an allowed steady-state error with damping √2/2; "
        "print the gains, the continuous closed-loop eigenvalues and the sampled-data poles "
        "and margins (ZOH, one period of computation delay).")
    p.add_argument("--inertia", default=DEFAULT_INERTIA, metavar="IXX,IYY,IZZ",
                   help=f"principal moments, kg m^2 (default {DEFAULT_INERTIA}, Table XVII)")
    orbit = p.add_mutually_exclusive_group()
    orbit.add_argument("--altitude-km", metavar="KM",
                       help=f"circular orbit altitude (default {DEFAULT_ALTITUDE_KM:g} km)")
    orbit.add_argument("--period-min", metavar="MIN", help="orbit period instead of altitude")
    p.add_argument("--disturbance-uNm", default=f"{DEFAULT_DISTURBANCE_UNM:.4f}",
                   metavar="T or T1,T2,T3",
                   help="constant disturbance torque per axis, µN m (default "
                        f"{DEFAULT_DISTURBANCE_UNM:.4f}: Table IX worst cases summed)")
    p.add_argument("--allowed-error-deg", default=f"{DEFAULT_ALLOWED_ERROR_DEG:g}",
                   metavar="E or E1,E2,E3",
                   help="allowed steady-state error per axis, deg (default "
                        f"{DEFAULT_ALLOWED_ERROR_DEG:g}: ADC-3 coarse control)")
    p.add_argument("--damping", default=None, metavar="ZETA",
                   help="closed-loop damping ratio (default √2/2)")
    p.add_argument("--period-s", default=f"{DEFAULT_PERIOD_S:g}", metavar="S",
                   help=f"control period (default {DEFAULT_PERIOD_S:g} s)")
    p.add_argument("--delay-periods", default="1", metavar="N",
                   help="computation delay in control periods (default 1)")
    p.add_argument("--no-gg-credit", action="store_true",
                   help="do not count gravity-gradient stiffness toward the steady-state "
                        "requirement (kp >= T_d/e on every axis)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=run_gains)
    return p


def _numbers(text: str, option: str, count: tuple[int, ...]) -> np.ndarray:
    try:
        values = [float(x) for x in str(text).split(",")]
    except ValueError:
        raise _BadInput(f"{option}: expected {' or '.join(map(str, count))} comma-separated "
                        f"numbers, got {text!r}") from None
    if len(values) not in count:
        raise _BadInput(f"{option}: expected {' or '.join(map(str, count))} comma-separated "
                        f"numbers, got {len(values)} in {text!r}")
    arr = np.array(values)
    if not np.all(np.isfinite(arr)):
        raise _BadInput(f"{option}: values must be finite, got {text!r}")
    return arr


def _positive(text: str, option: str, count=(1, 3)) -> np.ndarray:
    arr = _numbers(text, option, count)
    if not np.all(arr > 0.0):
        raise _BadInput(f"{option}: values must be > 0, got {text!r}")
    return arr


def _finite(x: float):
    """JSON-safe float: inf/nan become None."""
    return float(x) if math.isfinite(x) else None


def _complex(z: complex) -> dict:
    return {"re": _finite(z.real), "im": _finite(z.imag)}


def compute(args) -> dict:
    """The design and analysis for parsed arguments, as a JSON-ready dict (SI + edges)."""
    J = _positive(args.inertia, "--inertia", (3,))
    try:
        J = principal_moments(J)
    except ValueError as exc:
        raise _BadInput(f"--inertia: {exc}") from None
    if args.period_min is not None:
        period_orbit_s = float(_positive(args.period_min, "--period-min", (1,))[0]) * 60.0
        n = 2.0 * math.pi / period_orbit_s
        altitude_m = (MU_EARTH_M3PS2 / n**2) ** (1.0 / 3.0) - R_EARTH_M
    else:
        alt = DEFAULT_ALTITUDE_KM if args.altitude_km is None else args.altitude_km
        altitude_m = float(_numbers(alt, "--altitude-km", (1,))[0]) * 1e3
        if altitude_m <= -R_EARTH_M + 1.0:
            raise _BadInput(f"--altitude-km: {alt} is inside the Earth")
        n = mean_motion_radps(altitude_m)
        period_orbit_s = 2.0 * math.pi / n
    Td_Nm = _positive(args.disturbance_uNm, "--disturbance-uNm") * 1e-6
    e_rad = np.radians(_positive(args.allowed_error_deg, "--allowed-error-deg"))
    if np.any(e_rad >= math.pi / 2):
        raise _BadInput("--allowed-error-deg: must be below 90 deg (linear design)")
    xi = DAMPING_SQRT2_2 if args.damping is None else \
        float(_positive(args.damping, "--damping", (1,))[0])
    if xi >= 1.0:
        raise _BadInput(f"--damping: must be in (0, 1), got {args.damping}")
    T = float(_positive(args.period_s, "--period-s", (1,))[0])
    try:
        D = int(args.delay_periods)
    except ValueError:
        raise _BadInput(f"--delay-periods: expected a whole number, got {args.delay_periods!r}"
                        ) from None
    if D < 0:
        raise _BadInput(f"--delay-periods: must be >= 0, got {D}")

    gains = design_pd_gains(J, n, Td_Nm, e_rad, xi, gravity_gradient_credit=not args.no_gg_credit)
    co = orbit_coefficients(J, n)
    A_cl, B = linear_model(J, n, gains)
    Td3 = np.broadcast_to(Td_Nm, (3,))
    ss = np.linalg.solve(A_cl, -B @ Td3)[:3]  # steady state under the design disturbance
    modes = closed_loop_eigen(J, n, gains)
    sd = sampled_data_analysis(J, n, gains, T, D)
    return {
        "inputs": {
            "inertia_kgm2": J.tolist(), "altitude_km": altitude_m / 1e3,
            "orbit_period_min": period_orbit_s / 60.0, "mean_motion_radps": n,
            "disturbance_uNm": (Td3 * 1e6).tolist(),
            "allowed_error_deg": np.degrees(np.broadcast_to(e_rad, (3,))).tolist(),
            "damping": xi, "gravity_gradient_credit": not args.no_gg_credit,
            "control_period_s": T, "delay_periods": D,
        },
        "coefficients": {"a": co.a, "b": co.b, "c": co.c, "d": co.d},
        "axes": [
            {"axis": AXES[i], "kp_Nm_per_rad": float(gains.kp_Nm_per_rad[i]),
             "kd_Nms_per_rad": float(gains.kd_Nms_per_rad[i]),
             "gravity_gradient_stiffness_Nm_per_rad": float(co.stiffness_Nm_per_rad[i]),
             "steady_state_error_deg": float(np.degrees(ss[i]))}
            for i in range(3)],
        "continuous": [
            {"eigenvalue": _complex(m.eigenvalue),
             "natural_frequency_radps": _finite(m.natural_frequency_radps),
             "damping_ratio": _finite(m.damping_ratio)} for m in modes],
        "sampled": {
            "stable": sd.stable,
            "poles": [{"z": _complex(p.z), "s": _complex(p.s),
                       "natural_frequency_radps": _finite(p.natural_frequency_radps),
                       "damping_ratio": _finite(p.damping_ratio)} for p in sd.poles],
            "margins": [{"axis": m.axis, "gain_margin_dB": _finite(m.gain_margin_dB),
                         "phase_crossover_radps": _finite(m.phase_crossover_radps),
                         "lower_gain_margin_dB": _finite(m.lower_gain_margin_dB),
                         "phase_margin_deg": _finite(m.phase_margin_deg),
                         "gain_crossover_radps": _finite(m.gain_crossover_radps),
                         "delay_margin_s": _finite(m.delay_margin_s)} for m in sd.margins],
        },
    }


def _pairs(items, key):
    """Drop the negative-imaginary member of each conjugate pair (printed as ±)."""
    return [it for it in items if key(it).imag >= -1e-15 * max(abs(key(it)), 1e-300)]


def _cstr(z: complex, fmt: str = "10.3e") -> str:
    if z.imag == 0.0 or abs(z.imag) < 1e-12 * abs(z):
        return f"{z.real:{fmt}}" + " " * 14
    return f"{z.real:{fmt}} ± {abs(z.imag):.3e}j"


def _num(x, fmt: str) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "inf" if x is not None and x > 0 else ("-inf" if x is not None else "-")
    return f"{x:{fmt}}"


def format_text(r: dict) -> str:
    i = r["inputs"]
    out = []
    out.append("PD attitude gains: paper Eqs 19-35 with the DESIGN §5 corrections")
    out.append(f"  inertia {', '.join(f'{v:g}' for v in i['inertia_kgm2'])} kg m^2; "
               f"circular orbit {i['altitude_km']:.1f} km, period {i['orbit_period_min']:.2f} "
               f"min, n = {i['mean_motion_radps']:.5e} rad/s")
    out.append(f"  disturbance {', '.join(f'{v:g}' for v in i['disturbance_uNm'])} uN m; "
               f"allowed error {', '.join(f'{v:g}' for v in i['allowed_error_deg'])} deg; "
               f"damping {i['damping']:.6g}; gravity-gradient credit "
               f"{'on' if i['gravity_gradient_credit'] else 'off'}")
    out.append("")
    out.append(f"  {'axis':<6}{'kp [N m/rad]':>14}{'kd [N m s/rad]':>16}"
               f"{'GG stiffness [N m/rad]':>24}{'ss error [deg]':>16}")
    for a in r["axes"]:
        out.append(f"  {a['axis']:<6}{a['kp_Nm_per_rad']:>14.4e}{a['kd_Nms_per_rad']:>16.4e}"
                   f"{a['gravity_gradient_stiffness_Nm_per_rad']:>24.4e}"
                   f"{a['steady_state_error_deg']:>16.4f}")
    out.append("")
    out.append("  continuous closed loop (linear model about LVLH)")
    out.append(f"  {'eigenvalue [1/s]':<28}{'wn [rad/s]':>12}{'zeta':>10}")
    for m in _pairs(r["continuous"], lambda m: complex(m["eigenvalue"]["re"],
                                                       m["eigenvalue"]["im"])):
        s = complex(m["eigenvalue"]["re"], m["eigenvalue"]["im"])
        out.append(f"  {_cstr(s):<28}{_num(m['natural_frequency_radps'], '12.4e'):>12}"
                   f"{_num(m['damping_ratio'], '10.6f'):>10}")
    out.append("")
    sd = r["sampled"]
    out.append(f"  sampled data: T = {i['control_period_s']:g} s, ZOH, "
               f"{i['delay_periods']} period(s) of computation delay; "
               f"{'stable' if sd['stable'] else 'UNSTABLE'}")
    out.append(f"  {'z':<28}{'s = ln(z)/T [1/s]':<28}{'wn [rad/s]':>12}{'zeta':>10}")

    def zc(p, k):
        v = p[k]
        return complex(v["re"] if v["re"] is not None else -math.inf, v["im"] or 0.0)

    for p in _pairs(sd["poles"], lambda p: zc(p, "z")):
        z, s = zc(p, "z"), zc(p, "s")
        out.append(f"  {_cstr(z, '10.7f'):<28}{_cstr(s):<28}"
                   f"{_num(p['natural_frequency_radps'], '12.4e'):>12}"
                   f"{_num(p['damping_ratio'], '10.6f'):>10}")
    out.append("")
    out.append("  margins, loop broken at each axis' plant input (other axes closed)")
    out.append(f"  {'axis':<6}{'GM [dB]':>9}{'at [rad/s]':>12}{'PM [deg]':>10}"
               f"{'at [rad/s]':>12}{'delay margin [s]':>18}")
    for m in sd["margins"]:
        gm = _num(m["gain_margin_dB"], "9.2f") if m["gain_margin_dB"] is not None else "inf"
        out.append(f"  {m['axis']:<6}{gm:>9}{_num(m['phase_crossover_radps'], '12.4e'):>12}"
                   f"{_num(m['phase_margin_deg'], '10.2f'):>10}"
                   f"{_num(m['gain_crossover_radps'], '12.4e'):>12}"
                   f"{_num(m['delay_margin_s'], '18.1f'):>18}")
        if m["lower_gain_margin_dB"] is not None:
            out.append(f"  {'':<6}lower gain margin {m['lower_gain_margin_dB']:.2f} dB")
    return "\n".join(out)


def run_gains(args) -> int:
    """Handler of ``bench gains``: 0 on success, 2 with one ``error: ...`` line on bad input."""
    try:
        result = compute(args)
    except (_BadInput, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(result, indent=2, allow_nan=False))
    else:
        print(format_text(result))
    return EXIT_OK
