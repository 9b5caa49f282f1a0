"""The mass matrix, bias forces and inverse dynamics against Pinocchio's
``crba``, ``nonLinearEffects`` and ``rnea`` (to 1e-10 relative) on real robots,
floating and fixed base, and the synthetic ``features`` robot (mimic joint,
prismatic and tilted axes; Pinocchio models the follower as ``JointModelMimic``).

Pinocchio orders its free-flyer velocity linear-first in the base frame; rmp's
base body twist is angular-first: rows and columns are permuted by
``Robot.pin_columns_to_ours``. A fixed base is the floating model's joint
block, with the base at rest (``v0 = 0``, ``a0 = 0``) at the same pose.
"""

import numpy as np
import pytest

import rmp
from oracle import assert_close, pin, random_motion

RTOL = 1e-10


def ours_from_pin_matrix(robot, mat):
    """A Pinocchio ``(nv, nv)`` matrix to rmp's ``(6 + nq, 6 + nq)`` order."""
    return robot.pin_columns_to_ours(robot.pin_columns_to_ours(mat).T).T


def ours_from_pin_vector(robot, vec):
    """A Pinocchio generalized force ``(nv,)`` to rmp's ``(6 + nq,)`` order."""
    return robot.pin_columns_to_ours(np.asarray(vec)[None, :])[0]


def pin_mass(robot, q, base):
    pm, pd = robot.pmodel, robot.pin_data()
    mat = pin.crba(pm, pd, robot.pin_q(q, base))
    return ours_from_pin_matrix(robot, np.triu(mat) + np.triu(mat, 1).T)


def pin_rnea(robot, q, base, qd, v0, qdd, a0, pmodel=None):
    pm = robot.pmodel if pmodel is None else pmodel
    tau = pin.rnea(pm, pm.createData(), robot.pin_q(q, base), robot.pin_v(qd, v0), robot.pin_v(qdd, a0))
    return ours_from_pin_vector(robot, tau)


def fixed_model(robot):
    return rmp.Model.from_urdf(str(robot.urdf), floating_base=False)


def test_mass_matrix(robot, states):
    n = 6 + robot.nq
    for q, base in states:
        ours = robot.model.mass_matrix(q, base)
        assert ours.shape == (n, n)
        assert_close(ours, pin_mass(robot, q, base), rtol=RTOL, what=f"{robot.name} M")


def test_bias_forces(robot, states, rng):
    for q, base in states:
        qd, v0, _, _ = random_motion(robot, rng)
        ours = robot.model.bias_forces(q, base, qd, v0)
        assert ours.shape == (6 + robot.nq,)
        pm = robot.pmodel
        nle = pin.nonLinearEffects(pm, pm.createData(), robot.pin_q(q, base), robot.pin_v(qd, v0))
        assert_close(ours, ours_from_pin_vector(robot, nle), rtol=RTOL, what=f"{robot.name} h")
        zero = np.zeros(robot.nq), np.zeros(6)
        assert_close(ours, pin_rnea(robot, q, base, qd, v0, *zero), rtol=RTOL, what=f"{robot.name} rnea(a=0)")


def test_inverse_dynamics(robot, states, rng):
    for q, base in states:
        qd, v0, qdd, a0 = random_motion(robot, rng)
        ours = robot.model.inverse_dynamics(q, base, qd, v0, qdd, a0)
        assert_close(ours, pin_rnea(robot, q, base, qd, v0, qdd, a0), rtol=RTOL, what=f"{robot.name} tau")


def test_fixed_base_is_the_joint_block(robot, states, rng):
    fixed = fixed_model(robot)
    assert not fixed.floating_base
    n = robot.nq
    for q, base in states[:4]:
        qd, v0, qdd, _ = random_motion(robot, rng)
        mass = fixed.mass_matrix(q, base)
        assert mass.shape == (n, n)
        assert_close(mass, pin_mass(robot, q, base)[6:, 6:], rtol=RTOL, what=f"{robot.name} fixed M")
        # the base twist is ignored with a fixed base: the robot's base is at rest
        h = fixed.bias_forces(q, base, qd, v0)
        rest = np.zeros(6)
        assert h.shape == (n,)
        assert_close(h, pin_rnea(robot, q, base, qd, rest, np.zeros(n), rest)[6:], rtol=RTOL,
                     what=f"{robot.name} fixed h")
        tau = fixed.inverse_dynamics(q, base, qd, v0, qdd, v0)
        assert_close(tau, pin_rnea(robot, q, base, qd, rest, qdd, rest)[6:], rtol=RTOL,
                     what=f"{robot.name} fixed tau")


def test_gravity_argument(talos, rng):
    gravity = np.array([0.7, -0.4, -9.6])
    pm = pin.Model(talos.pmodel)
    pm.gravity = pin.Motion(gravity, np.zeros(3))
    q, base = talos.random_q(rng), np.eye(4)
    qd, v0, qdd, a0 = random_motion(talos, rng)
    ours = talos.model.bias_forces(q, base, qd, v0, gravity=gravity)
    zero = np.zeros(talos.nq), np.zeros(6)
    assert_close(ours, pin_rnea(talos, q, base, qd, v0, *zero, pmodel=pm), rtol=RTOL)
    ours = talos.model.inverse_dynamics(q, base, qd, v0, qdd, a0, gravity)
    assert_close(ours, pin_rnea(talos, q, base, qd, v0, qdd, a0, pmodel=pm), rtol=RTOL)
    # no gravity: zero velocity and acceleration need no force
    still = talos.model.bias_forces(q, base, np.zeros(talos.nq), np.zeros(6), gravity=np.zeros(3))
    assert np.abs(still).max() < 1e-12


@pytest.mark.parametrize("arg", ["q", "qd", "base_twist", "gravity"])
def test_bad_inputs(humanoid, arg):
    n = humanoid.nq
    args = dict(q=np.zeros(n), base=np.eye(4), qd=np.zeros(n), base_twist=np.zeros(6), gravity=np.zeros(3))
    good = args[arg]
    args[arg] = np.zeros(len(good) + 1)
    with pytest.raises(ValueError, match=arg):
        humanoid.model.bias_forces(**args)
    args[arg] = np.full(len(good), np.nan)
    with pytest.raises(ValueError, match=arg):
        humanoid.model.bias_forces(**args)
    if arg == "q":
        with pytest.raises(ValueError, match="q"):
            humanoid.model.mass_matrix(args["q"], np.eye(4))
