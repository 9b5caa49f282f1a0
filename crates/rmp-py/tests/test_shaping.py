"""Inertia shaping (eq. 38), verified with Pinocchio's kinematics on the
returned ``q`` and ``base``."""

import numpy as np
import pytest

import rmp
from oracle import load_robot, pin, pin_frame_pose, pin_inertia_to_ours, pin_mass_matrix, random_base

TALOS_HALF_SITTING = {
    **{f"leg_{s}_{i + 1}_joint": v for s in ("left", "right")
       for i, v in enumerate([0.0, 0.0, -0.411354, 0.859395, -0.448041, -0.001708])},
    "torso_1_joint": 0.0, "torso_2_joint": 0.006761,
    **{f"arm_left_{i + 1}_joint": v for i, v in enumerate([0.25847, 0.173046, -0.0002, -0.525366, 0.0, 0.0, 0.1])},
    **{f"arm_right_{i + 1}_joint": v for i, v in enumerate([-0.25847, -0.173046, 0.0002, -0.525366, 0.0, 0.0, 0.1])},
}


#: The shipped humanoid with bent knees (its zero pose has straight legs,
#: where the CoM cannot rise and first-order steps cannot lower it).
HUMANOID_CROUCH = {
    **{f"{s}_knee": 0.6 for s in ("left", "right")},
    **{f"{s}_hip_pitch": -0.3 for s in ("left", "right")},
    **{f"{s}_ankle_pitch": -0.3 for s in ("left", "right")},
}


def standing_q(robot):
    """A standing posture with bent knees (Talos: half-sitting)."""
    table = TALOS_HALF_SITTING if robot.name == "talos_reduced" else HUMANOID_CROUCH
    q = np.array([table.get(name, 0.0) for name in robot.model.joint_names])
    return np.clip(q, robot.lower, robot.upper)


def standing(robot):
    """:func:`standing_q` with the first sole on the ground (z = 0)."""
    q = standing_q(robot)
    sole_in_base = pin_frame_pose(robot, q, np.eye(4), robot.soles[0])
    base = sole_in_base.inverse().homogeneous
    base[:2, 3] += 0.1  # anywhere on the ground
    return q, base


def leg_joints(robot):
    names = robot.model.joint_names
    return [n for n in names if "leg" in n.lower() or "hip" in n or "knee" in n or "ankle" in n]


def pin_com(robot, q, base):
    pm, pd = robot.pmodel, robot.pin_data()
    return np.array(pin.centerOfMass(pm, pd, robot.pin_q(q, base)))


def pose_error(a: "pin.SE3", b: "pin.SE3"):
    """(translation error m, rotation error rad) between two poses."""
    d = a.inverse() * b
    return np.linalg.norm(d.translation), np.linalg.norm(pin.log3(d.rotation))


def check_limits(robot, q):
    assert np.all(q >= robot.lower - 1e-12) and np.all(q <= robot.upper + 1e-12)


@pytest.fixture(params=["talos_reduced", "humanoid"])
def biped(request):
    return load_robot(request.param)


# ---------------------------------------------------------------------------
# CoM targets with contacts, legs only
# ---------------------------------------------------------------------------
COM_OFFSETS = {
    "back": (-0.03, 0.0, 0.0),
    "forward": (0.03, 0.0, 0.0),
    "sideways": (0.0, 0.02, 0.0),
    "down": (0.0, 0.0, -0.04),
}


@pytest.mark.parametrize("support", ["double", "single"])
@pytest.mark.parametrize("direction", list(COM_OFFSETS))
def test_com_target_with_contacts(biped, support, direction):
    q0, base0 = standing(biped)
    contacts = list(biped.soles) if support == "double" else [biped.soles[0]]
    active = leg_joints(biped)
    assert len(active) == 12, active
    target = pin_com(biped, q0, base0) + np.array(COM_OFFSETS[direction])
    res = biped.model.shape_inertia(q0, base0, target_com=target, frame="world", contacts=contacts,
                                    active_joints=active, max_iters=300)
    assert res.converged, (res.termination, res.cost[-5:])
    q, base = res.q, res.base
    # verified with Pinocchio: the CoM reached, every contact still, limits held
    assert np.linalg.norm(pin_com(biped, q, base) - target) <= 1e-5
    worst = 0.0
    for c in contacts:
        dp, dr = pose_error(pin_frame_pose(biped, q0, base0, c), pin_frame_pose(biped, q, base, c))
        assert dp <= 1e-11 and dr <= 1e-11, (c, dp, dr)  # held to 1e-12 (Pinocchio's FK rounding aside)
        worst = max(worst, dp, dr)
    assert res.contact_residual <= 1e-12 and abs(res.contact_residual - worst) <= 1e-11
    check_limits(biped, q)
    inactive = [k for k, n in enumerate(biped.model.joint_names) if n not in active]
    assert np.array_equal(q[inactive], q0[inactive])
    assert np.all(np.diff(res.cost) <= 0.0)
    assert res.iterations == len(res.cost) - 1


# ---------------------------------------------------------------------------
# inertia targets
# ---------------------------------------------------------------------------
def pin_base_rotational(robot, q):
    return pin_inertia_to_ours(pin_mass_matrix(robot, q, np.eye(4))[:6, :6])[:3, :3]


def test_reachable_base_frame_inertia(talos, rng):
    """A base-frame inertia of another posture, reached from a nearby one."""
    q0, base0 = standing(talos)
    q_star = np.clip(q0 + rng.normal(scale=0.15, size=talos.nq), talos.lower, talos.upper)
    target = pin_base_rotational(talos, q_star)
    res = talos.model.shape_inertia(q0, base0, target_inertia=target, frame="base")
    assert res.converged, (res.termination, res.cost[-5:])
    reached = pin_base_rotational(talos, res.q)
    assert np.linalg.norm(reached - target) <= 1e-6 * np.linalg.norm(target)
    check_limits(talos, res.q)


def pin_centroidal_rotational(robot, q, base):
    pm, pd = robot.pmodel, robot.pin_data()
    pin.ccrba(pm, pd, robot.pin_q(q, base), np.zeros(pm.nv))
    return np.array(pd.Ig.inertia)


def test_diagonal_only_target_fig6(humanoid):
    """Fig. 6 a: expand in all directions, only the three diagonal components
    weighted (free floating)."""
    q0, base0 = standing_q(humanoid), np.eye(4)
    ig0 = pin_centroidal_rotational(humanoid, q0, base0)
    goal = np.diag(ig0) * 1.04
    weights = np.array([1, 0, 0, 1, 0, 1, 0, 0, 0], dtype=float)
    res = humanoid.model.shape_inertia(q0, base0, target_inertia=np.diag(goal), frame="centroidal", weights=weights)
    assert res.converged, (res.termination, res.cost[-5:])
    reached = np.diag(pin_centroidal_rotational(humanoid, res.q, res.base))
    assert np.linalg.norm(reached - goal) <= 1e-6 * np.linalg.norm(goal)
    check_limits(humanoid, res.q)


def test_unreachable_target_is_best_effort(humanoid):
    q0, base0 = np.zeros(humanoid.nq), np.eye(4)
    ig0 = pin_centroidal_rotational(humanoid, q0, base0)
    res = humanoid.model.shape_inertia(q0, base0, target_inertia=10.0 * ig0, max_iters=50)
    assert not res.converged
    assert res.termination in ("stalled", "iteration_limit")
    assert res.cost[-1] < res.cost[0] and np.all(np.diff(res.cost) <= 0.0)
    check_limits(humanoid, res.q)


# ---------------------------------------------------------------------------
# bad targets
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("target,match", [
    (np.diag([1.0, 1.0, -1.0]), "positive definite"),
    (np.diag([1.0, 1.0, 5.0]), "triangle"),
    (np.array([[1.0, 0.5, 0], [0, 1.0, 0], [0, 0, 1.0]]), "symmetric"),
    (np.full((3, 3), np.nan), "target_inertia"),
])
def test_nonphysical_target_inertia(humanoid, target, match):
    with pytest.raises(ValueError, match=match):
        humanoid.model.shape_inertia(np.zeros(humanoid.nq), np.eye(4), target_inertia=target)


def test_bad_shaping_arguments(humanoid):
    m, q0 = humanoid.model, np.zeros(humanoid.nq)
    with pytest.raises(ValueError, match="target"):
        m.shape_inertia(q0, np.eye(4))
    with pytest.raises(ValueError, match="target_com"):
        m.shape_inertia(q0, np.eye(4), target_com=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="no_such_joint"):
        m.shape_inertia(q0, np.eye(4), target_com=[0, 0, 0], active_joints=["no_such_joint"])
    with pytest.raises(ValueError, match="no_such_foot"):
        m.shape_inertia(q0, np.eye(4), target_com=[0, 0, 0], contacts=["no_such_foot"])
    with pytest.raises(ValueError, match="weights"):
        m.shape_inertia(q0, np.eye(4), target_com=[0, 0, 0], weights=np.ones(3))
    with pytest.raises(ValueError, match=r"q0 must have shape"):
        m.shape_inertia(np.zeros(2), np.eye(4), target_com=[0, 0, 0])
    with pytest.raises(ValueError, match="frame"):
        m.shape_inertia(q0, np.eye(4), target_com=[0, 0, 0], frame="sole")


def test_result_type(humanoid):
    res = humanoid.model.shape_inertia(np.zeros(humanoid.nq), np.eye(4), target_com=[0.0, 0.0, -0.1],
                                       frame="world", max_iters=5)
    assert isinstance(res, rmp.ShapingResult)
    assert res.q.shape == (humanoid.nq,) and res.base.shape == (4, 4)
    assert isinstance(res.converged, bool) and isinstance(res.iterations, int)
    assert res.contact_residual == 0.0  # no contacts
    assert "ShapingResult" in repr(res)


def test_contacts_not_held_is_reported(humanoid):
    """A knee past its limit is clamped at the start; with only the arms free
    the feet cannot be brought back: "contacts_not_held", never "converged"."""
    q0, base0 = standing(humanoid)
    names = humanoid.model.joint_names
    knee = names.index("right_knee")
    q0 = q0.copy()
    q0[knee] = humanoid.upper[knee] + 0.05
    arms = [n for n in names if "shoulder" in n]
    res = humanoid.model.shape_inertia(q0, base0, target_com=pin_com(humanoid, q0, base0), frame="world",
                                       contacts=list(humanoid.soles), active_joints=arms)
    assert res.termination == "contacts_not_held" and not res.converged
    assert res.contact_residual > 1e-6


def test_cost_is_relative_frobenius(humanoid, rng):
    """``cost = ||W dI||_F^2 / (M L^2)^2 + ||W M dc||^2 / (M L)^2`` with
    ``L^2 = trace(I_G) / (2 M)`` at the zero pose, all from Pinocchio."""
    pm, pd = humanoid.pmodel, humanoid.pin_data()
    zero = np.zeros(humanoid.nq)
    pin.ccrba(pm, pd, humanoid.pin_q(zero, np.eye(4)), np.zeros(pm.nv))
    mass, l2 = pd.Ig.mass, np.trace(pd.Ig.inertia) / (2 * pd.Ig.mass)
    q0, base0 = humanoid.random_q(rng), random_base(rng)
    pin.ccrba(pm, pd, humanoid.pin_q(q0, base0), np.zeros(pm.nv))
    ig, com = np.array(pd.Ig.inertia), np.array(pd.com[0])
    goal_i = ig + np.array([[0.3, 0.1, -0.2], [0.1, 0.2, 0.05], [-0.2, 0.05, 0.4]])
    goal_c = com + np.array([0.01, -0.02, 0.03])
    w = np.array([1.0, 2.0, 0.5, 1.5, 1.0, 0.7, 2.0, 1.0, 0.3])
    wm = np.array([[w[0], w[1], w[2]], [w[1], w[3], w[4]], [w[2], w[4], w[5]]])
    expected = np.sum((wm * (goal_i - ig)) ** 2) / (mass * l2) ** 2 + np.sum((w[6:] * mass * (goal_c - com)) ** 2) / (mass**2 * l2)
    res = humanoid.model.shape_inertia(q0, base0, target_inertia=goal_i, target_com=goal_c, frame="centroidal",
                                       weights=w, max_iters=1)
    assert abs(res.cost[0] - expected) <= 1e-9 * expected, (res.cost[0], expected)


@pytest.mark.parametrize("hands", [("left_hand",), ("left_hand", "right_hand")])
def test_three_and_four_contacts_held(humanoid, hands):
    """Both soles and one or both hands held (the hands' chains share the
    waist): the CoM target is reached and every contact holds, checked with
    Pinocchio's own kinematics."""
    q0, base0 = standing(humanoid)
    q0 = q0.copy()
    for name in ("left_elbow", "right_elbow"):
        q0[humanoid.model.joint_names.index(name)] = 0.8
    contacts = [*humanoid.soles, *hands]
    target = pin_com(humanoid, q0, base0) + np.array([0.01, 0.0, 0.0])  # (lower would put the knees on their limits)
    res = humanoid.model.shape_inertia(q0, base0, target_com=target, frame="world", contacts=contacts)
    assert res.converged, (res.termination, res.cost[-3:])
    assert np.linalg.norm(pin_com(humanoid, res.q, res.base) - target) <= 1e-5
    for c in contacts:
        dp, dr = pose_error(pin_frame_pose(humanoid, q0, base0, c), pin_frame_pose(humanoid, res.q, res.base, c))
        assert dp <= 1e-11 and dr <= 1e-11, (c, dp, dr)
    assert res.contact_residual <= 1e-12
    check_limits(humanoid, res.q)
