"""rmp.control.BalanceController / BalanceRegulator / DesiredMotion: contacts held,
CoM velocity and centroidal momentum checked with Pinocchio's kinematics,
limits, errors."""

import numpy as np
import pytest

import rmp
from oracle import load_robot, pin

DT = 0.002

#: Per robot: the flat-foot contact frames, and a standing posture.
FEET = {
    "humanoid": ("left_sole", "right_sole"),
    "g1": ("left_ankle_roll_link", "right_ankle_roll_link"),
}
TORSO = {"humanoid": "torso", "g1": "torso_link"}
BENT = {
    "humanoid": {"left_hip_pitch": -0.3, "right_hip_pitch": -0.3, "left_knee": 0.6, "right_knee": 0.6,
                 "left_ankle_pitch": -0.3, "right_ankle_pitch": -0.3},
    "g1": {"left_hip_pitch_joint": -0.3, "right_hip_pitch_joint": -0.3, "left_knee_joint": 0.6,
           "right_knee_joint": 0.6, "left_ankle_pitch_joint": -0.3, "right_ankle_pitch_joint": -0.3},
}


def standing(robot):
    names = list(robot.model.joint_names)
    q = np.zeros(robot.model.nq)
    for name, value in BENT[robot.name].items():
        q[names.index(name)] = value
    return np.clip(q, robot.lower, robot.upper)


def pin_contact_rows(robot, q, base, frames):
    """The LOCAL frame Jacobians of the contacts, in our column order."""
    pm, pd = robot.pmodel, robot.pin_data()
    pq = robot.pin_q(q, base)
    pin.computeJointJacobians(pm, pd, pq)
    pin.framesForwardKinematics(pm, pd, pq)
    rows = []
    for f in frames:
        j = pin.getFrameJacobian(pm, pd, robot.pin_frame_id(f), pin.ReferenceFrame.LOCAL)
        j = robot.pin_columns_to_ours(j)
        rows.append(np.vstack([j[3:6], j[0:3]]))  # angular first
    return np.vstack(rows)


def pin_com_velocity_and_k(robot, q, base, qd, v0):
    pm, pd = robot.pmodel, robot.pin_data()
    pq, pv = robot.pin_q(q, base), robot.pin_v(qd, v0)
    pin.centerOfMass(pm, pd, pq, pv)
    hg = pin.computeCentroidalMomentum(pm, pd, pq, pv)
    return np.array(pd.vcom[0]), np.array(hg.angular)


@pytest.fixture(params=["humanoid", "g1"])
def robot(request):
    return load_robot(request.param)


def test_contacts_held_and_level_2_met_against_pinocchio(robot):
    rng = np.random.default_rng(16)
    feet = FEET[robot.name]
    ctrl = rmp.control.BalanceController(robot.model, feet, DT)
    q0 = standing(robot)
    for _ in range(5):
        q = np.clip(q0 + 0.05 * rng.standard_normal(robot.model.nq), robot.lower + 0.05, robot.upper - 0.05)
        base = np.eye(4)
        base[:3, 3] = rng.normal(scale=0.3, size=3)
        desired = rmp.control.DesiredMotion(np.zeros(3), [0.03, -0.02, 0.01], [0.05, -0.02, 0.03])
        qd_cmd, v0_cmd = ctrl.tick(q, base, np.zeros(robot.model.nq), np.zeros(6), desired)
        assert qd_cmd.shape == (robot.model.nq,) and v0_cmd.shape == (6,)
        v = np.concatenate([v0_cmd, qd_cmd])
        jc = pin_contact_rows(robot, q, base, feet)
        assert np.abs(jc @ v).max() < 1e-9
        cd, k = pin_com_velocity_and_k(robot, q, base, qd_cmd, v0_cmd)
        # Met, and frozen (an equality) for the levels below.
        np.testing.assert_allclose(cd, desired.com_velocity, atol=1e-6)
        info = ctrl.last_tick()
        assert info["levels"] == ["solved", "skipped", "solved"]
        assert info["contact_residual"] < 1e-9
        mass = robot.model.total_mass
        # k rows are weighted 1/(M L), L below 1 m.
        np.testing.assert_allclose(k, desired.angular_momentum, atol=1e-6 * mass)


def test_regulator_and_step_with_a_dict(robot):
    feet = FEET[robot.name]
    ctrl = rmp.control.BalanceController(robot.model, feet, DT)
    reg = rmp.control.BalanceRegulator(robot.model, feet, horizon=DT)
    q, base, z = standing(robot), np.eye(4), np.zeros(robot.model.nq)
    d = reg.desired(q, base, z, np.zeros(6))
    assert isinstance(d, rmp.control.DesiredMotion)
    np.testing.assert_allclose(d.com_velocity, 0.0, atol=1e-12)
    assert d.crb_inertia is not None and d.crb_inertia.shape == (3, 3)
    # Pushed forward: the command slows the CoM (x) down.
    pushed = np.array([0.0, 0.0, 0.0, 0.4, 0.0, 0.0])
    d = reg.desired(q, base, z, pushed)
    cd, _ = pin_com_velocity_and_k(robot, q, base, z, pushed)
    assert d.com_velocity[0] < cd[0]
    qd_cmd, v0_cmd = ctrl.step(q, base, z, pushed, reg)
    assert np.all(np.isfinite(qd_cmd)) and np.all(np.isfinite(v0_cmd))
    as_dict = {"com": d.com, "com_velocity": d.com_velocity, "angular_momentum": d.angular_momentum,
               "crb_inertia": d.crb_inertia}
    a = ctrl.tick(q, base, z, pushed, as_dict)
    b = ctrl.tick(q, base, z, pushed, d)
    np.testing.assert_array_equal(a[0], b[0])
    assert ctrl.last_tick()["levels"] == ["solved", "solved", "solved"]


def test_velocity_limits_and_position_margin():
    robot = load_robot("humanoid")
    names = list(robot.model.joint_names)
    knee = names.index("left_knee")
    q = standing(robot)
    q[knee] = robot.lower[knee] + 0.003  # inside the 0.01 margin
    ctrl = rmp.control.BalanceController(robot.model, FEET["humanoid"], DT, velocity_limit=1.0)
    desired = {"com": np.zeros(3), "com_velocity": [0.5, 0.5, 0.5], "angular_momentum": [0.0, 0.0, 2.0]}
    qd, _ = ctrl.tick(q, np.eye(4), np.zeros(robot.model.nq), np.zeros(6), desired)
    assert np.abs(qd).max() <= 1.0 + 1e-7
    assert qd[knee] >= -1e-7
    limits = np.full(robot.model.nq, 2.0)
    limits[knee] = 0.1
    ctrl = rmp.control.BalanceController(robot.model, FEET["humanoid"], DT, velocity_limit=limits)
    qd, _ = ctrl.tick(standing(robot), np.eye(4), np.zeros(robot.model.nq), np.zeros(6), desired)
    assert abs(qd[knee]) <= 0.1 + 1e-7


def test_bad_inputs_raise_input_errors():
    m = rmp.Model.humanoid()
    with pytest.raises(rmp.InputError, match="nope"):
        rmp.control.BalanceController(m, ["nope"], DT)
    with pytest.raises(rmp.InputError, match="dt"):
        rmp.control.BalanceController(m, ["left_sole"], 0.0)
    with pytest.raises(rmp.InputError, match="sequence"):
        rmp.control.BalanceController(m, "left_sole", DT)
    ctrl = rmp.control.BalanceController(m, ["left_sole", "right_sole"], DT)
    q = np.zeros(m.nq)
    d = rmp.control.DesiredMotion(np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(rmp.InputError, match="q must have shape"):
        ctrl.tick(q[:3], np.eye(4), q, np.zeros(6), d)
    with pytest.raises(rmp.InputError, match="base_twist"):
        ctrl.tick(q, np.eye(4), q, np.zeros(5), d)
    with pytest.raises(rmp.InputError, match="com_velocity"):
        ctrl.tick(q, np.eye(4), q, np.zeros(6), {"com": np.zeros(3), "angular_momentum": np.zeros(3)})
    with pytest.raises(rmp.InputError):
        rmp.control.DesiredMotion(np.zeros(3), [np.nan, 0, 0], np.zeros(3))
    with pytest.raises(rmp.InputError, match="hip_strategy"):
        rmp.control.BalanceRegulator(m, ["left_sole"], hip_strategy=2.0)
    with pytest.raises(rmp.InputError, match="at least one contact"):
        rmp.control.BalanceRegulator(m, [])


def test_regulator_support_points_against_pinocchio():
    """support_points: the capture point c + cd / omega0 (Pinocchio's CoM and its velocity) at the
    points' mean height, omega0 = sqrt(g / z) with z the CoM over that height; bad points are errors."""
    from oracle import pin_frame_pose

    robot = load_robot("g1")
    feet = FEET["g1"]
    corners = [(f, np.array([dx, dy, -0.03])) for f in feet for dx in (-0.05, 0.12) for dy in (-0.03, 0.03)]
    reg = rmp.control.BalanceRegulator(robot.model, feet, horizon=DT,
                               support_points=[(f, tuple(p)) if k % 2 else (f, p) for k, (f, p) in enumerate(corners)])
    q, base, z = standing(robot), np.eye(4), np.zeros(robot.model.nq)
    pushed = np.array([0.0, 0.0, 0.0, 0.3, -0.1, 0.0])
    reg.desired(q, base, z, np.zeros(6))
    reg.desired(q, base, z, pushed)
    world = np.array([pin_frame_pose(robot, q, base, f).act(p) for f, p in corners])
    cd, _ = pin_com_velocity_and_k(robot, q, base, z, pushed)
    pd = robot.pin_data()
    com = np.array(pin.centerOfMass(robot.pmodel, pd, robot.pin_q(q, base)))
    ground = world[:, 2].mean()
    omega = np.sqrt(9.81 / (com[2] - ground))
    np.testing.assert_allclose(reg.capture_point, [*(com[:2] + cd[:2] / omega), ground], atol=1e-9)
    with pytest.raises(rmp.InputError, match="nope"):
        rmp.control.BalanceRegulator(robot.model, feet, support_points=[("nope", (0.0, 0.0, 0.0))])
    with pytest.raises(rmp.InputError, match="support_points"):
        rmp.control.BalanceRegulator(robot.model, feet, support_points=[(feet[0], (0.0, 0.0))])
    with pytest.raises(rmp.InputError, match="at least one support point"):
        rmp.control.BalanceRegulator(robot.model, feet, support_points=[])
    with pytest.raises(rmp.InputError, match="support point 0"):
        rmp.control.BalanceRegulator(robot.model, feet, support_points=[(feet[0], (np.nan, 0.0, 0.0))])


def test_a_released_foot_follows_its_frame_motion_against_pinocchio(robot):
    """One foot released, its twist and the torso's angular velocity asked: Pinocchio's LOCAL
    Jacobians give the held foot's twist 0, the released one's [R^T w; R^T v] (R its world
    rotation), the torso's R_t^T w_t, and the CoM velocity asked; held again, both feet stay;
    the regulator's support can shrink to the stance foot."""
    from oracle import pin_frame_pose

    stance, swing = FEET[robot.name]
    ctrl = rmp.control.BalanceController(robot.model, (stance, swing), DT)
    q, base, z = standing(robot), np.eye(4), np.zeros(robot.model.nq)
    base[:3, :3] = pin.rpy.rpyToMatrix(0.05, -0.1, 0.4)
    ctrl.set_contact_active(swing, False)
    assert ctrl.contact_active == {stance: True, swing: False}
    w, v = np.array([0.1, -0.2, 0.3]), np.array([0.05, 0.02, 0.1])
    desired = {"com": np.zeros(3), "com_velocity": [0.01, 0.0, 0.0], "angular_momentum": np.zeros(3)}
    torso, w_torso = TORSO[robot.name], np.array([-0.05, 0.08, 0.0])
    motions = [(swing, w, list(v)), (torso, w_torso, None)]
    qd_cmd, v0_cmd = ctrl.tick(q, base, z, np.zeros(6), desired, frame_motion=motions)
    x = np.concatenate([v0_cmd, qd_cmd])
    assert np.abs(pin_contact_rows(robot, q, base, [stance]) @ x).max() < 1e-9
    r = pin_frame_pose(robot, q, base, swing).rotation
    np.testing.assert_allclose(pin_contact_rows(robot, q, base, [swing]) @ x, np.concatenate([r.T @ w, r.T @ v]),
                               atol=1e-6)
    r_torso = pin_frame_pose(robot, q, base, torso).rotation
    np.testing.assert_allclose((pin_contact_rows(robot, q, base, [torso]) @ x)[:3], r_torso.T @ w_torso, atol=1e-6)
    cd, _ = pin_com_velocity_and_k(robot, q, base, qd_cmd, v0_cmd)
    np.testing.assert_allclose(cd, desired["com_velocity"], atol=1e-6)

    ctrl.set_contact_active(swing, True)
    qd_cmd, v0_cmd = ctrl.tick(q, base, z, np.zeros(6), desired, frame_motion=(swing, w, v))
    assert np.abs(pin_contact_rows(robot, q, base, [stance, swing]) @ np.concatenate([v0_cmd, qd_cmd])).max() < 1e-9

    with pytest.raises(rmp.InputError, match="not one of the controller's contacts"):
        ctrl.set_contact_active(robot.model.frame_names[0], False)
    with pytest.raises(rmp.InputError, match="nope"):
        ctrl.set_contact_active("nope", False)
    with pytest.raises(rmp.InputError, match="frame_motion"):
        ctrl.tick(q, base, z, np.zeros(6), desired, frame_motion=(swing, w))
    with pytest.raises(rmp.InputError, match="up to 2"):
        ctrl.tick(q, base, z, np.zeros(6), desired, frame_motion=[(swing, w, v)] * 3)
    with pytest.raises(rmp.InputError, match="linear_velocity"):
        ctrl.tick(q, base, z, np.zeros(6), desired, frame_motion=(swing, w, [0.0, np.nan, 0.0]))

    # The regulator on the stance foot alone, 2 cm under its frame (along the frame's z): the
    # capture point sits at that height, and the nominal CoM height recorded on both feet is
    # kept, so that the CoM, now higher over the support, is asked down (a fresh nominal
    # would ask nothing).
    reg = rmp.control.BalanceRegulator(robot.model, (stance, swing), horizon=DT)
    reg.desired(q, base, z, np.zeros(6))
    reg.set_support_points([(stance, (0.0, 0.0, -0.02))])
    d = reg.desired(q, base, z, np.zeros(6))
    below = pin_frame_pose(robot, q, base, stance).act(np.array([0.0, 0.0, -0.02]))
    np.testing.assert_allclose(reg.capture_point[2], below[2], atol=1e-12)
    assert d.com_velocity[2] < -1e-3
    with pytest.raises(rmp.InputError, match="support_points"):
        reg.set_support_points([(stance, (0.0, 0.0))])
