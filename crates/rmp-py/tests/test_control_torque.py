"""rmp.control.TorqueQp on the shipped humanoid, both soles as rectangle
contacts, seeded random states: every property is recomputed with Pinocchio
(``rnea``, LOCAL frame Jacobians and accelerations) and the URDF's own effort
limits, not with the QP's matrices.

Pinocchio's velocities and wrenches are linear-first; rmp's angular-first
(``oracle.SWAP6``). A contact wrench ``[tau; f]`` at the sole frame's origin in
its axes contributes ``J_c^T w`` to the generalized force (``J_c`` the frame's
body Jacobian)."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rmp
from oracle import HUMANOID_URDF, SWAP6, load_robot, pin

control = rmp.control
SOLES = ("left_sole", "right_sole")
HALF_LENGTH, HALF_WIDTH, FRICTION, MIN_FORCE = 0.1, 0.05, 0.7, 5.0
#: The Newton-Euler rows and the contact accelerations, relative to the
#: generalized force's norm (the QP is exact to rounding).
RTOL = 1e-9


@pytest.fixture(scope="module")
def robot():
    return load_robot("humanoid")


def efforts(robot) -> np.ndarray:
    """The URDF's effort limits in joint_names order, read from the file."""
    limits = {j.get("name"): float(j.find("limit").get("effort"))
              for j in ET.parse(HUMANOID_URDF).getroot().iter("joint") if j.find("limit") is not None}
    return np.array([limits[n] for n in robot.model.joint_names])


def qp_for(robot, min_force=MIN_FORCE, **params):
    shape = control.ContactShape.Rectangle(half_length=HALF_LENGTH, half_width=HALF_WIDTH)
    contacts = [control.TorqueContact(s, shape, FRICTION, min_force) for s in SOLES]
    return control.TorqueQp(robot.model, contacts, control.TorqueQpParams(**params))


def random_state(robot, rng):
    """Near the zero pose: joints within 0.2 rad, slow rates, the pelvis at
    standing height, slightly tilted and moving."""
    q = np.clip(0.2 * rng.uniform(-1, 1, robot.nq), robot.lower, robot.upper)
    base = np.eye(4)
    base[:3, :3] = pin.exp3(0.1 * rng.uniform(-1, 1, 3))
    base[:3, 3] = [0.0, 0.0, 0.9]
    return control.TorqueState(q, base, 0.3 * rng.uniform(-1, 1, robot.nq), 0.1 * rng.uniform(-1, 1, 6))


def targets(robot, com_acceleration=(0.0, 0.0, 0.0), frames=()):
    return control.TorqueTargets(com_acceleration, np.zeros(3), np.zeros(robot.nq), list(frames))


def pin_contact_jacobians(robot, state):
    """Each sole's body Jacobian, angular-first, in rmp's column order."""
    pm, pd = robot.pmodel, robot.pin_data()
    pq = robot.pin_q(state.q, state.base)
    pin.computeJointJacobians(pm, pd, pq)
    pin.updateFramePlacements(pm, pd)
    return [robot.pin_columns_to_ours(SWAP6 @ pin.getFrameJacobian(pm, pd, robot.pin_frame_id(s), pin.LOCAL))
            for s in SOLES]


@pytest.mark.parametrize("seed", range(4))
def test_the_solution_meets_newton_euler_by_pinocchio_rnea(robot, seed):
    """Pinocchio's rnea at (q, v, nu_dot) is the generalized force [0; tau] + J_c^T w:
    the floating base's six rows carry no actuation, the joints' rows are the torques."""
    rng = np.random.default_rng(seed)
    state = random_state(robot, rng)
    sol = qp_for(robot).solve(state, targets(robot, rng.uniform(-0.5, 0.5, 3)))
    pm = robot.pmodel
    nu_dot = sol.nu_dot
    rnea = pin.rnea(pm, pm.createData(), robot.pin_q(state.q, state.base), robot.pin_v(state.qdot, state.v0),
                    robot.pin_v(nu_dot[6:], nu_dot[:6]))
    force = robot.pin_columns_to_ours(np.asarray(rnea)[None, :])[0]
    contact = sum(jac.T @ w for jac, w in zip(pin_contact_jacobians(robot, state), sol.wrenches))
    scale = np.linalg.norm(force)
    np.testing.assert_allclose(force[:6], contact[:6], rtol=0, atol=RTOL * scale)
    np.testing.assert_allclose(sol.tau, force[6:] - contact[6:], rtol=0, atol=RTOL * scale)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("damping", [0.0, 20.0])
def test_held_soles_do_not_accelerate(robot, seed, damping):
    """Pinocchio's LOCAL spatial acceleration of each sole frame at (q, v, nu_dot) is zero, or with
    contact_damping K_c, -K_c times the frame's LOCAL velocity (the sole brought to rest)."""
    rng = np.random.default_rng(10 + seed)
    state = random_state(robot, rng)
    sol = qp_for(robot, contact_damping=damping).solve(state, targets(robot))
    pm, pd = robot.pmodel, robot.pin_data()
    nu_dot = sol.nu_dot
    pin.forwardKinematics(pm, pd, robot.pin_q(state.q, state.base), robot.pin_v(state.qdot, state.v0),
                          robot.pin_v(nu_dot[6:], nu_dot[:6]))
    for s in SOLES:
        frame = robot.pin_frame_id(s)
        acc = pin.getFrameAcceleration(pm, pd, frame, pin.LOCAL).vector
        velocity = pin.getFrameVelocity(pm, pd, frame, pin.LOCAL).vector
        assert damping == 0.0 or np.abs(velocity).max() > 0.05, "the sole hardly moves"
        expected = -damping * velocity
        assert np.abs(acc - expected).max() < 1e-9 * max(1.0, np.abs(nu_dot).max()), (s, acc, expected)


@pytest.mark.parametrize("seed", range(6))
def test_wrenches_in_their_cones_and_torques_within_the_efforts(robot, seed):
    """Each sole's wrench: normal force >= the minimum, the tangential force within the
    corner pyramids' mu / sqrt(2) per axis, the CoP (-ty / fz, tx / fz) in the rectangle
    and equal to the solution's cop; |tau| within the URDF's effort limits. A large CoM
    acceleration pushes the solution onto the limits."""
    rng = np.random.default_rng(20 + seed)
    state = random_state(robot, rng)
    sol = qp_for(robot).solve(state, targets(robot, rng.uniform(-4.0, 4.0, 3)))
    tol = 1e-9
    for w, cop in zip(sol.wrenches, sol.cop):
        fz = w[5]
        assert fz >= MIN_FORCE - tol
        assert np.abs(w[3:5]).max() <= FRICTION / np.sqrt(2) * fz + tol
        np.testing.assert_allclose(cop, [-w[1] / fz, w[0] / fz], rtol=1e-12)
        assert abs(cop[0]) <= HALF_LENGTH + tol and abs(cop[1]) <= HALF_WIDTH + tol
    assert np.all(np.abs(sol.tau) <= efforts(robot) + 1e-9)


def test_a_released_contact_carries_no_wrench(robot):
    """set_contact_active(1, False): the right sole's wrench and cop are zero / None,
    and the rnea identity still holds with the left sole alone."""
    qp = qp_for(robot)
    qp.set_contact_active(1, False)
    assert qp.contact_active == [True, False]
    state = random_state(robot, np.random.default_rng(3))
    sol = qp.solve(state, targets(robot))
    assert np.all(sol.wrenches[1] == 0.0) and sol.cop[1] is None
    pm = robot.pmodel
    rnea = pin.rnea(pm, pm.createData(), robot.pin_q(state.q, state.base), robot.pin_v(state.qdot, state.v0),
                    robot.pin_v(sol.nu_dot[6:], sol.nu_dot[:6]))
    force = robot.pin_columns_to_ours(np.asarray(rnea)[None, :])[0]
    left = pin_contact_jacobians(robot, state)[0].T @ sol.wrenches[0]
    np.testing.assert_allclose(force[:6], left[:6], rtol=0, atol=RTOL * np.linalg.norm(force))


def test_a_frame_task_drives_the_frame_acceleration(robot):
    """A heavily weighted task on the released right sole: its Pinocchio LOCAL spatial
    acceleration (angular-first) comes out as asked (to 1e-6: the task weighs 1e7 times the CoM task)."""
    qp = qp_for(robot)
    qp.set_contact_active(1, False)
    state = random_state(robot, np.random.default_rng(4))
    want = np.array([0.3, -0.2, 0.1, 0.5, 0.2, 1.0])
    task = control.FrameAccelerationTask("right_sole", want, 1e8, 1e8)
    sol = qp.solve(state, targets(robot, frames=[task]))
    pm, pd = robot.pmodel, robot.pin_data()
    pin.forwardKinematics(pm, pd, robot.pin_q(state.q, state.base), robot.pin_v(state.qdot, state.v0),
                          robot.pin_v(sol.nu_dot[6:], sol.nu_dot[:6]))
    acc = SWAP6 @ pin.getFrameAcceleration(pm, pd, robot.pin_frame_id("right_sole"), pin.LOCAL).vector
    np.testing.assert_allclose(acc, want, atol=1e-6)


def test_the_same_inputs_give_the_same_bits(robot):
    """Two QPs, the same state: the torques, accelerations and wrenches are equal to the bit."""
    state = random_state(robot, np.random.default_rng(5))
    a, b = (qp_for(robot).solve(state, targets(robot, (0.1, 0.2, 0.0))) for _ in range(2))
    for x, y in ((a.tau, b.tau), (a.nu_dot, b.nu_dot), (a.wrenches, b.wrenches)):
        assert x.tobytes() == y.tobytes()


def test_shapes_and_names(robot):
    """Shapes as in Rust: tau (nq,), nu_dot (6 + nq,), wrenches (contacts, 6); the contacts
    and the shape's fields read back."""
    qp = qp_for(robot)
    sol = qp.solve(random_state(robot, np.random.default_rng(6)), targets(robot))
    assert sol.tau.shape == (robot.nq,) and sol.nu_dot.shape == (6 + robot.nq,) and sol.wrenches.shape == (2, 6)
    assert [c.frame for c in qp.contacts] == list(SOLES)
    shape = qp.contacts[0].shape
    assert isinstance(shape, control.ContactShape.Rectangle)
    assert (shape.half_length, shape.half_width) == (HALF_LENGTH, HALF_WIDTH)
    assert control.ContactShape.Point(edges=4).edges == 4
    # every keyword reads back, the others keep Rust's defaults
    given = {"inertia_weight": 3.0, "inertia_stiffness": 16.0, "inertia_damping": 8.0, "contact_damping": 5.0}
    params = control.TorqueQpParams(**given)
    assert {k: getattr(params, k) for k in given} == given
    assert control.TorqueQpParams().contact_damping == 20.0 and params.com_weight == control.TorqueQpParams().com_weight


@pytest.mark.parametrize("make, word", [
    (lambda r: control.TorqueState(np.full(r.nq, np.nan), np.eye(4), np.zeros(r.nq), np.zeros(6)), "q"),
    (lambda r: control.TorqueState(np.zeros(r.nq), np.eye(4), np.zeros(r.nq), [0, 0, np.inf, 0, 0, 0]), "v0"),
    (lambda r: control.TorqueState(np.zeros(r.nq), np.eye(3), np.zeros(r.nq), np.zeros(6)), "base"),
    (lambda r: control.TorqueState(np.zeros((2, r.nq)), np.eye(4), np.zeros(r.nq), np.zeros(6)), "q"),
    (lambda r: control.TorqueTargets([0, 0], np.zeros(3), np.zeros(r.nq)), "com_acceleration"),
    (lambda r: control.FrameAccelerationTask("left_sole", np.zeros(5), 1.0, 1.0), "acceleration"),
    (lambda r: control.TorqueQpParams(com_weight=1.0, bogus=2.0), "bogus"),
])
def test_bad_inputs_name_the_argument(robot, make, word):
    with pytest.raises(rmp.InputError, match=word):
        make(robot)


def test_solve_errors_are_rmp_exceptions(robot):
    """A q of the wrong length at solve, an unknown frame, a pyramid of 2 edges, a
    negative weight: rmp.InputError naming them; forces no torque limit can hold:
    rmp.UndefinedError (never a PanicException)."""
    qp = qp_for(robot)
    short = control.TorqueState(np.zeros(3), np.eye(4), np.zeros(3), np.zeros(6))
    with pytest.raises(rmp.InputError, match="q"):
        qp.solve(short, targets(robot))
    with pytest.raises(rmp.InputError, match="nowhere"):
        qp.solve(random_state(robot, np.random.default_rng(7)),
                 targets(robot, frames=[control.FrameAccelerationTask("nowhere", np.zeros(6), 1.0, 1.0)]))
    with pytest.raises(rmp.InputError, match="nowhere"):
        control.TorqueQp(robot.model, [control.TorqueContact("nowhere", control.ContactShape.Point(edges=4), 0.5)])
    with pytest.raises(rmp.InputError, match="3 edges"):
        control.TorqueQp(robot.model, [control.TorqueContact("left_sole", control.ContactShape.Point(edges=2), 0.5)])
    with pytest.raises(rmp.InputError, match="com_weight"):
        qp_for(robot, com_weight=-1.0)
    with pytest.raises(rmp.InputError, match="out of range"):
        qp.set_contact_active(5, False)
    with pytest.raises(rmp.UndefinedError, match="infeasible"):
        qp_for(robot, min_force=1e6).solve(random_state(robot, np.random.default_rng(8)), targets(robot))
