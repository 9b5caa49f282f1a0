<robot name="q" version="1.2"><link name="a"/><link name="b"><inertial><origin xyz="0 0 1" quat_xyzw="0 0 0.7071 0.7071"/><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j" type="revolute"><origin quat_xyzw="0 0 0 1"/><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint></robot>
