"""Fig. 6 of the chapter: inertia shaping of a free-floating humanoid.

The shipped humanoid floats in space; inertia shaping moves its joints so
that the three diagonal elements of its CRB rotational inertia, in the base
frame, match a desired inertia (eq. 38; the off-diagonal elements are free):

  a: all three equal and large   ("expand in all directions")
  b: large about the vertical axis, small about the others
  c: large about the two horizontal axes (the chapter's X and Z; its Y is up)

Prints the cost per iteration and saves fig6_<case>.png (needs matplotlib).

    python examples/fig6_inertia_shaping.py [--out DIR]
"""

import argparse
import pathlib

import numpy as np

import rmp
from _draw import draw_pose_3d, have_matplotlib

DIAGONAL_ONLY = [1, 0, 0, 1, 0, 1, 0, 0, 0]  # weights of (Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m c)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="where to save the pictures")
    args = parser.parse_args()

    m = rmp.Model.humanoid()
    q0, base = np.zeros(m.nq), np.eye(4)
    d = np.diag(m.crb_inertia(q0, base, frame="base")[:3, :3])
    print(f"initial base-frame inertia diagonal: Ixx={d[0]:.3f} Iyy={d[1]:.3f} Izz={d[2]:.3f} kg m^2")
    cases = {
        "a": np.diag([1.3 * d.max()] * 3),
        "b": np.diag([0.7 * d[0], 0.7 * d[1], 4.0 * d[2]]),
        "c": np.diag([1.4 * d[0], 1.4 * d[1], d[2]]),
    }
    draw = have_matplotlib()
    for name, target in cases.items():
        res = m.shape_inertia(q0, base, target_inertia=target, frame="base", weights=DIAGONAL_ONLY, max_iters=300)
        got = np.diag(m.crb_inertia(res.q, res.base, frame="base")[:3, :3])
        print(f"\nFig. 6{name}: target diagonal {np.diag(target).round(3)} -> reached {got.round(3)}")
        print(f"  {res.iterations} iterations, converged={res.converged} (an unreachable target ends at the best pose)")
        for i, c in enumerate(res.cost):
            print(f"  iter {i:3d}  cost {c:.3e}")
        if draw:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig = plt.figure(figsize=(8, 4))
            draw_pose_3d(fig.add_subplot(1, 2, 1, projection="3d"), m, q0, base, "initial")
            draw_pose_3d(fig.add_subplot(1, 2, 2, projection="3d"), m, res.q, res.base, f"Fig. 6{name}")
            path = args.out / f"fig6_{name}.png"
            fig.savefig(path, dpi=90)
            plt.close(fig)
            print(f"  saved {path}")


if __name__ == "__main__":
    main()
