"""Batch variants: ``(N, nq)`` and ``(N, 4, 4)`` in, the single-call
results stacked out, computed in parallel with the GIL released."""

import os
import threading

import numpy as np
import pytest

import rmp
from oracle import random_base


def make_batch(robot, rng, n=37):
    qs = np.array([robot.random_q(rng) for _ in range(n)])
    bases = np.array([random_base(rng) for _ in range(n)])
    return qs, bases


@pytest.fixture
def batch(robot, rng):
    return make_batch(robot, rng)


@pytest.fixture
def talos_batch(talos, rng):
    return make_batch(talos, rng)


def test_com_batch(robot, batch):
    qs, bases = batch
    out = robot.model.com_batch(qs, bases)
    assert out.shape == (len(qs), 3)
    ref = np.array([robot.model.com(q, b) for q, b in zip(qs, bases)])
    assert np.array_equal(out, ref)


@pytest.mark.parametrize("frame", ["world", "base", "centroidal"])
def test_crb_inertia_batch(robot, batch, frame):
    qs, bases = batch
    out = robot.model.crb_inertia_batch(qs, bases, frame=frame)
    assert out.shape == (len(qs), 6, 6)
    ref = np.array([robot.model.crb_inertia(q, b, frame=frame) for q, b in zip(qs, bases)])
    assert np.array_equal(out, ref)


@pytest.mark.parametrize("contacts", [None, "one", "two"])
def test_crb_inertia_jacobian_batch(robot, batch, contacts):
    qs, bases = batch
    c = {None: None, "one": [robot.soles[0]], "two": list(robot.soles)}[contacts]
    out = robot.model.crb_inertia_jacobian_batch(qs, bases, contacts=c, frame="centroidal")
    cols = 6 + robot.nq if c is None else robot.nq
    assert out.shape == (len(qs), 9, cols)
    ref = np.array([robot.model.crb_inertia_jacobian(q, b, contacts=c, frame="centroidal") for q, b in zip(qs, bases)])
    assert np.array_equal(out, ref)


def test_one_base_for_all(talos, talos_batch):
    qs, bases = talos_batch
    out = talos.model.com_batch(qs, bases[0])
    ref = talos.model.com_batch(qs, np.repeat(bases[:1], len(qs), axis=0))
    assert np.array_equal(out, ref)


def test_empty_batch(talos):
    assert talos.model.com_batch(np.zeros((0, talos.nq)), np.zeros((0, 4, 4))).shape == (0, 3)
    assert talos.model.crb_inertia_batch(np.zeros((0, talos.nq)), np.eye(4)).shape == (0, 6, 6)


def test_batch_errors(talos, talos_batch):
    qs, bases = talos_batch
    m = talos.model
    with pytest.raises(ValueError, match=rf"Q must have shape \(N, {talos.nq}\), got \(37, 3\)"):
        m.com_batch(qs[:, :3], bases)
    with pytest.raises(ValueError, match=r"Q must have shape"):
        m.com_batch(qs[0], bases)
    with pytest.raises(ValueError, match=r"bases must have shape \(37, 4, 4\) or \(4, 4\), got \(36, 4, 4\)"):
        m.com_batch(qs, bases[1:])
    bad = qs.copy()
    bad[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"Q\[5, 2\] is not finite"):
        m.crb_inertia_batch(bad, bases)
    bad_bases = bases.copy()
    bad_bases[7, :3, :3] *= 2.0
    with pytest.raises(ValueError, match=r"bases\[7\] is not a rigid transform"):
        m.crb_inertia_jacobian_batch(qs, bad_bases)
    with pytest.raises(ValueError, match="frame"):
        m.crb_inertia_batch(qs, bases, frame="nope")


def test_batch_runs_with_gil_released(talos, rng):
    """Another Python thread makes progress while a large batch runs."""
    n = 20000
    qs = np.array([talos.random_q(rng) for _ in range(200)])
    qs = np.tile(qs, (n // 200, 1))
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(1)
            stop.wait(0.0005)

    t = threading.Thread(target=ticker)
    t.start()
    try:
        talos.model.crb_inertia_jacobian_batch(qs, np.eye(4))
    finally:
        stop.set()
        t.join()
    assert len(ticks) > 3


WALKER = os.path.join(os.path.dirname(__file__), "..", "..", "rmp-core", "tests", "data", "ball_walker.xml")


def random_walker_q(model, rng):
    """Random coordinates, each ball joint's four a random unit quaternion."""
    q = rng.uniform(-1.0, 1.0, size=model.nq)
    for k, name in enumerate(model.joint_names):
        if name.endswith("_qw"):
            q[k : k + 4] /= np.linalg.norm(q[k : k + 4])
    return q


@pytest.mark.parametrize("n", [1, 64, 200])
def test_batch_equals_the_per_configuration_calls_over_several_chunks(robot, rng, n):
    """Beyond one chunk of 64 (200 = three chunks and a remainder of 8, run
    in parallel), every row is the single call's, to the bit."""
    qs, bases = make_batch(robot, rng, n)
    m = robot.model
    assert np.array_equal(m.com_batch(qs, bases), np.array([m.com(q, b) for q, b in zip(qs, bases)]))
    for frame in ["world", "base", "centroidal"]:
        ref = np.array([m.crb_inertia(q, b, frame=frame) for q, b in zip(qs, bases)])
        assert np.array_equal(m.crb_inertia_batch(qs, bases, frame=frame), ref)


def test_batch_of_a_ball_joint_model_and_the_failing_sample_named(rng):
    model = rmp.Model.from_mjcf(WALKER)
    qs = np.array([random_walker_q(model, rng) for _ in range(150)])
    bases = np.array([random_base(rng) for _ in range(150)])
    assert np.array_equal(model.com_batch(qs, bases), np.array([model.com(q, b) for q, b in zip(qs, bases)]))
    ref = np.array([model.crb_inertia(q, b, frame="centroidal") for q, b in zip(qs, bases)])
    assert np.array_equal(model.crb_inertia_batch(qs, bases, frame="centroidal"), ref)
    # A quaternion of norm 2 in sample 130 (the third chunk): that sample is named.
    qs[130, :4] *= 2.0
    with pytest.raises(ValueError, match=r"^sample 130: .*unit quaternion"):
        model.com_batch(qs, bases)


def random_motion(model, rng, qs):
    """Rates, accelerations and base twists for the rows of ``qs``, moderate
    enough that the ground keeps pushing."""
    n = len(qs)
    return (
        rng.uniform(-0.5, 0.5, size=(n, model.nqdot)),
        rng.uniform(-0.2, 0.2, size=(n, 6)),
        rng.uniform(-1.0, 1.0, size=(n, model.nqdot)),
        rng.uniform(-0.5, 0.5, size=(n, 6)),
    )


@pytest.mark.parametrize("sequence", [True, False])
def test_rmp_sample_batch_equals_center_of_pressure_and_rmp_state(robot, rng, sequence):
    """Each row is what center_of_pressure and rmp_state (with qd, and the
    previous row's state when the rows are a sequence) give, over three
    chunks and a remainder; a sample with the base falling faster than gravity
    is the flight state."""
    n = 150
    qs, bases = make_batch(robot, rng, n)
    qds, twists, qdds, accs = random_motion(robot.model, rng, qs)
    accs[70, 3:] = bases[70][:3, :3].T @ np.array([0.0, 0.0, -30.0])  # falling at 3 g: flight
    m = robot.model
    out = m.rmp_sample_batch(qs, bases, qds, twists, qdds, accs, sequence=sequence)
    previous = None
    for i in range(n):
        args = (qs[i], bases[i], qds[i], twists[i], qdds[i], accs[i])
        if i == 70:
            with pytest.raises(rmp.UndefinedError):
                m.center_of_pressure(*args)
            cop = None
        else:
            cop, force, normal_moment = m.center_of_pressure(*args)
            np.testing.assert_allclose(out["force"][i], force, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(out["normal_moment"][i], normal_moment, rtol=1e-12, atol=1e-12)
        s = m.rmp_state(qs[i], bases[i], cop=cop, previous=previous, qd=qds[i], base_twist=twists[i])
        assert out["flight"][i] == s.flight == (i == 70)
        for key in ["com", "cop", "coordinates", "semi_axes", "rotation", "quaternion", "tilt", "angular_momentum", "angular_velocity"]:
            np.testing.assert_allclose(out[key][i], getattr(s, key), rtol=1e-10, atol=1e-10, err_msg=f"{key}[{i}]")
        np.testing.assert_allclose(out["moment_gap"][i], s.moment_gap, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(out["momentum"][i], m.centroidal_momentum(*args[:4]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(out["momentum_rate"][i], m.centroidal_momentum_rate(*args), rtol=1e-12, atol=1e-12)
        previous = s if sequence else None
    assert np.isnan(out["cop"][70]).all() and np.isnan(out["force"][70]).all()
    assert out["coordinates"].shape == (n, 11) and out["rotation"].shape == (n, 3, 3)
    assert out["flight"].dtype == np.bool_


def test_rmp_sample_batch_errors(rng):
    model = rmp.Model.from_mjcf(WALKER)
    n = 100
    qs = np.array([random_walker_q(model, rng) for _ in range(n)])
    bases = np.array([random_base(rng) for _ in range(n)])
    qds, twists, qdds, accs = random_motion(model, rng, qs)
    assert model.rmp_sample_batch(qs, bases, qds, twists, qdds, accs)["com"].shape == (n, 3)
    with pytest.raises(ValueError, match=r"Qd must have shape \(100, %d\)" % model.nqdot):
        model.rmp_sample_batch(qs, bases, qds[:, :-1], twists, qdds, accs)
    with pytest.raises(ValueError, match=r"base_accs must have shape \(100, 6\)"):
        model.rmp_sample_batch(qs, bases, qds, twists, qdds, accs[:50])
    qdds[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"Qdd\[3, 2\] is not finite"):
        model.rmp_sample_batch(qs, bases, qds, twists, qdds, accs)
    qdds[3, 2] = 0.0
    # A quaternion of norm 2 in sample 90 (the second chunk): that sample is named.
    qs[90, :4] *= 2.0
    with pytest.raises(ValueError, match=r"^sample 90: .*unit quaternion"):
        model.rmp_sample_batch(qs, bases, qds, twists, qdds, accs)
