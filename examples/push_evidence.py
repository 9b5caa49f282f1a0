"""The largest survived push of `rmp` and `posture` in 8 directions (examples/push_recovery.py --search).

Runs the bisection for both controllers at 0, 45, ..., 315 degrees (2 processes),
prints a markdown table and writes the raw figures (push_recovery.json) and a
polar plot (push_recovery.png, needs matplotlib) into --out.

    python examples/push_evidence.py [--model PATH] [--seconds S] [--out docs]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import pathlib

import push_recovery as pr
from _draw import have_matplotlib

DIRECTIONS = [0, 45, 90, 135, 180, 225, 270, 315]
CONTROLLERS = ["posture", "rmp"]


def one(job: tuple[str, str, float, float]) -> dict:
    model, controller, direction, seconds = job
    sim = pr.Sim(pathlib.Path(model))
    return {"controller": controller, **pr.search(sim, controller, direction, seconds)}


def table(results: list[dict]) -> str:
    by = {(r["controller"], r["direction"]): r["max_impulse"] for r in results}
    lines = ["| direction (deg) | posture (N s) | rmp (N s) | rmp / posture |", "|---:|---:|---:|---:|"]
    for a in DIRECTIONS:
        p, r = by[("posture", a)], by[("rmp", a)]
        ratio = f"{r / p:.2f}" if p > 0 else "-"
        lines.append(f"| {a} | {p:.2f} | {r:.2f} | {ratio} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=pathlib.Path, default=None, help="URDF or MJCF (default: the G1)")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path("docs"))
    args = parser.parse_args()
    model = str(args.model or pr.g1_urdf())
    jobs = [(model, c, float(a), args.seconds) for c in CONTROLLERS for a in DIRECTIONS]
    with multiprocessing.Pool(2) as pool:
        results = pool.map(one, jobs)
    md = table(results)
    print(md)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "push_recovery.json").write_text(json.dumps(results, indent=1) + "\n")
    if not have_matplotlib():
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(5, 5))
    ax = fig.add_subplot(projection="polar")
    for c in CONTROLLERS:
        r = sorted((x for x in results if x["controller"] == c), key=lambda x: x["direction"])
        theta = [math.radians(x["direction"]) for x in r] + [math.radians(r[0]["direction"])]
        imp = [x["max_impulse"] for x in r] + [r[0]["max_impulse"]]
        ax.plot(theta, imp, marker="o", label=c)
    ax.set_title("largest survived torso push (N s)\n0 deg = forward, 90 deg = left")
    ax.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.1))
    fig.tight_layout()
    fig.savefig(args.out / "push_recovery.png", dpi=110)
    print(f"saved {args.out / 'push_recovery.png'}")


if __name__ == "__main__":
    main()
