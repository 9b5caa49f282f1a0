"""The 2D reaction wheel pendulum (eqs. 19-23) and the 3D RMP's dynamics,
against an independent derivation: d'Alembert's principle on the point masses
``Q = sum_i m_i J_i^T (p_i'' + g e_up)``, with the positions written here from
the geometry and differentiated numerically (test side only)."""

import numpy as np
import pytest

import rmp

M, G = 55.0, 9.81


# ---------------------------------------------------------------------------
# independent point-mass models
# ---------------------------------------------------------------------------
def rwp_points(x):
    """2D: leg at elevation theta from the CoP (origin), bar at theta + alpha."""
    theta, alpha, r_l, r = x
    com = r_l * np.array([np.cos(theta), np.sin(theta)])
    bar = r * np.array([np.cos(theta + alpha), np.sin(theta + alpha)])
    return np.array([com + bar, com - bar]), np.array([M / 2, M / 2])


def euler_zyx(alpha, beta, gamma):
    ca, sa, cb, sb, cg, sg = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cg, -sg], [0, sg, cg]])
    return rz @ ry @ rx


def rmp3d_points(x):
    """3D (Table 1): CoM = CoP + r_l u(theta, phi); six masses M/6 at CoM +- r_k R e_k."""
    r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, x_cop, y_cop = x
    u = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), np.sin(theta)])
    com = np.array([x_cop, y_cop, 0.0]) + r_l * u
    rot = euler_zyx(alpha, beta, gamma)
    pts = []
    for k, rk in enumerate((r1, r2, r3)):
        pts += [com + rk * rot[:, k], com - rk * rot[:, k]]
    return np.array(pts), np.full(6, M / 6)


def dalembert_forces(points, x, xd, xdd, up_axis, h=1e-4):
    """``Q = sum m_i J_i^T (p_i'' + g e_up)`` with ``J_i`` by central differences
    and ``p_i''`` the second derivative along ``x(t) = x + xd t + xdd t^2 / 2``."""
    x, xd, xdd = (np.asarray(a, dtype=float) for a in (x, xd, xdd))
    n = len(x)
    p0, masses = points(x)
    path = lambda t: points(x + xd * t + 0.5 * xdd * t * t)[0]  # noqa: E731
    acc = (path(h) - 2 * p0 + path(-h)) / (h * h)
    acc[:, up_axis] += G
    q = np.zeros(n)
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = h
        jac_j = (points(x + dx)[0] - points(x - dx)[0]) / (2 * h)  # (points, dim)
        q[j] = np.sum(masses[:, None] * jac_j * acc)
    return q


def random_rwp_state(rng):
    x = np.array([rng.uniform(0.3, 2.8), rng.uniform(-3, 3), rng.uniform(0.5, 1.2), rng.uniform(0.1, 0.4)])
    return x, rng.uniform(-2, 2, 4), rng.uniform(-5, 5, 4)


def random_rmp3d_state(rng):
    x = np.concatenate([
        rng.uniform(0.1, 0.4, 3),          # radii
        rng.uniform(-2, 2, 1), rng.uniform(-1.2, 1.2, 1), rng.uniform(-2, 2, 1),  # Euler, |beta| < pi/2
        rng.uniform(0.6, 1.1, 1),          # leg length
        rng.uniform(0.4, 1.3, 1),          # elevation (not vertical)
        rng.uniform(-3, 3, 1),             # azimuth
        rng.uniform(-0.2, 0.2, 2),         # CoP
    ])
    return x, rng.uniform(-1, 1, 11), rng.uniform(-3, 3, 11)


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(1.0, np.linalg.norm(b))


# ---------------------------------------------------------------------------
# 2D
# ---------------------------------------------------------------------------
@pytest.fixture
def rwp():
    return rmp.ReactionWheelPendulum(mass=M, gravity=G)


def test_rwp_inverse_dynamics_independent(rwp, rng):
    for _ in range(20):
        x, xd, xdd = random_rwp_state(rng)
        ours = rwp.inverse_dynamics(x, xd, xdd)
        assert ours.shape == (4,)
        ref = dalembert_forces(rwp_points, x, xd, xdd, up_axis=1)
        assert rel(ours, ref) < 1e-6, (ours, ref)


def test_rwp_printed_equations_20_23(rwp, rng):
    """Eqs. 20-23 as printed (the chapter's alpha is relative to the leg)."""
    x, xd, xdd = random_rwp_state(rng)
    th, al, rl, r = x
    thd, ald, rld, rd = xd
    thdd, aldd, rldd, rdd = xdd
    w = thd + ald
    f_l = M * rldd - M * rl * thd**2 + M * G * np.sin(th)
    f = M * rdd - M * r * w**2
    tau_theta = M * rl**2 * thdd + M * r**2 * (thdd + aldd) + 2 * M * rl * rld * thd + 2 * M * r * rd * w + M * G * rl * np.cos(th)
    tau = M * r**2 * (thdd + aldd) + 2 * M * r * rd * w
    assert rel(rwp.inverse_dynamics(x, xd, xdd), [tau_theta, tau, f_l, f]) < 1e-12


def test_rwp_forward_inverts_inverse(rwp, rng):
    for _ in range(20):
        x, xd, xdd = random_rwp_state(rng)
        forces = rwp.inverse_dynamics(x, xd, xdd)
        assert rel(rwp.forward_dynamics(x, xd, forces), xdd) < 1e-10
        mm, b = rwp.mass_matrix(x), rwp.bias_forces(x, xd)
        assert rel(mm @ xdd + b, forces) < 1e-12


def test_rwp_energy_conserved_passive(rwp):
    x0 = np.array([1.2, 0.3, 0.9, 0.25])
    xd0 = np.array([0.4, 0.8, -0.1, 0.05])
    traj = rwp.simulate(x0, xd0, duration=2.0, dt=1e-3)
    assert len(traj) == traj.t.shape[0] == 2001
    assert traj.x.shape == traj.xd.shape == (2001, 4)
    assert traj.t[0] == 0.0 and abs(traj.t[-1] - 2.0) < 1e-12
    assert np.allclose(traj.x[0], x0) and np.allclose(traj.xd[0], xd0)
    e0 = rwp.energy(x0, xd0)
    drift = np.abs(traj.energy - e0).max()
    assert drift <= 1e-6 * max(1.0, abs(e0)), drift
    # the motion is not trivial: the CoM falls under gravity
    assert rwp.com_position(traj.x[-1])[1] < rwp.com_position(x0)[1] - 10.0


def test_rwp_balance_torque(rwp, rng):
    """With tau_theta = 0 and the wheel torque of balance, the leg does not move
    (checked with the independent model); the torque is -M g r_l cos(theta_c)."""
    for _ in range(5):
        theta_c, r_l, r = rng.uniform(0.3, 2.8), rng.uniform(0.5, 1.2), rng.uniform(0.1, 0.4)
        tau = rwp.balance_torque(theta=theta_c, leg_length=r_l)
        assert abs(tau + M * G * r_l * np.cos(theta_c)) < 1e-9
        x = np.array([theta_c, rng.uniform(-3, 3), r_l, r])
        f_l = M * G * np.sin(theta_c)
        xdd = rwp.forward_dynamics(x, np.zeros(4), [0.0, tau, f_l, 0.0])
        assert abs(xdd[0]) < 1e-12 and abs(xdd[2]) < 1e-12
        # independent: these accelerations need tau_theta = 0 and exactly tau
        q = dalembert_forces(rwp_points, x, np.zeros(4), xdd, up_axis=1)
        assert abs(q[0]) < 1e-6 * M * G and abs(q[1] - tau) < 1e-6 * abs(tau) + 1e-6


def test_rwp_forces_callable_and_constant(rwp):
    x0, xd0 = np.array([1.0, 0.0, 1.0, 0.2]), np.zeros(4)
    const = np.array([5.0, -2.0, M * G, 1.0])
    a = rwp.simulate(x0, xd0, duration=0.5, dt=1e-3, forces=const)
    calls = []

    def law(t, x, xd):
        calls.append(t)
        assert x.shape == (4,) and xd.shape == (4,)
        return const

    b = rwp.simulate(x0, xd0, duration=0.5, dt=1e-3, forces=law)
    assert np.array_equal(a.x, b.x) and len(calls) == 4 * 500
    c = rwp.simulate(x0, xd0, duration=0.5, dt=1e-3)
    assert not np.allclose(a.x, c.x)


def test_rwp_callback_error_propagates(rwp):
    class Boom(Exception):
        pass

    def law(t, x, xd):
        if t > 0.1:
            raise Boom("stop")
        return np.zeros(4)

    with pytest.raises(Boom):
        rwp.simulate([1.0, 0, 1.0, 0.2], np.zeros(4), duration=1.0, forces=law)
    with pytest.raises(ValueError, match="forces"):
        rwp.simulate([1.0, 0, 1.0, 0.2], np.zeros(4), duration=1.0, forces=lambda t, x, xd: [1.0, 2.0])


@pytest.mark.parametrize("kwargs", [dict(mass=-1.0), dict(mass=float("nan")), dict(mass=0.0),
                                    dict(mass=1.0, gravity=float("inf"))])
def test_rwp_bad_parameters(kwargs):
    with pytest.raises(ValueError, match="mass|gravity"):
        rmp.ReactionWheelPendulum(**kwargs)


def test_rwp_bad_inputs(rwp):
    with pytest.raises(ValueError, match=r"x must have shape \(4,\), got \(3,\)"):
        rwp.energy(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="xd"):
        rwp.inverse_dynamics(np.ones(4), [0, 0, np.nan, 0], np.zeros(4))
    with pytest.raises(ValueError, match="singular"):
        rwp.forward_dynamics([1.0, 0.0, 0.0, 0.2], np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match="dt"):
        rwp.simulate(np.ones(4), np.zeros(4), duration=1.0, dt=0.0)
    with pytest.raises(ValueError, match="steps|limit"):
        rwp.simulate(np.ones(4), np.zeros(4), duration=1e6, dt=1e-6)


# ---------------------------------------------------------------------------
# 3D
# ---------------------------------------------------------------------------
@pytest.fixture
def rmp3d():
    return rmp.Rmp3d(mass=M, gravity=G)


def test_rmp3d_inverse_dynamics_independent(rmp3d, rng):
    for _ in range(10):
        x, xd, xdd = random_rmp3d_state(rng)
        ours = rmp3d.inverse_dynamics(x, xd, xdd)
        assert ours.shape == (11,)
        ref = dalembert_forces(rmp3d_points, x, xd, xdd, up_axis=2)
        assert rel(ours, ref) < 1e-6, (ours, ref)


def test_rmp3d_geometry(rmp3d, rng):
    x, _, _ = random_rmp3d_state(rng)
    pts, _ = rmp3d_points(x)
    ours = rmp3d.point_mass_positions(x)
    # the same six points (any order)
    for p in pts:
        assert np.min(np.linalg.norm(ours - p, axis=1)) < 1e-12
    assert rel(rmp3d.com_position(x), pts.mean(axis=0)) < 1e-12
    assert rel(rmp3d.body_rotation(x), euler_zyx(*x[3:6])) < 1e-12
    inertia = sum(M / 6 * (p - pts.mean(0)) @ (p - pts.mean(0)) * np.eye(3) - M / 6 * np.outer(p - pts.mean(0), p - pts.mean(0)) for p in pts)
    assert rel(rmp3d.centroidal_inertia(x), inertia) < 1e-12


def test_rmp3d_forward_inverts_inverse(rmp3d, rng):
    for _ in range(10):
        x, xd, xdd = random_rmp3d_state(rng)
        forces = rmp3d.inverse_dynamics(x, xd, xdd)
        out = rmp3d.forward_dynamics(x, xd, forces[:9], cop_acceleration=xdd[9:])
        assert rel(out, xdd) < 1e-8


def test_rmp3d_energy_conserved_passive(rmp3d):
    x0 = np.array([0.3, 0.2, 0.15, 0.2, 0.3, -0.4, 0.9, 1.1, 0.5, 0.0, 0.0])
    xd0 = np.array([0.0, 0.05, 0.0, 0.3, -0.2, 0.4, 0.0, 0.1, 0.2, 0.0, 0.0])
    traj = rmp3d.simulate(x0, xd0, duration=2.0, dt=1e-3)
    assert traj.x.shape == (2001, 11)
    e0 = rmp3d.energy(x0, xd0)
    assert np.abs(traj.energy - e0).max() <= 1e-6 * max(1.0, abs(e0))


def test_rmp3d_simulates_from_upright(rmp3d):
    """theta = pi/2 (forward_dynamics refuses it: phi is undefined there): the
    simulation starts there, conserves energy to 1e-6 over 2 s, and matches
    the independent point-mass picture (ballistic CoM)."""
    x0 = np.array([0.2, 0.3, 0.5, 0.0, 0.0, 0.0, 0.9, np.pi / 2, 0.0, 0.0, 0.0])
    xd0 = np.array([0.05, -0.02, 0.0, 1.0, 0.5, -0.3, 2.0, 0.2, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="vertical"):
        rmp3d.forward_dynamics(x0, np.zeros(11), np.zeros(9))
    traj = rmp3d.simulate(x0, xd0, duration=2.0, dt=1e-3)
    e0 = rmp3d.energy(x0, xd0)
    assert np.abs(traj.energy - e0).max() <= 1e-6 * abs(e0)
    # the energy of the reported Table 1 states, evaluated independently of the chart
    for k in range(1, len(traj), 199):
        assert abs(rmp3d.energy(traj.x[k], traj.xd[k]) - e0) <= 1e-6 * abs(e0)
    c0 = rmp3d_points(x0)[0].mean(axis=0)
    v0 = (rmp3d_points(x0 + 1e-6 * xd0)[0].mean(axis=0) - rmp3d_points(x0 - 1e-6 * xd0)[0].mean(axis=0)) / 2e-6
    want = c0 + 2.0 * v0 - np.array([0.0, 0.0, 0.5 * G * 4.0])
    assert np.linalg.norm(rmp3d_points(traj.x[-1])[0].mean(axis=0) - want) < 1e-6
