"""Writes a ROS 2 MCAP log of the Unitree G1 (29 DoF, example-robot-data)
standing and swaying, with the official MCAP ROS 2 writer (mcap-ros2-support):
``/joint_states`` (``sensor_msgs/msg/JointState``, positions and velocities)
and ``/tf`` (``world -> pelvis``) at ``--rate`` Hz, and ``/robot_description``.

    .venv/bin/python benches/compare/g1_log.py OUT.mcap [--seconds 60] [--rate 500]

``reduce_vs_python.py`` and ``python_pipeline.py`` reduce such logs.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import sys

from mcap_ros2.writer import Writer

# the G1 of example-robot-data, found as the examples find it
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2] / "examples"))
from _robots import g1_urdf  # noqa: E402

HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
TIME = "int32 sec\nuint32 nanosec\n"
SEP = "=" * 80 + "\n"
JOINT_STATE = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    + SEP + "MSG: std_msgs/Header\n" + HEADER + SEP + "MSG: builtin_interfaces/Time\n" + TIME
)
TF_MESSAGE = (
    "geometry_msgs/TransformStamped[] transforms\n"
    + SEP + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n"
    + SEP + "MSG: std_msgs/Header\n" + HEADER + SEP + "MSG: builtin_interfaces/Time\n" + TIME
    + SEP + "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
    + SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
)
STRING = "string data\n"


def write_log(out: pathlib.Path, seconds: float, rate: float) -> int:
    """Writes the log; returns the number of joint-state messages."""
    import rmp

    urdf = g1_urdf()
    text = urdf.read_text()
    names = list(rmp.Model.from_urdf(str(urdf)).joint_names)
    t0 = 1_700_000_000_000_000_000
    n = int(round(seconds * rate)) + 1
    with open(out, "wb") as f:
        writer = Writer(f)
        js = writer.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE)
        tf = writer.register_msgdef("tf2_msgs/msg/TFMessage", TF_MESSAGE)
        desc = writer.register_msgdef("std_msgs/msg/String", STRING)
        writer.write_message("/robot_description", desc, {"data": text}, log_time=t0 - 1_000_000, publish_time=t0 - 1_000_000)
        for i in range(n):
            t = i / rate
            ns = t0 + int(round(t * 1e9))
            stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
            pos = [0.15 * math.sin(0.7 * t + 0.3 * k) for k in range(len(names))]
            vel = [0.105 * math.cos(0.7 * t + 0.3 * k) for k in range(len(names))]
            writer.write_message(
                "/joint_states", js,
                {"header": {"stamp": stamp, "frame_id": ""}, "name": names, "position": pos, "velocity": vel, "effort": []},
                log_time=ns, publish_time=ns, sequence=i,
            )
            yaw = 0.05 * math.sin(0.5 * t)
            writer.write_message(
                "/tf", tf,
                {"transforms": [{
                    "header": {"stamp": stamp, "frame_id": "world"},
                    "child_frame_id": "pelvis",
                    "transform": {
                        "translation": {"x": 0.02 * math.sin(0.9 * t), "y": 0.03 * math.sin(0.6 * t), "z": 0.78 + 0.01 * math.sin(1.1 * t)},
                        "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
                    },
                }]},
                log_time=ns, publish_time=ns, sequence=i,
            )
        writer.finish()
    return n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=pathlib.Path)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--rate", type=float, default=500.0)
    args = parser.parse_args()
    n = write_log(args.out, args.seconds, args.rate)
    print(f"wrote {args.out}: {n} joint states and /tf at {args.rate:g} Hz, {args.seconds:g} s")


if __name__ == "__main__":
    main()
