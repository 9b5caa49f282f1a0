"""The reduction a Python user would write without rmp, doing the work
`rmp-cli reduce` does: the official MCAP reader with the mcap-ros2 decoder,
joints placed through a dict of indices built once, the base pose at every
joint-state time from one vectorized interpolation of the whole /tf track
(linear in position, normalized linear in the quaternion), velocities and
accelerations by central differences with ``pinocchio.difference``, and per
sample Pinocchio's ``ccrba`` (CoM, centroidal inertia), the centroidal
momentum rate (``computeCentroidalMomentumTimeVariation``), the CoP and the
ellipsoid's axes (``numpy.linalg.eigh``). Linear in the log's length.

    python benches/compare/python_pipeline.py LOG.mcap [--coms OUT.npy]

Prints one JSON line: samples reduced and the seconds the reduction took
(after the imports). ``--coms`` saves the CoMs (one row per sample, the
log's first and last joint states left out: no central difference there).
``reduce_vs_python.py`` times it as a whole process beside ``rmp-cli reduce``
and ``python_minimal.py``.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np
import pinocchio as pin
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

GRAVITY = np.array([0.0, 0.0, -9.81])
UP = np.array([0.0, 0.0, 1.0])


def load_model(log: pathlib.Path) -> pin.Model:
    """The robot of the log's ``/robot_description``, on a free-flyer base."""
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        urdf = next(m for _, _, _, m in reader.iter_decoded_messages(topics=["/robot_description"])).data
    return pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())


def joint_indices(model: pin.Model) -> dict[str, int]:
    """Joint name -> its index in q (the joints after the free flyer)."""
    return {name: model.joints[k].idx_q for k, name in enumerate(model.names) if k >= 2}


def read_log(log: pathlib.Path, model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(joint-state times, q per joint state, /tf times, /tf poses as
    ``[x, y, z, qx, qy, qz, qw]``), decoded message by message."""
    index = joint_indices(model)
    neutral = pin.neutral(model)
    times, qs, pose_times, poses = [], [], [], []
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(topics=["/joint_states", "/tf"], log_time_order=True):
            t = message.log_time * 1e-9
            if channel.topic == "/tf":
                for tr in msg.transforms:
                    p, r = tr.transform.translation, tr.transform.rotation
                    pose_times.append(t)
                    poses.append((p.x, p.y, p.z, r.x, r.y, r.z, r.w))
                continue
            q = neutral.copy()
            for name, value in zip(msg.name, msg.position):
                k = index.get(name)
                if k is not None:
                    q[k] = value
            times.append(t)
            qs.append(q)
    return np.array(times), np.array(qs), np.array(pose_times), np.array(poses)


def interpolate_poses(times: np.ndarray, pose_times: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """The base pose at every time in one vectorized pass: linear between the
    two /tf poses around it (held at the ends, as ``np.interp``), the
    quaternion normalized."""
    hi = np.clip(np.searchsorted(pose_times, times), 1, len(pose_times) - 1)
    lo = hi - 1
    w = np.clip((times - pose_times[lo]) / (pose_times[hi] - pose_times[lo]), 0.0, 1.0)[:, None]
    x = (1.0 - w) * poses[lo] + w * poses[hi]
    x[:, 3:] /= np.linalg.norm(x[:, 3:], axis=1, keepdims=True)
    return x


def reduce_log(log: pathlib.Path) -> np.ndarray:
    """The CoMs of every interior joint state (the rest of each sample's
    figures computed and dropped, as a benchmark may)."""
    model = load_model(log)
    data = model.createData()
    mass = pin.computeTotalMass(model)
    ts, qs, pose_times, poses = read_log(log, model)
    qs[:, :7] = interpolate_poses(ts, pose_times, poses)
    coms = []
    for i in range(1, len(qs) - 1):
        dt = ts[i + 1] - ts[i - 1]
        v = pin.difference(model, qs[i - 1], qs[i + 1]) / dt
        a = (
            pin.difference(model, qs[i], qs[i + 1]) / (ts[i + 1] - ts[i])
            - pin.difference(model, qs[i - 1], qs[i]) / (ts[i] - ts[i - 1])
        ) / (0.5 * dt)
        pin.ccrba(model, data, qs[i], v)
        inertia = data.Ig.inertia
        rate = pin.computeCentroidalMomentumTimeVariation(model, data, qs[i], v, a)
        com = data.com[0]
        f_r = rate.linear - mass * GRAVITY
        cop = np.cross(UP, rate.angular + np.cross(com, f_r)) / UP.dot(f_r)
        np.linalg.eigh(inertia)  # the ellipsoid's principal axes
        coms.append(com.copy())
        del cop
    return np.array(coms)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=pathlib.Path)
    parser.add_argument("--coms", type=pathlib.Path, help="save the CoMs here (.npy)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    coms = reduce_log(args.log)
    seconds = time.perf_counter() - t0
    if args.coms:
        np.save(args.coms, coms)
    print(json.dumps({"pipeline": "same work", "samples": len(coms), "seconds": seconds}))


if __name__ == "__main__":
    main()
