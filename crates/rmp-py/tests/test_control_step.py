"""rmp.control's stepping configuration, step planner and swing on the
shipped humanoid: each value recomputed another way (the LIPM's units by
hand, the CoM and sole heights by rmp's kinematics, finite differences of
the swing path)."""

import math

import numpy as np
import pytest

import rmp
from oracle import load_robot

control = rmp.control
SOLE = [(0.1, 0.05), (-0.1, 0.05), (-0.1, -0.05), (0.1, -0.05)]
STANDING = np.eye(4)
STANDING[2, 3] = 0.9


@pytest.fixture(scope="module")
def robot():
    return load_robot("humanoid")


def standing(robot):
    """The zero pose with both soles on the floor z = 0."""
    base = STANDING.copy()
    base[2, 3] -= robot.model.frame_pose("left_sole", np.zeros(robot.nq), STANDING)[2, 3]
    return np.zeros(robot.nq), base


def config_for(robot, **params):
    q, base = standing(robot)
    feet = [control.FootConfig(f, SOLE) for f in ("left_sole", "right_sole")]
    return control.StepConfig.from_model(robot.model, q, base, *feet, control.StepParams(**params))


def test_config_from_the_robot(robot):
    """The mass is the model's, the leg length the CoM's height above the soles (by rmp's
    CoM and frame poses), gravity standard, the parameters the defaults."""
    config = config_for(robot)
    q, base = standing(robot)
    assert config.mass == pytest.approx(robot.model.total_mass, rel=1e-12)
    assert config.leg_length == pytest.approx(robot.model.com(q, base)[2], abs=1e-12)
    assert config.gravity == 9.81
    assert config.params == control.StepParams()
    assert config.left.frame == "left_sole" and config.left.sole.shape == (4, 2)


def test_toml_round_trip(robot):
    """to_toml then from_toml gives an equal configuration; the text names every field."""
    config = config_for(robot, dwell=0.5, swing_time=0.7)
    text = config.to_toml()
    assert control.StepConfig.from_toml(text) == config
    for name in control.StepParams().as_dict():
        assert name in text
    assert "leg_length" in text and "left_sole" in text


def test_resolve_scales_by_the_lipm_units(robot):
    """Lengths times l, times over omega0 = sqrt(g / l), speeds times sqrt(g l), rates times
    omega0, stiffnesses times omega0^2, the inertia task's weight over (M l)^2: computed here
    by hand for every field."""
    config = config_for(robot, inertia_weight=2.0)
    p, si = config.params.as_dict(), config.resolve()
    l, g = config.leg_length, config.gravity
    omega = math.sqrt(g / l)
    unit = {"first_trigger": 1, "next_trigger": 1, "spin_capture": 1, "min_swing_fraction": 1, "replan_fraction": 1,
            "dwell": 1 / omega, "swing_time": 1 / omega, "touchdown_speed": math.sqrt(g * l),
            "touchdown_rest_speed": math.sqrt(g * l), "swing_feedback": omega, "swing_kd": omega,
            "swing_kp": omega**2, "inertia_weight": 1 / (config.mass * l) ** 2,
            "inertia_stiffness": omega**2, "inertia_damping": omega}
    assert si.omega0 == pytest.approx(omega, rel=1e-15)
    assert (si.mass, si.leg_length) == (config.mass, l)
    for name, value in p.items():
        assert getattr(si, name) == pytest.approx(value * unit.get(name, l), rel=1e-14), name


@pytest.mark.parametrize("make, word", [
    (lambda r: config_for(r, dwell=float("nan")), "dwell"),
    (lambda r: config_for(r, swing_time=-1.0), "swing_time"),
    (lambda r: config_for(r, min_width=2.0, max_width=1.0), "min_width"),
    (lambda r: control.StepParams(not_a_parameter=1.0), "not_a_parameter"),
    (lambda r: control.StepConfig.from_toml("mass = "), "stepping configuration"),
    (lambda r: control.FootConfig("left_sole", [[0, 0, 0]]), "sole"),
    (lambda r: control.StepConfig.from_model(r.model, np.zeros(r.nq), np.eye(4),
                                             control.FootConfig("no_foot", SOLE),
                                             control.FootConfig("right_sole", SOLE)), "no_foot"),
    (lambda r: control.StepConfig(control.FootConfig("a", [(0, 0), (1, 1), (1, 0), (0, 1)]),
                                  control.FootConfig("b", SOLE), 10.0, 1.0), "convex"),
])
def test_bad_configurations_name_the_problem(robot, make, word):
    with pytest.raises(rmp.InputError, match=word):
        make(robot)


def test_swing_path_by_finite_differences():
    """The sampled velocity and acceleration are the path's derivatives (central differences);
    it starts at rest at the start, reaches the target at the end time coming down at the
    touchdown speed; a re-target keeps position, velocity and acceleration continuous."""
    shape = control.SwingShape(0.4, 0.05, 0.2, 0.2)
    swing = control.SwingTrajectory(shape, [0.0, 0.1, 0.0], [0.3, 0.15, -0.01])
    p0, v0, _ = swing.sample(0.0)
    np.testing.assert_allclose(p0, [0.0, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(v0, 0.0, atol=1e-15)
    p1, v1, _ = swing.sample(swing.end_time)
    np.testing.assert_allclose(p1, swing.target, atol=1e-12)
    np.testing.assert_allclose(v1, [0.0, 0.0, -0.2], atol=1e-12)
    h = 1e-5
    for t in (0.05, 0.17, 0.3):
        (pm, vm, _), (p, v, a), (pp, vp, _) = swing.sample(t - h), swing.sample(t), swing.sample(t + h)
        np.testing.assert_allclose(v, (pp - pm) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-5)
    before = swing.sample(0.1)
    swing.retarget(0.1, [0.35, 0.2, -0.01])
    for x, y in zip(before, swing.sample(0.1)):
        np.testing.assert_allclose(x, y, atol=1e-12)
    assert swing.target.tolist() == [0.35, 0.2, -0.01]


def test_touchdown_thresholds():
    """A contact sensor decides where there is one; else the height and the downward speed."""
    t = control.TouchdownThresholds(0.1, 0.005, 0.05)
    assert t.touching(control.FootSignal(True, 1.0, -5.0))
    assert not t.touching(control.FootSignal(False, 0.0, 0.0))
    assert t.touching(control.FootSignal(None, 0.004, -0.01))
    assert not t.touching(control.FootSignal(None, 0.004, -0.1))
    assert not t.landed(0.05, control.FootSignal(True, 0.0, 0.0)) and t.landed(0.1, control.FootSignal(True, 0.0, 0.0))
    assert t.released(control.FootSignal(None, 0.02, 0.0))


def measured(robot, com_velocity, spin=(0.0, 0.0, 0.0)):
    q, base = standing(robot)
    feet = []
    for f in ("left_sole", "right_sole"):
        pose = robot.model.frame_pose(f, q, base)
        feet.append(control.FootState(pose[:3, 3], 0.0, 0.0, True))
    return control.MeasuredState(control.CentroidalState(robot.model.com(q, base), com_velocity, spin), tuple(feet))


def test_capture_point_is_the_flywheel_lipm_formula(robot):
    """c + (v + spin (k x e_z) / (M l)) / omega0, by hand."""
    config = config_for(robot)
    limits = config.resolve()
    state = measured(robot, [0.2, -0.1, 0.0], [1.0, 2.0, 3.0])
    c = state.centroidal
    k = c.angular_momentum
    want = c.com[:2] + (c.com_velocity[:2] + 0.5 * np.array([k[1], -k[0]]) / (config.mass * config.leg_length)) / limits.omega0
    np.testing.assert_allclose(control.capture_point(c, limits, 0.5), want, rtol=1e-14)


def test_planner_steps_when_the_capture_point_leaves_the_feet(robot):
    """At rest: no step. With 0.8 m/s forward the capture point leaves the soles: a capture
    step starts, its target ahead of the stance sole within max_reach and beside it between
    min_width and max_width on the swing foot's side, sink below the floor; the swing is
    then in progress and a landing (contact after the earliest touchdown) ends it."""
    config = config_for(robot)
    limits = config.resolve()
    planner = control.StepPlanner(config)
    assert planner.update(measured(robot, [0.0, 0.0, 0.0]), 0.002).kind == "none"
    pushed = measured(robot, [0.8, 0.0, 0.0])
    event = planner.update(pushed, 0.002)
    assert event.kind == "started" and event.step.kind == control.StepKind.Capture
    foot, target = event.foot, event.step.target
    stance = pushed.feet[1 - foot].position
    dy = (target[1] - stance[1]) * (1 if foot == 0 else -1)
    assert 0.0 < target[0] - stance[0] <= limits.max_reach + 1e-12
    assert limits.min_width - 1e-12 <= dy <= limits.max_width + 1e-12
    assert target[2] == pytest.approx(-limits.sink, abs=1e-12)
    assert planner.swing is not None and planner.steps_taken == 1
    t = 0.0
    while t < limits.min_swing_fraction * limits.swing_time + 0.01:
        event = planner.update(pushed, 0.002)
        t += 0.002
        if event.kind == "landed":
            break
    assert event.kind == "landed" and event.foot == foot and planner.swing is None


def test_hull_and_inside_by_brute_force():
    """convex_hull's vertices are the points that no other triple's triangle contains, and
    inside_convex agrees with every edge's side test."""
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 1, (12, 2))
    hull = control.convex_hull(pts)
    area = 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(hull, np.roll(hull, -1, axis=0)))
    assert area > 0  # counter-clockwise
    for p in pts:
        edges = [(b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) for a, b in zip(hull, np.roll(hull, -1, axis=0))]
        assert min(edges) >= -1e-12
        assert control.inside_convex(hull, p)
    assert not control.inside_convex(hull, [2.0, 0.0])

