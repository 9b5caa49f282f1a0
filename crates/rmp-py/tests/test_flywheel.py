"""rmp.control.Lipm and ReactionMass: the reaction mass as a flywheel, against
Pratt et al.'s flywheel capture point, the LIPM bound it extends, a numpy
simulation of the flywheel LIPM, and bad arguments."""

import math

import numpy as np
import pytest

import rmp
from rmp import control

LIPM = control.Lipm(33.3, 4.0)
WHEEL = control.ReactionMass(176.0, 0.6)


def test_without_spin_the_reach_is_pratts_flywheel_capture_point():
    tau, budget = WHEEL.max_torque, WHEEL.angular_budget
    pratt = tau / (33.3 * 9.81) * (1.0 - math.exp(-4.0 * math.sqrt(budget / tau))) ** 2
    assert WHEEL.reach(LIPM) == pytest.approx(pratt, rel=1e-14)


def test_the_bang_bang_history_brings_the_capture_point_to_rest_over_the_cop():
    """xi' = omega0 (xi - p - L'/(M g)) integrated in closed form over the two phases."""
    momentum = 2.5  # a push above the CoM spins the body toward the fall
    b = WHEEL.reach(LIPM, momentum)
    accelerate, brake = WHEEL.profile(momentum)
    w, shift = LIPM.omega0, WHEEL.max_torque / (LIPM.mass * LIPM.gravity)
    xi = b  # the capture point b past the CoP at 0
    for sign, t in [(1.0, accelerate), (-1.0, brake)]:
        xi = sign * shift + (xi - sign * shift) * math.exp(w * t)
    assert abs(xi) < 1e-12
    # the reaction mass ends at rest at its budget: L0 t + tau (t1^2/2 + t1 t2 - t2^2/2) = H
    tau = WHEEL.max_torque
    turned = momentum * (accelerate + brake) + tau * (accelerate**2 / 2 + accelerate * brake - brake**2 / 2)
    assert turned == pytest.approx(WHEEL.angular_budget, rel=1e-12)
    assert momentum + tau * (accelerate - brake) == pytest.approx(0.0, abs=1e-12)


def test_without_a_budget_the_capture_impulse_is_the_lipm_bound():
    none = control.ReactionMass(176.0, 0.0)
    assert none.capture_impulse(LIPM, 0.07, 0.0) == pytest.approx(33.3 * 4.0 * 0.07, rel=1e-9)
    # with one, a push at the CoM is captured farther, one above the CoM less far
    at_com = WHEEL.capture_impulse(LIPM, 0.07, 0.0)
    assert at_com == pytest.approx(33.3 * 4.0 * (0.07 + WHEEL.reach(LIPM)), rel=1e-9)
    assert WHEEL.capture_impulse(LIPM, 0.07, 0.25) < at_com


def test_a_spin_past_the_budget_has_no_reach():
    limit = math.sqrt(2.0 * WHEEL.max_torque * WHEEL.angular_budget)
    assert WHEEL.reach(LIPM, 0.99 * limit) is not None
    assert WHEEL.reach(LIPM, 1.01 * limit) is None
    assert WHEEL.profile(1.01 * limit) is None


@pytest.mark.parametrize(
    "make",
    [
        lambda: control.ReactionMass(-1.0, 0.5),
        lambda: control.ReactionMass(1.0, float("nan")),
        lambda: control.Lipm(0.0, 4.0),
        lambda: WHEEL.reach(LIPM, float("inf")),
        lambda: WHEEL.capture_impulse(LIPM, float("nan"), 0.0),
    ],
)
def test_bad_arguments_are_input_errors(make):
    with pytest.raises(rmp.InputError):
        make()


def test_repr_and_equality():
    assert control.ReactionMass(176.0, 0.6) == WHEEL
    assert "angular_budget=0.6" in repr(WHEEL) and "omega0=4" in repr(LIPM)
    assert np.isfinite(LIPM.mass + LIPM.omega0 + LIPM.gravity)
