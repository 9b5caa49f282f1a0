"""examples/push_evidence.py --bounds, run as a script: the LIPM capture bound against the support's
reach found another way, and the rigid-body tipping bound against MuJoCo (posture pushed past it falls)."""

import importlib.metadata
import json

import numpy as np
import pytest

from oracle import erd_urdf, run_example

pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def bounds(tmp_path_factory):
    try:
        erd_urdf("g1")
    except (FileNotFoundError, importlib.metadata.PackageNotFoundError) as e:
        pytest.skip(f"the G1 of example-robot-data: {e}")
    out = tmp_path_factory.mktemp("bounds") / "bounds.json"
    run_example("push_evidence.py", "--bounds", str(out))
    return json.loads(out.read_text())


def test_capture_bound_is_the_lipm_reach_to_the_support_edges(bounds):
    """Forward and to the left: along +x (+y) from the CoM, the farthest point of the support hull is
    the farthest crossing of the CoM's line y = c_y (x = c_x) by a segment between two hull points;
    J = M omega0 reach, omega0 = sqrt(g / (c_z - ground))."""
    pts, com, mass = np.array(bounds["hull"]), np.array(bounds["com"]), bounds["mass"]
    omega = np.sqrt(9.81 / (com[2] - bounds["ground"]))

    def reach(along: int) -> float:
        other = 1 - along
        return max(a[along] + (b[along] - a[along]) * (com[other] - a[other]) / (b[other] - a[other])
                   for a in pts for b in pts if (a[other] - com[other]) * (b[other] - com[other]) < 0) - com[along]

    assert bounds["capture"]["0"] == pytest.approx(mass * omega * reach(0), rel=1e-9)
    assert bounds["capture"]["90"] == pytest.approx(mass * omega * reach(1), rel=1e-9)
    assert 9.0 < bounds["capture"]["0"] < bounds["capture"]["180"] < bounds["capture"]["90"]


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["0", "90", "180"])
def test_posture_holding_does_not_beat_the_rigid_body_bound(bounds, direction, tmp_path):
    """Stiff posture holding is at best the robot as one rigid body: pushed at 1.05x the tipping bound
    it falls within 3 s."""
    out = tmp_path / "r.json"
    impulse = 1.05 * bounds["tipping"][direction]
    run_example("push_recovery.py", "--controller", "posture", "--impulse", str(impulse), "--direction", direction,
                "--seconds", "3", "--json", str(out))
    assert json.loads(out.read_text())["fell"]
