"""examples/push_recovery.py: the G1 pushed in MuJoCo, posture holding against
rmp's balance controller, and its MCAP log reduced by rmp."""

import importlib.metadata
import sys

import numpy as np
import pytest

from oracle import REPO

mujoco = pytest.importorskip("mujoco")

sys.path.insert(0, str(REPO / "examples"))
import push_recovery as pr  # noqa: E402

import rmp  # noqa: E402


@pytest.fixture(scope="module")
def sim():
    try:
        urdf = pr.g1_urdf()
    except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
        pytest.skip(f"the G1 of example-robot-data: {e}")
    return pr.Sim(urdf)


def test_posture_stands_still(sim):
    """Unpushed, the settled G1 stays put: CoM within 5 mm, torso within 3 degrees of its pose."""
    r = pr.run(sim, "posture", 0.0, 0.0, 3.0)
    assert not r["fell"]
    assert r["com_excursion"] < 5e-3
    assert r["max_tilt"] < np.radians(3.0)


def test_posture_falls_forward_at_10_ns(sim):
    """The push is applied: 10 N s forward (0.3 m/s of CoM velocity on 33 kg) topples the stiff posture."""
    assert pr.run(sim, "posture", 10.0, 0.0, 5.0)["fell"]


@pytest.mark.parametrize("direction", [0.0, 90.0, 180.0, 270.0])
def test_rmp_recovers_from_a_small_push(sim, direction):
    """rmp's controller in the loop (regulator, QP, velocities integrated into PD targets):
    a 3 N s push each way, 1 s after it the G1 still stands."""
    r = pr.run(sim, "rmp", 3.0, direction, 1.5)
    assert not r["fell"], r
    assert "controller_error" not in r
    assert r["max_tilt"] < np.radians(15.0)


def test_rmp_stands_still(sim):
    """Unpushed, the rmp loop holds the settled G1: CoM within 5 mm, torso within 3 degrees."""
    r = pr.run(sim, "rmp", 0.0, 0.0, 2.0)
    assert not r["fell"]
    assert r["com_excursion"] < 5e-3
    assert r["max_tilt"] < np.radians(3.0)


def test_mcap_log_reduces_to_mujoco_com(sim, tmp_path):
    """The --mcap log (JointState + /tf) reduced by rmp: the CoM at every sample is MuJoCo's."""
    out, trace = tmp_path / "push.mcap", []
    pr.run(sim, "posture", 4.0, 90.0, 1.0, mcap=out, trace=trace)
    red = rmp.reduce_mcap(out, sim.path)
    com = np.array([c for _, c in trace])
    assert red.com.shape == com.shape
    np.testing.assert_allclose(red.com, com, atol=1e-6)
    np.testing.assert_array_equal(red.stamp - red.stamp[0], [round((t - trace[0][0]) * 1e9) for t, _ in trace])
