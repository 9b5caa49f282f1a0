<mujoco model="seed">
  <compiler angle="degree" eulerseq="xyz" inertiafromgeom="auto"/>
  <default>
    <joint damping="1"/>
    <default class="limb"><geom type="capsule" size="0.05"/></default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1" euler="0 0 10">
      <freejoint/>
      <geom type="box" size="0.1 0.2 0.3" density="500"/>
      <site name="imu" pos="0 0 0.1"/>
      <body name="leg" pos="0 0.1 -0.3" childclass="limb" axisangle="1 0 0 5">
        <joint name="hip" type="hinge" axis="0 1 0" range="-30 60" ref="5"/>
        <joint name="hip_roll" axis="1 0 0" pos="0 0 0.02"/>
        <geom fromto="0 0 0 0 0 -0.4"/>
        <body name="shin" pos="0 0 -0.4" xyaxes="1 0 0 0 1 0">
          <joint name="knee" type="slide" axis="0 0 1"/>
          <inertial pos="0 0 -0.2" mass="1.5" fullinertia="0.02 0.02 0.005 0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
