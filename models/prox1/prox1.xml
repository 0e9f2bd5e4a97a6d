<!-- Prox-1 microsatellite with three reaction wheels, three magnetorquers, and the 3U target
     CubeSat. Every number's provenance is in README.md beside this file; the hub inertia
     comes from derive.py so that the total inertia equals the paper's Table XVII. -->
<mujoco model="prox1">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <!-- Space: no gravity (central gravity, J2 and gravity gradient are applied by the bench's
       passive-force callback), no contacts, RK4 (MuJoCo's default is Euler). No automatic
       reset: a state gone non-finite stays so and the loop aborts the run. -->
  <option timestep="0.1" integrator="RK4" gravity="0 0 0">
    <flag contact="disable" constraint="disable" autoreset="disable"/>
  </option>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <default class="rotor">
      <joint type="hinge" axis="0 0 1" damping="0" armature="0"/>
      <geom contype="0" conaffinity="0" group="1" type="cylinder" size="0.0326 0.01"
        rgba="0.75 0.75 0.8 1"/>
    </default>
    <default class="wheel_motor">
      <!-- Motor torque limit 5 mN m (Table X asks for >= 2.96 mN m) is enforced by the wheel
           actuator model together with friction; the hinge ctrlrange leaves room for the
           friction torque on top of a full braking command. -->
      <motor gear="1" ctrlrange="-0.0055 0.0055"/>
    </default>
    <default class="sensor_site">
      <site type="box" size="0.015 0.015 0.01" group="2" rgba="0.2 0.8 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <body name="bus">
      <freejoint name="bus_free"/>
      <!-- Hub: 69.1 kg, CoM offset so the system CoM (hub + rotors) is the bus origin. -->
      <inertial pos="-0.000434153400868 -0.000434153400868 -0.000434153400868" mass="69.1"
        fullinertia="3.77363564091 3.79363564091 1.20363564091 1.3024602026e-05 1.3024602026e-05 1.3024602026e-05"/>
      <geom name="bus_box" class="visual" type="box" size="0.16 0.16 0.37" rgba="0.8 0.65 0.2 1"/>
      <geom name="imager_face" class="visual" type="box" size="0.15 0.15 0.002" pos="0 0 0.372"
        rgba="0.1 0.1 0.1 1"/>

      <!-- Reaction wheel rotors: centres 0.1 m out along each bus axis; local z = spin axis. -->
      <body name="rw_x" pos="0.1 0 0" zaxis="1 0 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="8.957747155e-05 8.957747155e-05 1.591549431e-04"/>
        <joint name="rw_x" class="rotor"/>
        <geom name="rw_x_rotor" class="rotor"/>
      </body>
      <body name="rw_y" pos="0 0.1 0" zaxis="0 1 0">
        <inertial pos="0 0 0" mass="0.3" diaginertia="8.957747155e-05 8.957747155e-05 1.591549431e-04"/>
        <joint name="rw_y" class="rotor"/>
        <geom name="rw_y_rotor" class="rotor"/>
      </body>
      <body name="rw_z" pos="0 0 0.1" zaxis="0 0 1">
        <inertial pos="0 0 0" mass="0.3" diaginertia="8.957747155e-05 8.957747155e-05 1.591549431e-04"/>
        <joint name="rw_z" class="rotor"/>
        <geom name="rw_z_rotor" class="rotor"/>
      </body>

      <!-- Torque rods (Table VIII: 10 A m^2 each). Sites carry the rod centres for the
           magnetometer contamination model; orientation = bus axes. -->
      <site name="mtq_x" pos="0 -0.10 -0.05" type="capsule" size="0.0064 0.15" zaxis="1 0 0"
        group="2" rgba="0.6 0.3 0.1 1"/>
      <site name="mtq_y" pos="-0.10 0 -0.05" type="capsule" size="0.0064 0.15" zaxis="0 1 0"
        group="2" rgba="0.6 0.3 0.1 1"/>
      <site name="mtq_z" pos="-0.10 -0.10 0.10" type="capsule" size="0.0064 0.15" zaxis="0 0 1"
        group="2" rgba="0.6 0.3 0.1 1"/>
      <site name="mtq_frame" pos="0 0 0" size="0.005" group="3"/>

      <!-- Sensors. A site's local z axis is the sensor boresight. -->
      <site name="magnetometer" class="sensor_site" pos="0.10 0.10 -0.30"/>
      <site name="star_tracker" class="sensor_site" pos="0 -0.16 -0.25" zaxis="0 -0.5 -0.8660254038"/>
      <site name="sun_sensor" class="sensor_site" pos="0.08 0.08 0.372"/>
      <site name="imager_vis" class="sensor_site" pos="-0.05 0 0.372" rgba="0.2 0.2 0.9 1"/>
      <site name="imager_ir" class="sensor_site" pos="0.05 0 0.372" rgba="0.9 0.2 0.2 1"/>
    </body>

    <!-- Target 3U CubeSat: 4 kg uniform 0.1 x 0.1 x 0.34 m box. -->
    <body name="cubesat" pos="0 0 0">
      <freejoint name="cubesat_free"/>
      <inertial pos="0 0 0" mass="4.0" diaginertia="0.0418666666667 0.0418666666667 0.00666666666667"/>
      <geom name="cubesat_box" class="visual" type="box" size="0.05 0.05 0.17" rgba="0.3 0.3 0.9 1"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="rw_x_motor" class="wheel_motor" joint="rw_x"/>
    <motor name="rw_y_motor" class="wheel_motor" joint="rw_y"/>
    <motor name="rw_z_motor" class="wheel_motor" joint="rw_z"/>
    <!-- Magnetorquer torque m x B (N m, bus axes), computed by the actuator model. -->
    <motor name="mtq_x_torque" site="mtq_frame" gear="0 0 0 1 0 0"/>
    <motor name="mtq_y_torque" site="mtq_frame" gear="0 0 0 0 1 0"/>
    <motor name="mtq_z_torque" site="mtq_frame" gear="0 0 0 0 0 1"/>
    <!-- Environmental disturbance torques (aero, solar pressure, residual dipole), N m, bus
         axes, evaluated by the environment models and held over the environment period. -->
    <motor name="dist_x_torque" site="mtq_frame" gear="0 0 0 1 0 0"/>
    <motor name="dist_y_torque" site="mtq_frame" gear="0 0 0 0 1 0"/>
    <motor name="dist_z_torque" site="mtq_frame" gear="0 0 0 0 0 1"/>
  </actuator>

  <keyframe>
    <!-- 500 km circular equatorial orbit, bus axes = ECI, CubeSat 100 m behind along-track. -->
    <key name="orbit_500km"
      qpos="6878137 0 0 1 0 0 0  0 0 0  6878137 -100 0 1 0 0 0"
      qvel="0 7612.608 0 0 0 0  0 0 0  0 7612.608 0 0 0 0"/>
  </keyframe>
</mujoco>
