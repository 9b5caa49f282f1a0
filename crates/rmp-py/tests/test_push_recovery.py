"""examples/push_recovery.py: the G1 pushed in MuJoCo, posture holding against
rmp's balance controller, and its MCAP log reduced by rmp."""

import importlib.metadata
import math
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


@pytest.mark.parametrize("controller", ["rmp", "rmp-velocity"])
@pytest.mark.parametrize("direction", [0.0, 90.0, 180.0, 270.0])
def test_rmp_recovers_from_a_small_push(sim, controller, direction):
    """rmp's controller in the loop (regulator and QP; through the torque QP, or with its
    velocities integrated into PD targets): a 3 N s push each way, 1 s after it the G1 still stands."""
    r = pr.run(sim, controller, 3.0, direction, 1.5)
    assert not r["fell"], r
    assert "controller_error" not in r
    assert r["max_tilt"] < np.radians(15.0)


@pytest.mark.parametrize("controller", ["rmp", "rmp-velocity"])
def test_rmp_stands_still(sim, controller):
    """Unpushed, the rmp loops hold the settled G1: CoM within 5 mm, torso within 3 degrees."""
    r = pr.run(sim, controller, 0.0, 0.0, 2.0)
    assert not r["fell"]
    assert r["com_excursion"] < 5e-3
    assert r["max_tilt"] < np.radians(3.0)


def test_the_torque_loop_survives_a_push_that_topples_posture(sim):
    """7.5 N s forward (posture's largest survived push is 6.5, docs/book/src/balance.md): posture falls
    within 5 s; the torque loop stands, and by the end its torso is back within 8 degrees of
    vertical (it stands at about 2)."""
    assert pr.run(sim, "posture", 7.5, 0.0, 5.0)["fell"]
    r = pr.run(sim, "rmp", 7.5, 0.0, 5.0)
    assert not r["fell"], r
    assert sim.tilt() < np.radians(8.0)


@pytest.mark.parametrize("impulse, direction", [(12.0, 0.0), (13.0, 180.0), (19.0, 90.0), (19.0, 270.0)])
def test_a_step_catches_a_push_that_the_stance_loop_cannot(sim, impulse, direction):
    """Beyond the LIPM's capture bound without a step (9.75 N s forward, 11.74 backward, 18.49 and
    18.52 sideways: docs/book/src/balance.md), the torque loop with its feet kept down falls, and with steps it
    stands for 5 s: the first step lands within 3 cm of its target, more than 10 cm from where it left
    in the push's direction, and by the end the torso is back within 10 degrees of vertical."""
    assert pr.run(sim, "rmp-stance", impulse, direction, 5.0)["fell"]
    r = pr.run(sim, "rmp", impulse, direction, 5.0)
    assert not r["fell"], r
    first = r["steps"][0]
    assert np.linalg.norm(np.subtract(first["landed"], first["target"])) < 0.03, first
    u = np.array([np.cos(np.radians(direction)), np.sin(np.radians(direction))])
    assert u @ np.subtract(first["landed"], first["from"]) > 0.1, first
    assert sim.tilt() < np.radians(10.0)


@pytest.mark.parametrize("direction", [90.0, 270.0])
def test_a_wide_side_step_is_followed_by_a_closing_step(sim, direction):
    """19 N s sideways: the side step lands more than 0.45 m sideways of the other foot, which then
    closes in (a legs-apart stance cannot keep both soles flat); the robot stands 5 s, its feet
    ending 0.2-0.3 m apart sideways."""
    r = pr.run(sim, "rmp", 19.0, direction, 5.0)
    assert not r["fell"], r
    side, closing = r["steps"][:2]
    assert abs(side["landed"][1] - closing["from"][1]) > 0.45, r["steps"]
    assert closing.get("closing") and "closing" not in side, r["steps"]
    feet = [sim.d.xpos[b][1] for b in (sim.mj.body("left_ankle_roll_link").id, sim.mj.body("right_ankle_roll_link").id)]
    assert 0.2 < abs(feet[0] - feet[1]) < 0.3, feet


@pytest.mark.parametrize("direction", [60.0, 75.0, 90.0, 270.0, 285.0])
def test_rmp_survives_one_and_a_half_times_posture(sim, direction):
    """The goal of 1.5x posture where it is tightest (docs/book/src/balance.md: sideways; 75 and 285 degrees, the only
    directions of 24 below it before the closing step kept to its side; 60, which with that change
    alone fell from 12.5 N s, before a later step's foot was chosen by the capture point): posture's
    largest survived push (bisection to 0.25 N s) times 1.5, rounded up to the evidence's 0.25 N s
    grid, and the grid point below it: the stepping loop stands 5 s after both."""
    posture = pr.search(sim, "posture", direction, 5.0)["max_impulse"]
    goal = math.ceil(1.5 * posture / 0.25) * 0.25
    for impulse in (goal - 0.25, goal):
        r = pr.run(sim, "rmp", impulse, direction, 5.0)
        assert not r["fell"], (posture, r)


@pytest.mark.parametrize("direction", [75.0, 285.0])
def test_a_closing_step_keeps_to_its_side(sim, direction):
    """18 N s at 75 (285) degrees: the side step lands 0.1 m ahead of the other foot. Closing in
    beside it (`close_shift` 1 m: 0.1 m forward and 0.3 m across) swings the leg across the stance
    foot, which lifts and turns, and the robot falls; with the default the closing foot moves at
    most 4 cm forward and the robot stands 5 s."""
    diagonal = pr.run(sim, "rmp", 18.0, direction, 5.0, close_shift=1.0)
    assert diagonal["fell"], diagonal
    closing = diagonal["steps"][1]
    assert closing.get("closing") and closing["target"][0] - closing["from"][0] > 0.08, diagonal["steps"]
    r = pr.run(sim, "rmp", 18.0, direction, 5.0)
    assert not r["fell"], r
    closing = r["steps"][1]  # the record rounds to 0.1 mm
    assert closing.get("closing") and abs(closing["target"][0] - closing["from"][0]) <= 0.04 + 2e-4, r["steps"]


def test_a_later_step_is_taken_by_the_foot_farther_from_the_capture_point(sim):
    """12.5 N s at 60 degrees: the left foot steps out wide (no closing step: the CoM stays between
    the feet), and when the capture point leaves the feet again, forward, it is nearer the right
    sole: the left foot steps again, and the robot stands 5 s (alternating, the right foot stepped
    with the CoM 0.3 m from the left sole it stood on, and the robot fell: docs/book/src/balance.md)."""
    r = pr.run(sim, "rmp", 12.5, 60.0, 5.0)
    assert not r["fell"], r
    assert [s["foot"] for s in r["steps"][:2]] == ["left_ankle_roll_link"] * 2, r["steps"]
    assert r["steps"][1]["target"][0] > r["steps"][1]["from"][0] + 0.1, r["steps"]


def test_no_closing_step_while_the_com_is_between_the_feet(sim):
    """12 N s at 60 degrees: the side step lands wide (more than 0.45 m), but the CoM stays between
    the feet. Closing in at once (`close_reach` 1 m) leaves the robot on a sole far from its CoM, and
    it falls; with the default it stands 5 s without a closing step."""
    hasty = pr.run(sim, "rmp", 12.0, 60.0, 5.0, close_reach=1.0)
    assert hasty["fell"] and hasty["steps"][1].get("closing"), hasty
    r = pr.run(sim, "rmp", 12.0, 60.0, 5.0)
    assert not r["fell"], r
    assert not any(s.get("closing") for s in r["steps"]), r["steps"]


def test_no_step_without_a_push(sim):
    """At rest and after a 3 N s push (the capture point well inside the feet) the loop takes no step."""
    for impulse in (0.0, 3.0):
        assert pr.run(sim, "rmp", impulse, 0.0, 2.0)["steps"] == []


def test_mcap_log_reduces_to_mujoco_com(sim, tmp_path):
    """The --mcap log (JointState + /tf) reduced by rmp: the CoM at every sample is MuJoCo's."""
    out, trace = tmp_path / "push.mcap", []
    pr.run(sim, "posture", 4.0, 90.0, 1.0, mcap=out, trace=trace)
    red = rmp.reduce_mcap(out, sim.path)
    com = np.array([c for _, c in trace])
    assert red.com.shape == com.shape
    np.testing.assert_allclose(red.com, com, atol=1e-6)
    np.testing.assert_array_equal(red.stamp - red.stamp[0], [round((t - trace[0][0]) * 1e9) for t, _ in trace])



def test_capture_bound_is_the_lipm_reach_to_the_sole_edges(sim):
    """push_evidence.capture_bound forward and left, against the hull's reach found another way:
    along +x (+y) from the CoM, the farthest point of the contacts' hull is the farthest crossing
    of the CoM's line y = c_y (x = c_x) by a segment between two contacts; J = M omega0 reach."""
    import push_evidence as pe

    bound = pe.capture_bound(sim)  # settles the robot: the contacts below are those it used
    d = sim.d
    pts = np.array([c.pos for c in d.contact[: d.ncon]])
    com = d.subtree_com[sim.base_body]
    mass = sim.mj.body_subtreemass[sim.base_body]
    omega = np.sqrt(9.81 / (com[2] - pts[:, 2].mean()))

    def reach(along: int) -> float:
        other = 1 - along
        return max(a[along] + (b[along] - a[along]) * (com[other] - a[other]) / (b[other] - a[other])
                   for a in pts for b in pts if (a[other] - com[other]) * (b[other] - com[other]) < 0) - com[along]

    assert bound[0] == pytest.approx(mass * omega * reach(0), rel=1e-9)
    assert bound[90] == pytest.approx(mass * omega * reach(1), rel=1e-9)
    assert 9.0 < bound[0] < bound[180] < bound[90]  # the toes are nearer the CoM than the heels


def test_posture_holding_does_not_beat_the_rigid_body_bound(sim):
    """Stiff posture holding is at best the robot as one rigid body: pushed at 1.05x
    push_evidence.tipping_bound (forward, to the left, backward), it falls within 5 s."""
    import push_evidence as pe

    bound = pe.tipping_bound(sim)
    for direction in (0, 90, 180):
        assert pr.run(sim, "posture", 1.05 * bound[direction], float(direction), 5.0)["fell"], direction


BOX = """<mujoco><option timestep="0.001"/><worldbody><geom type="plane" size="5 5 0.1" friction="2"/>
<body name="box" pos="0 0 0.31"><freejoint/>
 <geom type="box" size="0.08 0.12 0.3" mass="20" contype="0" conaffinity="0"/>
 <geom type="sphere" size="0.002" pos=" 0.07  0.11 -0.308" mass="0" friction="2"/>
 <geom type="sphere" size="0.002" pos=" 0.07 -0.11 -0.308" mass="0" friction="2"/>
 <geom type="sphere" size="0.002" pos="-0.07  0.11 -0.308" mass="0" friction="2"/>
 <geom type="sphere" size="0.002" pos="-0.07 -0.11 -0.308" mass="0" friction="2"/>
 <body name="head" pos="0.02 0 0.45"><geom type="sphere" size="0.06" mass="6" contype="0" conaffinity="0"/></body>
</body></worldbody></mujoco>"""


@pytest.mark.parametrize("direction", [0, 90, 180])
def test_tipping_impulse_is_where_a_pushed_rigid_body_goes_over(direction):
    """push_evidence.tipping_impulse against MuJoCo: a rigid box with an off-centre head, standing on
    four 2 mm spheres, pushed on its head for 1 ms, stays up at 0.995x the bound and goes over (tilts
    past 60 degrees within 3 s) at 1.01x. (The residual is the spheres rolling and the push's length:
    with 1 cm spheres and a 10 ms push the body goes over at 1.03x.)"""
    import push_evidence as pe

    mj = mujoco.MjModel.from_xml_string(BOX)
    head = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "head")

    def settled() -> mujoco.MjData:
        d = mujoco.MjData(mj)
        for _ in range(1000):
            mujoco.mj_step(mj, d)
        mujoco.mj_forward(mj, d)
        return d

    d = settled()
    hull = pr.convex_hull(sorted({(float(c.pos[0]), float(c.pos[1])) for c in d.contact[: d.ncon]}))
    assert len(hull) == 4
    com = d.subtree_com[1].copy()
    mass = float(mj.body_subtreemass[1])
    u = np.array([np.cos(np.radians(direction)), np.sin(np.radians(direction)), 0.0])
    bound = pe.tipping_impulse(hull, float(np.mean([c.pos[2] for c in d.contact[: d.ncon]])), com, mass,
                               pe.composite_inertia(mj, d, com), d.xipos[head].copy(), u)

    def goes_over(impulse: float) -> bool:
        d = settled()
        for k in range(3000):
            d.xfrc_applied[head, :3] = impulse / 0.001 * u if k == 0 else 0.0
            mujoco.mj_step(mj, d)
            if d.xmat[1][8] < 0.5:
                return True
        return False

    assert not goes_over(0.995 * bound)
    assert goes_over(1.01 * bound)
