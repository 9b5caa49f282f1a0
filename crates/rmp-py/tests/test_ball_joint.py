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
        if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE or mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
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
        mujoco.mj_fullM(mj, d, full)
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


# ---- Pinocchio's JointModelSpherical ------------------------------------------

pin = pytest.importorskip("pinocchio")

#: A floating trunk and a tree of ball joints and a hinge: name, parent, joint
#: (ball or hinge about y), placement in the parent (translation, w x y z).
TREE = [
    ("a", "trunk", "ball", (0.1, 0.2, -0.3), (0.9, 0.1, -0.3, 0.2)),
    ("b", "a", "hinge", (0.0, 0.05, -0.4), (0.8, 0.0, 0.4, -0.1)),
    ("c", "b", "ball", (0.02, 0.0, -0.35), (1.0, 0.0, 0.0, 0.0)),
    ("d", "trunk", "ball", (-0.1, -0.2, 0.25), (0.6, -0.5, 0.2, 0.3)),
]


def random_inertia(rng):
    """mass, CoM, rotational inertia about the CoM (principal moments in [0.05, 0.1])."""
    r, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return rng.uniform(1, 5), rng.uniform(-0.1, 0.1, 3), r @ np.diag(rng.uniform(0.05, 0.1, 3)) @ r.T


def twin_models():
    """The same robot built with Pinocchio's API and written as MJCF for rmp."""
    rng = np.random.default_rng(9)
    inertias = {name: random_inertia(rng) for name in ["trunk"] + [t[0] for t in TREE]}
    pm = pin.Model()
    ids = {"trunk": pm.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root")}

    def inertial(name):
        m, c, i = inertias[name]
        full = " ".join(f"{x:.17g}" for x in (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]))
        return f'<inertial pos="{c[0]:.17g} {c[1]:.17g} {c[2]:.17g}" mass="{m:.17g}" fullinertia="{full}"/>'

    pm.appendBodyToJoint(ids["trunk"], pin.Inertia(*inertias["trunk"]), pin.SE3.Identity())
    xml = {"trunk": [f'<body name="trunk"><freejoint/>{inertial("trunk")}']}
    for name, parent, kind, t, quat in TREE:
        w, x, y, z = np.asarray(quat) / np.linalg.norm(quat)
        placement = pin.SE3(pin.Quaternion(w, x, y, z).matrix(), np.array(t))
        joint = pin.JointModelSpherical() if kind == "ball" else pin.JointModelRY()
        ids[name] = pm.addJoint(ids[parent], joint, placement, f"j{name}")
        pm.appendBodyToJoint(ids[name], pin.Inertia(*inertias[name]), pin.SE3.Identity())
        mj_joint = f'<joint name="j{name}" type="ball"/>' if kind == "ball" else f'<joint name="j{name}" axis="0 1 0"/>'
        xml[name] = [f'<body name="{name}" pos="{t[0]} {t[1]} {t[2]}" quat="{w:.17g} {x:.17g} {y:.17g} {z:.17g}">'
                     f'{mj_joint}{inertial(name)}']

    def write(name):
        kids = [write(t[0]) for t in TREE if t[1] == name]
        return xml[name][0] + "".join(kids) + "</body>"

    text = f'<mujoco><compiler angle="radian"/><worldbody>{write("trunk")}</worldbody></mujoco>'
    return rmp.Model.from_mjcf_string(text), pm


def test_against_pinocchio_spherical_joints():
    """Mass matrix (crba), bias forces (nonLinearEffects), CoM and CMM (ccrba).
    Pinocchio's q is the free-flyer (position, quaternion x y z w) and each
    spherical joint's quaternion x y z w; its velocity the free-flyer's local
    [v; omega] and each joint's child-frame omega: rmp's nu is T nu_pin with T
    swapping the base's linear and angular blocks; Pinocchio's momentum is
    linear-first."""
    model, pm = twin_models()
    pd = pm.createData()
    assert (model.nq, model.nqdot) == (pm.nq - 7, pm.nv - 6)
    rng = np.random.default_rng(10)
    t = np.eye(pm.nv)
    t[:6, :6] = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
    swap = t[:6, :6]
    for _ in range(5):
        pq = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
        v = rng.normal(size=pm.nv)
        base = pin.XYZQUATToSE3(pq[:7]).homogeneous
        q = []
        for j in pm.joints[2:]:
            if j.nq == 4:
                x, y, z, w = pq[j.idx_q : j.idx_q + 4]
                q += [w, x, y, z]
            else:
                q.append(pq[j.idx_q])
        q = np.array(q)
        nu = t @ v
        twist, qd = nu[:6], nu[6:]
        mass = pin.crba(pm, pd, pq)
        mass = np.triu(mass) + np.triu(mass, 1).T
        np.testing.assert_allclose(t.T @ model.mass_matrix(q, base) @ t, mass, atol=1e-10)
        h = pin.nonLinearEffects(pm, pd, pq, v)
        np.testing.assert_allclose(t.T @ model.bias_forces(q, base, qd, twist, gravity=pm.gravity.linear), h, atol=1e-10)
        np.testing.assert_allclose(model.com(q, base), pin.centerOfMass(pm, pd, pq), atol=1e-12)
        pin.ccrba(pm, pd, pq, v)
        np.testing.assert_allclose(swap @ model.centroidal_momentum_matrix(q, base) @ t, pd.Ag, atol=1e-10)
        np.testing.assert_allclose(swap @ model.centroidal_momentum(q, base, qd, twist), pd.hg.vector, atol=1e-10)
