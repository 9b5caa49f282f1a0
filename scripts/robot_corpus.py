#!/usr/bin/env python3
"""Counts the robots of a URDF collection that rmp loads and that agree with
Pinocchio (joint names, depth-first joint order, total mass, CoM and centroidal CRB inertia at seeded
random poses, relative error <= 1e-9): prints one line per file with -v, then
``N of M load, K agree`` (M: the files Pinocchio loads). Then the same for the
MJCF models of gymnasium's and dm_control's asset folders and rmp's test
models against MuJoCo (mass, CoM, centroidal inertia, centroidal momentum
matrix), refusals with rmp's message.

    .venv/bin/python scripts/robot_corpus.py            # example-robot-data, then the MJCF corpus
    .venv/bin/python scripts/robot_corpus.py -v DIR...  # any directories of URDFs (no MJCF)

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
    MjcfRobot,
    depth_first_joints,
    mimic_relations,
    mjcf_corpus,
    mjcf_id,
    mujoco_model,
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


def mjcf_disagreement(path: Path, model: "rmp.Model") -> str | None:
    """Why rmp and MuJoCo disagree on this MJCF model, or None."""
    robot = MjcfRobot(model, mujoco_model(path))
    mj = robot.mj
    total = mj.body_mass[robot.bodies].sum()
    if rel_err(model.total_mass, total) > RTOL:
        return "total mass differs"
    if total <= 0.0:
        return None
    rng = np.random.default_rng(20090612)
    for k in range(4):
        robot.random_state(rng)
        q, base = robot.inputs()
        com, inertia, cmm = robot.centroidal()
        if rel_err(model.com(q, base), com) > RTOL:
            return f"CoM differs at state {k}"
        if rel_err(model.crb_inertia(q, base, "centroidal")[:3, :3], inertia) > RTOL:
            return f"centroidal inertia differs at state {k}"
        if rel_err(model.centroidal_momentum_matrix(q, base) @ robot.rmp_columns(base), cmm) > RTOL:
            return f"CMM differs at state {k}"
    return None


def mjcf_counts(verbose: bool) -> tuple[int, int, int]:
    """(files, loaded, agreeing) of the MJCF corpus."""
    files = mjcf_corpus()
    loaded = agree = 0
    for path in files:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                model = rmp.Model.from_mjcf(str(path))
        except ValueError as e:
            status = f"REFUSED: {e}"
        else:
            loaded += 1
            why = mjcf_disagreement(path, model)
            agree += why is None
            status = f"DISAGREES: {why}" if why else "agrees"
        if verbose:
            print(f"{mjcf_id(path)}: {status}")
    print(f"MJCF: {loaded} of {len(files)} load, {agree} agree with MuJoCo")
    return len(files), loaded, agree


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
    mjcf_agree = True
    if not args.dirs:
        _, mj_loaded, mj_agree = mjcf_counts(args.verbose)
        mjcf_agree = mj_agree == mj_loaded
    return 0 if agree == len(reference) and mjcf_agree else 1


if __name__ == "__main__":
    sys.exit(main())
