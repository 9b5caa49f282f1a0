"""What turning the reaction mass can add to standing push recovery, by the flywheel LIPM
(`rmp.control.ReactionMass`), on the settled robot of examples/push_recovery.py (_humanoid_sim.Sim).

For each horizontal direction u, three bounds on the largest push on the torso (10 ms, at the torso's
CoM, a height h above the whole-body CoM) that the robot can take without a step, the CoP anywhere in
the support polygon from the instant of the push:

- `lipm`: the push's linear momentum alone, J <= M omega0 d (d the CoM's distance to the support's
  edge along u), as push_evidence's capture_bound;
- `spin_removed`: a CoM-only controller that takes the push's spin k_G . a = h J out at once
  (the planner's capture point with the spin term, c + (v + (k_G x e_z) / (M z)) / omega0):
  J <= M omega0 d / (1 + h / z);
- `reaction_mass`: the reaction mass turned at its best (`ReactionMass.capture_impulse`): the
  spin kept and used, the upper body driven by its hips' effort limits as far as its joints allow.

The reaction mass about the axis a = e_z x u is the robot's own: the upper body turning about the
line through its hips along a, each leg's joints keeping its foot still (least squares on the foot's
body Jacobian); per unit rate that motion has the centroidal angular momentum I_G,a = a . k_G
(`centroidal_momentum_matrix`) and the angular momentum about the hips I_hip = a . (k_G + (c - pivot)
x M c'); the hips' torque tau_hip (pitch and roll effort limits of both legs, combined along a) turns
it at tau_hip / I_hip, so |dk_G . a / dt| <= tau_hip I_G,a / I_hip; and its angle is bounded by
--max-angle and by the first joint of the motion to reach its limit, so int k_G . a dt <= I_G,a
angle. Assumed as in rmp_control::flywheel: CoM height and shape held, one direction at a time.

    python examples/reaction_mass_bounds.py [--model URDF] [--max-angle RAD] [--directions N] [--out DIR]

Prints a markdown table; writes the figures (reaction_mass_bounds.json; with the hip motion's checks
`feet_speed`, the largest foot body velocity, and `axis_error`, the base's turn off the axis, both 0 to
rounding) and a polar plot (reaction_mass_bounds.png, needs matplotlib) into --out (default
docs/book/src/images).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np
import push_evidence as pe
from _draw import have_matplotlib
from _humanoid_sim import Sim
from _robots import g1_urdf

from rmp import control


def hip_pivot(sim: Sim, q: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The midpoint of the hip links (each `*hip_pitch_joint`'s `*_link`), else the base origin."""
    links = [n.replace("_joint", "_link") for n in sim.names if "hip_pitch" in n]
    links = [n for n in links if n in sim.robot.link_names]
    if not links:
        return base[:3, 3].copy()
    return np.mean([sim.robot.frame_pose(n, q, base)[:3, 3] for n in links], axis=0)


def hip_strategy(sim: Sim, q: np.ndarray, base: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The generalized velocity `[v0; qd]` of the upper body turning at 1 rad/s about the hips' line
    along `axis`, the feet still; with its `a . k_G` and its angular momentum about the hips."""
    robot, nq = sim.robot, sim.robot.nq
    pivot = hip_pivot(sim, q, base)
    rot = base[:3, :3]
    v = np.zeros(6 + nq)
    v[:3] = rot.T @ axis  # the base body twist: angular part in the base frame
    v[3:6] = rot.T @ np.cross(axis, base[:3, 3] - pivot)
    for foot in sim.soles:
        jac = robot.frame_jacobian(foot, q, base)
        leg = [6 + j for j in range(nq) if np.abs(jac[:, 6 + j]).max() > 1e-12]
        v[leg] = np.linalg.lstsq(jac[:, leg], -jac[:, :6] @ v[:6], rcond=None)[0]
    momentum = robot.centroidal_momentum_matrix(q, base)
    k, com_velocity = momentum[:3] @ v, momentum[3:] @ v / robot.total_mass
    about_hips = k + robot.total_mass * np.cross(robot.com(q, base) - pivot, com_velocity)
    return v, float(axis @ k), float(axis @ about_hips)


def reaction_mass(sim: Sim, q: np.ndarray, base: np.ndarray, u: np.ndarray, max_angle: float) -> tuple[control.ReactionMass, dict]:
    """The reaction mass about a = e_z x u (module doc) and the figures it comes from."""
    axis = np.cross([0.0, 0.0, 1.0], u)
    v, inertia, about_hips = hip_strategy(sim, q, base, axis)
    lo, hi = np.asarray(sim.robot.joint_limits).T
    rates = v[6:]
    # the first joint to reach its limit when the upper body turns toward the push (positive about a)
    room = [((hi[j] - q[j]) if r > 0 else (q[j] - lo[j])) / abs(r) for j, r in enumerate(rates) if abs(r) > 1e-9]
    angle = min([max_angle, *room])
    pitch = sum(sim.effort[j] for j, n in enumerate(sim.names) if "hip_pitch" in n)
    roll = sum(sim.effort[j] for j, n in enumerate(sim.names) if "hip_roll" in n)
    # the torque t a that pitch (about y) and roll (about x) can make together
    hip_torque = min(pitch / max(abs(axis[1]), 1e-12), roll / max(abs(axis[0]), 1e-12))
    wheel = control.ReactionMass(hip_torque * inertia / about_hips, inertia * angle)
    # the motion's checks: the feet's body velocities (0) and the base's turn off the axis (0)
    feet_speed = max(float(np.abs(sim.robot.frame_jacobian(f, q, base) @ v).max()) for f in sim.soles)
    axis_error = float(np.abs(base[:3, :3] @ v[:3] - axis).max())
    return wheel, {"inertia": inertia, "inertia_about_hips": about_hips, "angle": angle, "hip_torque": hip_torque,
                   "feet_speed": feet_speed, "axis_error": axis_error}


def bounds(sim: Sim, directions: list[float], max_angle: float) -> list[dict]:
    """The three bounds per direction (module doc), with the reaction mass's figures."""
    hull, ground = pe.support(sim)
    q, base, _, _ = sim.state()
    robot = sim.robot
    com = robot.com(q, base)
    mass, height = robot.total_mass, com[2] - ground
    lipm = control.Lipm(mass, math.sqrt(9.81 / height), 9.81)
    h = float(sim.d.xipos[sim.torso][2] - com[2])
    out = []
    for a in directions:
        u = np.array([math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0])
        d = pe.edge_distance(hull, com[:2], u[:2])
        wheel, figures = reaction_mass(sim, q, base, u, max_angle)
        j_lipm = mass * lipm.omega0 * d
        out.append({
            "direction": a, "distance": d, "push_height": h, **figures,
            "max_torque": wheel.max_torque, "angular_budget": wheel.angular_budget,
            "lipm": j_lipm, "spin_removed": j_lipm / (1.0 + h / height),
            "reaction_mass": wheel.capture_impulse(lipm, d, h),
        })
    return out


def plot(rows: list[dict], out: pathlib.Path) -> None:
    """The polar plot of the three bounds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(5.5, 6.5))
    ax = fig.add_subplot(projection="polar")
    closed = rows + rows[:1]
    theta = [math.radians(r["direction"]) for r in closed]
    for key, style, label in [("lipm", "k--", "push at the CoM (LIPM)"),
                              ("spin_removed", "o-", "torso push, spin removed (CoM only)"),
                              ("reaction_mass", "s-", "torso push, reaction mass turned")]:
        ax.plot(theta, [r[key] for r in closed], style, ms=3, label=label)
    ax.set_title("largest push captured without a step (N s)\n0 deg = forward, 90 deg = left")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"saved {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", type=pathlib.Path, default=None, help="robot URDF (default: the G1)")
    ap.add_argument("--max-angle", type=float, default=0.5, help="the upper body's largest turn (rad)")
    ap.add_argument("--directions", type=int, default=16, help="directions, evenly spaced from 0 (forward)")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parent.parent
                    / "docs/book/src/images", help="directory for the JSON and the plot")
    args = ap.parse_args()
    sim = Sim(args.model or g1_urdf())
    rows = bounds(sim, [360.0 * i / args.directions for i in range(args.directions)], args.max_angle)
    print("| direction (deg) | LIPM (N s) | spin removed | reaction mass | reaction mass / spin removed "
          "| tau (N m) | H (kg m^2 rad) | angle (rad) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['direction']:.1f} | {r['lipm']:.2f} | {r['spin_removed']:.2f} | {r['reaction_mass']:.2f} "
              f"| {r['reaction_mass'] / r['spin_removed']:.2f} | {r['max_torque']:.1f} | {r['angular_budget']:.3f} "
              f"| {r['angle']:.2f} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "reaction_mass_bounds.json").write_text(json.dumps(rows, indent=1))
    if have_matplotlib():
        plot(rows, args.out / "reaction_mass_bounds.png")


if __name__ == "__main__":
    main()
