"""The CoM Jacobian (3 x (6 + nq)) against Pinocchio's ``jacobianCenterOfMass``
and against the CoM velocity of a random motion."""

import numpy as np

from oracle import assert_close, pin, random_twist


def test_com_jacobian_vs_pinocchio(robot, states):
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        ref = robot.pin_columns_to_ours(pin.jacobianCenterOfMass(pm, pd, robot.pin_q(q, base)))
        ours = robot.model.com_jacobian(q, base)
        assert ours.shape == (3, 6 + robot.nq)
        assert_close(ours, ref, what=f"{robot.name} CoM Jacobian")


def test_com_jacobian_gives_com_velocity(robot, states, rng):
    """``J_G [v0; qdot]`` is the CoM velocity that Pinocchio computes from ``v``."""
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        qd, v0 = rng.normal(size=robot.nq), random_twist(rng)
        pin.centerOfMass(pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0))
        ours = robot.model.com_jacobian(q, base) @ np.concatenate([v0, qd])
        assert_close(ours, pd.vcom[0], what=f"{robot.name} CoM velocity")


def test_com_jacobian_finite_difference(talos, rng):
    """Base columns: the CoM moves under the body-frame perturbation ``T0 exp(xi)``."""
    from oracle import random_base

    model = talos.model
    q, base = talos.random_q(rng), random_base(rng)
    jac = model.com_jacobian(q, base)
    h = 1e-6
    for k in range(6 + talos.nq):
        if k < 6:
            xi = np.zeros(6)
            xi[k] = h
            # pin.exp6 takes a linear-first motion
            step = pin.exp6(pin.Motion(xi[3:], xi[:3])).homogeneous
            plus, minus = base @ step, base @ np.linalg.inv(step)
            d = (model.com(q, plus) - model.com(q, minus)) / (2 * h)
        else:
            dq = np.zeros(talos.nq)
            dq[k - 6] = h
            d = (model.com(q + dq, base) - model.com(q - dq, base)) / (2 * h)
        assert_close(jac[:, k], d, rtol=1e-6, what=f"column {k}")


def test_com_jacobian_fixed_base(robot, rng):
    """A fixed base: the base columns vanish and the joint columns are those of
    Pinocchio's fixed-base model placed at ``base``. Pinocchio leaves the root
    link's mass out of a fixed-base model (it is welded to the universe); rmp
    counts the whole robot, so the Jacobian scales by ``M_pin / M``."""
    import rmp
    from oracle import random_base

    fixed = rmp.Model.from_urdf(str(robot.urdf), floating_base=False)
    assert not fixed.floating_base and fixed.joint_names == robot.model.joint_names
    assert fixed.total_mass == robot.model.total_mass
    pfixed = pin.buildModelFromUrdf(str(robot.urdf), True)  # (path, mimic)
    pd = pfixed.createData()
    scale = pin.computeTotalMass(pfixed) / fixed.total_mass
    for _ in range(3):
        q, base = robot.random_q(rng), random_base(rng)
        qf = robot.pin_q(q, base)[7:]  # the same joints without the free flyer
        ours = fixed.com_jacobian(q, base)
        assert ours.shape == (3, 6 + robot.nq)
        assert np.all(ours[:, :6] == 0.0)
        ref = scale * base[:3, :3] @ pin.jacobianCenterOfMass(pfixed, pd, qf)[:, robot.idx_v - 6]
        assert_close(ours[:, 6:], ref, what=f"{robot.name} fixed-base CoM Jacobian")
