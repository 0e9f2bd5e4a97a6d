"""The bench's telemetry channels (topics, fields, frames, units). docs/telemetry.md is
generated from this list (`python -m bench.telemetry.channels > ...`)."""

from bench.telemetry.schema import Channel, Field, Kind, describe_markdown

V, Q, D, S = Kind.VEC3, Kind.QUAT, Kind.DOUBLE, Kind.STRING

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
    Channel("/fsw/command", "FswCommand", (
        Field("dipole_body_Am2", V, "A m^2", "body", "commanded torque-rod dipole"),
        Field("wheel_torque_Nm", V, "N m", "rotor axes", "commanded wheel motor torque"),
    ), "flight-software commands, held over the control cycle"),
    Channel("/fsw/status", "FswStatus", (
        Field("mode", S, "", "", "flight-software mode"),
    ), "flight-software mode"),
)


def main() -> None:
    print(describe_markdown(CHANNELS))


if __name__ == "__main__":
    main()
