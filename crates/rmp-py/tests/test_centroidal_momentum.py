"""Centroidal momentum ``h_G`` and its analytic rate against Pinocchio's
``computeCentroidalMomentumTimeVariation`` (to 1e-8 relative)."""

import numpy as np
import pytest

from oracle import assert_close, pin_centroidal, random_motion

RTOL_RATE = 1e-8


def test_centroidal_momentum(robot, states, rng):
    for q, base in states:
        qd, v0, qdd, a0 = random_motion(robot, rng)
        hg, _, _ = pin_centroidal(robot, q, base, qd, v0, qdd, a0)
        ours = robot.model.centroidal_momentum(q, base, qd, v0)
        assert ours.shape == (6,)
        assert_close(ours, hg, rtol=RTOL_RATE, what=f"{robot.name} h_G")
        # the same as the momentum matrix applied to the velocity
        assert_close(robot.model.centroidal_momentum_matrix(q, base) @ np.concatenate([v0, qd]), ours)


def test_centroidal_momentum_rate(robot, states, rng):
    for q, base in states:
        qd, v0, qdd, a0 = random_motion(robot, rng)
        _, dhg, _ = pin_centroidal(robot, q, base, qd, v0, qdd, a0)
        ours = robot.model.centroidal_momentum_rate(q, base, qd, v0, qdd, a0)
        assert ours.shape == (6,)
        assert_close(ours, dhg, rtol=RTOL_RATE, what=f"{robot.name} dh_G/dt")


def test_rate_is_derivative_along_motion(talos, rng):
    """Independent of Pinocchio's rate: central differences of our h_G along
    ``q(t) = q + qd t + qdd t^2/2``, ``v0(t) = v0 + a0 t``, ``T0(t)`` integrated."""
    from oracle import base_exp, random_base

    q0, base0 = talos.random_q(rng), random_base(rng)
    qd, v0, qdd, a0 = random_motion(talos, rng, 0.5)
    h = 1e-5

    def state(t):
        # base body twist v0 + a0 t: T0(t) = T0 exp(v0 t + a0 t^2 / 2) up to O(t^3) commutators
        xi = v0 * t + 0.5 * a0 * t * t
        return q0 + qd * t + 0.5 * qdd * t * t, base_exp(base0, xi), qd + qdd * t, v0 + a0 * t

    hp = talos.model.centroidal_momentum(*state(h))
    hm = talos.model.centroidal_momentum(*state(-h))
    fd = (hp - hm) / (2 * h)
    ours = talos.model.centroidal_momentum_rate(q0, base0, qd, v0, qdd, a0)
    assert np.linalg.norm(ours - fd) <= 1e-6 * max(1.0, np.linalg.norm(fd))


@pytest.mark.parametrize("arg", ["qd", "base_twist", "qdd", "base_acc"])
def test_bad_rates(humanoid, arg):
    n = humanoid.nq
    args = dict(qd=np.zeros(n), base_twist=np.zeros(6), qdd=np.zeros(n), base_acc=np.zeros(6))
    args[arg] = np.zeros(3)
    with pytest.raises(ValueError, match=rf"{arg} must have shape"):
        humanoid.model.centroidal_momentum_rate(np.zeros(n), np.eye(4), **args)
    args[arg] = np.full(6 if "base" in arg else n, np.nan)
    with pytest.raises(ValueError, match=rf"{arg}.*finite"):
        humanoid.model.centroidal_momentum_rate(np.zeros(n), np.eye(4), **args)
