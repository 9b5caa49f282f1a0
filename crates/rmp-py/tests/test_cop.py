"""CoP, ground reaction force and normal moment (appendix 8.1) from Pinocchio's
centroidal momentum rate (to 1e-8 relative)."""

import numpy as np
import pytest

import rmp
from oracle import assert_close, pin_centroidal, random_motion, reference_cop

RTOL = 1e-8


def support_motion(rng, robot, scale=0.3):
    """A random state whose vertical reaction is positive (the robot pushes)."""
    return random_motion(robot, rng, scale)


@pytest.mark.parametrize("ground", [
    dict(),
    dict(gravity=(0.3, -0.2, -9.7), normal=(0.1, -0.05, 1.0), ground_height=0.05),
])
def test_cop_vs_pinocchio(robot, states, rng, ground):
    gravity = ground.get("gravity", (0.0, 0.0, -9.81))
    normal = ground.get("normal", (0.0, 0.0, 1.0))
    height = ground.get("ground_height", 0.0)
    mass = robot.model.total_mass
    for q, base in states:
        qd, v0, qdd, a0 = support_motion(rng, robot)
        _, dhg, com = pin_centroidal(robot, q, base, qd, v0, qdd, a0)
        cop, f_r, m_n = robot.model.center_of_pressure(q, base, qd, v0, qdd, a0, **ground)
        ref_cop, ref_f, ref_mn = reference_cop(mass, com, dhg, gravity, normal, height)
        assert_close(f_r, ref_f, rtol=RTOL, what="f_r")
        assert_close(cop, ref_cop, rtol=RTOL, what="CoP")
        assert abs(m_n - ref_mn) <= RTOL * max(1.0, abs(ref_mn), np.linalg.norm(dhg[:3]))
        n = np.asarray(normal) / np.linalg.norm(normal)
        assert abs(n @ cop - height) <= 1e-12 * max(1.0, np.linalg.norm(cop))


def test_static_cop_under_com(humanoid):
    q, base = np.zeros(humanoid.nq), np.eye(4)
    base[:3, 3] = [0.2, -0.1, 0.7]
    zero_n, zero6 = np.zeros(humanoid.nq), np.zeros(6)
    cop, f_r, m_n = humanoid.model.center_of_pressure(q, base, zero_n, zero6, zero_n, zero6)
    com = humanoid.model.com(q, base)
    assert np.allclose(cop, [com[0], com[1], 0.0], atol=1e-12)
    assert np.allclose(f_r, [0, 0, humanoid.model.total_mass * 9.81], rtol=1e-12)
    assert abs(m_n) < 1e-9


def test_flight_has_no_cop(humanoid):
    """In free fall the ground reaction vanishes: an explicit error, no inf/NaN."""
    q, base = np.zeros(humanoid.nq), np.eye(4)
    zero_n, zero6 = np.zeros(humanoid.nq), np.zeros(6)
    falling = np.array([0, 0, 0, 0, 0, -9.81])  # base (and, joints frozen, CoM) accelerating at g
    with pytest.raises(rmp.UndefinedError, match="push|flight|center of pressure"):
        humanoid.model.center_of_pressure(q, base, zero_n, zero6, zero_n, falling)
    # also a subclass of ValueError
    with pytest.raises(ValueError):
        humanoid.model.center_of_pressure(q, base, zero_n, zero6, zero_n, 2 * falling)


def test_bad_ground(humanoid):
    q, zero_n, zero6 = np.zeros(humanoid.nq), np.zeros(humanoid.nq), np.zeros(6)
    with pytest.raises(ValueError, match="normal"):
        humanoid.model.center_of_pressure(q, np.eye(4), zero_n, zero6, zero_n, zero6, normal=(0, 0, 0))
    with pytest.raises(ValueError, match="gravity"):
        humanoid.model.center_of_pressure(q, np.eye(4), zero_n, zero6, zero_n, zero6, gravity=(0, np.nan, 0))
    with pytest.raises(ValueError, match="ground_height"):
        humanoid.model.center_of_pressure(q, np.eye(4), zero_n, zero6, zero_n, zero6, ground_height=np.inf)
