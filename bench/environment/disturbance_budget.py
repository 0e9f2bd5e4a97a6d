"""Worst-case disturbance budget of the default spacecraft at 500 km, beside paper Table IX.

Each disturbance is computed two ways, with the same stated assumptions
(``BudgetAssumptions``; none tuned to the paper):

- **closed form**: SMAD (Wertz & Larson, *Space Mission Analysis and Design*, 3rd ed. 1999),
  §11.1, Table 11-9 "Disturbance torques":
  gravity gradient ``T = 3μ/(2R³) |Iz - Iy| sin 2θ``; solar radiation
  ``T = (Fs/c) As (1 + q) cos i (cps - cm)``; magnetic ``T = D B`` with ``B = 2M/R³`` (the
  dipole field over the magnetic pole); aerodynamic ``T = 0.5 ρ Cd A V² (cpa - cm)``.
  One plate: the largest face at normal incidence, lever arm the full CoP-CoM distance.
  The facet model can exceed it at oblique incidence, where two or three faces are wetted
  (aerodynamic: up to 1.46 times here).
- **bench model**: the bench's truth models maximised over attitude — the gravity-gradient
  torque ``3μ/R³ |r̂ × I r̂|`` the plant applies (bench/sim/gravity_kernel.py), and the
  facet models of ``disturbances`` on ``box_facets()``, over Sun / flow directions on a
  Fibonacci sphere refined by Nelder-Mead. The residual-dipole model is ``m × B`` itself.

Run ``python -m bench.environment.disturbance_budget`` to print the table (docs/disturbances.md).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from bench.astro.constants import MU_EARTH_M3PS2, R_EARTH_M
from bench.environment.atmosphere import density_kgpm3
from bench.environment.disturbances import (
    BUS_SIZE_M,
    CD_DEFAULT,
    DEFAULT_CP_OFFSET_M,
    DEFAULT_SPECULAR,
    P_SRP_1AU_NPM2,
    aero_torque_body_Nm,
    box_facets,
    srp_torque_body_Nm,
)

# Paper Table IX, worst-case estimated disturbance torques, µN m (as printed).
TABLE_IX_UNM = {
    "gravity gradient": 0.4304,
    "solar radiation": 0.4374,
    "magnetic field": 50.0077,
    "aerodynamic": 15.8053,
}

# Earth's dipole moment times μ0/4π, T m^3 (SMAD 3rd ed. §11.1: M = 7.96e15 T m^3; the IGRF
# dipole of 2025, ~29.7 µT at R_E = 6371.2 km, gives 7.7e15, 3 % less).
SMAD_EARTH_DIPOLE_TM3 = 7.96e15


@dataclass(frozen=True)
class BudgetAssumptions:
    """Inputs of the budget, SI. Defaults: the bench's default spacecraft (models/prox1 and
    ``disturbances``) in a circular 500 km orbit."""

    altitude_m: float = 500e3
    inertia_diag_kgm2: tuple[float, float, float] = (3.78, 3.80, 1.21)  # paper Table XVII
    gg_angle_rad: float = math.pi / 4.0  # SMAD's worst case, sin 2θ = 1
    size_m: tuple[float, float, float] = BUS_SIZE_M
    cp_offset_m: tuple[float, float, float] = DEFAULT_CP_OFFSET_M
    cd: float = CD_DEFAULT
    reflectance_q: float = DEFAULT_SPECULAR  # specular, SMAD's q
    p_srp_Npm2: float = P_SRP_1AU_NPM2  # at 1 AU (perihelion adds 3.4 %)
    residual_dipole_Am2: float = 1.0  # SMAD's small uncompensated spacecraft
    earth_dipole_Tm3: float = SMAD_EARTH_DIPOLE_TM3

    @property
    def radius_m(self) -> float:
        return R_EARTH_M + self.altitude_m

    @property
    def speed_mps(self) -> float:
        """Circular orbital speed, inertial: the co-rotating air lowers v_rel by up to
        ω⊕ r = 0.50 km/s (6.6 %) on a prograde orbit, so this is the worst case."""
        return math.sqrt(MU_EARTH_M3PS2 / self.radius_m)

    @property
    def rho_kgpm3(self) -> float:
        return density_kgpm3(self.altitude_m)

    @property
    def b_polar_T(self) -> float:
        return 2.0 * self.earth_dipole_Tm3 / self.radius_m**3


@dataclass(frozen=True)
class BudgetRow:
    """One disturbance: paper value, SMAD closed form and bench model (N m), and a note."""

    name: str
    paper_Nm: float
    closed_form_Nm: float
    bench_model_Nm: float
    note: str


def gravity_gradient_closed_form_Nm(
    r_m: float, dI_kgm2: float, theta_rad: float, mu: float = MU_EARTH_M3PS2
) -> float:
    """SMAD Table 11-9: ``T = 3μ/(2R³) |ΔI| sin 2θ`` (N m), θ the angle between the local
    vertical and the principal axis, ΔI the difference of the two principal moments in the
    plane of the rotation."""
    return 3.0 * mu / (2.0 * r_m**3) * abs(dI_kgm2) * abs(math.sin(2.0 * theta_rad))


def _fibonacci_sphere(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = math.pi * (1.0 + math.sqrt(5.0)) * k
    s = np.sqrt(1.0 - z * z)
    return np.column_stack((s * np.cos(phi), s * np.sin(phi), z))


def _max_over_directions(f, n: int = 3000) -> float:
    """max over unit vectors u of f(u) >= 0: Fibonacci grid, then Nelder-Mead in (θ, φ)."""
    dirs = _fibonacci_sphere(n)
    vals = [f(u) for u in dirs]
    u0 = dirs[int(np.argmax(vals))]
    th0, ph0 = math.acos(max(-1.0, min(1.0, u0[2]))), math.atan2(u0[1], u0[0])

    def neg(x):
        th, ph = x
        return -f(
            np.array([math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)])
        )

    res = minimize(
        neg,
        [th0, ph0],
        method="Nelder-Mead",
        options={"xatol": 1e-7, "fatol": 1e-16, "maxiter": 2000},
    )
    return max(max(vals), -float(res.fun))


def table_ix_comparison(a: BudgetAssumptions = BudgetAssumptions()) -> tuple[BudgetRow, ...]:
    """The four disturbances of paper Table IX for the assumptions ``a`` (see module)."""
    r = a.radius_m
    I = np.diag(a.inertia_diag_kgm2)
    Id = sorted(a.inertia_diag_kgm2)
    facets = box_facets(a.size_m, a.cp_offset_m, a.reflectance_q, 0.0)
    d = math.sqrt(sum(c * c for c in a.cp_offset_m))
    big_face = max(f.area_m2 for f in facets)

    gg_cf = gravity_gradient_closed_form_Nm(r, Id[2] - Id[0], a.gg_angle_rad)
    gg_model = _max_over_directions(
        lambda u: 3.0 * MU_EARTH_M3PS2 / r**3 * float(np.linalg.norm(np.cross(u, I @ u)))
    )

    srp_cf = a.p_srp_Npm2 * big_face * (1.0 + a.reflectance_q) * d
    srp_model = _max_over_directions(
        lambda u: float(np.linalg.norm(srp_torque_body_Nm(facets, u, 1.0, a.p_srp_Npm2)))
    )

    mag = a.residual_dipole_Am2 * a.b_polar_T

    q_dyn = 0.5 * a.rho_kgpm3 * a.cd * a.speed_mps**2
    aero_cf = q_dyn * big_face * d
    aero_model = _max_over_directions(
        lambda u: float(
            np.linalg.norm(aero_torque_body_Nm(facets, a.speed_mps * u, a.rho_kgpm3, a.cd))
        )
    )

    off = ", ".join(f"{c * 100:g}" for c in a.cp_offset_m)
    return (
        BudgetRow(
            "gravity gradient",
            TABLE_IX_UNM["gravity gradient"] * 1e-6,
            gg_cf,
            gg_model,
            f"Imax - Imin = {Id[2] - Id[0]:.2f} kg m² (Table XVII), θ = "
            f"{math.degrees(a.gg_angle_rad):g} deg, R = {r / 1e3:.0f} km",
        ),
        BudgetRow(
            "solar radiation",
            TABLE_IX_UNM["solar radiation"] * 1e-6,
            srp_cf,
            srp_model,
            f"P = {a.p_srp_Npm2:.3g} N/m² (1 AU), q = ρs = {a.reflectance_q:g}, "
            f"A = {big_face:.4f} m², CoP offset ({off}) cm, d = {d * 100:.1f} cm",
        ),
        BudgetRow(
            "magnetic field",
            TABLE_IX_UNM["magnetic field"] * 1e-6,
            mag,
            mag,
            f"D = {a.residual_dipole_Am2:g} A m², B = 2M/R³ = {a.b_polar_T * 1e6:.1f} µT "
            f"(M = {a.earth_dipole_Tm3:.3g} T m³, over the pole)",
        ),
        BudgetRow(
            "aerodynamic",
            TABLE_IX_UNM["aerodynamic"] * 1e-6,
            aero_cf,
            aero_model,
            f"ρ = {a.rho_kgpm3:.3e} kg/m³ (Vallado Table 8-4), V = "
            f"{a.speed_mps:.0f} m/s, Cd = {a.cd:g}, same offset",
        ),
    )


def format_markdown(rows) -> str:
    """The rows as a markdown table, torques in µN m."""
    lines = [
        "| disturbance | paper Table IX (µN m) | SMAD closed form (µN m) | bench model, worst "
        "attitude (µN m) | bench / paper | assumptions |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row.name} | {row.paper_Nm * 1e6:.4f} | {row.closed_form_Nm * 1e6:.4f} | "
            f"{row.bench_model_Nm * 1e6:.4f} | {row.bench_model_Nm / row.paper_Nm:.3g} | "
            f"{row.note} |"
        )
    return "\n".join(lines)


def main() -> None:
    print(format_markdown(table_ix_comparison()))


if __name__ == "__main__":
    main()
