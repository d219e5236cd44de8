<!-- Go2 on flat ground with a 0.35 m box ahead (the box-jump task: front face at x = 0.4 m, 10 m deep, so a 10 s episode of jumps along its top stays on it). -->
<mujoco model="go2_box">
  <include file="go2.xml"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.3 0.4" rgb2="0.3 0.4 0.5" width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8" reflectance="0.1"/>
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1" condim="3" friction="1.0 0.02 0.01"/>
    <geom name="box" type="box" pos="5.4 0 0.175" size="5.0 1.0 0.175" rgba="0.6 0.5 0.4 1" contype="1" conaffinity="1" condim="3" friction="1.0 0.02 0.01"/>
  </worldbody>
</mujoco>
