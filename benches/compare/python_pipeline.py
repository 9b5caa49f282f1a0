"""Side by side: `rmp-cli reduce` against the pipeline a Python user would
write instead -- the official MCAP reader with the mcap-ros2 decoder, and
Pinocchio per message (CoM, centroidal CRB inertia, centroidal momentum rate,
CoP, ellipsoid) -- on the same log. Prints messages per second and the ratio.

    .venv/bin/python benches/compare/python_pipeline.py [--robot humanoid|g1] [--duration 60] [--rmp-cli target/dist/rmp-cli]

It writes a log -- `--robot humanoid`: `rmp-cli simulate --duration D` (the
demo motion, 100 Hz joint states); `--robot g1`: the Unitree G1 standing and
swaying at 500 Hz from the official MCAP ROS 2 writer (`g1_log.py`) -- reduces
it both ways, checks that both pipelines agree on the CoM, and reports the best
and the median of `--repeat` runs (the whole `rmp-cli` process included).
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import tempfile
import time

import numpy as np
import pinocchio as pin
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import rmp

GRAVITY = np.array([0.0, 0.0, -9.81])


def python_pipeline(log: pathlib.Path) -> tuple[int, np.ndarray]:
    """What a Python user writes: decode every message, Pinocchio per sample.
    Returns the number of reduced samples and their CoMs."""
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        urdf = next(m for _, _, _, m in reader.iter_decoded_messages(topics=["/robot_description"])).data
    model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    mass = pin.computeTotalMass(model)
    poses: list[tuple[float, np.ndarray, np.ndarray]] = []
    samples: list[tuple[float, np.ndarray, np.ndarray]] = []
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(topics=["/joint_states", "/tf"], log_time_order=True):
            t = message.log_time * 1e-9
            if channel.topic == "/tf":
                for tr in msg.transforms:
                    p, r = tr.transform.translation, tr.transform.rotation
                    poses.append((t, np.array([p.x, p.y, p.z]), np.array([r.x, r.y, r.z, r.w])))
                continue
            q = pin.neutral(model)
            for name, value in zip(msg.name, msg.position):
                if model.existJointName(name):
                    q[model.joints[model.getJointId(name)].idx_q] = value
            samples.append((t, q, np.array(msg.velocity) if len(msg.velocity) else None))
    # Base pose at each sample: linear interpolation of position, normalized lerp of the quaternion.
    pt = np.array([p[0] for p in poses])
    pos = np.array([p[1] for p in poses])
    quat = np.array([p[2] for p in poses])
    qs = []
    for t, q, _ in samples:
        q = q.copy()
        q[:3] = [np.interp(t, pt, pos[:, k]) for k in range(3)]
        quat_t = np.array([np.interp(t, pt, quat[:, k]) for k in range(4)])
        q[3:7] = quat_t / np.linalg.norm(quat_t)
        qs.append(q)
    # Velocities and accelerations by central differences in the tangent space.
    ts = np.array([s[0] for s in samples])
    coms = []
    for i in range(1, len(qs) - 1):
        dt = ts[i + 1] - ts[i - 1]
        v = pin.difference(model, qs[i - 1], qs[i + 1]) / dt
        a = (pin.difference(model, qs[i], qs[i + 1]) / (ts[i + 1] - ts[i]) - pin.difference(model, qs[i - 1], qs[i]) / (ts[i] - ts[i - 1])) / (0.5 * dt)
        pin.ccrba(model, data, qs[i], v)
        ig = data.Ig.inertia
        dhg = pin.computeCentroidalMomentumTimeVariation(model, data, qs[i], v, a)
        com = data.com[0]
        f_r = dhg.linear - mass * GRAVITY
        n = np.array([0.0, 0.0, 1.0])
        cop = np.cross(n, dhg.angular + np.cross(com, f_r)) / n.dot(f_r)
        np.linalg.eigh(ig)  # the ellipsoid's principal axes
        coms.append(com.copy())
        del cop
    return len(coms), np.array(coms)


def timed(fn, repeat: int) -> tuple[float, float, object]:
    """(best, median) wall time of `repeat` runs, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), float(np.median(times)), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--robot", choices=["humanoid", "g1"], default="humanoid",
                        help="humanoid: the demo motion at 100 Hz; g1: the Unitree G1 at 500 Hz")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of motion")
    parser.add_argument("--rmp-cli", default="target/dist/rmp-cli", help="the rmp-cli binary (dist build: cargo build --profile dist -p rmp-cli)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = pathlib.Path(tmp) / "log.mcap"
        if args.robot == "g1":
            import g1_log

            g1_log.write_log(log, args.duration, 500.0)
        else:
            subprocess.run([args.rmp_cli, "simulate", "-o", str(log), "--duration", str(args.duration)], check=True)
        out = pathlib.Path(tmp) / "out.mcap"
        csv = pathlib.Path(tmp) / "out.csv"
        cli = lambda o: subprocess.run([args.rmp_cli, "reduce", str(log), "-o", str(o), "--quiet"], check=True)  # noqa: E731
        t_cli = timed(lambda: cli(out), args.repeat)
        t_csv = timed(lambda: cli(csv), args.repeat)
        t_rmp_py = timed(lambda: rmp.reduce_mcap(str(log)), args.repeat)
        reduced = t_rmp_py[2]
        t_py = timed(lambda: python_pipeline(log), args.repeat)
        n_py, coms_py = t_py[2]
    ours = np.asarray(reduced["com"])
    n = len(ours)
    # The pipelines differ at the two ends (one-sided differences); compare the interior.
    k = min(len(coms_py), n - 2)
    agreement = np.abs(ours[1 : 1 + k] - coms_py[:k]).max()
    print(f"log: {args.robot}, {args.duration:.0f} s, {n} joint-state samples; CoM agreement {agreement:.1e} m")
    print(f"{'pipeline':<48} {'best [s]':>9} {'median [s]':>10} {'samples/s':>11} {'speed-up':>9}")
    for name, (best, median, _), count in [
        ("Python: mcap-ros2 decoder + Pinocchio per message", t_py, n_py),
        ("rmp.reduce_mcap (in-process)", t_rmp_py, n),
        ("rmp-cli reduce (process, MCAP output)", t_cli, n),
        ("rmp-cli reduce (process, CSV output)", t_csv, n),
    ]:
        speedup = (count / best) / (n_py / t_py[0])
        print(f"{name:<48} {best:>9.3f} {median:>10.3f} {count / best:>11.0f} {speedup:>8.1f}x")


if __name__ == "__main__":
    main()
