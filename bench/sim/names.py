"""Names of the Prox-1 model's MJCF elements, in one place (mujoco_playground style).

Code looks elements up by these names through `Plant`, never by raw index.
"""

from pathlib import Path

MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "prox1"
MODEL_XML = MODEL_DIR / "prox1.xml"

BUS_BODY = "bus"
BUS_JOINT = "bus_free"
CUBESAT_BODY = "cubesat"
CUBESAT_JOINT = "cubesat_free"

WHEEL_BODIES = ("rw_x", "rw_y", "rw_z")
WHEEL_JOINTS = ("rw_x", "rw_y", "rw_z")
WHEEL_MOTORS = ("rw_x_motor", "rw_y_motor", "rw_z_motor")
ROD_SITES = ("mtq_x", "mtq_y", "mtq_z")
ROD_TORQUE_ACTUATORS = ("mtq_x_torque", "mtq_y_torque", "mtq_z_torque")
DISTURBANCE_ACTUATORS = ("dist_x_torque", "dist_y_torque", "dist_z_torque")

MAGNETOMETER_SITE = "magnetometer"
STAR_TRACKER_SITE = "star_tracker"
SUN_SENSOR_SITE = "sun_sensor"
IMAGER_SITES = ("imager_vis", "imager_ir")

KEY_ORBIT = "orbit_500km"
