"""A human walking, reduced to its RMP: OpenSim's gait2392 subject01 (opensim-models,
crates/rmp-py/tests/data/opensim/) with its force plates.

Reduces RRA's dynamically consistent coordinates (200 Hz) and the raw inverse
kinematics (60 Hz) with rmp.reduce_log, prints the kinematic CoP's distance to
the force plates' CoP for each, and draws (human_walking.png, needs matplotlib):
the CoM, the leg length, the ellipsoid's semi-axes, k_G, and the kinematic CoP
against the force-plate CoP over the trial.

    python examples/human_walking.py [--out docs/book/src/images]
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

import numpy as np
from _draw import have_matplotlib

import rmp

DATA = pathlib.Path(__file__).resolve().parent.parent / "crates/rmp-py/tests/data/opensim"
MODEL = DATA / "subject01_simbody_adjusted.osim"
# The IK ran with the unadjusted model, whose torso mass center is RRA's only change.
ADJUSTED_TORSO = "<mass_center>0.0052781399999999997 0.34551037000000001 0.033127570000000002</mass_center>"
IK_TORSO = "<mass_center>-0.0323916 0.34551037000000001 0</mass_center>"
PLATE_HEIGHT = -0.0075  # the plates' points lie on OpenSim's y = -0.0075 m


def cop_distance(res) -> tuple[float, float, int]:
    both = ~np.isnan(res.measured_cop[:, 0]) & ~np.isnan(res.cop[:, 0])
    d = np.linalg.norm(res.cop[both] - res.measured_cop[both], axis=1)
    return float(np.sqrt(np.mean(d**2))), float(d.max()), int(both.sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).parent.parent / "docs/book/src/images")
    args = parser.parse_args()
    grf = DATA / "subject01_walk1_grf.mot"
    rra = rmp.reduce_log(DATA / "subject01_walk1_RRA_Kinematics_q.sto", model=MODEL, grf=grf, angles="deg",
                         ground_height=PLATE_HEIGHT)
    with tempfile.TemporaryDirectory() as tmp:
        ik_model = pathlib.Path(tmp) / "subject01_simbody.osim"
        ik_model.write_text(MODEL.read_text().replace(ADJUSTED_TORSO, IK_TORSO))
        ik = rmp.reduce_log(DATA / "subject01_walk1_ik.mot", model=ik_model, grf=grf, ground_height=PLATE_HEIGHT)
    for name, res in (("RRA (200 Hz, consistent)", rra), ("IK (60 Hz, raw)", ik)):
        rms, worst, n = cop_distance(res)
        print(f"{name}: {n} samples, kinematic vs force-plate CoP {rms * 100:.2f} cm RMS, {worst * 100:.2f} cm max")
    print(f"mass {rra.mass[0]:.2f} kg, CoM height {rra.com[:, 2].min():.3f} .. {rra.com[:, 2].max():.3f} m")
    if not have_matplotlib():
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rra.stamp * 1e-9
    t_ik = ik.stamp * 1e-9
    fig, axes = plt.subplots(3, 2, figsize=(9.5, 7.5), sharex=True)
    (a_com, a_leg), (a_axes, a_k), (a_copx, a_copy) = axes
    for k, (label, color) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
        a_com.plot(t, rra.com[:, k] - rra.com[0, k], color=color, label=f"CoM {label} - {rra.com[0, k]:.2f} m")
        a_axes.plot(t, rra.semi_axes[:, k], color=color, label=f"semi-axis {label}")
        a_k.plot(t, rra.angular_momentum[:, k], color=color, label=f"$k_G$ {label}")
    a_com.set_ylabel("m")
    a_com.set_title("CoM (from its first value)")
    a_leg.plot(t, rra.leg_length, color="C3", label="leg length $r_l$")
    a_leg.set_title("leg, CoP to CoM")
    a_leg.set_ylabel("m")
    a_axes.set_title("equimomental ellipsoid")
    a_axes.set_ylabel("m")
    a_k.set_title("centroidal angular momentum (world)")
    a_k.set_ylabel("N m s")
    for k, (ax, label) in enumerate(((a_copx, "x (forward)"), (a_copy, "y (left)"))):
        ax.plot(t_ik, ik.cop[:, k], color="0.75", lw=0.8, label="kinematic, raw IK")
        ax.plot(t, rra.cop[:, k], color="C3", label="kinematic, RRA")
        ax.plot(t, rra.measured_cop[:, k], color="k", ls="--", label="force plates")
        ax.set_title(f"CoP {label}")
        ax.set_ylabel("m")
        ax.set_xlabel("time (s)")
    rms, worst, _ = cop_distance(rra)
    a_copx.text(0.02, 0.04, f"RRA vs plates: {rms * 100:.1f} cm RMS, {worst * 100:.1f} cm max",
                transform=a_copx.transAxes, fontsize=8)
    for ax in axes.flat:
        ax.legend(fontsize=7, loc="upper right")
        ax.grid(alpha=0.3)
    a_copy.set_ylim(-0.25, 0.25)
    fig.suptitle("gait2392 subject01 walking, reduced to its RMP (world: x forward, y left, z up)", fontsize=10)
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "human_walking.png"
    fig.savefig(path, dpi=72)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
