"""The scenario schema (v1): one dataclass per TOML table, SI values inside.

Keys in the file carry their unit (``altitude_km``, ``rate_body_deg_s``); `fields.key` converts
each once at load. Defaults are the paper's (DESIGN §2) or stated assumptions. docs/scenarios.md
documents every key with an annotated example.
"""

import math
import typing
from dataclasses import dataclass

from bench.geomag.models import MODEL_NAMES
from bench.hardware import (
    GpsConfig,
    MagnetometerConfig,
    ReactionWheelConfig,
    StarTrackerConfig,
    SunSensorConfig,
    TargetLosConfig,
    TorqueRodConfig,
    WheelTachConfig,
)
from bench.scenario.fields import key

DEG = math.pi / 180.0
RPM = 2.0 * math.pi / 60.0
TABLE_XVII_DIAG_KGM2 = (3.78, 3.80, 1.21)


@dataclass(frozen=True)
class Meta:
    name: str = key("name", doc="scenario id, versioned: <what>_v<N>")
    description: str = key("description", doc="what the scenario verifies, one paragraph")
    seed: int = key("seed", 0, lo=0, doc="random seed (noise, dispersions)")


@dataclass(frozen=True)
class Time:
    epoch_utc: str = key("epoch_utc", doc="start epoch, ISO 8601 UTC, e.g. 2026-03-20T12:00:00Z")
    duration_s: float = key("duration_s", lo=0.0, lo_open=True, hi=30 * 86400.0,
                            doc="simulated duration")
    physics_step_s: float = key("physics_step_s", 0.1, lo=0.0, lo_open=True, hi=10.0,
                                doc="MuJoCo RK4 step")


@dataclass(frozen=True)
class Rates:
    """Task periods; each must be a whole multiple of the physics step."""

    environment_period_s: float = key("environment_period_s", 1.0, lo=0.0, lo_open=True,
                                      hi=3600.0, doc="environment models (field, sun)")
    fsw_period_s: float = key("fsw_period_s", 1.0, lo=0.0, lo_open=True, hi=3600.0,
                              doc="flight-software control cycle")
    record_period_s: float = key("record_period_s", 1.0, lo=0.0, lo_open=True, hi=3600.0,
                                 doc="in-memory samples the checks are evaluated on")
    telemetry_period_s: float = key("telemetry_period_s", 10.0, lo=0.0, lo_open=True,
                                    hi=3600.0, doc="MCAP telemetry decimation")


@dataclass(frozen=True)
class Orbit:
    """Classical elements (altitude or semi-major axis) or an ECI state, not both."""

    altitude_m: float | None = key("altitude_km", None, scale=1e3, lo=100.0, hi=100000.0,
                                   doc="circular-orbit altitude above R_E = 6378.137 km "
                                       "(sets a = R_E + h)")
    semi_major_axis_m: float | None = key("semi_major_axis_km", None, scale=1e3, lo=6478.0,
                                          hi=500000.0, doc="semi-major axis")
    eccentricity: float = key("eccentricity", 0.0, lo=0.0, hi=1.0, hi_open=True)
    inclination_rad: float = key("inclination_deg", 0.0, scale=DEG, lo=0.0, hi=180.0)
    raan_rad: float = key("raan_deg", 0.0, scale=DEG, lo=-360.0, hi=360.0)
    arg_perigee_rad: float = key("arg_perigee_deg", 0.0, scale=DEG, lo=-360.0, hi=360.0)
    true_anomaly_rad: float = key("true_anomaly_deg", 0.0, scale=DEG, lo=-360.0, hi=360.0)
    r_eci_m: tuple[float, float, float] | None = key("r_eci_km", None, scale=1e3,
                                                     doc="ECI (GCRF) position")
    v_eci_mps: tuple[float, float, float] | None = key("v_eci_km_s", None, scale=1e3,
                                                       doc="ECI (GCRF) velocity")


@dataclass(frozen=True)
class Attitude:
    reference: str = key("reference", "lvlh", choices=("lvlh", "eci"),
                         doc="frame the initial attitude is given in")
    euler321_rad: tuple[float, float, float] = key(
        "euler321_deg", (0.0, 0.0, 0.0), scale=DEG, lo=-360.0, hi=360.0,
        doc="[roll, pitch, yaw] 3-2-1 angles of body relative to the reference frame")
    rate_body_radps: tuple[float, float, float] = key(
        "rate_body_deg_s", (0.0, 0.0, 0.0), scale=DEG, lo=-180.0, hi=180.0,
        doc="body rate relative to ECI, body axes")
    wheel_speed_radps: tuple[float, float, float] = key(
        "wheel_speed_rpm", (0.0, 0.0, 0.0), scale=RPM, lo=-20000.0, hi=20000.0,
        doc="initial wheel speeds relative to the bus")


@dataclass(frozen=True)
class Spacecraft:
    inertia_kgm2: tuple[float, ...] = key(
        "inertia_kgm2", TABLE_XVII_DIAG_KGM2, doc="total inertia with wheels about the CoM, "
        "body axes: [Ixx, Iyy, Izz] or [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (paper Table XVII)")
    mass_kg: float = key("mass_kg", 70.0, lo=1.0, hi=1000.0, doc="total mass (assumption)")
    com_offset_m: tuple[float, float, float] = key(
        "com_offset_m", (0.0, 0.0, 0.0), lo=-0.5, hi=0.5,
        doc="system CoM offset from the bus frame origin, body axes")


@dataclass(frozen=True)
class Cubesat:
    enabled: bool = key("enabled", False, doc="fly the target CubeSat as a second free body")
    offset_lvlh_m: tuple[float, float, float] = key(
        "offset_lvlh_m", (-100.0, 0.0, 0.0), lo=-1e5, hi=1e5,
        doc="initial position relative to Prox-1, LVLH axes")
    velocity_lvlh_mps: tuple[float, float, float] = key(
        "velocity_lvlh_mps", (0.0, 0.0, 0.0), lo=-100.0, hi=100.0,
        doc="initial velocity relative to Prox-1 (rotating LVLH frame), LVLH axes")


@dataclass(frozen=True)
class Environment:
    gravity: bool = key("gravity", True, doc="central (point-mass) gravity")
    j2: bool = key("j2", True, doc="J2 zonal term")
    gravity_gradient: bool = key("gravity_gradient", True, doc="gravity-gradient torque (Eq. 5)")
    field_model: str = key("field_model", "WMM2025", choices=tuple(MODEL_NAMES),
                           doc="truth geomagnetic field model (docs/magnetic.md)")
    field_degree: int | None = key("field_degree", None, lo=1, hi=13,
                                   doc="truncate the truth field at this degree")
    field_extrapolate: bool = key("field_extrapolate", False,
                                  doc="allow (and log) an epoch outside the model's validity")
    aero: bool = key("aero", True, doc="aerodynamic drag torque")
    srp: bool = key("srp", True, doc="solar radiation pressure torque")
    residual_dipole: bool = key("residual_dipole", True, doc="residual magnetic dipole torque")
    residual_dipole_Am2: tuple[float, float, float] = key(
        "residual_dipole_Am2", (0.5773502691896258,) * 3, lo=-100.0, hi=100.0,
        doc="spacecraft residual dipole, body axes (SMAD's 1 A m^2 class)")
    cp_offset_m: tuple[float, float, float] = key(
        "cp_offset_m", (0.02, 0.02, 0.05), lo=-1.0, hi=1.0,
        doc="centre of the bus outline relative to the CoM (sets the CoP offsets)")
    drag_coefficient: float = key("drag_coefficient", 2.2, lo=0.0, hi=10.0)
    specular: float = key("specular", 0.6, lo=0.0, hi=1.0, doc="facet specular reflectivity")
    diffuse: float = key("diffuse", 0.0, lo=0.0, hi=1.0, doc="facet diffuse reflectivity")
    density_scale: float = key("density_scale", 1.0, lo=0.0, hi=100.0,
                               doc="multiplies the exponential atmosphere (solar activity)")
    eclipse_model: str = key("eclipse_model", "conical", choices=("conical", "cylindrical"))


SENSOR_NAMES = ("magnetometer", "star_tracker", "gps", "sun_sensor", "wheel_tach",
                "target_los")


@dataclass(frozen=True)
class Sensors:
    """Sensor models (docs/hardware.md); keys are the configs' field names in file units."""

    enabled: tuple[str, ...] = key("enabled", SENSOR_NAMES, choices=SENSOR_NAMES,
                                   doc="the sensors fitted and sampled in this run")
    magnetometer: MagnetometerConfig = key("magnetometer", default_factory=MagnetometerConfig)
    star_tracker: StarTrackerConfig = key("star_tracker", default_factory=StarTrackerConfig)
    gps: GpsConfig = key("gps", default_factory=GpsConfig)
    sun_sensor: SunSensorConfig = key("sun_sensor", default_factory=SunSensorConfig)
    wheel_tach: WheelTachConfig = key("wheel_tach", default_factory=WheelTachConfig)
    target_los: TargetLosConfig = key("target_los", default_factory=TargetLosConfig)


@dataclass(frozen=True)
class Actuators:
    torque_rods: TorqueRodConfig = key("torque_rods", default_factory=TorqueRodConfig)
    reaction_wheels: ReactionWheelConfig = key("reaction_wheels",
                                               default_factory=ReactionWheelConfig)


@dataclass(frozen=True)
class Fsw:
    entry: str = key("entry", "bench.fsw.null:NullFlightSoftware",
                     doc="flight software to fly, package.module:Class (docs/fsw.md)")
    config: dict = key("config", default_factory=dict,
                       doc="table handed to the flight software's Config")


@dataclass(frozen=True)
class Event:
    t_s: float = key("t_s", lo=0.0, doc="simulated time of the event")
    action: str = key("action", choices=("mode", "set", "fault", "target"),
                      doc="mode: command an FSW mode; set: change a parameter; fault: inject a "
                          "sensor/actuator fault; target: command a pointing target")
    target: str = key("target", doc="mode name, key path of the parameter to set, the "
                                    "faulted unit (sensors.<name>, actuators.<name>) or the "
                                    "pointing target (lvlh, inertial, sun, cubesat)")
    value: typing.Any = key("value", None, doc="set: the new value; fault: a table with kind "
                                               "and the fault's parameters; target: the "
                                               "target's parameters (docs/fsw.md Guidance)")


@dataclass(frozen=True)
class Window:
    from_s: float = key("from_s", 0.0, lo=0.0, doc="window start (sim time)")
    to_s: float | None = key("to_s", None, lo=0.0, doc="window end; default the end of run")
    mode: str | None = key("mode", None, doc="only samples where the FSW is in this mode")


@dataclass(frozen=True)
class Check:
    requirement: str = key("requirement", doc="requirement id, e.g. ADC-2")
    metric: str = key("metric", doc="metric name (docs/scenarios.md, Metrics)")
    comparator: str = key("comparator", choices=("<", "<=", ">", ">="))
    threshold: float = key("threshold", doc="in `unit`")
    unit: str = key("unit", doc="unit of threshold and reported value")
    description: str = key("description", "", doc="what the check shows")
    window: Window = key("window", default_factory=Window)


@dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter of a Monte Carlo campaign (docs/montecarlo.md)."""

    path: str = key("key", doc="key path in file units, e.g. attitude.rate_body_deg_s")
    distribution: str = key("distribution",
                            choices=("uniform", "normal", "truncated_normal", "choice"))
    low: typing.Any = key("low", None, doc="uniform / truncated_normal lower bound (number "
                                           "or one per component)")
    high: typing.Any = key("high", None, doc="uniform / truncated_normal upper bound")
    mean: typing.Any = key("mean", 0.0, doc="normal / truncated_normal mean")
    sigma: typing.Any = key("sigma", None, doc="normal / truncated_normal standard deviation")
    values: typing.Any = key("values", None, doc="choice: an array of the values to pick from")
    apply: str = key("apply", "set", choices=("set", "add", "scale"),
                     doc="set: value = sample; add: nominal + sample; scale: nominal x "
                         "(1 + sample)")


@dataclass(frozen=True)
class Scenario:
    scenario: Meta = key("scenario")
    time: Time = key("time")
    orbit: Orbit = key("orbit")
    checks: list[Check] = key("checks", doc="pass/fail checks ([[checks]] tables)")
    rates: Rates = key("rates", default_factory=Rates)
    attitude: Attitude = key("attitude", default_factory=Attitude)
    spacecraft: Spacecraft = key("spacecraft", default_factory=Spacecraft)
    cubesat: Cubesat = key("cubesat", default_factory=Cubesat)
    environment: Environment = key("environment", default_factory=Environment)
    sensors: Sensors = key("sensors", default_factory=Sensors)
    actuators: Actuators = key("actuators", default_factory=Actuators)
    fsw: Fsw = key("fsw", default_factory=Fsw)
    events: list[Event] = key("events", default_factory=list)
    dispersions: list[Dispersion] = key("dispersions", default_factory=list,
                                        doc="Monte Carlo dispersions ([[dispersions]] tables)")
