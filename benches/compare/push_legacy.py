"""The push-recovery loop that rmp-control's TorqueBalanceController replaced, on today's grid.

The loop is examples/push_recovery.py at commit ddc18a3: 870 lines of Python with its own torque QP (daqp,
MuJoCo's mass matrix), rmp's velocity hierarchy and 42 tuned constants. This script reads that commit's
examples/ from the git history into a temporary directory, renames the two classes rmp has moved since
(rmp.BalanceRegulator and rmp.BalanceController are rmp.control's now), and runs the search of today's
examples/push_recovery.py --search on it: the impulses --step, 2 --step, ... N s in --seconds runs until
the first fall, the figure the grid point below it. Prints one JSON line per direction.

    python benches/compare/push_legacy.py [--step 0.5] [--seconds 3] [--jobs 2] [--directions 0 45 ...]

Needs git (a clone with its history), mujoco, daqp and example-robot-data.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import pathlib
import subprocess
import sys
import tempfile

COMMIT = "ddc18a3"
ROOT = pathlib.Path(__file__).resolve().parents[2]
MOVED = {"rmp.BalanceRegulator": "rmp.control.BalanceRegulator", "rmp.BalanceController": "rmp.control.BalanceController"}


def extract(into: pathlib.Path) -> None:
    """The commit's examples/*.py into `into`, the moved names renamed."""
    names = subprocess.run(["git", "-C", str(ROOT), "ls-tree", "--name-only", f"{COMMIT}:examples"],
                           check=True, capture_output=True, text=True).stdout.split()
    for name in (n for n in names if n.endswith(".py")):
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{COMMIT}:examples/{name}"],
                              check=True, capture_output=True, text=True).stdout
        for old, new in MOVED.items():
            text = text.replace(old, new)
        (into / name).write_text(text)


def search(job: tuple[str, float, float, float]) -> dict:
    """The lowest failing impulse of the old loop on the grid, in one direction."""
    path, direction, step, seconds = job
    sys.path.insert(0, path)
    import push_recovery as old  # the extracted example
    from _robots import g1_urdf

    sim = old.Sim(g1_urdf())
    k = 1
    while not old.run(sim, "rmp", k * step, direction, seconds)["fell"]:
        k += 1
        if k * step > 100.0:
            raise RuntimeError("no fall up to 100 N s: is the push applied?")
    return {"direction": direction, "first_fall": k * step, "max_impulse": (k - 1) * step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--step", type=float, default=0.5, help="the grid (N s)")
    parser.add_argument("--seconds", type=float, default=3.0, help="simulated time after the settling")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--directions", type=float, nargs="+", default=[0, 45, 90, 135, 180, 225, 270, 315])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        extract(pathlib.Path(tmp))
        jobs = [(tmp, d, args.step, args.seconds) for d in args.directions]
        with multiprocessing.Pool(args.jobs) as pool:
            for result in pool.imap(search, jobs):
                print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
