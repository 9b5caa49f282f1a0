"""``Model.kinematics``: the forward kinematics once, several quantities read
from it, each bit-identical to the one-shot method at the same configuration."""

import numpy as np
import pytest

import rmp
from oracle import HUMANOID_URDF


def _configs(model, n, seed):
    """Random joint vectors within the limits and random base poses."""
    rng = np.random.default_rng(seed)
    lim = model.joint_limits
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -np.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], np.pi)
    for _ in range(n):
        axis = rng.normal(size=3)
        angle = np.linalg.norm(axis)
        k = axis / angle
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        base = np.eye(4)
        base[:3, :3] = np.cos(angle) * np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * np.outer(k, k)
        base[:3, 3] = rng.normal(size=3)
        yield rng.uniform(lo, hi), base


@pytest.mark.parametrize("floating_base", [True, False])
def test_every_quantity_equals_the_one_shot_call(floating_base):
    """Each Kinematics method returns exactly (array_equal) what the Model method returns,
    whatever was read before it."""
    m = rmp.Model.from_urdf(HUMANOID_URDF, floating_base=floating_base)
    frames = ["left_sole", "right_sole", m.frame_names[len(m.frame_names) // 2]]
    for q, base in _configs(m, 5, seed=3):
        k = m.kinematics(q, base)
        assert k.model is m
        np.testing.assert_array_equal(k.q, q)
        np.testing.assert_array_equal(k.base, base)
        # Twice, so that the second reads follow every scratch-buffer write.
        for _ in range(2):
            np.testing.assert_array_equal(k.com(), m.com(q, base))
            for frame in ["world", "base", "centroidal"]:
                np.testing.assert_array_equal(k.crb_inertia(frame), m.crb_inertia(q, base, frame))
            for name in frames:
                np.testing.assert_array_equal(k.frame_pose(name), m.frame_pose(name, q, base))
                np.testing.assert_array_equal(k.frame_jacobian(name), m.frame_jacobian(name, q, base))
            np.testing.assert_array_equal(k.com_jacobian(), m.com_jacobian(q, base))
            np.testing.assert_array_equal(k.centroidal_momentum_matrix(), m.centroidal_momentum_matrix(q, base))
            for a, b in zip(k.equimomental_ellipsoid(), m.equimomental_ellipsoid(q, base)):
                np.testing.assert_array_equal(a, b)


def test_one_configuration_is_not_changed_by_calls_at_another():
    """The Model's own workspace is not the Kinematics': a one-shot call elsewhere leaves it alone."""
    m = rmp.Model.humanoid()
    (q1, b1), (q2, b2) = list(_configs(m, 2, seed=5))
    k = m.kinematics(q1, b1)
    before = k.centroidal_momentum_matrix()
    m.centroidal_momentum_matrix(q2, b2)
    np.testing.assert_array_equal(k.centroidal_momentum_matrix(), before)


def test_bad_inputs_are_refused():
    """A wrong-length q or a non-rigid base at creation, an unknown frame at a read: InputError."""
    m = rmp.Model.humanoid()
    with pytest.raises(rmp.InputError, match=r"q must have shape"):
        m.kinematics(np.zeros(m.nq + 1), np.eye(4))
    with pytest.raises(rmp.InputError):
        m.kinematics(np.zeros(m.nq), 2 * np.eye(4))
    with pytest.raises(rmp.InputError):
        m.kinematics(np.full(m.nq, np.nan), np.eye(4))
    k = m.kinematics(np.zeros(m.nq), np.eye(4))
    with pytest.raises(rmp.InputError, match="no_such_frame"):
        k.frame_jacobian("no_such_frame")
