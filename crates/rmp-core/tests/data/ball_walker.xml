<!-- A floating walker with ball joints (hips, ankle, waist, neck, shoulders), a
     ball joint sharing a body with hinges (before and after it), ball joints
     with anchors off the body origin, a mesh geom (inline vertices: MuJoCo's
     legacy mesh inertia), explicit and geom inertias, and sites named like
     their bodies. Written for rmp's tests (Rust finite differences, Python
     against MuJoCo and Pinocchio). -->
<mujoco model="ball_walker">
  <compiler angle="radian"/>
  <default>
    <geom density="900"/>
    <default class="limb"><geom type="capsule" size="0.05"/></default>
  </default>
  <asset>
    <mesh name="wedge" vertex="0 0 0  0.2 0 0  0 0.12 0  0 0 0.08  0.2 0.12 0  0.2 0 0.03"
          face="0 2 1  0 1 3  0 3 2  1 2 4  1 4 5  1 5 3  3 5 4  2 3 4"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="pelvis" pos="0 0 1.0">
      <freejoint name="root"/>
      <geom type="box" size="0.12 0.15 0.08"/>
      <site name="pelvis" pos="0 0 0.05"/>
      <body name="torso" pos="0 0 0.1" quat="0.98 0.05 0.1 0.15">
        <joint name="waist" type="ball" pos="0 0.01 -0.02"/>
        <geom class="limb" fromto="0 0 0 0 0 0.4" size="0.1"/>
        <site name="torso" pos="0.05 0 0.3" euler="0.2 0.1 0"/>
        <body name="head" pos="0 0 0.55">
          <joint name="neck" type="ball"/>
          <geom type="sphere" size="0.1" pos="0.02 0 0.05"/>
          <geom type="mesh" mesh="wedge" pos="0 0 0.1" euler="0.3 -0.2 0.5"/>
        </body>
        <body name="left_arm" pos="0 0.2 0.35" euler="0.3 0 0.1">
          <joint name="left_shoulder" type="ball" pos="0 -0.03 0.01"/>
          <joint name="left_reach" type="slide" axis="0 1 0.2"/>
          <geom class="limb" fromto="0 0 0 0.05 0.3 -0.2" size="0.04"/>
          <body name="left_forearm" pos="0.05 0.3 -0.2">
            <joint name="left_elbow" axis="1 0 0" range="-2 0.1"/>
            <geom type="cylinder" fromto="0 0 0 0 0.25 -0.05" size="0.03"/>
            <site name="left_hand" pos="0 0.27 -0.05"/>
          </body>
        </body>
        <body name="right_arm" pos="0 -0.2 0.35">
          <joint name="right_lift" type="slide" axis="0 0.3 1"/>
          <joint name="right_shoulder" type="ball" pos="0 0.02 0"/>
          <geom type="ellipsoid" size="0.05 0.06 0.15" pos="0 0 -0.15"/>
        </body>
      </body>
      <body name="left_thigh" pos="0 0.1 -0.1">
        <joint name="left_hip" type="ball" pos="0 0 0.02"/>
        <geom class="limb" fromto="0 0 0 0 0 -0.4" size="0.06"/>
        <body name="left_shin" pos="0 0 -0.45">
          <joint name="left_knee" axis="0 1 0" range="0 2.5"/>
          <geom class="limb" fromto="0 0 0 0 0 -0.4"/>
          <body name="left_foot" pos="0 0 -0.45">
            <joint name="left_ankle" type="ball"/>
            <geom type="box" size="0.1 0.05 0.02" pos="0.04 0 -0.02"/>
            <site name="left_foot" pos="0.04 0 -0.04"/>
          </body>
        </body>
      </body>
      <body name="right_thigh" pos="0 -0.1 -0.1">
        <joint name="right_hip" type="ball"/>
        <inertial pos="0.01 0 -0.2" quat="0.9 0.1 0.3 0.2" mass="4" diaginertia="0.05 0.06 0.02"/>
        <geom class="limb" fromto="0 0 0 0 0 -0.4" size="0.06"/>
        <body name="right_shin" pos="0 0 -0.45">
          <joint name="right_knee" axis="0 1 0"/>
          <geom class="limb" fromto="0 0 0 0 0 -0.4"/>
          <site name="right_foot" pos="0 0 -0.45"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
