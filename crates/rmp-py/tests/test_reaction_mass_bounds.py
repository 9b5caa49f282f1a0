"""examples/reaction_mass_bounds.py: the reaction mass of the settled G1 and the three bounds on a
push captured without a step, checked against push_evidence's independent LIPM bound (MuJoCo's CoM
and mass), the feet held by the hip-strategy motion, and the order the flywheel LIPM proves."""

import importlib.metadata
import math
import sys

import numpy as np
import pytest

from oracle import REPO, erd_urdf

pytest.importorskip("mujoco")
sys.path.insert(0, str(REPO / "examples"))

try:
    G1 = erd_urdf("g1")
except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
    pytest.skip(f"the G1 of example-robot-data: {e}", allow_module_level=True)

import push_evidence as pe  # noqa: E402
import push_recovery as pr  # noqa: E402
import reaction_mass_bounds as rmb  # noqa: E402

DIRECTIONS = [0, 90, 180, 315]


@pytest.fixture(scope="module")
def sim():
    return pr.Sim(G1)


@pytest.fixture(scope="module")
def rows(sim):
    return {r["direction"]: r for r in rmb.bounds(sim, DIRECTIONS, 0.5)}


def test_the_lipm_bound_is_push_evidences(sim, rows):
    reference = pe.capture_bound(sim)
    for a in DIRECTIONS:
        assert rows[a]["lipm"] == pytest.approx(reference[a], rel=1e-9)


def test_the_hip_strategy_keeps_the_feet_still_and_turns_the_pelvis(sim):
    sim.reset_standing()
    q, base, _, _ = sim.state()
    for a in DIRECTIONS:
        u = np.array([math.cos(math.radians(a)), math.sin(math.radians(a)), 0.0])
        axis = np.cross([0.0, 0.0, 1.0], u)
        v, inertia, about_hips = rmb.hip_strategy(sim, q, base, axis)
        for foot in sim.soles:
            assert np.abs(sim.robot.frame_jacobian(foot, q, base) @ v).max() < 1e-9
        assert np.allclose(base[:3, :3] @ v[:3], axis, atol=1e-15)
        # the upper body's inertia about the hips is positive, and its momentum about the CoM is smaller
        assert 0.0 < inertia < about_hips


def test_turning_the_reaction_mass_beats_removing_the_spin(rows):
    for r in rows.values():
        assert r["push_height"] > 0.0  # the torso's CoM is above the robot's
        assert r["spin_removed"] < r["reaction_mass"]
        assert r["spin_removed"] < r["lipm"]  # the spin of a push above the CoM only costs when removed
        assert 0.0 < r["angle"] <= 0.5 and r["angular_budget"] == pytest.approx(r["inertia"] * r["angle"])
