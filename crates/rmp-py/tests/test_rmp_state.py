"""The 11 RMP coordinates (Table 1): they reconstruct the CoM and the centroidal
inertia (Pinocchio) to 1e-9, semi-axes agree with the radii, and the state is
continuous along a trajectory."""

import numpy as np
import pytest

import rmp
from oracle import assert_close, base_exp, load_robot, pin, random_base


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


# ---- upright, orientation, momentum, flight ---------------------------------

DEMO_LOG = __import__("pathlib").Path(__file__).resolve().parents[3] / "crates" / "rmp-cli" / "data" / "demo.mcap"


def test_angular_velocity_matches_pinocchio(robot, states, rng):
    """``k_G`` is Pinocchio's ``hg`` (ccrba) and ``omega = Ig^-1 k_G`` with its ``Ig``."""
    pm, pd = robot.pmodel, robot.pin_data()
    for q, base in states:
        qd, v0 = rng.normal(size=robot.nq), rng.normal(size=6)
        pin.ccrba(pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0))
        k_ref = np.array(pd.hg.angular)
        ig_ref = np.array(pd.Ig.inertia)
        com = np.array(pd.com[0])
        s = robot.model.rmp_state(q, base, cop=[com[0], com[1] + 0.05, 0.0], qd=qd, base_twist=v0)
        assert_close(s.angular_momentum, k_ref, what=f"{robot.name} k_G")
        assert_close(s.angular_velocity, np.linalg.solve(ig_ref, k_ref), what=f"{robot.name} Ig^-1 k_G")
        # Without velocities there is neither.
        plain = robot.model.rmp_state(q, base, cop=[com[0], com[1] + 0.05, 0.0])
        assert plain.angular_momentum is None and plain.angular_velocity is None
        assert np.array_equal(plain.coordinates, s.coordinates)


def test_rigid_rotation_angular_velocity_is_the_base_rate(humanoid, rng):
    """Joints frozen: the robot is one rigid body turning at ``R0 w0``."""
    q, base = humanoid.random_q(rng), random_base(rng)
    v0 = rng.normal(size=6)
    s = humanoid.model.rmp_state(q, base, qd=np.zeros(humanoid.nq), base_twist=v0)
    assert_close(s.angular_velocity, base[:3, :3] @ v0[:3], what="omega of a rigid robot")
    with pytest.raises(ValueError, match="qd"):
        humanoid.model.rmp_state(q, base, base_twist=v0)


def test_flight_state(humanoid, rng):
    q, base = humanoid.random_q(rng), random_base(rng)
    com = humanoid.model.com(q, base)
    grounded = humanoid.model.rmp_state(q, base, cop=[com[0] + 0.1, com[1], 0.0])
    s = humanoid.model.rmp_state(q, base, previous=grounded)
    assert s.flight and not grounded.flight
    assert np.all(np.isnan(s.cop)) and np.all(np.isnan(s.tilt))
    assert all(np.isnan(x) for x in (s.leg_length, s.theta, s.phi, s.x_cop, s.y_cop))
    assert np.all(np.isnan(s.coordinates[6:])) and np.array_equal(s.coordinates[:6], grounded.coordinates[:6])
    assert np.array_equal(s.com, grounded.com) and np.array_equal(s.quaternion, grounded.quaternion)
    assert "flight" in repr(s)
    # a flight state is a valid previous one
    again = humanoid.model.rmp_state(q, base, cop=[com[0] + 0.1, com[1], 0.0], previous=s)
    assert not again.flight and abs(again.theta - grounded.theta) < 1e-12


def test_quaternion_and_tilt(robot, states, rng):
    for q, base in states:
        com = robot.model.com(q, base)
        cop = cop_near(com, rng)
        s = robot.model.rmp_state(q, base, cop=cop)
        x, y, z, w = s.quaternion
        assert w >= 0.0
        ref = pin.Quaternion(s.rotation)  # Pinocchio's own rotation -> quaternion
        assert_close(abs(np.dot(s.quaternion, [ref.x, ref.y, ref.z, ref.w])), 1.0, what="quaternion")
        u = (com - cop) / np.linalg.norm(com - cop)
        assert_close(s.tilt, u[:2], what="tilt = horizontal part of the unit leg")
        assert_close(s.tilt, np.cos(s.theta) * np.array([np.cos(s.phi), np.sin(s.phi)]), what="tilt from theta, phi")
        # moment gap from Pinocchio's centroidal inertia
        sig = np.linalg.eigvalsh(np.array(pin_com_inertia(robot, q, base)[1]))
        gap = min(sig[1] - sig[0], sig[2] - sig[1]) / sig[2]
        assert abs(s.moment_gap - gap) < 1e-9


def test_upright_ellipsoid_axes_are_stable_under_rounding_noise(humanoid, rng):
    """The upright robot (horizontal axes with rounding-level z) turned by 1e-12 rad: same axes."""
    q, base = np.zeros(humanoid.nq), np.eye(4)
    _, rot0 = humanoid.model.equimomental_ellipsoid(q, base)
    for _ in range(50):
        noisy = base_exp(base, np.concatenate([rng.uniform(-1e-12, 1e-12, 3), np.zeros(3)]))
        _, rot = humanoid.model.equimomental_ellipsoid(q, noisy)
        assert np.max(np.abs(rot - rot0)) < 1e-9
        s = humanoid.model.rmp_state(q, noisy, cop=[0.0, 0.0, 0.0])
        assert np.max(np.abs(s.rotation - np.eye(3))) < 0.2  # near the world axes, no flip


def _unit_step_bound(d0, d1):
    """``|d1/|d1| - d0/|d0|| <= 2 |d1 - d0| / max(|d0|, |d1|)`` (triangle inequality)."""
    return 2.0 * np.linalg.norm(d1 - d0) / max(np.linalg.norm(d0), np.linalg.norm(d1))


def _axes_step_bound(ig0, ig1):
    """A bound on the rotation of the principal frame between two inertias.

    Davis-Kahan: each axis turns by ``sin(angle_k) <= |dI|_2 / delta_k``, with
    ``delta_k`` the distance from ``sigma_k`` to the other moments. A rotation
    by ``psi`` moves some column by a chord ``>= 2 sin(psi/2) sqrt(2/3)``, so
    ``2 sin(psi/2) <= sqrt(3/2) max_k chord_k``. Returns ``psi``.
    """
    s0, s1 = np.linalg.eigvalsh(ig0), np.linalg.eigvalsh(ig1)
    e = np.linalg.norm(ig1 - ig0, 2)
    delta = min(min(abs(s0[k] - s1[j]) for j in range(3) if j != k) for k in range(3))
    sin_k = min(1.0, e / delta)
    chord = 2.0 * np.sin(np.arcsin(sin_k) / 2.0)
    return 2.0 * np.arcsin(min(1.0, np.sqrt(1.5) * chord / 2.0))


def _check_smooth(states, legs, inertias):
    """Every step of tilt, quaternion and Euler angles within the motion's own bound."""
    worst = {"tilt": 0.0, "quaternion": 0.0, "euler": 0.0}
    for k in range(1, len(states)):
        p, s = states[k - 1], states[k]
        tilt_bound = _unit_step_bound(legs[k - 1], legs[k])
        psi = _axes_step_bound(inertias[k - 1], inertias[k])
        # chordal quaternion distance of a rotation by psi: 2 sin(psi / 4)
        q_bound = 2.0 * np.sin(psi / 4.0)
        # Z-Y-X rates from omega: |d(alpha, beta, gamma)| <= (1 + 1/cos(beta)) |omega|
        e_bound = (1.0 + 1.0 / np.cos(s.beta)) * psi
        dt, dq = np.linalg.norm(s.tilt - p.tilt), np.linalg.norm(s.quaternion - p.quaternion)
        de = np.max(np.abs(np.array([s.alpha - p.alpha, s.beta - p.beta, s.gamma - p.gamma])))
        assert dt <= tilt_bound * (1 + 1e-9) + 1e-15, (k, dt, tilt_bound)
        assert dq <= q_bound * 1.05 + 1e-12, (k, dq, q_bound)
        assert de <= e_bound * 1.05 + 1e-12, (k, de, e_bound)
        worst = {
            "tilt": max(worst["tilt"], dt),
            "quaternion": max(worst["quaternion"], dq),
            "euler": max(worst["euler"], de),
        }
    return worst


def _slerp_pose(t, t0, p0, t1, p1):
    """The base pose at ``t`` between tf samples: linear translation, slerp rotation."""
    a = (t - t0) / (t1 - t0)
    out = np.eye(4)
    out[:3, 3] = (1 - a) * p0[:3, 3] + a * p1[:3, 3]
    q0, q1 = pin.Quaternion(p0[:3, :3]), pin.Quaternion(p1[:3, :3])
    out[:3, :3] = q0.slerp(a, q1).matrix()
    return out


def _read_demo(model):
    """``(times s, Q, bases)`` at the demo log's joint-state stamps."""
    reader_mod = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    joints, tfs = [], []
    with open(DEMO_LOG, "rb") as f:
        reader = reader_mod.make_reader(f, decoder_factories=[decoder.DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=["/joint_states", "/tf"]):
            stamp = lambda h: h.stamp.sec + 1e-9 * h.stamp.nanosec  # noqa: E731
            if channel.topic == "/joint_states":
                pos = dict(zip(msg.name, msg.position))
                joints.append((stamp(msg.header), np.array([pos[n] for n in model.joint_names])))
            else:
                for tr in msg.transforms:
                    if tr.header.frame_id == "world" and tr.child_frame_id == "pelvis":
                        r, p = tr.transform.rotation, tr.transform.translation
                        pose = np.eye(4)
                        pose[:3, :3] = pin.Quaternion(r.w, r.x, r.y, r.z).matrix()
                        pose[:3, 3] = [p.x, p.y, p.z]
                        tfs.append((stamp(tr.header), pose))
    tfs.sort(key=lambda x: x[0])
    tf_t = np.array([t for t, _ in tfs])
    times, Q, bases = [], [], []
    for t, q in sorted(joints, key=lambda x: x[0]):
        i = np.searchsorted(tf_t, t)
        if i == 0 or i == len(tf_t):
            continue
        times.append(t)
        Q.append(q)
        bases.append(_slerp_pose(t, tf_t[i - 1], tfs[i - 1][1], tf_t[i], tfs[i][1]))
    return np.array(times), np.array(Q), bases


def _log_se3_body(a, b):
    """``log(a^-1 b)`` angular-first."""
    m = pin.log6(pin.SE3(a[:3, :3], a[:3, 3]).inverse() * pin.SE3(b[:3, :3], b[:3, 3]))
    return np.concatenate([m.angular, m.linear])


def test_demo_log_is_smooth_near_upright(humanoid):
    """Along the shipped demo log (a standing sway with theta up to ~pi/2),
    each sample-to-sample change of tilt, quaternion and Euler angles stays
    within the bound the motion itself implies: the tilt by
    ``2 |d(r_G - r_P)| / |r_G - r_P|``, the quaternion by ``2 sin(psi/4)`` and
    the Euler angles by ``(1 + 1/cos(beta)) psi``, with ``psi`` the Davis-Kahan
    bound on the principal frame's rotation from Pinocchio's ``Ig`` change.
    The CoP comes from finite-difference velocities and accelerations."""
    model = humanoid.model
    times, Q, bases = _read_demo(model)
    assert len(times) > 100
    qd, qdd = np.gradient(Q, times, axis=0), None
    qdd = np.gradient(qd, times, axis=0)
    v0 = np.zeros((len(times), 6))
    for k in range(1, len(times) - 1):
        v0[k] = _log_se3_body(bases[k - 1], bases[k + 1]) / (times[k + 1] - times[k - 1])
    a0 = np.gradient(v0, times, axis=0)
    states, legs, inertias = [], [], []
    prev = None
    for k in range(2, len(times) - 2):
        cop, _, _ = model.center_of_pressure(Q[k], bases[k], qd[k], v0[k], qdd[k], a0[k])
        s = model.rmp_state(Q[k], bases[k], cop=cop, previous=prev)
        com, ig = pin_com_inertia(humanoid, Q[k], bases[k])
        states.append(s)
        legs.append(com - cop)
        inertias.append(ig)
        prev = s
    thetas = np.array([s.theta for s in states])
    tilts = np.array([np.linalg.norm(s.tilt) for s in states])
    assert thetas.max() > 1.55 and tilts.min() < 0.02, (thetas.max(), tilts.min())
    worst = _check_smooth(states, legs, inertias)
    assert worst["quaternion"] < 0.05 and worst["euler"] < 0.1, worst
    # The symptom before phi was held: phi jumped by up to 1.37 rad per sample
    # and wound to -12 rad. Held near upright, it no longer winds (it stays
    # within one turn) and its jumps are bounded by the release rule.
    phis = np.array([s.phi for s in states])
    assert np.ptp(phis) < 2 * np.pi and np.max(np.abs(np.diff(phis))) < 0.5, (np.ptp(phis), np.max(np.abs(np.diff(phis))))
    assert any(s.phi_held for s in states)


@pytest.mark.parametrize("name", ["humanoid", "g1"])
def test_generated_standing_sway_is_smooth(name):
    """A generated sway: the rigid robot (the shipped humanoid, and the Unitree
    G1 of example-robot-data) rocking about its ankle point in a figure-eight
    of 30 mrad, so that the CoM passes right over the fixed CoP, plus a slow
    arm swing that changes the inertia."""
    humanoid = load_robot(name)
    model = humanoid.model
    q0, base0 = np.clip(np.zeros(humanoid.nq), humanoid.lower, humanoid.upper), np.eye(4)
    base0[2, 3] = 0.68
    com0 = model.com(q0, base0)
    pivot = np.array([com0[0], com0[1], 0.0])
    arms = [i for i, n in enumerate(model.joint_names) if "shoulder_pitch" in n]
    states, legs, inertias = [], [], []
    prev, held = None, []
    for k in range(1001):
        t = 2e-3 * k
        ax, ay = 0.03 * np.sin(np.pi * t), 0.03 * (np.sin(2 * np.pi * t + 0.3) - np.sin(0.3))
        rot = pin.exp3(np.array([ax, ay, 0.0]))
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rot, pivot - rot @ pivot
        base = pose @ base0
        q = q0.copy()
        q[arms] = 0.2 * np.sin(0.5 * t)
        s = model.rmp_state(q, base, cop=pivot, previous=prev)
        com, ig = pin_com_inertia(humanoid, q, base)
        states.append(s)
        legs.append(com - pivot)
        inertias.append(ig)
        held.append(s.phi_held)
        prev = s
    assert min(np.linalg.norm(s.tilt) for s in states) < 1e-4
    assert any(held) and not all(held)
    _check_smooth(states, legs, inertias)
