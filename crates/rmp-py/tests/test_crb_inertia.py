"""Total mass, CoM and the CRB inertia (eq. 12) in the world, base and centroidal
frames, against Pinocchio on seeded random configurations and base poses."""

import numpy as np
import pytest

from oracle import RTOL, assert_close, pin, pin_inertia_to_ours, pin_mass_matrix, skew


def pin_world_crb(robot, q, base):
    """Independent oracle: the sum of Pinocchio's link inertias moved to the world
    origin, ``sum_i oMi.act(I_i)`` (spatial inertia about the origin, world axes)."""
    pm, pd = robot.pmodel, robot.pin_data()
    pin.forwardKinematics(pm, pd, robot.pin_q(q, base))
    total = pin.Inertia.Zero()
    for i in range(1, pm.njoints):
        total += pd.oMi[i].act(pm.inertias[i])
    return pin_inertia_to_ours(total.matrix())


def test_total_mass(robot):
    m_pin = pin.computeTotalMass(robot.pmodel)
    assert robot.model.total_mass > 0
    assert_close(robot.model.total_mass, m_pin, what=f"{robot.name} total mass")


def test_com(robot, states):
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        c_pin = pin.centerOfMass(pm, pd, robot.pin_q(q, base))
        c = robot.model.com(q, base)
        assert c.shape == (3,)
        assert c.dtype == np.float64
        assert_close(c, c_pin, what=f"{robot.name} CoM")


def test_crb_world(robot, states):
    for q, base in states:
        ref = pin_world_crb(robot, q, base)
        ours = robot.model.crb_inertia(q, base, frame="world")
        assert ours.shape == (6, 6)
        assert_close(ours, ref, what=f"{robot.name} CRB inertia (world)")
        # default frame is world
        assert_close(robot.model.crb_inertia(q, base), ref, what="default frame")


def test_crb_base_is_crba_block(robot, states):
    """About and along the base frame = the free-flyer block of the joint-space
    mass matrix (Pinocchio crba), reordered angular-first."""
    for q, base in states:
        mass_matrix = pin_mass_matrix(robot, q, base)
        ref = pin_inertia_to_ours(mass_matrix[:6, :6])
        ours = robot.model.crb_inertia(q, base, frame="base")
        assert_close(ours, ref, what=f"{robot.name} CRB inertia (base)")


def test_crb_centroidal_is_ccrba(robot, states):
    """About the CoM with world axes = Pinocchio's centroidal composite inertia
    ``Ig`` (ccrba), reordered angular-first: block-diagonal ``diag(I_G, M 1)``."""
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        pin.ccrba(pm, pd, robot.pin_q(q, base), np.zeros(pm.nv))
        ref = pin_inertia_to_ours(pd.Ig.matrix())
        ours = robot.model.crb_inertia(q, base, frame="centroidal")
        assert_close(ours, ref, what=f"{robot.name} CRB inertia (centroidal)")
        # the coupling blocks vanish at the CoM
        assert np.abs(ours[:3, 3:]).max() <= RTOL * np.abs(ours).max()


def test_crb_structure_eq9(robot, states):
    """Our world inertia has the block form of eq. 9 with our own mass and CoM:
    ``[[I, m S(c)], [-m S(c), m 1]]``, symmetric, positive definite."""
    model = robot.model
    for q, base in states:
        ours = model.crb_inertia(q, base, frame="world")
        mass, c = model.total_mass, model.com(q, base)
        assert_close(ours, ours.T, what="symmetry")
        assert_close(ours[3:, 3:], mass * np.eye(3), what="m 1 block")
        assert_close(ours[:3, 3:], mass * skew(c), what="m S(c) block")
        assert np.linalg.eigvalsh(ours).min() > 0


def test_frames_consistent_by_transform(robot, states):
    """World inertia = Ad*_{T0^-1} (base inertia) Ad_{T0^-1} (eq. 10)."""
    model = robot.model
    for q, base in states:
        world = model.crb_inertia(q, base, frame="world")
        in_base = model.crb_inertia(q, base, frame="base")
        # Ad of the transform base_from_world, angular-first
        inv = np.linalg.inv(base)
        rot, p = inv[:3, :3], inv[:3, 3]
        ad = np.block([[rot, np.zeros((3, 3))], [skew(p) @ rot, rot]])
        assert_close(ad.T @ in_base @ ad, world, what=f"{robot.name} base->world")


def test_crb_lists_accepted(robot, states):
    """Any float array-like works: lists, int arrays, Fortran order."""
    q, base = states[1]
    ref = robot.model.crb_inertia(q, base, frame="world")
    assert_close(robot.model.crb_inertia(list(q), base.tolist(), frame="world"), ref)
    assert_close(robot.model.crb_inertia(q, np.asfortranarray(base), frame="world"), ref)
    assert_close(robot.model.crb_inertia(np.zeros(robot.nq, dtype=int), np.eye(4, dtype=int)),
                 robot.model.crb_inertia(np.zeros(robot.nq), np.eye(4)))


@pytest.mark.parametrize("frame", ["world", "base", "centroidal"])
def test_crb_frames_valid_and_distinct(talos, rng, frame):
    from oracle import random_base

    q, base = talos.random_q(rng), random_base(rng)
    mat = talos.model.crb_inertia(q, base, frame=frame)
    assert mat.shape == (6, 6) and np.all(np.isfinite(mat))
    others = {"world", "base", "centroidal"} - {frame}
    for other in others:
        assert rel_diff(mat, talos.model.crb_inertia(q, base, frame=other)) > 1e-3


def rel_diff(a, b):
    return np.linalg.norm(a - b) / max(1.0, np.linalg.norm(b))
