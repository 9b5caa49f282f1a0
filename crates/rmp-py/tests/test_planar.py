"""URDF planar joints against Pinocchio's JointModelPlanar.

rmp loads a planar joint as three coordinates of ``q``: ``<joint>_x``,
``<joint>_y`` (slides along the joint frame's x and y, the plane normal to the
axis ``z``) and ``<joint>_yaw`` (the rotation about it). Pinocchio's planar
joint has ``nq = 4``, ``(x, y, cos yaw, sin yaw)``, and ``nv = 3``, the child's
local velocity ``(vx, vy, omega)`` with ``(vx, vy) = R(yaw)^T (xdot, ydot)``:
both are converted here. Checked at random configurations: mass, CoM,
centroidal inertia and the centroidal momentum matrix.
"""

import numpy as np
import pinocchio as pin

import rmp

INERTIAL = (
    '<inertial><origin xyz="{c}" rpy="0.1 0.2 0.3"/><mass value="{m}"/>'
    '<inertia ixx="0.3" iyy="0.2" izz="0.25" ixy="0.01" ixz="-0.02" iyz="0.03"/></inertial>'
)

CART = f"""<robot name="cart">
  <link name="ground"/>
  <link name="cart">{INERTIAL.format(c="0.02 -0.01 0.1", m=10)}</link>
  <link name="arm">{INERTIAL.format(c="0.05 0.02 0.25", m=2)}</link>
  <link name="forearm">{INERTIAL.format(c="0 0.1 0.2", m=1.5)}</link>
  <joint name="floor" type="planar"><parent link="ground"/><child link="cart"/>
    <origin xyz="0.3 -0.1 0.05" rpy="0.2 -0.1 0.4"/><axis xyz="0 0 1"/></joint>
  <joint name="shoulder" type="revolute"><parent link="cart"/><child link="arm"/>
    <origin xyz="0.1 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>
  <joint name="wrist" type="planar"><parent link="arm"/><child link="forearm"/>
    <origin xyz="0 0 0.5" rpy="0 0.3 0"/><axis xyz="0 0 1"/></joint>
</robot>"""

SWAP = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


def pin_config(pm, model, q):
    """rmp's q to Pinocchio's (q, D), D mapping rmp's qdot to Pinocchio's v."""
    names = model.joint_names
    pq, d = pin.neutral(pm), np.zeros((pm.nv, len(names)))
    for joint in ("floor", "wrist"):
        j = pm.joints[pm.getJointId(joint)]
        assert (j.shortname(), j.nq, j.nv) == ("JointModelPlanar", 4, 3)
        ix, iy, iyaw = (names.index(f"{joint}_{s}") for s in ("x", "y", "yaw"))
        yaw = q[iyaw]
        pq[j.idx_q:j.idx_q + 4] = [q[ix], q[iy], np.cos(yaw), np.sin(yaw)]
        c, s = np.cos(yaw), np.sin(yaw)
        d[j.idx_v:j.idx_v + 2, [ix, iy]] = [[c, s], [-s, c]]  # R(yaw)^T
        d[j.idx_v + 2, iyaw] = 1.0
    j = pm.joints[pm.getJointId("shoulder")]
    pq[j.idx_q] = q[names.index("shoulder")]
    d[j.idx_v, names.index("shoulder")] = 1.0
    return pq, d


def test_planar_joints_match_pinocchio():
    model = rmp.Model.from_urdf_string(CART, floating_base=False)
    assert model.joint_names == ["floor_x", "floor_y", "floor_yaw", "shoulder", "wrist_x", "wrist_y", "wrist_yaw"]
    pm = pin.buildModelFromXML(CART)
    pd = pm.createData()
    np.testing.assert_allclose(model.total_mass, pin.computeTotalMass(pm), rtol=1e-14)
    rng = np.random.default_rng(31)
    base = np.eye(4)
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, model.nq)
        pq, d = pin_config(pm, model, q)
        np.testing.assert_allclose(model.com(q, base), pin.centerOfMass(pm, pd, pq), atol=1e-12)
        ag = pin.ccrba(pm, pd, pq, np.zeros(pm.nv))
        ig = SWAP @ pd.Ig.matrix() @ SWAP  # angular-first, about the CoM, world axes
        np.testing.assert_allclose(model.crb_inertia(q, base, "centroidal"), ig, atol=1e-12)
        a = model.centroidal_momentum_matrix(q, base)
        np.testing.assert_allclose(a[:, :6], 0.0)
        np.testing.assert_allclose(a[:, 6:], SWAP @ ag @ d, atol=1e-12)
        # and a frame of the chain where Pinocchio has it
        pin.framesForwardKinematics(pm, pd, pq)
        for name in ("cart", "forearm"):
            want = pd.oMf[pm.getFrameId(name)]
            pose = model.frame_pose(name, q, base)
            np.testing.assert_allclose(pose[:3, :3], want.rotation, atol=1e-12)
            np.testing.assert_allclose(pose[:3, 3], want.translation, atol=1e-12)
