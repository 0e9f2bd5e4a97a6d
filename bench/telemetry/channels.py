"""The bench's telemetry channels (topics, fields, frames, units). docs/telemetry.md is
generated from this list (`python -m bench.telemetry.channels > ...`)."""

from bench.telemetry.schema import Channel, Field, Kind, describe_markdown

V, Q, D, S, B = Kind.VEC3, Kind.QUAT, Kind.DOUBLE, Kind.STRING, Kind.BOOL

CHANNELS: tuple[Channel, ...] = (
    Channel("/truth/state", "TruthState", (
        Field("r_eci_m", V, "m", "ECI", "bus frame origin (nominal system CoM) position"),
        Field("v_eci_mps", V, "m/s", "ECI", "bus frame origin velocity"),
        Field("q_eci_body", Q, "", "body->ECI", "attitude, maps body components to ECI"),
        Field("w_body_radps", V, "rad/s", "body", "body rate relative to ECI"),
        Field("wheel_speed_radps", V, "rad/s", "rotor axes = body x, y, z",
              "wheel speeds relative to the bus"),
        Field("h_total_eci_Nms", V, "N m s", "ECI",
              "total angular momentum of bus + wheels about their CoM"),
    ), "true spacecraft state (MuJoCo)"),
    Channel("/truth/torques", "TruthTorques", (
        Field("gravity_gradient_body_Nm", V, "N m", "body",
              "gravity torque about the system CoM: gravity gradient of every body plus the "
              "tidal moment of their offsets (from the passive-force callback)"),
        Field("rods_body_Nm", V, "N m", "body", "magnetorquer torque m x B applied"),
        Field("wheels_body_Nm", V, "N m", "body", "reaction torque of the wheel motors on "
                                                  "the bus (minus the motor torques)"),
    ), "torques acting on the spacecraft"),
    Channel("/truth/cubesat", "TruthCubesat", (
        Field("r_eci_m", V, "m", "ECI", "CubeSat position"),
        Field("v_eci_mps", V, "m/s", "ECI", "CubeSat velocity"),
        Field("q_eci_cubesat", Q, "", "cubesat->ECI", "CubeSat attitude"),
        Field("range_m", D, "m", "", "distance Prox-1 to CubeSat"),
    ), "the target CubeSat (only when the scenario flies it)"),
    Channel("/truth/environment", "TruthEnvironment", (
        Field("b_eci_T", V, "T", "ECI", "geomagnetic field at the spacecraft (truth model)"),
        Field("b_body_T", V, "T", "body", "the same field in body axes"),
        Field("sun_eci_unit", V, "", "ECI", "unit vector spacecraft -> Sun"),
        Field("sunlit", D, "", "", "visible fraction of the solar disc (0 umbra, 1 sun)"),
        Field("sun_angle_rad", D, "rad", "", "angle between the Sun and the imager "
                                             "boresight (+z body); ADC-5"),
    ), "truth environment at the spacecraft"),
    Channel("/truth/disturbances", "TruthDisturbances", (
        Field("aero_body_Nm", V, "N m", "body", "aerodynamic torque"),
        Field("srp_body_Nm", V, "N m", "body", "solar radiation pressure torque"),
        Field("residual_dipole_body_Nm", V, "N m", "body", "residual magnetic dipole torque"),
        Field("density_kgpm3", D, "kg/m^3", "", "atmospheric density"),
    ), "environmental disturbance torques (held over the environment period)"),
    Channel("/truth/actuators", "TruthActuators", (
        Field("rod_moment_body_Am2", V, "A m^2", "body", "actual torque-rod moments"),
        Field("rod_power_W", D, "W", "", "torque-rod electrical power"),
        Field("wheel_momentum_Nms", V, "N m s", "rotor axes",
              "wheel momentum J w relative to the bus"),
        Field("wheel_motor_Nm", V, "N m", "rotor axes", "motor torque after the limits"),
        Field("wheel_power_W", D, "W", "", "wheel electrical power, all three"),
    ), "actuator outputs"),
    Channel("/sensors/magnetometer", "SensorMagnetometer", (
        Field("b_sensor_T", V, "T", "magnetometer = body", "measured field"),
        Field("true_b_sensor_T", V, "T", "magnetometer = body",
              "true field at the sensor (Earth + rods)"),
        Field("valid", B), Field("status", S),
    ), "magnetometer measurement and truth"),
    Channel("/sensors/star_tracker", "SensorStarTracker", (
        Field("q_eci_sensor", Q, "", "sensor->GCRF", "measured attitude (NaN when invalid)"),
        Field("true_q_eci_sensor", Q, "", "sensor->GCRF", "true attitude of the nominal "
                                                          "sensor frame"),
        Field("valid", B), Field("status", S),
    ), "star tracker"),
    Channel("/sensors/gps", "SensorGps", (
        Field("r_ecef_m", V, "m", "ECEF", "measured position"),
        Field("v_ecef_mps", V, "m/s", "ECEF", "measured velocity"),
        Field("true_r_ecef_m", V, "m", "ECEF"), Field("true_v_ecef_mps", V, "m/s", "ECEF"),
        Field("valid", B), Field("status", S),
    ), "GPS receiver"),
    Channel("/sensors/sun_sensor", "SensorSunSensor", (
        Field("cos_angle", D, "", "", "normalised output"),
        Field("true_cos_angle", D, "", "", "cosine of the true sun angle to the normal"),
        Field("albedo", D, "", "", "Earth-albedo part of the true input"),
        Field("valid", B), Field("status", S),
    ), "coarse sun sensor on the nadir face"),
    Channel("/sensors/wheel_tach", "SensorWheelTach", (
        Field("speed_radps", V, "rad/s", "rotor axes", "measured wheel speeds"),
        Field("true_speed_radps", V, "rad/s", "rotor axes"),
        Field("status", S),
    ), "wheel tachometers"),
    Channel("/sensors/target_los", "SensorTargetLos", (
        Field("u_body", V, "", "body", "measured unit vector to the CubeSat"),
        Field("true_u_body", V, "", "body"), Field("range_m", D, "m"),
        Field("valid", B), Field("status", S),
    ), "target line-of-sight (imager stand-in)"),
    Channel("/fsw/estimate", "FswEstimate", (
        Field("q_eci_body", Q, "", "body->FSW ECI", "estimated attitude"),
        Field("w_body_radps", V, "rad/s", "body", "estimated body rate"),
        Field("sigma_att_rad", V, "rad", "body", "1-sigma attitude error angles"),
        Field("sigma_w_radps", V, "rad/s", "body", "1-sigma rate error"),
        Field("nis", D, "", "", "normalised innovation squared of the last update"),
        Field("nees_att", D, "", "", "attitude NEES against truth with the reported sigmas "
                                     "(diagonal): sum of (error rotation vector / sigma)^2, "
                                     "body axes; chi-square 3 dof when consistent"),
    ), "flight-software estimate"),
    Channel("/errors", "Errors", (
        Field("attitude_error_321_rad", V, "rad", "roll, pitch, yaw",
              "true attitude vs true LVLH, 3-2-1 angles of q_lvlh^-1 q_true"),
        Field("estimation_error_321_rad", V, "rad", "roll, pitch, yaw",
              "estimate vs truth, 3-2-1 angles of q_est^-1 q_true (NaN without estimate)"),
        Field("nav_position_error_m", D, "m", "ECEF", "|onboard - true| position"),
        Field("nav_velocity_error_mps", D, "m/s", "ECEF", "|onboard - true| velocity"),
        Field("target_error_321_rad", V, "rad", "roll, pitch, yaw",
              "true attitude vs the commanded target built from the true geometry"),
        Field("los_pointing_error_rad", D, "rad", "", "imager boresight vs the true line "
                                                      "of sight to the CubeSat (NaN without)"),
        Field("los_estimate_error_rad", D, "rad", "", "onboard vs true direction to the "
                                                      "CubeSat (ADC-4.3)"),
        Field("range_estimate_error_m", D, "m", "", "onboard minus true range to the CubeSat"),
    ), "errors the requirement checks use"),
    Channel("/fsw/command", "FswCommand", (
        Field("dipole_body_Am2", V, "A m^2", "body", "commanded torque-rod dipole"),
        Field("wheel_torque_Nm", V, "N m", "rotor axes", "commanded wheel motor torque"),
        Field("ideal_torque_body_Nm", V, "N m", "body", "the control law's torque before the "
              "torque-rod projection (NaN when no law ran); compare with /truth/torques"),
    ), "flight-software commands, held over the control cycle"),
    Channel("/fsw/status", "FswStatus", (
        Field("mode", S, "", "", "flight-software mode"),
        Field("guidance_flags", S, "", "", "guidance states: slewing, sun_keep_out, "
                                           "sun_alarm (space separated)"),
    ), "flight-software mode"),
    Channel("/fsw/guidance", "FswGuidance", (
        Field("q_eci_ref", Q, "", "reference->FSW ECI", "commanded attitude (after the slew "
                                                       "limiter and the sun keep-out)"),
        Field("tracking_error_321_rad", V, "rad", "roll, pitch, yaw",
              "true attitude vs the commanded one"),
    ), "fine guidance output (fine flight software only)"),
)


def main() -> None:
    print(describe_markdown(CHANNELS))


if __name__ == "__main__":
    main()
