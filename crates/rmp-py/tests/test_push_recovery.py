"""examples/push_recovery.py, run as a script: the G1 of example-robot-data pushed in MuJoCo,
posture holding against rmp.control.TorqueBalanceController. Properties, not tuned figures: the unpushed
robot stands still, 10 N s topples posture, rmp's contact wrenches and torques stay within their
limits, a run is deterministic, --search returns the lowest failing impulse of its grid, and the
--mcap log reduces to MuJoCo's CoM; Talos (box feet) and Romeo (mesh feet) stand under the gains, pose and
soles the example derives for them, and topple when pushed past their capture bound. The closed-loop runs
of a few seconds are marked `slow` (`pytest -m "not slow"` leaves them out)."""

import importlib.metadata
import json

import numpy as np
import pytest

import rmp
from oracle import erd_robots_dir, erd_urdf, run_example

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def g1():
    try:
        return erd_urdf("g1")
    except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
        pytest.skip(f"the G1 of example-robot-data: {e}")


def run(tmp_path, *args: str) -> dict:
    """The example's --json figures (the same interpreter and rmp as this suite)."""
    out = tmp_path / f"run{len(list(tmp_path.iterdir()))}.json"
    run_example("push_recovery.py", *args, "--json", str(out))
    return json.loads(out.read_text())


def test_posture_stands_still(tmp_path, g1):
    """Unpushed, the settled G1 stays put under posture holding: CoM within 5 mm, torso within 3 degrees."""
    r = run(tmp_path, "--controller", "posture", "--impulse", "0", "--seconds", "2")
    assert not r["fell"] and r["com_excursion"] < 5e-3 and r["max_tilt"] < np.radians(3.0), r


def test_posture_falls_at_10_ns(tmp_path, g1):
    """The push is applied: 10 N s forward (0.3 m/s of CoM velocity on 33 kg) topples the stiff posture."""
    assert run(tmp_path, "--controller", "posture", "--impulse", "10", "--seconds", "3")["fell"]


def test_rmp_stands_still_unpushed(tmp_path, g1):
    """Unpushed, rmp's controller holds the settled G1 without a step: CoM within 5 mm, torso within
    3 degrees, and its QP's torques, friction and CoP inside their limits."""
    r = run(tmp_path, "--controller", "rmp", "--impulse", "0", "--seconds", "1")
    assert not r["fell"] and r["steps"] == [] and r["relaxed_ticks"] == 0, r
    assert r["com_excursion"] < 5e-3 and r["max_tilt"] < np.radians(3.0), r
    within_limits(r)


def within_limits(r: dict) -> None:
    """The torques within their efforts (to 1e-9 relative), the tangential forces and CoP moments within
    their cones to 1e-6 N and N m (rounding of forces of some 300 N)."""
    assert r["torque_ratio"] <= 1.0 + 1e-9, r
    assert r["friction_excess"] <= 1e-6 and r["cop_excess"] <= 1e-6, r


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["0", "90", "225"])
def test_rmp_keeps_contacts_and_torques_within_limits(tmp_path, g1, direction):
    """Pushed hard enough to step (12 N s), every tick's torques are within the URDF's effort limits, each
    stance sole's tangential force within its friction pyramids and its CoP within the sole, whether or
    not the robot stands."""
    r = run(tmp_path, "--controller", "rmp", "--impulse", "12", "--direction", direction, "--seconds", "2")
    assert r["steps"], r
    within_limits(r)


@pytest.mark.slow
def test_the_same_run_twice_gives_the_same_bits(tmp_path, g1):
    """A stepping run (12 N s to the left) twice: the final MuJoCo state is equal to the bit (JSON keeps
    every float's digits), and so are the steps."""
    args = ("--controller", "rmp", "--impulse", "12", "--direction", "90", "--seconds", "1.5")
    a, b = run(tmp_path, *args), run(tmp_path, *args)
    assert a["final_qpos"] == b["final_qpos"] and a["steps"] == b["steps"]


@pytest.mark.slow
def test_search_returns_the_lowest_failing_impulse_of_its_grid(tmp_path, g1):
    """--search on a 2 N s grid (posture, 2 s runs): the impulse it reports as the first fall falls, and
    every grid impulse below it survives."""
    r = run(tmp_path, "--controller", "posture", "--search", "--step", "2", "--seconds", "2")
    assert r["first_fall"] == r["max_impulse"] + 2.0 and r["fell"], r
    for k in range(1, int(round(r["first_fall"] / 2))):
        assert not run(tmp_path, "--controller", "posture", "--impulse", str(2.0 * k), "--seconds", "2")["fell"]


def test_mcap_log_reduces_to_mujoco_com(tmp_path, g1):
    """The --mcap log (JointState + /tf) reduced by rmp with the G1's URDF: the CoM of every sample is
    MuJoCo's whole-body CoM at that step (the --json "com_trace")."""
    out = tmp_path / "push.mcap"
    r = run(tmp_path, "--controller", "posture", "--impulse", "4", "--direction", "90", "--seconds", "0.6",
            "--mcap", str(out))
    red = rmp.reduce_mcap(out, g1)
    com = np.array(r["com_trace"])
    assert red.com.shape == com.shape
    np.testing.assert_allclose(red.com, com, atol=1e-6)


#: Other humanoids: URDF, forward push (N s) past the ankle strategy's capture bound. That bound is the CoM
#: speed d sqrt(g / l) that a CoP at the toes (d ahead of the CoM, l its height) can still stop: Talos
#: 90.3 kg, d = 0.105 m (its 21 cm foot box), l = 0.92 m: 0.34 m/s, 31 N s; Romeo 40.5 kg, d = 0.122 m (its
#: 24 cm foot mesh), l = 0.69 m: 0.46 m/s, 19 N s. The pushes are 1.5 times these.
OTHER_ROBOTS = {"talos": ("talos_data/robots/talos_reduced_box.urdf", 46.0),
                "romeo": ("romeo_description/urdf/romeo_small.urdf", 28.0)}


@pytest.mark.parametrize("name", sorted(OTHER_ROBOTS))
def test_other_robot_stands_under_posture_and_a_large_push_topples_it(tmp_path, name):
    """Unpushed for 3 s, the settled robot stands: CoM within 1 cm, torso within 5 degrees (it leans by its
    legs' static PD deflection, about 4 degrees on both); pushed 1.5 times past its capture bound, it falls."""
    if name == "romeo":
        pytest.importorskip("coal")  # reads the Collada foot meshes
    try:
        urdf = erd_robots_dir() / OTHER_ROBOTS[name][0]
    except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
        pytest.skip(f"example-robot-data: {e}")
    if not urdf.is_file():
        pytest.skip(f"{urdf} missing")
    r = run(tmp_path, "--model", str(urdf), "--controller", "posture", "--impulse", "0", "--seconds", "3")
    assert not r["fell"] and r["com_excursion"] < 1e-2 and r["max_tilt"] < np.radians(5.0), r
    push = str(OTHER_ROBOTS[name][1])
    assert run(tmp_path, "--model", str(urdf), "--controller", "posture", "--impulse", push, "--seconds", "3")["fell"]
