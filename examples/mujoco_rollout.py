"""The RMP of a MuJoCo humanoid along a simulated rollout.

Loads gymnasium's humanoid.xml (MJCF) into rmp and into MuJoCo, lets MuJoCo
simulate it (no control: it drops onto the floor and collapses), and at each
step reduces the robot to its RMP: the CoP from the centroidal momentum rate
(appendix 8.1, from MuJoCo's qacc; undefined in flight), then the Table 1 state.
Prints a line every 0.1 s and saves mujoco_rollout.png (needs matplotlib).

Mapping MuJoCo's state to rmp's: q = qpos[7:] - qpos0[7:]; the base pose is the
free joint's (qpos[:3], quaternion w x y z qpos[3:7]); MuJoCo's free-joint qvel
is [world linear velocity; body angular velocity], rmp's base twist is the body
twist [omega_b; R^T v_world], whose derivative is [dw_b; R^T a_world - w_b x R^T v_world].

    python examples/mujoco_rollout.py [--out DIR] [--seconds T]

Needs the test-only packages `mujoco` and `gymnasium` (crates/rmp-py/requirements-test.txt).
"""

import argparse
import os
import pathlib

import gymnasium
import mujoco
import numpy as np

import rmp
from _draw import have_matplotlib

PATH = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", "humanoid.xml")


def rmp_state_of(mj, d):
    """(q, base, qd, base_twist, qdd, base_acc) of rmp from MuJoCo's state."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, d.qpos[3:7])
    base = np.eye(4)
    base[:3, :3], base[:3, 3] = rot.reshape(3, 3), d.qpos[:3]
    r = base[:3, :3]
    w, v = d.qvel[3:6], r.T @ d.qvel[:3]
    twist = np.concatenate([w, v])
    acc = np.concatenate([d.qacc[3:6], r.T @ d.qacc[:3] - np.cross(w, v)])
    return d.qpos[7:] - mj.qpos0[7:], base, d.qvel[6:], twist, d.qacc[6:], acc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="where to save the picture")
    parser.add_argument("--seconds", type=float, default=1.5, help="simulated time")
    args = parser.parse_args()

    robot = rmp.Model.from_mjcf(PATH)
    mj = mujoco.MjModel.from_xml_path(PATH)
    d = mujoco.MjData(mj)
    print(f"{robot}: {robot.nq} joints, MuJoCo nq = {mj.nq}, total mass {robot.total_mass:.3f} kg")

    rows, previous = [], None
    every = max(1, round(0.1 / mj.opt.timestep))
    for step in range(int(args.seconds / mj.opt.timestep)):
        mujoco.mj_forward(mj, d)  # qacc at the current state
        q, base, qd, twist, qdd, acc = rmp_state_of(mj, d)
        try:
            cop, force, _ = robot.center_of_pressure(q, base, qd, twist, qdd, acc)
        except rmp.UndefinedError:  # in flight: no CoP
            previous = None
            cop = None
        if cop is not None:
            state = robot.rmp_state(q, base, cop, previous=previous)
            previous = state
            rows.append([d.time, *state.com, state.leg_length, state.theta, *state.radii])
        if step % every == 0:
            what = "flight" if cop is None else f"CoP ({cop[0]:+.3f}, {cop[1]:+.3f}), leg {previous.leg_length:.3f} m"
            print(f"t = {d.time:5.2f} s  CoM z = {robot.com(q, base)[2]:.3f} m  {what}")
        mujoco.mj_step(mj, d)

    rows = np.array(rows)
    print(f"{len(rows)} RMP samples in contact out of {step + 1} steps")
    if not have_matplotlib() or len(rows) == 0:
        return
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    t = rows[:, 0]
    axes[0].plot(t, rows[:, 3], label="CoM height")
    axes[0].plot(t, rows[:, 4], label="leg length |CoM - CoP|")
    axes[0].set(xlabel="t (s)", ylabel="m", title="RMP leg")
    axes[1].plot(t, np.degrees(rows[:, 5]))
    axes[1].set(xlabel="t (s)", ylabel="deg", title="leg elevation theta")
    for k in range(3):
        axes[2].plot(t, rows[:, 6 + k], label=f"r{k + 1}")
    axes[2].set(xlabel="t (s)", ylabel="m", title="RMP radii")
    for ax in (axes[0], axes[2]):
        ax.legend()
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "mujoco_rollout.png", dpi=110)
    print(f"saved {args.out / 'mujoco_rollout.png'}")


if __name__ == "__main__":
    main()
