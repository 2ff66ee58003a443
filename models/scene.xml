<!-- The kite of kite.xml in a scene for viewing and rendering: ground, sky
     light and a camera at the bar looking downwind. Contacts are disabled in
     kite.xml: the ground is drawn here, a crash is kite_mj's height test. -->
<mujoco model="kite scene">
  <include file="kite.xml"/>

  <statistic center="12 0 12" extent="30"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="180" elevation="-15"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0.9 0.95 1" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.3 0.45 0.3" rgb2="0.25 0.4 0.25"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0"/>
  </asset>

  <worldbody>
    <light pos="0 0 60" dir="0 0 -1" directional="true"/>
    <geom name="ground" type="plane" size="60 60 0.1" material="groundplane" contype="0" conaffinity="0"/>
    <camera name="bar" pos="-4 0 1.5" xyaxes="0 -1 0 -0.57 0 0.82" fovy="60"/>
    <camera name="side" pos="12 -45 12" xyaxes="1 0 0 0 0 1" fovy="50"/>
  </worldbody>

  <!-- zenith: the kite directly above the bar, all lines taut (qpos0). -->
  <keyframe>
    <key name="zenith"/>
  </keyframe>
</mujoco>
