"""rmp.control.TorqueBalanceController (Rust's whole torque-level loop) on the
shipped humanoid standing on both soles: Newton-Euler by Pinocchio's rnea, the
URDF's effort limits, the soles' friction and CoP bounds recomputed from the
wrenches, a step started by a fast CoM and none without stepping, the same bits
from the same run, and every bad input named."""

import numpy as np
import pytest

import rmp
from oracle import SWAP6, load_robot, pin
from test_control_torque import efforts

control = rmp.control
SOLE = [(0.1, 0.05), (-0.1, 0.05), (-0.1, -0.05), (0.1, -0.05)]
SOLES = ("left_sole", "right_sole")
FRICTION, MIN_FORCE = 0.7, 5.0


@pytest.fixture(scope="module")
def robot():
    return load_robot("humanoid")


def standing(robot):
    """The zero pose with both soles on the floor z = 0."""
    base = np.eye(4)
    base[2, 3] = 0.9
    base[2, 3] -= robot.model.frame_pose("left_sole", np.zeros(robot.nq), base)[2, 3]
    return np.zeros(robot.nq), base


def controller(robot, **kw):
    q, base = standing(robot)
    feet = [control.FootConfig(f, SOLE) for f in SOLES]
    config = control.StepConfig.from_model(robot.model, q, base, *feet, control.StepParams())
    return control.TorqueBalanceController(robot.model, config, friction=FRICTION, min_normal_force=MIN_FORCE, **kw)


def state(robot, forward_speed=0.0):
    q, base = standing(robot)
    return control.TorqueState(q, base, np.zeros(robot.nq), np.array([0, 0, 0, forward_speed, 0, 0.0]))


def rnea_residual(robot, st, sol):
    """rnea(q, v, nu_dot) - ([0; tau] + sum_c J_c^T w_c), and rnea's norm."""
    pm, pd = robot.pmodel, robot.pin_data()
    pq = robot.pin_q(st.q, st.base)
    rnea = pin.rnea(pm, pd, pq, robot.pin_v(st.qdot, st.v0), robot.pin_v(sol.nu_dot[6:], sol.nu_dot[:6]))
    force = robot.pin_columns_to_ours(np.asarray(rnea)[None, :])[0]
    pin.computeJointJacobians(pm, pd, pq)
    pin.updateFramePlacements(pm, pd)
    contact = sum(robot.pin_columns_to_ours(SWAP6 @ pin.getFrameJacobian(pm, pd, robot.pin_frame_id(s), pin.LOCAL)).T @ w
                  for s, w in zip(SOLES, sol.wrenches))
    return force - contact - np.concatenate([np.zeros(6), sol.tau]), np.linalg.norm(force)


def test_ticks_meet_newton_euler_and_the_contact_limits(robot):
    """At rest, then moving forward at 0.3 m/s: Pinocchio's rnea equals [0; tau] + J_c^T w to
    1e-9; the torques are within the URDF's efforts; each held sole pushes at least the least
    normal force, inside its friction pyramids, with its CoP inside the 0.2 x 0.1 m sole."""
    ctl = controller(robot)
    limit = efforts(robot)
    for k, speed in enumerate((0.0, 0.3)):
        st = state(robot, speed)
        sol = ctl.tick(k * ctl.dt, st)
        residual, scale = rnea_residual(robot, st, sol)
        assert np.abs(residual).max() <= 1e-9 * scale
        assert np.all(np.abs(sol.tau) <= limit * (1 + 1e-9))
        assert ctl.contact_active == [True, True]
        for w, cop in zip(sol.wrenches, sol.cop):
            tau, f = w[:3], w[3:]
            assert f[2] >= MIN_FORCE * (1 - 1e-9)
            # the corner pyramids: mu / sqrt(2) per axis
            assert max(abs(f[0]), abs(f[1])) <= FRICTION / np.sqrt(2) * f[2] + 1e-9
            # the CoP from the wrench at the frame's origin: tau_x = y f_z, tau_y = -x f_z
            x, y = -tau[1] / f[2], tau[0] / f[2]
            np.testing.assert_allclose(cop, [x, y], atol=1e-12)
            assert abs(x) <= 0.1 + 1e-9 and abs(y) <= 0.05 + 1e-9


def test_a_fast_com_starts_a_step_and_stance_balance_does_not(robot):
    """After a tick at rest (its desired CoM the measured one), 0.8 m/s forward makes the planner
    start a step: that foot is released (its wrench zero), the swing is the planner's and the desired
    CoM is the configuration's swing_drop lower; with stepping=False both soles stay held."""
    ctl = controller(robot)
    ctl.tick(0.0, state(robot))
    assert ctl.last_event.kind == "none"
    q, base = standing(robot)
    np.testing.assert_allclose(ctl.desired.com, robot.model.com(q, base), atol=1e-12)  # the first tick's
    rest_height = ctl.desired.com[2]
    sol = ctl.tick(ctl.dt, state(robot, 0.8))
    event = ctl.last_event
    assert event.kind == "started" and event.foot in (0, 1)
    # a capture step's swing holds the CoM the configuration's swing_drop lower
    drop = control.StepConfig.from_model(robot.model, q, base, *[control.FootConfig(f, SOLE) for f in SOLES],
                                         control.StepParams()).resolve().swing_drop
    assert drop > 0.03 and ctl.desired.com[2] == pytest.approx(rest_height - drop, abs=1e-12)
    assert ctl.contact_active[event.foot] is False and ctl.contact_active[1 - event.foot] is True
    assert np.all(sol.wrenches[event.foot] == 0.0)
    assert ctl.planner.swing is not None and ctl.planner.swing.step.foot == event.foot
    residual, scale = rnea_residual(robot, state(robot, 0.8), sol)
    assert np.abs(residual).max() <= 1e-9 * scale

    stance = controller(robot, stepping=False)
    for k, speed in enumerate((0.0, 0.8)):
        stance.tick(k * stance.dt, state(robot, speed))
        assert stance.last_event.kind == "none" and stance.contact_active == [True, True]


def test_the_same_run_gives_the_same_bits(robot):
    runs = []
    for _ in range(2):
        ctl = controller(robot, upright="torso")
        runs.append([ctl.tick(k * ctl.dt, state(robot, v)).tau for k, v in enumerate((0.0, 0.4, 0.8))])
    for a, b in zip(*runs):
        assert np.array_equal(a, b)


def test_bad_settings_and_states_are_named(robot):
    with pytest.raises(rmp.InputError, match="dt"):
        controller(robot, dt=0.0)
    with pytest.raises(rmp.InputError, match="swing_weight"):
        controller(robot, swing_weight=-1.0)
    with pytest.raises(rmp.InputError, match="upright stiffness"):
        controller(robot, upright="torso", upright_stiffness=float("nan"))
    with pytest.raises(rmp.Error, match="no_such_frame"):
        controller(robot, upright="no_such_frame")
    ctl = controller(robot)
    ctl.tick(0.0, state(robot))
    with pytest.raises(rmp.InputError, match="stale state"):
        ctl.tick(0.0, state(robot))
    q, base = standing(robot)
    with pytest.raises(rmp.InputError, match="q"):
        ctl.tick(0.1, control.TorqueState(q[:-1], base, np.zeros(robot.nq), np.zeros(6)))
    with pytest.raises(rmp.InputError, match=r"qdot\[2\]"):
        control.TorqueState(q, base, np.array([0, 0, np.nan] + [0.0] * (robot.nq - 3)), np.zeros(6))
    assert "TorqueBalanceController(dt=0.001, stepping=True" in repr(ctl)


def test_settings_in_toml_set_the_hierarchy_and_read_back(robot):
    """from_toml takes every setting (the hierarchy's velocity limit, the QP's contact damping,
    the keywords' ones): the text read back holds them and a controller from it ticks the same
    bits as one from the same text again; a misspelt field and a bad value are named."""
    q, base = standing(robot)
    config = control.StepConfig.from_model(robot.model, q, base, *[control.FootConfig(f, SOLE) for f in SOLES],
                                           control.StepParams())
    text = controller(robot, upright="torso").settings_toml()
    assert "velocity_limit = 5.0" in text and 'frame = "torso"' in text
    text = text.replace("velocity_limit = 5.0", "velocity_limit = 20.0").replace("contact_damping = 20.0",
                                                                                 "contact_damping = 7.5")
    a = control.TorqueBalanceController.from_toml(robot.model, config, text)
    written = a.settings_toml()
    assert "velocity_limit = 20.0" in written and "contact_damping = 7.5" in written and 'frame = "torso"' in written
    b = control.TorqueBalanceController.from_toml(robot.model, config, written)
    for k, v in enumerate((0.0, 0.4, 0.8)):
        assert np.array_equal(a.tick(k * a.dt, state(robot, v)).tau, b.tick(k * b.dt, state(robot, v)).tau)
    with pytest.raises(rmp.InputError, match="velocity_limt"):
        control.TorqueBalanceController.from_toml(robot.model, config, "[hierarchy]\nvelocity_limt = 3.0\n")
    with pytest.raises(rmp.InputError, match="contact_damping"):
        control.TorqueBalanceController.from_toml(robot.model, config, "[qp]\ncontact_damping = -1.0\n")
