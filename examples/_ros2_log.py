"""A robot's motion as a ROS 2 MCAP log: /joint_states (sensor_msgs/msg/JointState) and /tf (world -> base),
the two topics `rmp.reduce_mcap` reads. Needs `mcap-ros2-support`."""

from __future__ import annotations

import pathlib

import numpy as np

SEP = "=" * 80 + "\n"
HEADER = ("MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n" + SEP
          + "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n")
JOINT_STATE = ("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
               + SEP + HEADER)
TF_MESSAGE = ("geometry_msgs/TransformStamped[] transforms\n" + SEP + "MSG: geometry_msgs/TransformStamped\n"
              "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n" + SEP + HEADER
              + SEP + "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
              + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
              + SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")


class Ros2Log:
    """Writes the joints `names` and the base `base_frame`'s pose, stamped from 1.7e18 ns on."""

    def __init__(self, out: pathlib.Path, names: list[str], base_frame: str):
        from mcap_ros2.writer import Writer

        self.file = open(out, "wb")
        self.writer = Writer(self.file)
        self.js = self.writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        self.tf = self.writer.register_msgdef("tf2_msgs/msg/TFMessage", TF_MESSAGE)
        self.names, self.base_frame, self.seq, self.t0 = names, base_frame, 0, 1_700_000_000_000_000_000

    def write(self, t: float, q: np.ndarray, qd: np.ndarray, position: np.ndarray, quat_wxyz: np.ndarray) -> None:
        """One sample at `t` s: joint positions and rates, the base's position and orientation (w, x, y, z)."""
        ns = self.t0 + int(round(t * 1e9))
        stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
        times = {"log_time": ns, "publish_time": ns, "sequence": self.seq}
        self.writer.write_message("/joint_states", self.js, {
            "header": {"stamp": stamp, "frame_id": ""}, "name": self.names,
            "position": q.tolist(), "velocity": qd.tolist(), "effort": []}, **times)
        w, x, y, z = map(float, quat_wxyz)
        self.writer.write_message("/tf", self.tf, {"transforms": [{
            "header": {"stamp": stamp, "frame_id": "world"}, "child_frame_id": self.base_frame,
            "transform": {"translation": dict(zip("xyz", map(float, position))),
                          "rotation": {"x": x, "y": y, "z": z, "w": w}}}]}, **times)
        self.seq += 1

    def close(self) -> None:
        self.writer.finish()
        self.file.close()
