"""rmp.Model.from_mjcf against MuJoCo itself (the `mujoco` package, tests only).

On gymnasium's humanoid.xml and humanoidstandup.xml and on a synthetic model
that uses every MJCF feature the loader reads, at seeded random (qpos, qvel):
total mass, CoM (`subtree_com`), the centroidal inertia assembled from
`xipos`, `ximat` and `body_inertia`, the free joint's block of `mj_fullM`,
the centroidal momentum (from `mj_jac` at each body's CoM, and MuJoCo's
`subtree_angmom`), and every body and site pose.

Conventions mapped here: rmp's q = qpos[7:] - qpos0[7:] (hinge/slide), the base
pose is the free joint's (qpos[:3], quaternion w x y z qpos[3:7]); MuJoCo's
free-joint qvel is [world linear velocity of the body origin; body-frame angular
velocity], rmp's base twist is the body twist [omega_body; R^T v_world].
"""

import os
import pickle
import re

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
gymnasium = pytest.importorskip("gymnasium")

import rmp  # noqa: E402

ASSETS = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")
GYM_FILES = ["humanoid.xml", "humanoidstandup.xml"]
TOL = 1e-9


def quat_mat(quat):
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(quat, float))
    return r.reshape(3, 3)


class Pair:
    """An rmp model and the MuJoCo model of the same file."""

    def __init__(self, model, mj):
        self.model, self.mj, self.data = model, mj, mujoco.MjData(mj)
        self.free = mj.njnt > 0 and mj.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
        self.off = 7 if self.free else 0  # first hinge/slide qpos
        self.voff = 6 if self.free else 0
        # The robot's bodies: the free body's subtree (static scenery beside it is
        # not part of the rmp model), else every body but the world.
        self.root = mj.jnt_bodyid[0] if self.free else 0
        self.bodies = [b for b in range(1, mj.nbody) if not self.free or mj.body_rootid[b] == self.root]
        self.mass = mj.body_mass[self.bodies].sum()

    def random_state(self, rng):
        d, mj = self.data, self.mj
        d.qpos[:] = mj.qpos0
        d.qpos[self.off:] += rng.uniform(-1.2, 1.2, mj.nq - self.off)
        d.qvel[:] = rng.normal(size=mj.nv)
        if self.free:
            d.qpos[:3] = rng.normal(size=3)
            quat = rng.normal(size=4)
            d.qpos[3:7] = quat / np.linalg.norm(quat)
        mujoco.mj_forward(mj, d)

    def rmp_inputs(self):
        d, mj = self.data, self.mj
        q = d.qpos[self.off:] - mj.qpos0[self.off:]
        base = np.eye(4)
        if self.free:
            base[:3, :3] = quat_mat(d.qpos[3:7])
            base[:3, 3] = d.qpos[:3]
            r = base[:3, :3]
            twist = np.concatenate([d.qvel[3:6], r.T @ d.qvel[:3]])
        else:
            twist = np.zeros(6)
        return q, base, d.qvel[self.voff:].copy(), twist

    def centroidal_inertia(self):
        d, mj = self.data, self.mj
        com = d.subtree_com[self.root]
        total = np.zeros((3, 3))
        for b in self.bodies:
            r = d.ximat[b].reshape(3, 3)
            off = d.xipos[b] - com
            total += r @ np.diag(mj.body_inertia[b]) @ r.T + mj.body_mass[b] * (off @ off * np.eye(3) - np.outer(off, off))
        return com, total

    def centroidal_momentum(self):
        """h_G = [k_G; l] from each body's CoM velocity (mj_jac at xipos)."""
        d, mj = self.data, self.mj
        com, _ = self.centroidal_inertia()
        k, lin = np.zeros(3), np.zeros(3)
        jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
        for b in self.bodies:
            mujoco.mj_jac(mj, d, jacp, jacr, d.xipos[b], b)
            v, w = jacp @ d.qvel, jacr @ d.qvel
            r = d.ximat[b].reshape(3, 3)
            m = mj.body_mass[b]
            k += r @ np.diag(mj.body_inertia[b]) @ r.T @ w + m * np.cross(d.xipos[b] - com, v)
            lin += m * v
        return np.concatenate([k, lin])


def gym_pair(name):
    path = os.path.join(ASSETS, name)
    return Pair(rmp.Model.from_mjcf(path), mujoco.MjModel.from_xml_path(path))


@pytest.fixture(params=GYM_FILES)
def gym(request):
    return gym_pair(request.param)


def test_gym_structure(gym):
    m, mj = gym.model, gym.mj
    assert m.floating_base
    names = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, mj.njnt)]
    assert m.joint_names == names  # MuJoCo's qpos order, free joint left out
    assert m.nq == mj.nq - 7
    bodies = [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, mj.nbody)]
    assert set(bodies) <= set(m.frame_names)
    # range - ref, in radians (the files use degrees)
    for j in range(1, mj.njnt):
        lo, hi = m.joint_limits[j - 1]
        adr = mj.jnt_qposadr[j]
        np.testing.assert_allclose([lo, hi], mj.jnt_range[j] - mj.qpos0[adr], atol=1e-12)


def test_gym_mass_com_inertia(gym):
    rng = np.random.default_rng(7)
    np.testing.assert_allclose(gym.model.total_mass, gym.mj.body_mass.sum(), rtol=0, atol=TOL)
    for _ in range(20):
        gym.random_state(rng)
        q, base, _, _ = gym.rmp_inputs()
        com, inertia = gym.centroidal_inertia()
        np.testing.assert_allclose(gym.model.com(q, base), com, atol=TOL)
        crb = gym.model.crb_inertia(q, base, "centroidal")
        np.testing.assert_allclose(crb[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(crb[3:, 3:], gym.mj.body_mass.sum() * np.eye(3), atol=TOL)


def test_gym_free_joint_block_of_mass_matrix(gym):
    """mj_fullM's free-joint block is P^T I_base P, with P mapping MuJoCo's free
    qvel [v_world; omega_body] to rmp's body twist [omega_body; R^T v_world]."""
    rng = np.random.default_rng(11)
    for _ in range(10):
        gym.random_state(rng)
        q, base, _, _ = gym.rmp_inputs()
        full = np.zeros((gym.mj.nv, gym.mj.nv))
        mujoco.mj_fullM(gym.mj, gym.data, full)
        p = np.zeros((6, 6))
        p[:3, 3:] = np.eye(3)
        p[3:, :3] = base[:3, :3].T
        i_base = gym.model.crb_inertia(q, base, "base")
        np.testing.assert_allclose(p.T @ i_base @ p, full[:6, :6], atol=TOL)


def test_gym_centroidal_momentum(gym):
    rng = np.random.default_rng(13)
    for _ in range(20):
        gym.random_state(rng)
        q, base, qd, twist = gym.rmp_inputs()
        h = gym.model.centroidal_momentum(q, base, qd, twist)
        np.testing.assert_allclose(h, gym.centroidal_momentum(), atol=TOL)
        mujoco.mj_subtreeVel(gym.mj, gym.data)
        np.testing.assert_allclose(h[:3], gym.data.subtree_angmom[1], atol=TOL)
        np.testing.assert_allclose(h[3:], gym.mj.body_mass.sum() * gym.data.subtree_linvel[1], atol=TOL)


def test_gym_frame_poses(gym):
    rng = np.random.default_rng(17)
    gym.random_state(rng)
    q, base, _, _ = gym.rmp_inputs()
    for b in range(1, gym.mj.nbody):
        name = mujoco.mj_id2name(gym.mj, mujoco.mjtObj.mjOBJ_BODY, b)
        pose = gym.model.frame_pose(name, q, base)
        np.testing.assert_allclose(pose[:3, 3], gym.data.xpos[b], atol=TOL)
        np.testing.assert_allclose(pose[:3, :3], gym.data.xmat[b].reshape(3, 3), atol=TOL)


ALL_GYM = sorted(f for f in os.listdir(ASSETS) if f.endswith(".xml"))


@pytest.mark.parametrize("name", ALL_GYM)
def test_every_gymnasium_model(name):
    """Every MJCF model gymnasium ships (free-floating ant and humanoids; planar
    walkers with slide/hinge root joints and arms on a world base): CoM,
    centroidal inertia and momentum as MuJoCo's."""
    pair = gym_pair(name)
    np.testing.assert_allclose(pair.model.total_mass, pair.mass, atol=TOL)
    assert pair.model.nq == pair.mj.nq - pair.off
    rng = np.random.default_rng(23)
    for _ in range(5):
        pair.random_state(rng)
        q, base, qd, twist = pair.rmp_inputs()
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(pair.model.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(pair.model.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(pair.model.centroidal_momentum(q, base, qd, twist), pair.centroidal_momentum(), atol=TOL)


# ---- a synthetic model with every feature the loader reads ---------------

FEATURES = """
<mujoco model="features">
  <compiler angle="radian" eulerseq="zyx"/>
  <default>
    <geom density="800"/>
    <joint range="-1 1"/>
    <default class="limb">
      <geom type="capsule" size="0.04 0.1" rgba="1 0 0 1"/>
      <joint axis="0 1 0" damping="1"/>
      <default class="thin">
        <geom size="0.02"/>
      </default>
    </default>
    <default class="big">
      <geom type="box" size="0.1 0.05 0.02" mass="3"/>
    </default>
  </default>
  <worldbody>
    <geom type="plane" size="5 5 0.1"/>
    <body name="trunk" pos="0.1 0.2 1.0" euler="0.1 0.2 0.3">
      <freejoint name="root"/>
      <geom type="ellipsoid" size="0.15 0.1 0.2" pos="0 0 0.05"/>
      <geom class="big" pos="0.05 0 -0.1" axisangle="1 1 0 0.5"/>
      <geom type="cylinder" fromto="-0.1 -0.1 0 0.1 0.1 0.05" size="0.03" group="2"/>
      <geom type="box" fromto="0 0 0.2 0 0.1 0.3" size="0.02" shellinertia="true"/>
      <geom type="sphere" size="0.3" group="4" contype="0" conaffinity="0"/>
      <geom type="sphere" size="0.05" mass="0"/>
      <site name="imu" pos="0 0 0.1" quat="0.9 0.1 0.2 0.3"/>
      <frame pos="0 0.1 0" euler="0 0 1.5707963267948966" childclass="limb">
        <body name="arm" pos="0.2 0 0.1" xyaxes="0 1 0 -1 0 0.2">
          <joint name="shoulder_a" pos="0 0 0.02" axis="1 0 0" ref="0.3"/>
          <joint name="shoulder_b" pos="0.01 0 0.02"/>
          <joint name="shoulder_c" type="slide" axis="1 1 0" pos="0.5 0.5 0.5" range="-0.1 0.2" ref="0.05"/>
          <geom fromto="0 0 0 0.3 0 0"/>
          <geom class="thin" pos="0.3 0 0" zaxis="1 0 1"/>
          <site name="hand" pos="0.35 0 0" zaxis="0 -1 1"/>
          <body name="forearm" pos="0.4 0 0" childclass="thin">
            <joint name="elbow" pos="0.01 0.02 0" range="-2 0.5" limited="false"/>
            <inertial pos="0.1 0.01 0" mass="0.7" fullinertia="0.01 0.012 0.005 0.001 -0.0005 0.0002"/>
            <geom fromto="0 0 0 0.25 0 0"/>
          </body>
        </body>
      </frame>
      <body name="leg" pos="0 -0.1 -0.3" quat="0 1 0 0">
        <joint name="hip" axis="0 0.6 0.8" pos="0 0 -0.05"/>
        <inertial pos="0 0 0.2" quat="0.7 0.1 0.7 0" mass="4" diaginertia="0.05 0.04 0.02"/>
        <geom type="capsule" size="0.05" fromto="0 0 0 0 0 0.4"/>
        <body name="foot" pos="0 0 0.45" euler="0.3 -0.2 0.1">
          <geom type="box" size="0.1 0.05 0.02"/>
          <site name="sole" pos="0 0 0.02" axisangle="0 0 1 0.4" type="box" size="0.1 0.05 0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def features():
    return Pair(rmp.Model.from_mjcf_string(FEATURES), mujoco.MjModel.from_xml_string(FEATURES))


def test_features_structure(features):
    m, mj = features.model, features.mj
    assert m.joint_names == ["shoulder_a", "shoulder_b", "shoulder_c", "elbow", "hip"]
    np.testing.assert_allclose(m.total_mass, mj.body_mass.sum(), atol=TOL)
    for j in range(1, mj.njnt):
        lo, hi = m.joint_limits[j - 1]
        if mj.jnt_limited[j]:
            np.testing.assert_allclose([lo, hi], mj.jnt_range[j] - mj.qpos0[mj.jnt_qposadr[j]], atol=1e-12)
        else:
            assert (lo, hi) == (-np.inf, np.inf)
    assert {"trunk", "arm", "forearm", "leg", "foot", "imu", "hand", "sole"} <= set(m.frame_names)


def test_features_against_mujoco(features):
    rng = np.random.default_rng(3)
    m, mj, d = features.model, features.mj, features.data
    for _ in range(10):
        features.random_state(rng)
        q, base, qd, twist = features.rmp_inputs()
        com, inertia = features.centroidal_inertia()
        np.testing.assert_allclose(m.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(m.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(m.centroidal_momentum(q, base, qd, twist), features.centroidal_momentum(), atol=TOL)
        full = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, full)
        p = np.zeros((6, 6))
        p[:3, 3:] = np.eye(3)
        p[3:, :3] = base[:3, :3].T
        np.testing.assert_allclose(p.T @ m.crb_inertia(q, base, "base") @ p, full[:6, :6], atol=TOL)
        for b in range(1, mj.nbody):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
            pose = m.frame_pose(name, q, base)
            np.testing.assert_allclose(pose[:3, 3], d.xpos[b], atol=TOL, err_msg=name)
            np.testing.assert_allclose(pose[:3, :3], d.xmat[b].reshape(3, 3), atol=TOL, err_msg=name)
        for s in range(mj.nsite):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s)
            pose = m.frame_pose(name, q, base)
            np.testing.assert_allclose(pose[:3, 3], d.site_xpos[s], atol=TOL, err_msg=name)
            np.testing.assert_allclose(pose[:3, :3], d.site_xmat[s].reshape(3, 3), atol=TOL, err_msg=name)


COMPILER_VARIANTS = [
    '<compiler angle="degree"/>',
    '<compiler angle="radian" eulerseq="XYZ" inertiagrouprange="0 2"/>',
    '<compiler angle="radian" inertiafromgeom="true"/>',
    '<compiler angle="radian" eulerseq="zXy" settotalmass="55" boundmass="0.5" boundinertia="0.001"/>',
]


@pytest.mark.parametrize("compiler", COMPILER_VARIANTS)
def test_compiler_options_against_mujoco(compiler):
    xml = FEATURES.replace('<compiler angle="radian" eulerseq="zyx"/>', compiler)
    pair = Pair(rmp.Model.from_mjcf_string(xml), mujoco.MjModel.from_xml_string(xml))
    rng = np.random.default_rng(5)
    np.testing.assert_allclose(pair.model.total_mass, pair.mass, atol=TOL)
    for _ in range(5):
        pair.random_state(rng)
        q, base, qd, twist = pair.rmp_inputs()
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(pair.model.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(pair.model.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(pair.model.centroidal_momentum(q, base, qd, twist), pair.centroidal_momentum(), atol=TOL)


WALKER = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <body name="torso" pos="0 0 1.2">
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1" ref="1.2"/>
      <joint name="rooty" type="hinge" axis="0 1 0" pos="0 0 0.1"/>
      <geom type="capsule" fromto="0 0 1.45 0 0 1.05" size="0.05"/>
      <body name="thigh" pos="0 0 1.05">
        <joint name="thigh_joint" axis="0 -1 0" pos="0 0 1.05" range="-2.6 0"/>
        <geom type="capsule" fromto="0 0 1.05 0 0 0.6" size="0.05"/>
      </body>
    </body>
    <body name="table" pos="2 0 0.5"><geom type="box" size="0.3 0.3 0.02"/></body>
  </worldbody>
</mujoco>
"""


def test_world_base_model_against_mujoco():
    """Hinges and slides on the top-level body, and a second top-level body:
    the base is MuJoCo's world frame, fixed."""
    pair = Pair(rmp.Model.from_mjcf_string(WALKER), mujoco.MjModel.from_xml_string(WALKER))
    m = pair.model
    assert not m.floating_base
    assert m.joint_names == ["rootx", "rootz", "rooty", "thigh_joint"]
    assert "world" in m.frame_names
    rng = np.random.default_rng(9)
    for _ in range(5):
        pair.random_state(rng)
        q, base, qd, twist = pair.rmp_inputs()
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(m.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(m.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(m.centroidal_momentum(q, base, qd, twist), pair.centroidal_momentum(), atol=TOL)
        for b in range(1, pair.mj.nbody):
            name = mujoco.mj_id2name(pair.mj, mujoco.mjtObj.mjOBJ_BODY, b)
            np.testing.assert_allclose(m.frame_pose(name, q, base)[:3, 3], pair.data.xpos[b], atol=TOL)


SCENE = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="table" pos="1 0 0.4"><geom type="box" size="0.5 0.5 0.02"/><body><geom size="0.1"/></body></body>
    <body name="robot" pos="0 0 1">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.1"/>
      <body><joint axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.05"/></body>
    </body>
    <body name="stairs" pos="-1 0 0"><geom type="box" size="0.3 0.3 0.1"/></body>
  </worldbody>
</mujoco>
"""


def test_static_scenery_beside_a_floating_robot():
    """Top-level bodies without joints beside the one free body are scenery:
    left out, while unnamed bodies and joints keep MuJoCo's ids."""
    pair = Pair(rmp.Model.from_mjcf_string(SCENE), mujoco.MjModel.from_xml_string(SCENE))
    m, mj = pair.model, pair.mj
    assert m.floating_base and "table" not in m.frame_names and "stairs" not in m.frame_names
    unnamed = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, 4)
    assert unnamed is None and "body4" in m.frame_names and m.joint_names == ["joint1"]
    np.testing.assert_allclose(m.total_mass, mj.body_subtreemass[pair.root], atol=TOL)
    rng = np.random.default_rng(29)
    for _ in range(5):
        pair.random_state(rng)
        q, base, qd, twist = pair.rmp_inputs()
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(m.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(m.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(m.centroidal_momentum(q, base, qd, twist), pair.centroidal_momentum(), atol=TOL)
        np.testing.assert_allclose(m.frame_pose("body4", q, base)[:3, 3], pair.data.xpos[4], atol=TOL)


PROPS = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <body name="ball" pos="1 0 0.2"><freejoint name="ball_root"/><geom size="0.15"/></body>
    <body name="robot" pos="0 0 1">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 0.5" size="0.1"/>
      <body><joint axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.05"/></body>
      <body pos="0 0.2 0"><joint name="hip" axis="1 0 0"/><geom type="box" size="0.05 0.1 0.2"/></body>
    </body>
    <body name="target" pos="-1 0 0"><freejoint/><geom type="box" size="0.3 0.3 0.1"/></body>
  </worldbody>
</mujoco>
"""


def test_free_props_beside_a_floating_robot():
    """Free top-level bodies beside the robot (a ball before it, a target after
    it) are left out, each a PhysicsWarning naming it (strict: a ValueError);
    the robot, the free body with the most bodies, agrees with MuJoCo's
    subtree of it; unnamed bodies and joints keep MuJoCo's ids."""
    with pytest.warns(rmp.PhysicsWarning) as caught:
        m = rmp.Model.from_mjcf_string(PROPS)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2 and messages[0].startswith("link 'ball': a free body beside the robot"), messages
    assert messages[1].startswith("link 'target':"), messages
    with pytest.raises(ValueError, match="body 'ball': a free body beside the robot"):
        rmp.Model.from_mjcf_string(PROPS, strict=True)
    mj = mujoco.MjModel.from_xml_string(PROPS)
    pair = Pair(m, mj)
    robot = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "robot")
    pair.root, pair.off = robot, mj.jnt_qposadr[2]
    pair.bodies = [b for b in range(1, mj.nbody) if mj.body_rootid[b] == robot]
    assert m.floating_base and m.link_names[0] == "robot" and "ball" not in m.frame_names
    # MuJoCo's ids: world 0, ball 1, robot 2, its unnamed child 3; joints
    # ball_root 0, the robot's free joint 1, the unnamed hinge 2.
    assert mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, 3) is None and "body3" in m.frame_names
    assert m.joint_names == ["joint2", "hip"]
    np.testing.assert_allclose(m.total_mass, mj.body_subtreemass[robot], rtol=TOL)
    rng = np.random.default_rng(31)
    d = pair.data
    for _ in range(5):
        d.qpos[:] = mj.qpos0
        for j in range(4):  # ball_root, the robot's free joint, its two hinges; the target stays
            adr = mj.jnt_qposadr[j]
            if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                quat = rng.normal(size=4)
                d.qpos[adr : adr + 7] = np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat)])
            else:
                d.qpos[adr] += rng.uniform(-1.2, 1.2)
        mujoco.mj_forward(mj, d)
        q = d.qpos[pair.off : pair.off + 2] - mj.qpos0[pair.off : pair.off + 2]
        base = np.eye(4)
        base[:3, :3], base[:3, 3] = d.xmat[robot].reshape(3, 3), d.xpos[robot]
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(m.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(m.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(m.frame_pose("body3", q, base)[:3, 3], d.xpos[3], atol=TOL)


BALLS = """
<mujoco>
  <compiler angle="{angle}"/>
  <default><default class="cone"><joint type="ball" range="0 {a}"/></default></default>
  <worldbody>
    <body name="pelvis"><freejoint/><geom size="0.1"/>
      <body name="l" pos="0 0.2 0"><joint name="hip_l" class="cone"/><geom size="0.05"/></body>
      <body name="r" pos="0 -0.2 0"><joint name="hip_r" type="ball" range="0 {b}"/><geom size="0.05"/></body>
      <body name="n" pos="0 0 0.3"><joint name="neck" type="ball"/><geom size="0.05"/></body>
      <body name="w" pos="0 0 -0.3"><joint name="wrist" type="ball" range="0 {b}" limited="false"/><geom size="0.05"/></body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("angle, a, b", [("degree", 45, 120), ("radian", 0.5, 2.0)])
def test_ball_joint_cone_limits_are_mujocos(angle, a, b):
    """A ball joint's range (0 and the largest rotation angle, in the compiler's
    unit): rmp's ball_joint_limits are MuJoCo's jnt_range[:, 1] in radians where
    jnt_limited, else inf."""
    xml = BALLS.format(angle=angle, a=a, b=b)
    m, mj = rmp.Model.from_mjcf_string(xml), mujoco.MjModel.from_xml_string(xml)
    balls = [j for j in range(mj.njnt) if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL]
    assert m.ball_joints == [mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_JOINT, j) for j in balls]
    want = [mj.jnt_range[j, 1] if mj.jnt_limited[j] else np.inf for j in balls]
    np.testing.assert_allclose(m.ball_joint_limits, want, rtol=1e-15)
    assert np.isinf(m.joint_limits).all()  # the quaternions' entries stay unbounded


def test_include_and_floating_override(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "leg.xml").write_text(
        '<mujoco><body name="leg" pos="0 0 -0.2"><joint name="hip"/>'
        '<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.04"/></body></mujoco>'
    )
    (tmp_path / "parts" / "trunk.xml").write_text(
        '<mujoco><body name="trunk"><geom type="box" size="0.1 0.1 0.2"/>'
        '<include file="leg.xml"/></body></mujoco>'
    )
    main = tmp_path / "robot.xml"
    main.write_text('<mujoco model="r"><worldbody><include file="parts/trunk.xml"/></worldbody></mujoco>')
    fixed = rmp.Model.from_mjcf(main)
    assert not fixed.floating_base and fixed.joint_names == ["hip"]
    floating = rmp.Model.from_mjcf(main, floating_base=True)
    assert floating.floating_base
    mj = mujoco.MjModel.from_xml_path(str(main))
    np.testing.assert_allclose(fixed.total_mass, mj.body_mass.sum(), atol=TOL)
    clone = pickle.loads(pickle.dumps(floating))
    assert clone.floating_base and clone.joint_names == ["hip"]


@pytest.mark.parametrize(
    "body, message",
    [
        ('<body><joint type="socket" name="shoulder"/><geom size="0.1"/></body>', "unknown joint type 'socket'"),
        ('<body><geom type="mesh" mesh="m" name="shell"/></body>', "mesh 'm': no <mesh> asset"),
        ('<body><inertial pos="0 0 0" mass="1" diaginertia="1 1 3"/></body>', "A + B >= C"),
        ('<body><geom size="0.1" class="nope"/></body>', "unknown default class 'nope'"),
        ('<body><geom size="0.1" quat="1 0 0 0" euler="0 0 1"/></body>', "several orientations"),
    ],
)
def test_errors(body, message):
    xml = f"<mujoco><worldbody>{body}</worldbody></mujoco>"
    with pytest.raises(ValueError, match=re.escape(message)):
        rmp.Model.from_mjcf_string(xml)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="MJCF file not found"):
        rmp.Model.from_mjcf(tmp_path / "nope.xml")


def test_cop_along_a_rollout_matches_mujoco_contact_forces():
    """examples/mujoco_rollout.py's mapping (qacc -> base acceleration), checked
    against MuJoCo's own contact forces: along a simulated fall of the humanoid,
    rmp's ground reaction M (r_G'' - g) is the sum of the floor contact forces,
    and their moment about rmp's CoP has no horizontal component. Self-contacts
    are internal forces and cancel."""
    pair = gym_pair("humanoid.xml")
    mj, d = pair.mj, pair.data
    floor = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    checked = 0
    for step in range(400):
        mujoco.mj_forward(mj, d)
        force, moment = np.zeros(3), np.zeros(3)
        for i in range(d.ncon):
            c = d.contact[i]
            if floor not in (c.geom1, c.geom2):
                continue
            local = np.zeros(6)
            mujoco.mj_contactForce(mj, d, i, local)
            frame = c.frame.reshape(3, 3)  # rows: normal, tangents; the force acts on geom2
            sign = 1.0 if c.geom2 != floor else -1.0
            f, tau = sign * frame.T @ local[:3], sign * frame.T @ local[3:]
            force += f
            moment += np.cross(c.pos, f) + tau
        if force[2] > 1.0 and step % 5 == 0:
            q, base, qd, twist = pair.rmp_inputs()
            r = base[:3, :3]
            acc = np.concatenate([d.qacc[3:6], r.T @ d.qacc[:3] - np.cross(twist[:3], twist[3:])])
            cop, f_r, _ = pair.model.center_of_pressure(q, base, qd, twist, d.qacc[6:], acc)
            scale = np.abs(force).max()
            np.testing.assert_allclose(f_r, force, atol=1e-9 * scale)
            about_cop = moment - np.cross(cop, force)
            np.testing.assert_allclose(about_cop[:2], 0.0, atol=1e-9 * scale)
            checked += 1
        mujoco.mj_step(mj, d)
    assert checked > 20


def test_errors_name_the_file(tmp_path):
    path = tmp_path / "robot.xml"
    path.write_text('<mujoco><worldbody><body>\n<joint type="socket" name="neck"/></body></worldbody></mujoco>')
    with pytest.raises(ValueError, match=r"robot\.xml line 2: <joint>: unknown joint type 'socket'"):
        rmp.Model.from_mjcf(path)


# ---- meshes, and names MuJoCo keeps apart ----------------------------------


def write_binary_stl(path, triangles):
    """A binary STL of float32 triangles (n, 3, 3), counter-clockwise from outside."""
    tri = np.asarray(triangles, dtype="<f4").reshape(-1, 3, 3)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rec["v"] = tri
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + np.uint32(len(tri)).tobytes() + rec.tobytes())


def box_triangles(lo, hi):
    """The 12 outward triangles of the box [lo, hi]."""
    corner = lambda i: [hi[k] if (i >> k) & 1 else lo[k] for k in range(3)]  # noqa: E731
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return [[corner(a), corner(b), corner(c)] for q in quads for a, b, c in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]


def assert_same_inertia(pair, seed=41):
    np.testing.assert_allclose(pair.model.total_mass, pair.mass, rtol=1e-12, atol=TOL)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        pair.random_state(rng)
        q, base, qd, twist = pair.rmp_inputs()
        com, inertia = pair.centroidal_inertia()
        np.testing.assert_allclose(pair.model.com(q, base), com, atol=TOL)
        np.testing.assert_allclose(pair.model.crb_inertia(q, base, "centroidal")[:3, :3], inertia, atol=TOL)
        np.testing.assert_allclose(pair.model.centroidal_momentum(q, base, qd, twist), pair.centroidal_momentum(), atol=TOL)


MASSLESS_MESHES = """
<mujoco>
  <compiler inertiagrouprange="0 3"/>
  <asset><mesh name="shell" file="shell.stl"/></asset>
  <default>
    <default class="visual"><geom type="mesh" density="0" contype="0" conaffinity="0" group="2"/></default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1"><freejoint/>
      <geom size="0.1"/>
      <geom class="visual" mesh="shell"/>
      <geom type="mesh" mesh="shell" mass="0" pos="0.1 0 0"/>
      <geom type="mesh" mesh="shell" group="4"/>
      <body name="arm" pos="0.2 0 0"><joint axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/>
        <geom class="visual" mesh="shell" pos="0.3 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_massless_mesh_geoms_count_for_nothing(tmp_path):
    """Visual meshes (density 0 by class, mass 0, a group outside
    inertiagrouprange): MuJoCo gives them no mass; rmp loads them without
    reading the mesh file."""
    write_binary_stl(tmp_path / "shell.stl", box_triangles([-0.1, -0.05, 0], [0.2, 0.05, 0.3]))
    path = tmp_path / "robot.xml"
    path.write_text(MASSLESS_MESHES)
    pair = Pair(rmp.Model.from_mjcf(path), mujoco.MjModel.from_xml_path(str(path)))
    assert_same_inertia(pair)
    (tmp_path / "shell.stl").unlink()
    np.testing.assert_allclose(rmp.Model.from_mjcf(path).total_mass, pair.mass, rtol=1e-12)


NAME_SPACES = """
<mujoco>
  <worldbody>
    <body name="pelvis" pos="0 0 1" euler="10 20 30"><freejoint/>
      <geom size="0.1"/>
      <site name="pelvis" pos="0 0 0.1" euler="0 30 0"/>
      <site name="thigh" pos="0.1 0 0"/>
      <body name="thigh" pos="0 0 -0.2"><joint name="thigh" axis="0 1 0"/>
        <geom name="thigh" type="capsule" fromto="0 0 0 0 0 -0.4" size="0.05"/>
        <site name="knee" pos="0 0 -0.4"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_sites_named_like_bodies_are_site_frames():
    """MuJoCo's bodies, joints, geoms and sites have separate name spaces: a
    site named like a body is rmp's frame `site:<name>`, at MuJoCo's site pose."""
    pair = Pair(rmp.Model.from_mjcf_string(NAME_SPACES), mujoco.MjModel.from_xml_string(NAME_SPACES))
    m, mj = pair.model, pair.mj
    assert m.joint_names == ["thigh"]
    assert {"pelvis", "thigh", "site:pelvis", "site:thigh", "knee"} <= set(m.frame_names)
    bodies = {mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(mj.nbody)}
    rng = np.random.default_rng(43)
    for _ in range(3):
        pair.random_state(rng)
        q, base, _, _ = pair.rmp_inputs()
        for s in range(mj.nsite):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_SITE, s)
            frame = f"site:{name}" if name in bodies else name
            pose = m.frame_pose(frame, q, base)
            np.testing.assert_allclose(pose[:3, 3], pair.data.site_xpos[s], atol=TOL, err_msg=name)
            np.testing.assert_allclose(pose[:3, :3], pair.data.site_xmat[s].reshape(3, 3), atol=TOL, err_msg=name)
        for b in range(1, mj.nbody):
            name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
            np.testing.assert_allclose(m.frame_pose(name, q, base)[:3, 3], pair.data.xpos[b], atol=TOL, err_msg=name)


def prism_faces(polygon_faces, n, side_loops):
    """Faces of a prism over a polygon of n corners (bottom 0..n-1, top n..2n-1):
    the caps (given counter-clockwise from above) and the side quads."""
    faces = [tuple(reversed(f)) for f in polygon_faces] + [tuple(i + n for i in f) for f in polygon_faces]
    for a, b in side_loops:
        faces.append((a, b, b + n, a + n))
    return faces


def write_obj(path, vertices, faces):
    with open(path, "w") as f:
        f.write("o mesh\n")
        for v in vertices:
            f.write("v {:.9g} {:.9g} {:.9g}\n".format(*v))
        for face in faces:
            f.write("f " + " ".join(str(i + 1) for i in face) + "\n")


def triangles(vertices, faces):
    tris = []
    for face in faces:
        for k in range(1, len(face) - 1):
            tris.append([vertices[face[0]], vertices[face[k]], vertices[face[k + 1]]])
    return tris


#: An L-shaped prism (not convex) and a wedge (convex, no symmetry).
L_CORNERS = [(0, 0), (0.3, 0), (0.3, 0.1), (0.1, 0.1), (0.1, 0.25), (0, 0.25)]
WEDGE_CORNERS = [(0, 0), (0.3, 0), (0.1, 0.2)]


def prism(corners, height, caps):
    n = len(corners)
    vertices = [(x, y, 0.0) for x, y in corners] + [(x, y, height) for x, y in corners]
    return vertices, prism_faces(caps, n, [(k, (k + 1) % n) for k in range(n)])


MESH_MODEL = """
<mujoco>
  <compiler meshdir="meshes" angle="radian"/>
  <asset>
    <mesh name="wedge" file="wedge.stl"/>
    <mesh name="ell" file="ell.obj" inertia="exact"/>
    <mesh name="placed" file="wedge.stl" scale="1.5 -0.8 1.2" refpos="0.1 0.2 0.05" refquat="0.9 0.1 -0.3 0.2"/>
    <mesh name="skin" file="ell.obj" inertia="shell"/>
    <mesh name="legacy_ell" file="ell.obj"/>
    <mesh name="tet" file="tet.msh"/>
    <mesh class="big" file="ell.obj" name="big_ell" inertia="exact"/>
    <mesh name="hull" file="ell.obj" inertia="convex" refquat="0.7 0.1 0.7 0.1"/>
  </asset>
  <default>
    <default class="heavy"><geom density="2500"/></default>
    <default class="big"><mesh scale="2 1 1.5"/></default>
  </default>
  <worldbody>
    <body name="torso" pos="0 0 1"><freejoint/>
      <geom type="mesh" mesh="wedge"/>
      <geom type="mesh" mesh="ell" pos="0.1 0 0" euler="0.3 0.2 0.1" class="heavy"/>
      <body name="arm" pos="0.3 0 0"><joint axis="0 1 0"/>
        <geom type="mesh" mesh="placed" mass="2.5" pos="0.05 0.1 0" quat="0.8 0.2 0.3 -0.1"/>
      </body>
      <body name="leg" pos="0 0 -0.3"><joint axis="1 0 0"/>
        <geom type="mesh" mesh="skin" mass="1.2"/>
        <geom type="mesh" mesh="legacy_ell" density="300" pos="0 0.1 -0.2"/>
      </body>
      <body name="tail" pos="-0.2 0 0"><joint axis="0 0 1"/>
        <geom type="mesh" mesh="tet" density="700"/>
        <body name="fin"><joint axis="1 0 0"/><geom type="mesh" mesh="big_ell" mass="0.4"/></body>
        <body name="knob" pos="0 0.2 0"><joint axis="0 1 0"/><geom type="mesh" mesh="hull" density="900"/></body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def write_mesh_model(tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    wedge, wedge_faces = prism(WEDGE_CORNERS, 0.15, [(0, 1, 2)])
    write_binary_stl(meshes / "wedge.stl", triangles(wedge, wedge_faces))
    ell, ell_faces = prism(L_CORNERS, 0.12, [(0, 1, 2, 3), (0, 3, 4, 5)])
    write_obj(meshes / "ell.obj", ell, ell_faces)
    tet = np.array([[0, 0, 0], [0.2, 0, 0], [0, 0.1, 0], [0.05, 0.05, 0.3]], "<f4")
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], "<i4")
    (meshes / "tet.msh").write_bytes(np.array([4, 0, 0, 4], "<i4").tobytes() + tet.tobytes() + faces.tobytes())
    path = tmp_path / "robot.xml"
    path.write_text(MESH_MODEL)
    return path


def test_mesh_inertia_against_mujoco(tmp_path):
    """Mesh geoms' mass, CoM and inertia as MuJoCo computes them: binary STL,
    OBJ quads and MSH files under meshdir; density (given, default, by class)
    and mass; scale (mirroring too), refpos, refquat, a mesh default class;
    the legacy (default), exact, shell and convex (hull) inertia of a convex
    wedge and a non-convex L-shaped prism."""
    path = write_mesh_model(tmp_path)
    pair = Pair(rmp.Model.from_mjcf(path), mujoco.MjModel.from_xml_path(str(path)))
    mj = pair.mj
    for b in range(1, mj.nbody):
        assert mj.body_mass[b] > 0.1, mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b)
    # every body's mass moves the CoM and inertia differently at each state
    assert_same_inertia(pair, seed=47)


def test_mesh_files_that_mujoco_refuses_are_refused(tmp_path):
    """An ASCII STL and a truncated binary STL: MuJoCo refuses both, rmp too,
    naming the file."""
    (tmp_path / "a.stl").write_text("solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid a\n")
    write_binary_stl(tmp_path / "b.stl", box_triangles([0, 0, 0], [1, 1, 1]))
    (tmp_path / "b.stl").write_bytes((tmp_path / "b.stl").read_bytes()[:-10])
    for name in ("a.stl", "b.stl"):
        xml = f'<mujoco><asset><mesh name="m" file="{name}"/></asset><worldbody><body><freejoint/><geom type="mesh" mesh="m"/></body></worldbody></mujoco>'
        path = tmp_path / "robot.xml"
        path.write_text(xml)
        with pytest.raises(ValueError):
            mujoco.MjModel.from_xml_path(str(path))
        with pytest.raises(ValueError, match=re.escape(name)):
            rmp.Model.from_mjcf(path)


def test_convex_hull_of_a_point_cloud_against_mujoco(tmp_path):
    """An OBJ of vertices only (a point cloud: 1500 points on an ellipsoid and
    500 inside): its convex hull's mass, CoM and inertia, rmp's quickhull
    against MuJoCo's qhull."""
    rng = np.random.default_rng(53)
    u = rng.normal(size=(1500, 3))
    surface = u / np.linalg.norm(u, axis=1, keepdims=True) * [0.2, 0.1, 0.3] + [0.05, 0, 0.1]
    inner = rng.uniform(-0.05, 0.05, size=(500, 3))
    with open(tmp_path / "cloud.obj", "w") as f:
        for v in np.vstack([surface, inner]).astype(np.float32):
            f.write("v {:.9g} {:.9g} {:.9g}\n".format(*v))
    xml = """<mujoco><asset><mesh name="cloud" file="cloud.obj" inertia="convex"/></asset><worldbody>
      <body name="trunk"><freejoint/><geom type="sphere" size="0.05"/>
        <body name="pod" pos="0.3 0 0"><joint axis="0 1 0"/><geom type="mesh" mesh="cloud" density="800"/></body>
      </body></worldbody></mujoco>"""
    path = tmp_path / "robot.xml"
    path.write_text(xml)
    pair = Pair(rmp.Model.from_mjcf(path), mujoco.MjModel.from_xml_path(str(path)))
    assert pair.mj.body_mass[2] > 1.0
    assert_same_inertia(pair, seed=59)
