"""The least a Python reduction of a robot log does: decode every message
(the official MCAP reader with the mcap-ros2 decoder) and run Pinocchio's
``ccrba`` (CoM and centroidal inertia) once per joint state, the base at the
latest /tf pose, the joints placed through a dict of indices built once. No
interpolation, no accelerations, no CoP, no ellipsoid.

    python benches/compare/python_minimal.py LOG.mcap [--coms OUT.npy]

Prints one JSON line: samples reduced and the seconds the reduction took
(after the imports). ``--coms`` saves the CoM of every joint state.
``reduce_vs_python.py`` times it as a whole process beside ``rmp-cli reduce``
and ``python_pipeline.py`` (the same work as ``rmp-cli reduce``).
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

from python_pipeline import joint_indices, load_model


def reduce_log(log: pathlib.Path) -> np.ndarray:
    """The CoM of every joint state."""
    model = load_model(log)
    data = model.createData()
    index = joint_indices(model)
    velocity_index = {name: model.joints[k].idx_v for k, name in enumerate(model.names) if k >= 2}
    q = pin.neutral(model)
    v = np.zeros(model.nv)
    coms = []
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/joint_states", "/tf"], log_time_order=True):
            if channel.topic == "/tf":
                for tr in msg.transforms:
                    p, r = tr.transform.translation, tr.transform.rotation
                    q[:7] = (p.x, p.y, p.z, r.x, r.y, r.z, r.w)
                continue
            for name, value in zip(msg.name, msg.position):
                k = index.get(name)
                if k is not None:
                    q[k] = value
            for name, value in zip(msg.name, msg.velocity):
                k = velocity_index.get(name)
                if k is not None:
                    v[k] = value
            pin.ccrba(model, data, q, v)
            coms.append(data.com[0].copy())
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
    print(json.dumps({"pipeline": "minimal", "samples": len(coms), "seconds": seconds}))


if __name__ == "__main__":
    main()
