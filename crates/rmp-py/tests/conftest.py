"""Fixtures of the Python suite (the helpers they use live in ``oracle.py``)."""

import json
import os
import subprocess

import numpy as np
import pytest

from oracle import REPO, Robot, load_robot, random_base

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


@pytest.fixture(scope="session")
def rmp_cli() -> str:
    """The rmp-cli binary: ``$RMP_CLI``, else built (up to date) by cargo."""
    if os.environ.get("RMP_CLI"):
        return os.environ["RMP_CLI"]
    proc = subprocess.run(
        ["cargo", "build", "--quiet", "-p", "rmp-cli", "--bin", "rmp-cli", "--message-format=json"],
        cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for line in proc.stdout.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg.get("executable") \
                and msg["target"]["name"] == "rmp-cli":
            return msg["executable"]
    raise AssertionError("cargo built no rmp-cli executable")
