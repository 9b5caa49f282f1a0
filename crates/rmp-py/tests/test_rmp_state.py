"""The 11 RMP coordinates (Table 1): they reconstruct the CoM and the centroidal
inertia (Pinocchio) to 1e-9, semi-axes agree with the radii, and the state is
continuous along a trajectory (issue 4 acceptance)."""

import numpy as np
import pytest

import rmp
from oracle import assert_close, pin, random_base


def euler_zyx(alpha, beta, gamma):
    ca, sa, cb, sb, cg, sg = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cg, -sg], [0, sg, cg]])
    return rz @ ry @ rx


def reconstruct(mass, coords):
    """CoM, CoP and centroidal inertia from the 11 coordinates alone (default ground)."""
    r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, x_cop, y_cop = coords
    cop = np.array([x_cop, y_cop, 0.0])
    com = cop + r_l * np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)])
    rot = euler_zyx(alpha, beta, gamma)
    inertia = sum(mass / 3 * r * r * (np.eye(3) - np.outer(rot[:, k], rot[:, k])) for k, r in enumerate((r1, r2, r3)))
    return com, cop, inertia, rot


def pin_com_inertia(robot, q, base):
    pm, pd = robot.pmodel, robot.pin_data()
    pin.ccrba(pm, pd, robot.pin_q(q, base), np.zeros(pm.nv))
    return np.array(pd.com[0]), np.array(pd.Ig.inertia)


def cop_near(com, rng):
    return np.array([com[0] + rng.uniform(-0.1, 0.1), com[1] + rng.uniform(-0.1, 0.1), 0.0])


def test_coordinates_reconstruct_com_and_inertia(robot, states, rng):
    mass = robot.model.total_mass
    for q, base in states:
        com_ref, ig_ref = pin_com_inertia(robot, q, base)
        cop = cop_near(com_ref, rng)
        s = robot.model.rmp_state(q, base, cop=cop)
        c = s.coordinates
        assert c.shape == (11,)
        com, cop2, inertia, rot = reconstruct(mass, c)
        assert_close(com, com_ref, what=f"{robot.name} CoM from the coordinates")
        assert_close(cop2, cop, what="CoP")
        assert_close(inertia, ig_ref, what=f"{robot.name} inertia from the coordinates")
        assert_close(rot, s.rotation, what="R = Rz Ry Rx")
        assert_close(s.semi_axes, np.sqrt(5.0 / 3.0) * s.radii, what="a_k = sqrt(5/3) r_k")
        assert_close(s.com, com_ref)
        assert_close(s.centroidal_inertia(), ig_ref)
        assert abs(s.leg_length - np.linalg.norm(com_ref - cop)) <= 1e-12 * max(1, s.leg_length)
        assert np.array_equal(c, [*s.radii, s.alpha, s.beta, s.gamma, s.leg_length, s.theta, s.phi, s.x_cop, s.y_cop])
        # the ellipsoid semi-axes are those of equimomental_ellipsoid, up to order
        a, _ = robot.model.equimomental_ellipsoid(q, base)
        assert_close(np.sort(s.semi_axes), np.sort(a))


def test_matches_rmp3d_model(humanoid, rng):
    """The coordinates mean the same thing to the 3D RMP model (rmp.Rmp3d)."""
    q, base = np.zeros(humanoid.nq), random_base(rng)
    com = humanoid.model.com(q, base)
    s = humanoid.model.rmp_state(q, base, cop=cop_near(com, rng))
    pend = rmp.Rmp3d(mass=humanoid.model.total_mass)
    assert_close(pend.com_position(s.coordinates), s.com)
    assert_close(pend.centroidal_inertia(s.coordinates), s.centroidal_inertia())


def test_upright_default_order(humanoid):
    """Without a previous state an upright robot gets R near the identity and
    its long vertical axis third."""
    q, base = np.zeros(humanoid.nq), np.eye(4)
    base[2, 3] = 0.68  # soles on the ground
    com = humanoid.model.com(q, base)
    s = humanoid.model.rmp_state(q, base, cop=[com[0], com[1], 0.0])
    assert abs(s.theta - np.pi / 2) < 1e-12 and abs(s.leg_length - com[2]) < 1e-12
    assert s.rotation[2, 2] > 0.99
    assert s.radii[2] > s.radii[0] and s.radii[2] > s.radii[1]


def test_continuity_along_trajectory(talos, rng):
    """Consecutive samples: no axis flips or swaps, angles unwrapped."""
    q0, base0 = talos.random_q(rng), random_base(rng, 0.2)
    q1 = talos.random_q(rng)
    prev, prev_rot = None, None
    steps = 400
    for k in range(steps + 1):
        t = k / steps
        q = (1 - t) * q0 + t * q1
        base = base0.copy()
        yaw = 4.0 * np.pi * t  # two full turns: angles must unwrap
        base[:3, :3] = euler_zyx(yaw, 0.0, 0.0) @ base0[:3, :3]
        com = talos.model.com(q, base)
        s = talos.model.rmp_state(q, base, cop=[com[0] + 0.05, com[1], 0.0], previous=prev)
        if prev is not None:
            assert np.trace(prev_rot.T @ s.rotation) > 3.0 - 0.05, k  # no flip / swap
            assert np.max(np.abs(s.coordinates - prev.coordinates)) < 0.2, (k, s.coordinates - prev.coordinates)
        prev, prev_rot = s, s.rotation
    # two turns of heading show up unwrapped in alpha (about 4 pi in total)
    first = talos.model.rmp_state(q0, base0, cop=[talos.model.com(q0, base0)[0] + 0.05, talos.model.com(q0, base0)[1], 0.0])
    assert abs((prev.alpha - first.alpha) - 4.0 * np.pi) < 1.0


def test_cop_off_ground(humanoid):
    with pytest.raises(ValueError, match="ground plane|off"):
        humanoid.model.rmp_state(np.zeros(humanoid.nq), np.eye(4), cop=[0.0, 0.0, 0.3])


def test_coordinate_names():
    assert rmp.RmpState.coordinate_names == ["r1", "r2", "r3", "alpha", "beta", "gamma", "r_l", "theta", "phi",
                                             "x_cop", "y_cop"]
