"""The largest survived push of `posture` and `rmp` in 8 directions (examples/push_recovery.py --search).

Runs the grid search for each controller at 0, 45, ..., 315 degrees (--jobs processes, niced): the
impulses --step, 2 --step, ... N s until the first fall, the figure the grid point below it. Prints a markdown
table (with two bounds per direction: the rigid body's, tipping_bound, and the LIPM's, capture_bound)
and writes the raw figures (push_recovery.json) and a polar plot (push_recovery.png, needs matplotlib)
into --out.

    python examples/push_evidence.py [--model PATH] [--seconds S] [--jobs N] [--step NS] [--nice N] [--out docs/book/src/images]
    python examples/push_evidence.py --bounds OUT.json   # the bounds and the settled support only
    python examples/push_evidence.py --controllers posture rmp rmp_no_drop rmp_undamped rmp_neither --out DIR
        # the ablation: rmp with the CoM drop during capture steps, the held soles' damping, or both off
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import pathlib

import os

import numpy as np
import push_recovery as pr
from _draw import have_matplotlib
from _humanoid_sim import Sim
from _robots import g1_urdf

import rmp

DIRECTIONS = [0, 45, 90, 135, 180, 225, 270, 315]
CONTROLLERS = ["posture", "rmp"]


def support(sim: Sim) -> tuple[list[tuple[float, float]], float]:
    """The settled robot's support polygon: the convex hull (counter-clockwise) of its floor contacts,
    and their mean height."""
    sim.reset_standing()
    d = sim.d
    pts = sorted({(float(c.pos[0]), float(c.pos[1])) for c in d.contact[: d.ncon]})
    return [tuple(p) for p in rmp.control.convex_hull(pts)], float(np.mean([c.pos[2] for c in d.contact[: d.ncon]]))


def capture_bound(sim: Sim) -> dict[int, float]:
    """Per direction, the largest impulse J = M omega0 d that the LIPM can capture without a step or
    angular momentum: the capture point c + J / (M omega0) u (omega0 = sqrt(g / z)) inside the convex
    hull of the floor contacts after settling, d the CoM's distance to the hull along u."""
    hull, ground = support(sim)
    com = sim.d.subtree_com[1]
    mass = float(sim.mj.body_subtreemass[1])
    omega = math.sqrt(9.81 / (com[2] - ground))
    out = {}
    for a in DIRECTIONS:
        u = np.array([math.cos(math.radians(a)), math.sin(math.radians(a))])
        out[a] = mass * omega * edge_distance(hull, com[:2], u)
    return out


def edge_distance(hull: list[tuple[float, float]], point: np.ndarray, u: np.ndarray) -> float:
    """How far `point` can move along `u` before it leaves the counter-clockwise polygon `hull`."""
    reach = math.inf
    for p, q in zip(hull, hull[1:] + hull[:1]):
        n = np.array([q[1] - p[1], p[0] - q[0]])  # the outward normal of a counter-clockwise edge
        if n @ u > 1e-12:
            reach = min(reach, float(n @ (np.array(p) - point) / (n @ u)))
    return reach


def tipping_bound(sim: Sim) -> dict[int, float]:
    """Per direction, the largest push on the torso that the settled robot survives as one rigid
    body (tipping_impulse): what stiff posture holding can at best do."""
    hull, ground = support(sim)
    mj, d = sim.mj, sim.d
    com = d.subtree_com[1].copy()
    mass = float(mj.body_subtreemass[1])
    inertia = composite_inertia(mj, d, com)
    return {a: tipping_impulse(hull, ground, com, mass, inertia, d.xipos[sim.torso],
                               np.array([math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0]))
            for a in DIRECTIONS}


def composite_inertia(mj, d, com: np.ndarray) -> np.ndarray:
    """The rotational inertia (world axes) of all of the model's bodies as one rigid body, about `com`."""
    out = np.zeros((3, 3))
    for b in range(1, mj.nbody):
        r, rot = d.xipos[b] - com, d.ximat[b].reshape(3, 3)
        out += rot @ np.diag(mj.body_inertia[b]) @ rot.T + mj.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    return out


def tipping_impulse(hull: list[tuple[float, float]], ground: float, com: np.ndarray, mass: float,
                    inertia: np.ndarray, point: np.ndarray, u: np.ndarray) -> float:
    """The largest horizontal impulse J u at `point` after which a rigid body standing on the polygon
    `hull` (at height `ground`) does not tip over one of its edges.

    Tipping about an edge (unit vector e, counter-clockwise, through the hull point p): the ground's
    impulse acts on the edge, so the body's angular momentum about it is the push's,
    L = J e . ((point - p) x u); the body turns at L / I_e (I_e = e' I_c e + M r^2, r the CoM's distance
    to the edge line) and goes over iff its kinetic energy L^2 / (2 I_e) exceeds the rise of its CoM
    to above the edge, M g (r - h) (h the CoM's height): J = sqrt(2 I_e M g (r - h)) / (e . ((point - p) x u)),
    the least over the edges the push turns the body over. A diagonal push on a corner is taken as
    tipping about the nearer edge, not rolling about the corner."""
    best = math.inf
    for p, q in zip(hull, hull[1:] + hull[:1]):
        e = np.array([q[0] - p[0], q[1] - p[1], 0.0])
        e /= np.linalg.norm(e)
        pivot = np.array([p[0], p[1], ground])
        arm = float(e @ np.cross(point - pivot, u))
        if arm <= 1e-12:  # this push turns the body away from that edge
            continue
        rel = com - pivot
        normal = rel - (rel @ e) * e  # from the edge line to the CoM
        r = float(np.linalg.norm(normal))
        moment = float(e @ inertia @ e) + mass * r * r
        best = min(best, math.sqrt(2.0 * moment * mass * 9.81 * (r - (com[2] - ground))) / arm)
    return best


def one(job: tuple[str, str, float, float, float, int]) -> dict:
    model, controller, direction, seconds, step, niceness = job
    os.nice(niceness)  # a shared machine: the searches yield to interactive work
    found = pr.search(Sim(pathlib.Path(model)), controller, direction, seconds, step)
    return {"controller": controller, **{k: v for k, v in found.items() if k != "final_qpos"}}


def table(results: list[dict], bound: dict[int, float], rigid: dict[int, float], controllers: list[str]) -> str:
    by = {(r["controller"], r["direction"]): r["max_impulse"] for r in results}
    others = controllers[1:]
    lines = ["| direction (deg) | posture (N s) | " + " | ".join(f"{c} (N s) | {c} / posture" for c in others)
             + " | rigid-body tipping bound (N s) | LIPM capture bound (N s) |",
             "|---:" * (2 + 2 * len(others) + 2) + "|"]
    for a in DIRECTIONS:
        p = by[("posture", a)]
        cells = [f"{by[(c, a)]:.2f} | " + (f"{by[(c, a)] / p:.2f}" if p > 0 else "-") for c in others]
        lines.append(f"| {a} | {p:.2f} | " + " | ".join(cells) + f" | {rigid[a]:.2f} | {bound[a]:.2f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=pathlib.Path, default=None, help="URDF (default: the G1)")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--jobs", type=int, default=2, help="parallel searches")
    parser.add_argument("--step", type=float, default=0.25, help="the grid (N s)")
    parser.add_argument("--nice", type=int, default=10, help="the searches' niceness")
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs/book/src/images"))
    parser.add_argument("--bounds", type=pathlib.Path, help="only write the two bounds and the support here (JSON)")
    parser.add_argument("--controllers", nargs="+", default=CONTROLLERS, choices=sorted(pr.CONTROLLERS),
                        help="posture first, the ratios' base (default: posture rmp)")
    args = parser.parse_args()
    if args.controllers[0] != "posture":
        parser.error("--controllers must start with posture (the ratios' base)")
    model = str(args.model or g1_urdf())
    if args.bounds:
        sim = Sim(pathlib.Path(model))
        hull, ground = support(sim)
        args.bounds.write_text(json.dumps({
            "capture": capture_bound(sim), "tipping": tipping_bound(sim), "hull": hull, "ground": ground,
            "com": sim.d.subtree_com[1].tolist(), "mass": float(sim.mj.body_subtreemass[1])}))
        return
    jobs = [(model, c, float(a), args.seconds, args.step, args.nice)  # rmp first: longer
            for c in reversed(args.controllers) for a in DIRECTIONS]
    with multiprocessing.Pool(args.jobs) as pool:
        results = pool.map(one, jobs, chunksize=1)
    sim = Sim(pathlib.Path(model))
    bound, rigid = capture_bound(sim), tipping_bound(sim)
    print(table(results, bound, rigid, args.controllers))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "push_recovery.json").write_text(json.dumps(results, indent=1) + "\n")
    if have_matplotlib():
        plot(results, bound, rigid, args.controllers, args.out / "push_recovery.png")


def plot(results: list[dict], bound: dict[int, float], rigid: dict[int, float], controllers: list[str],
         out: pathlib.Path) -> None:
    """The polar plot: each controller's largest survived impulse, 1.5x posture's, the rigid-body and the
    LIPM bounds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(5.5, 7.0))
    ax = fig.add_subplot(projection="polar")
    closed = DIRECTIONS + DIRECTIONS[:1]
    ax.plot([math.radians(a) for a in closed], [bound[a] for a in closed], "k--", lw=1, label="LIPM capture bound")
    ax.plot([math.radians(a) for a in closed], [rigid[a] for a in closed], "k:", lw=1, label="rigid-body tipping bound")
    posture = {x["direction"]: x["max_impulse"] for x in results if x["controller"] == "posture"}
    ax.plot([math.radians(a) for a in closed], [1.5 * posture[a] for a in closed], color="gray", ls="-.", lw=1,
            label="1.5x posture (the goal)")
    for c in controllers:
        r = sorted((x for x in results if x["controller"] == c), key=lambda x: x["direction"])
        theta = [math.radians(x["direction"]) for x in r] + [math.radians(r[0]["direction"])]
        imp = [x["max_impulse"] for x in r] + [r[0]["max_impulse"]]
        ax.plot(theta, imp, marker="o", label=c)
    ax.set_title("largest survived torso push (N s)\n0 deg = forward, 90 deg = left")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, fontsize="small")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"saved {out}")


if __name__ == "__main__":
    main()
