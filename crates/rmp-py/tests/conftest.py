"""Fixtures of the Python suite (the helpers they use live in ``oracle.py``)."""

import numpy as np
import pytest

from oracle import Robot, load_robot, random_base

#: Every robot the cross-checks run on.
ROBOT_NAMES = ["talos_reduced", "simple_humanoid", "humanoid", "features"]


@pytest.fixture(params=ROBOT_NAMES)
def robot(request) -> Robot:
    """Each robot in turn: talos_reduced, simple_humanoid, the shipped humanoid and
    the synthetic ``features`` robot (tests/data/features.urdf)."""
    return load_robot(request.param)


@pytest.fixture
def talos() -> Robot:
    return load_robot("talos_reduced")


@pytest.fixture
def humanoid() -> Robot:
    return load_robot("humanoid")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, so that every run tests the same states."""
    return np.random.default_rng(20090612)


#: Random states per robot and test.
N_SAMPLES = 8


@pytest.fixture
def states(robot, rng):
    """``N_SAMPLES`` random ``(q, base)`` pairs of ``robot`` (the first at the
    zero pose with an identity base, the others random)."""
    out = [(np.clip(np.zeros(robot.nq), robot.lower, robot.upper), np.eye(4))]
    for _ in range(N_SAMPLES - 1):
        out.append((robot.random_q(rng), random_base(rng)))
    return out
