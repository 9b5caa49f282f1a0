"""Spatial momentum (eq. 17): the centroidal momentum matrix against Pinocchio's
``computeCentroidalMap`` and the mechanical connection ``A(q)`` through
``0h = 0I (v0 + A qdot)`` with ``0h`` from Pinocchio's link velocities."""

import numpy as np

from oracle import SWAP6, assert_close, pin, pin_inertia_to_ours, pin_mass_matrix, random_base, random_twist


def test_centroidal_momentum_matrix_vs_pinocchio(robot, states):
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        ag = pin.computeCentroidalMap(pm, pd, robot.pin_q(q, base))  # rows [l; k]
        ref = robot.pin_columns_to_ours(SWAP6 @ ag)  # rows [k_G; l]
        ours = robot.model.centroidal_momentum_matrix(q, base)
        assert ours.shape == (6, 6 + robot.nq)
        assert_close(ours, ref, what=f"{robot.name} centroidal momentum matrix")


def test_centroidal_momentum_matrix_times_velocity(robot, states, rng):
    """``A_G [v0; qdot]`` = Pinocchio's ``computeCentroidalMomentum`` (h_G at the CoM)."""
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        qd, v0 = rng.normal(size=robot.nq), random_twist(rng)
        hg = pin.computeCentroidalMomentum(pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0))
        ref = np.concatenate([hg.angular, hg.linear])
        ours = robot.model.centroidal_momentum_matrix(q, base) @ np.concatenate([v0, qd])
        assert_close(ours, ref, what=f"{robot.name} h_G")


def base_frame_momentum(robot, q, base, qd, v0):
    """Oracle ``0h``: sum over Pinocchio links of ``I_i v_i`` (local), moved to the
    world origin, then expressed about/along the base frame; angular-first."""
    pm, pd = robot.pmodel, robot.pin_data()
    pin.forwardKinematics(pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0))
    h_world = pin.Force.Zero()
    for i in range(1, pm.njoints):
        h_world += pd.oMi[i].act(pm.inertias[i] * pd.v[i])
    h_base = pd.oMi[1].actInv(h_world)
    return np.concatenate([h_base.angular, h_base.linear])


def pin_base_inertia(robot, q, base):
    return pin_inertia_to_ours(pin_mass_matrix(robot, q, base)[:6, :6])


def test_mechanical_connection(robot, states, rng):
    model = robot.model
    for q, base in states:
        a = model.mechanical_connection(q)
        assert a.shape == (6, robot.nq)
        inertia = pin_base_inertia(robot, q, base)
        for _ in range(2):
            qd, v0 = rng.normal(size=robot.nq), random_twist(rng)
            ref = base_frame_momentum(robot, q, base, qd, v0)
            assert_close(inertia @ (v0 + a @ qd), ref, what=f"{robot.name} 0h = 0I (v0 + A qdot)")


def test_mechanical_connection_zero_momentum_motion(robot, states, rng):
    """``v0 = -A qdot`` is a motion with zero total momentum (the free-floating
    robot's internal motion): Pinocchio's h_G vanishes."""
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        qd = rng.normal(size=robot.nq)
        v0 = -robot.model.mechanical_connection(q) @ qd
        hg = pin.computeCentroidalMomentum(pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0))
        scale = np.linalg.norm(robot.model.centroidal_momentum_matrix(q, base)[:, 6:] @ qd)
        assert np.linalg.norm(hg.np) <= 1e-9 * max(1.0, scale)


def test_mechanical_connection_independent_of_base(talos, rng):
    """``A(q)`` is expressed in the base frame: no base pose argument, and the base
    block of the momentum matrix times ``A`` equals its joint block."""
    q = talos.random_q(rng)
    a = talos.model.mechanical_connection(q)
    for _ in range(3):
        base = random_base(rng)
        cmm = talos.model.centroidal_momentum_matrix(q, base)
        assert_close(cmm[:, :6] @ a, cmm[:, 6:], what="A_G,0 A = A_G,q")
