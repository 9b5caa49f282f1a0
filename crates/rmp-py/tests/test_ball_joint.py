"""Ball joints against MuJoCo (and Pinocchio's JointModelSpherical).

The model is crates/rmp-core/tests/data/ball_walker.xml: a floating walker
with seven ball joints (anchors off the body origin, one after a slide in its
body, one before a slide), a mesh geom and sites named like their bodies.

Conventions mapped here: rmp's q is MuJoCo's qpos[7:] with each hinge/slide
entry minus its qpos0 and each ball joint's quaternion (w, x, y, z) as it is;
rmp's qd is MuJoCo's qvel[6:] unchanged (a ball joint's three entries are the
child-frame angular velocity in both). The free joint: MuJoCo's qvel is
[world linear velocity; body angular velocity], rmp's base twist the body
twist [omega_b; R^T v_world], so nu_rmp = P nu_mj, and MuJoCo's mass matrix,
Jacobians and forces are P^T M P, J P and P^T tau.
"""

import os

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

import rmp  # noqa: E402

WALKER = os.path.join(os.path.dirname(__file__), "..", "..", "rmp-core", "tests", "data", "ball_walker.xml")
TOL = 1e-9


@pytest.fixture(scope="module")
def walker():
    mj = mujoco.MjModel.from_xml_path(WALKER)
    return rmp.Model.from_mjcf(WALKER), mj, mujoco.MjData(mj)


def quat_mat(quat):
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(quat, float))
    return r.reshape(3, 3)


def random_state(mj, d, rng):
    """Random qpos (unit quaternions, hinges and slides around qpos0), qvel."""
    d.qpos[:] = mj.qpos0
    for j in range(mj.njnt):
        adr = mj.jnt_qposadr[j]
        if mj.jnt_type[j] in (mujoco.mjtJoint.mjJNT_FREE, mujoco.mjtJoint.mjJNT_BALL):
            at = adr + (3 if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE else 0)
            quat = rng.normal(size=4)
            d.qpos[at : at + 4] = quat / np.linalg.norm(quat)
            if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                d.qpos[adr : adr + 3] = rng.normal(size=3)
        else:
            d.qpos[adr] += rng.uniform(-1.2, 1.2)
    d.qvel[:] = rng.normal(size=mj.nv)
    mujoco.mj_forward(mj, d)


def rmp_inputs(mj, d):
    """(q, base, qd, base_twist) of MuJoCo's state."""
    q = []
    for j in range(1, mj.njnt):
        adr = mj.jnt_qposadr[j]
        if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            q.extend(d.qpos[adr : adr + 4])
        else:
            q.append(d.qpos[adr] - mj.qpos0[adr])
    base = np.eye(4)
    base[:3, :3] = quat_mat(d.qpos[3:7])
    base[:3, 3] = d.qpos[:3]
    twist = np.concatenate([d.qvel[3:6], base[:3, :3].T @ d.qvel[:3]])
    return np.array(q), base, d.qvel[6:].copy(), twist


def free_map(base, nv):
    """P with nu_rmp = P nu_mj."""
    p = np.eye(nv)
    p[:6, :6] = 0.0
    p[:3, 3:6] = np.eye(3)
    p[3:6, :3] = base[:3, :3].T
    return p


def test_structure_follows_mujoco(walker):
    m, mj, _ = walker
    assert (m.nq, m.nqdot, m.nv) == (mj.nq - 7, mj.nv - 6, mj.nv)
    names, velocities = [], []
    for j in range(1, mj.njnt):
        name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j)
        if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            names += [f"{name}_q{c}" for c in "wxyz"]
            velocities += [f"{name}_w{c}" for c in "xyz"]
        else:
            names.append(name)
            velocities.append(name)
    assert m.joint_names == names
    assert m.velocity_names == velocities
    neutral = m.neutral()
    assert neutral.shape == (m.nq,)
    # MuJoCo's qpos0 of the joints, as rmp's q: the same configuration.
    q0 = [1.0 if n.endswith("_qw") else 0.0 for n in names]
    np.testing.assert_array_equal(neutral, q0)


def test_poses_com_inertia_and_momentum_match_mujoco(walker):
    m, mj, d = walker
    rng = np.random.default_rng(1)
    total = mj.body_mass[1:].sum()
    for _ in range(10):
        random_state(mj, d, rng)
        q, base, qd, twist = rmp_inputs(mj, d)
        for b in range(1, mj.nbody):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
            pose = m.frame_pose(name, q, base)
            np.testing.assert_allclose(pose[:3, 3], d.xpos[b], atol=TOL, err_msg=name)
            np.testing.assert_allclose(pose[:3, :3], d.xmat[b].reshape(3, 3), atol=TOL, err_msg=name)
        for s in range(mj.nsite):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s)
            frame = name if name not in {"pelvis", "torso", "left_foot"} else f"site:{name}"
            pose = m.frame_pose(frame, q, base)
            np.testing.assert_allclose(pose[:3, 3], d.site_xpos[s], atol=TOL, err_msg=name)
            np.testing.assert_allclose(pose[:3, :3], d.site_xmat[s].reshape(3, 3), atol=TOL, err_msg=name)
        com = d.subtree_com[1]
        np.testing.assert_allclose(m.com(q, base), com, atol=TOL)
        inertia, momentum, cmm = np.zeros((3, 3)), np.zeros(6), np.zeros((6, mj.nv))
        jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
        for b in range(1, mj.nbody):
            r = d.ximat[b].reshape(3, 3)
            i_world = r @ np.diag(mj.body_inertia[b]) @ r.T
            off, mass = d.xipos[b] - com, mj.body_mass[b]
            inertia += i_world + mass * (off @ off * np.eye(3) - np.outer(off, off))
            mujoco.mj_jac(mj, d, jacp, jacr, d.xipos[b], b)
            cmm[:3] += i_world @ jacr + mass * np.cross(off, jacp.T).T
            cmm[3:] += mass * jacp
        momentum = cmm @ d.qvel
        crb = m.crb_inertia(q, base, "centroidal")
        np.testing.assert_allclose(crb[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(crb[3:, 3:], total * np.eye(3), atol=TOL)
        p = free_map(base, mj.nv)
        np.testing.assert_allclose(m.centroidal_momentum_matrix(q, base) @ p, cmm, atol=TOL)
        np.testing.assert_allclose(m.centroidal_momentum(q, base, qd, twist), momentum, atol=TOL)


def test_jacobians_match_mujoco(walker):
    m, mj, d = walker
    rng = np.random.default_rng(2)
    jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
    for _ in range(5):
        random_state(mj, d, rng)
        q, base, _, _ = rmp_inputs(mj, d)
        p = free_map(base, mj.nv)
        mujoco.mj_jacSubtreeCom(mj, d, jacp, 1)
        np.testing.assert_allclose(m.com_jacobian(q, base) @ p, jacp, atol=TOL)
        for b in range(1, mj.nbody):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
            mujoco.mj_jacBody(mj, d, jacp, jacr, b)
            rt = d.xmat[b].reshape(3, 3).T
            want = np.vstack([rt @ jacr, rt @ jacp])  # the body twist [omega_b; v_b]
            np.testing.assert_allclose(m.frame_jacobian(name, q, base) @ p, want, atol=TOL, err_msg=name)


def test_mass_matrix_and_bias_forces_match_mujoco(walker):
    """mj_fullM = P^T M P; qfrc_bias = P^T tau with tau rmp's inverse dynamics at
    MuJoCo's zero acceleration, which for rmp's base is dP/dt nu_mj =
    [0; -omega_b x (R^T v_world)] (rmp's linear base velocity turns with the body)."""
    m, mj, d = walker
    rng = np.random.default_rng(3)
    gravity = mj.opt.gravity.copy()
    for _ in range(10):
        random_state(mj, d, rng)
        q, base, qd, twist = rmp_inputs(mj, d)
        p = free_map(base, mj.nv)
        full = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, full, d.qM)
        mass = m.mass_matrix(q, base)
        np.testing.assert_allclose(p.T @ mass @ p, full, atol=TOL)
        base_acc = np.concatenate([np.zeros(3), -np.cross(twist[:3], twist[3:])])
        tau = m.inverse_dynamics(q, base, qd, twist, np.zeros(m.nqdot), base_acc, gravity=gravity)
        np.testing.assert_allclose(p.T @ tau, d.qfrc_bias, atol=1e-8)


def test_non_unit_quaternions_and_wrong_lengths_are_input_errors(walker):
    m, _, _ = walker
    q = m.neutral()
    with pytest.raises(rmp.InputError, match=r"q must have .*33.*got.*26"):
        m.com(q[: m.nqdot], np.eye(4))
    bad = q.copy()
    bad[4] = 0.5  # the neck's w
    with pytest.raises(rmp.InputError, match=r"ball joint 'neck'.*norm 0\.5"):
        m.com(bad, np.eye(4))
    with pytest.raises(rmp.InputError, match=r"qd must have .*26.*got.*33.*nq = 33"):
        m.centroidal_momentum(q, np.eye(4), np.zeros(m.nq), np.zeros(6))
