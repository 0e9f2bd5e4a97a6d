<!-- Viewer scene for the Prox-1 model: lights and a dark sky; no physics of its own. -->
<mujoco model="prox1_scene">
  <include file="prox1.xml"/>
  <statistic center="6878137 0 0" extent="2"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20"/>
    <map znear="0.01" zfar="1000"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0 0 0.02" rgb2="0 0 0"
      width="512" height="3072"/>
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 1" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
  </worldbody>
</mujoco>
