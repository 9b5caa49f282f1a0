"""examples/reaction_mass_bounds.py, run as a script on the settled G1 in the 8 main directions: its
LIPM bound is push_evidence.py's independent one (MuJoCo's CoM and mass, from `--bounds`), its hip-strategy
motion keeps the feet still and turns the base about the axis, and its three bounds come in the order the
flywheel LIPM proves."""

import importlib.metadata
import json

import pytest

from oracle import erd_urdf, run_example

pytest.importorskip("mujoco")

try:
    erd_urdf("g1")
except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
    pytest.skip(f"the G1 of example-robot-data: {e}", allow_module_level=True)


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("reaction_mass")
    run_example("reaction_mass_bounds.py", "--directions", "8", "--out", str(out))
    return {int(r["direction"]): r for r in json.loads((out / "reaction_mass_bounds.json").read_text())}


@pytest.fixture(scope="module")
def evidence_bounds(tmp_path_factory):
    out = tmp_path_factory.mktemp("bounds") / "bounds.json"
    run_example("push_evidence.py", "--bounds", str(out))
    return json.loads(out.read_text())


def test_the_lipm_bound_is_push_evidences(rows, evidence_bounds):
    assert sorted(rows) == [0, 45, 90, 135, 180, 225, 270, 315]
    for a, r in rows.items():
        assert r["lipm"] == pytest.approx(evidence_bounds["capture"][str(a)], rel=1e-9)


def test_the_hip_strategy_keeps_the_feet_still_and_turns_the_base(rows):
    for r in rows.values():
        assert r["feet_speed"] < 1e-9 and r["axis_error"] < 1e-15
        # the upper body's inertia about the hips is positive, and its momentum about the CoM is smaller
        assert 0.0 < r["inertia"] < r["inertia_about_hips"]


def test_turning_the_reaction_mass_beats_removing_the_spin(rows):
    for r in rows.values():
        assert r["push_height"] > 0.0  # the torso's CoM is above the robot's
        assert r["spin_removed"] < r["reaction_mass"]
        assert r["spin_removed"] < r["lipm"]  # the spin of a push above the CoM only costs when removed
        assert 0.0 < r["angle"] <= 0.5 and r["angular_budget"] == pytest.approx(r["inertia"] * r["angle"])
