"""Fig. 7 of the chapter: CoM control by inertia shaping in double support.

The shipped humanoid stands on both soles with bent knees. Only the CoM is
specified (eq. 37; the rotational inertia is free) and only the twelve leg
joints move (arms and head stay fixed), while both soles stay put. The CoM is
moved gradually backward, forward and downward; each row starts from the
previous solution. Prints the cost per iteration and saves fig7.png (needs
matplotlib): side views with the CoP-to-CoM leg and a circle whose radius is
the centroidal radius of gyration about the lateral axis.

    python examples/fig7_com_shaping.py [--out DIR]
"""

import argparse
import pathlib

import numpy as np

import rmp
from _draw import draw_side_view, have_matplotlib

SIDES = ("left", "right")
LEG = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def crouch(m):
    """Knees bent 0.8 rad with flat feet; the left sole on the ground at the origin."""
    q = np.zeros(m.nq)
    for side in SIDES:
        for joint, value in (("hip_pitch", -0.4), ("knee", 0.8), ("ankle_pitch", -0.4)):
            q[m.joint_names.index(f"{side}_{joint}")] = value
    sole = m.frame_pose("left_sole", q, np.eye(4))
    ground = np.eye(4)
    ground[1, 3] = sole[1, 3]
    return q, ground @ np.linalg.inv(sole)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="where to save the picture")
    args = parser.parse_args()

    m = rmp.Model.humanoid()
    q0, base0 = crouch(m)
    legs = [f"{s}_{j}" for s in SIDES for j in LEG]
    com0 = m.com(q0, base0)
    rows = {"backward": [-0.01, 0.0, 0.0], "forward": [0.01, 0.0, 0.0], "downward": [0.0, 0.0, -0.015]}
    poses = {}
    for row, step in rows.items():
        q, base = q0, base0
        poses[row] = []
        for k in range(1, 5):
            target = com0 + k * np.asarray(step)
            res = m.shape_inertia(q, base, target_com=target, frame="world", contacts=["left_sole", "right_sole"], active_joints=legs)
            q, base = res.q, res.base
            err = np.linalg.norm(m.com(q, base) - target)
            print(f"{row} {k}: CoM {target.round(4)} reached to {err:.1e} m in {res.iterations} iterations; cost per iteration:")
            print("   " + " ".join(f"{c:.2e}" for c in res.cost))
            poses[row].append((q, base))
    if have_matplotlib():
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 4, figsize=(10, 9))
        for r, (row, states) in enumerate(poses.items()):
            for k, (q, base) in enumerate(states):
                draw_side_view(axes[r, k], m, q, base, f"{row} {k + 1}")
        path = args.out / "fig7.png"
        fig.tight_layout()
        fig.savefig(path, dpi=80)
        print(f"saved {path}")


if __name__ == "__main__":
    main()
