"""A robot without mass (no <inertial> at all: a kinematic stub) loads; its
frame poses and Jacobians are Pinocchio's, and whatever needs mass raises
rmp.UndefinedError at that call."""

import numpy as np
import pinocchio as pin
import pytest

import rmp

STUB = """<robot name="stub">
  <link name="base"/><link name="upper"/><link name="lower"/><link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="10" velocity="5"/></joint>
  <joint name="mount" type="fixed"><parent link="lower"/><child link="tool"/><origin xyz="0 0.05 0.3" rpy="0 0.2 0"/></joint>
</robot>"""


def test_a_robot_without_mass_has_kinematics_but_no_com():
    m = rmp.Model.from_urdf_string(STUB, floating_base=False)
    assert m.total_mass == 0.0 and m.joint_names == ["shoulder", "elbow"]
    pm = pin.buildModelFromXML(STUB)
    pd = pm.createData()
    q, base = np.array([0.4, -1.1]), np.eye(4)
    pin.computeJointJacobians(pm, pd, q)
    pin.framesForwardKinematics(pm, pd, q)
    for name in ("upper", "tool"):
        fid = pm.getFrameId(name)
        pose = m.frame_pose(name, q, base)
        np.testing.assert_allclose(pose[:3, :3], pd.oMf[fid].rotation, atol=1e-12)
        np.testing.assert_allclose(pose[:3, 3], pd.oMf[fid].translation, atol=1e-12)
        local = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL)  # linear-first body Jacobian
        np.testing.assert_allclose(m.frame_jacobian(name, q, base)[:, 6:], np.vstack([local[3:], local[:3]]), atol=1e-12)
    for call in (
        lambda: m.com(q, base),
        lambda: m.crb_inertia(q, base, "centroidal"),
        lambda: m.com_jacobian(q, base),
        lambda: m.centroidal_momentum_matrix(q, base),
        lambda: m.centroidal_momentum(q, base, [0.1, 0.2], np.zeros(6)),
        lambda: m.equimomental_ellipsoid(q, base),
        lambda: m.rmp_state(q, base),
        lambda: m.shape_inertia(q, base, target_com=[0, 0, 1], frame="world"),
    ):
        with pytest.raises(rmp.UndefinedError, match="no mass"):
            call()
    # the spatial inertia about a frame is simply zero
    np.testing.assert_array_equal(m.crb_inertia(q, base, "world"), np.zeros((6, 6)))
