"""The equimomental ellipsoid (eq. 18): a uniform solid ellipsoid of the robot's
mass with the robot's centroidal rotational inertia. Checked against Pinocchio's
centroidal inertia ``Ig`` (ccrba)."""

import numpy as np

from oracle import RTOL, assert_close, pin


def pin_centroidal_rotational(robot, q, base):
    pm, pd = robot.pmodel, robot.pin_data()
    pin.ccrba(pm, pd, robot.pin_q(q, base), np.zeros(pm.nv))
    return np.array(pd.Ig.inertia)


def ellipsoid_moments(mass, a):
    """Principal moments of a uniform solid ellipsoid: ``M (a_j^2 + a_k^2) / 5``."""
    a2 = np.asarray(a) ** 2
    return mass / 5.0 * np.array([a2[1] + a2[2], a2[0] + a2[2], a2[0] + a2[1]])


def test_ellipsoid_reproduces_centroidal_inertia(robot, states):
    mass = robot.model.total_mass
    for q, base in states:
        ref = pin_centroidal_rotational(robot, q, base)
        semi_axes, rot = robot.model.equimomental_ellipsoid(q, base)
        assert semi_axes.shape == (3,) and rot.shape == (3, 3)
        assert np.all(semi_axes > 0)
        sigma = ellipsoid_moments(mass, semi_axes)
        # the moments are the eigenvalues of the centroidal inertia
        assert_close(np.sort(sigma), np.linalg.eigvalsh(ref), what=f"{robot.name} eigenvalues")
        # and the columns of R its eigenvectors: R diag(sigma) R^T = I_G
        assert_close(rot @ np.diag(sigma) @ rot.T, ref, what=f"{robot.name} R diag(sigma) R^T")
        # R is a right-handed rotation
        assert_close(rot.T @ rot, np.eye(3), what="R^T R")
        assert abs(np.linalg.det(rot) - 1.0) <= RTOL


def test_ellipsoid_columns_are_eigenvectors(robot, states):
    mass = robot.model.total_mass
    for q, base in states:
        ref = pin_centroidal_rotational(robot, q, base)
        semi_axes, rot = robot.model.equimomental_ellipsoid(q, base)
        sigma = ellipsoid_moments(mass, semi_axes)
        for i in range(3):
            assert_close(ref @ rot[:, i], sigma[i] * rot[:, i], what=f"axis {i}")


def test_ellipsoid_invariant_under_base_translation(talos, rng):
    """The centroidal inertia does not depend on where the robot stands."""
    q = talos.random_q(rng)
    base = np.eye(4)
    a0, r0 = talos.model.equimomental_ellipsoid(q, base)
    base[:3, 3] = [3.0, -2.0, 0.5]
    a1, r1 = talos.model.equimomental_ellipsoid(q, base)
    assert_close(a1, a0, what="semi-axes")
    mass = talos.model.total_mass
    s = ellipsoid_moments(mass, a0)
    assert_close(r1 @ np.diag(s) @ r1.T, r0 @ np.diag(s) @ r0.T, what="inertia")
