#!/usr/bin/env python3
"""Counts the robots of a URDF collection that rmp loads and that agree with
Pinocchio (joint names, depth-first joint order, total mass, CoM and centroidal CRB inertia at seeded
random poses, relative error <= 1e-9): prints one line per file with -v, then
``N of M load, K agree`` (M: the files Pinocchio loads).

    .venv/bin/python scripts/robot_corpus.py            # example-robot-data
    .venv/bin/python scripts/robot_corpus.py -v DIR...  # any directories of URDFs

Needs ``rmp``, ``pin`` and (for the default) ``example-robot-data``, as
installed by crates/rmp-py/requirements-test.txt. The checks are those of
crates/rmp-py/tests/test_robot_corpus.py, imported from there.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "crates" / "rmp-py" / "tests"))

import numpy as np  # noqa: E402

import rmp  # noqa: E402
from oracle import RTOL, erd_robots_dir, pin, pin_inertia_to_ours, random_base, rel_err  # noqa: E402
from test_robot_corpus import (  # noqa: E402
    N_POSES,
    CorpusRobot,
    depth_first_joints,
    mimic_relations,
    pinocchio_model,
)


def disagreement(path: Path, model: "rmp.Model") -> str | None:
    """Why rmp and Pinocchio disagree on this robot, or None."""
    pmodel = pinocchio_model(path)
    mimics = mimic_relations(path)
    robot = CorpusRobot(path.name, path, model, pmodel, mimics)
    pin_names = [n for n in list(pmodel.names)[2:] if n not in mimics]
    if sorted(model.joint_names) != sorted(pin_names):
        return "joint names differ"
    # Both depth-first; siblings in file order (rmp), in name order (Pinocchio).
    if model.joint_names != depth_first_joints(path, mimics, by_name=False):
        return "joint order is not depth-first in file order"
    if rel_err(model.total_mass, pin.computeTotalMass(pmodel)) > RTOL:
        return "total mass differs"
    rng = np.random.default_rng(20090612)
    pd = pmodel.createData()
    for k in range(N_POSES):
        q, base = ((np.clip(np.zeros(robot.nq), robot.lower, robot.upper), np.eye(4)) if k == 0
                   else (robot.random_q(rng), random_base(rng)))
        pq = robot.pin_q(q, base)
        if rel_err(model.com(q, base), pin.centerOfMass(pmodel, pd, pq)) > RTOL:
            return f"CoM differs at pose {k}"
        pin.ccrba(pmodel, pd, pq, np.zeros(pmodel.nv))
        if rel_err(model.crb_inertia(q, base, frame="centroidal"), pin_inertia_to_ours(pd.Ig.matrix())) > RTOL:
            return f"centroidal inertia differs at pose {k}"
    return None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="*", type=Path, help="directories searched for *.urdf (default: example-robot-data)")
    parser.add_argument("-v", "--verbose", action="store_true", help="one line per file")
    args = parser.parse_args()
    files = sorted(f for d in (args.dirs or [erd_robots_dir()]) for f in Path(d).glob("**/*.urdf"))
    reference = [f for f in files if pinocchio_model(f) is not None]
    loaded = agree = 0
    for path in reference:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                model = rmp.Model.from_urdf(str(path))
            except ValueError as e:
                status = f"REFUSED: {e}"
                model = None
        if model is not None:
            loaded += 1
            why = disagreement(path, model)
            agree += why is None
            status = f"DISAGREES: {why}" if why else "agrees"
            if caught:
                status += f" ({len(caught)} warning{'s' if len(caught) > 1 else ''})"
        if args.verbose:
            print(f"{path}: {status}")
    print(f"{loaded} of {len(reference)} load, {agree} agree"
          f" ({len(files)} URDF files, {len(files) - len(reference)} refused by Pinocchio too)")
    return 0 if agree == len(reference) else 1


if __name__ == "__main__":
    sys.exit(main())
