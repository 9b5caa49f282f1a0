"""Forward kinematics: poses of every link and fixed frame against Pinocchio's
``updateFramePlacements``; the model's names against the URDF."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import rmp
from oracle import assert_close, pin


def urdf_names(path):
    root = ET.parse(path).getroot()
    links = [e.get("name") for e in root.findall("link")]
    joints = {e.get("name"): e.get("type") for e in root.findall("joint")}
    mimic = {e.get("name") for e in root.findall("joint") if e.find("mimic") is not None}
    return links, joints, mimic


def test_names_match_urdf(robot):
    links, joints, mimic = urdf_names(robot.urdf)
    model = robot.model
    movable = {n for n, t in joints.items() if t in ("revolute", "continuous", "prismatic")} - mimic
    assert model.nq == len(model.joint_names) == len(movable)
    assert set(model.joint_names) == movable
    assert len(set(model.joint_names)) == model.nq
    # every URDF link is addressable, as a link (body) or as a frame
    addressable = set(model.link_names) | set(model.frame_names)
    assert set(links) <= addressable
    assert all(isinstance(n, str) for n in model.link_names + model.frame_names)


def test_joint_order_deterministic(robot):
    again = rmp.Model.from_urdf(str(robot.urdf))
    assert again.joint_names == robot.model.joint_names
    assert again.link_names == robot.model.link_names
    assert again.frame_names == robot.model.frame_names


def test_from_urdf_string_equals_file(robot):
    xml = robot.urdf.read_text()
    model = rmp.Model.from_urdf_string(xml)
    assert model.joint_names == robot.model.joint_names
    q, base = np.linspace(-0.1, 0.1, model.nq), np.eye(4)
    assert_close(model.com(q, base), robot.model.com(q, base), rtol=0)


def _all_names(model):
    return list(dict.fromkeys(model.link_names + model.frame_names))


def test_frame_poses(robot, states):
    pm, pd = robot.pmodel, robot.pin_data()
    names = _all_names(robot.model)
    ids = [robot.pin_frame_id(n) for n in names]
    for q, base in states:
        pin.framesForwardKinematics(pm, pd, robot.pin_q(q, base))
        for name, fid in zip(names, ids):
            pose = robot.model.frame_pose(name, q, base)
            assert pose.shape == (4, 4)
            assert_close(pose, pd.oMf[fid].homogeneous, what=f"{robot.name} pose of {name}")


def test_talos_sole_frame(talos, rng):
    """A fixed child link (merged into its parent body) stays addressable."""
    from oracle import random_base

    assert "left_sole_link" in talos.model.frame_names + talos.model.link_names
    pm, pd = talos.pmodel, talos.pin_data()
    fid = pm.getFrameId("left_sole_link")
    for _ in range(5):
        q, base = talos.random_q(rng), random_base(rng)
        pin.framesForwardKinematics(pm, pd, talos.pin_q(q, base))
        assert_close(talos.model.frame_pose("left_sole_link", q, base), pd.oMf[fid].homogeneous,
                     what="left_sole_link")


def test_base_link_pose_is_base(robot, states):
    """The URDF root link is the base: its pose is ``base`` itself."""
    root = robot.model.link_names[0]
    for q, base in states:
        assert_close(robot.model.frame_pose(root, q, base), base, what="root link")


def test_humanoid_shipped():
    """The shipped humanoid: 25-30 joints, a sole frame on each foot, physical mass."""
    model = rmp.Model.humanoid()
    assert 25 <= model.nq <= 30
    soles = [n for n in model.frame_names + model.link_names if "sole" in n.lower()]
    assert len(set(soles)) >= 2, soles
    assert 10.0 < model.total_mass < 200.0
    # the two soles sit at the bottom at the zero pose, symmetric about the sagittal plane
    poses = [model.frame_pose(n, np.zeros(model.nq), np.eye(4)) for n in sorted(set(soles))[:2]]
    c = model.com(np.zeros(model.nq), np.eye(4))
    for p in poses:
        assert p[2, 3] < c[2]
    assert abs(poses[0][1, 3] + poses[1][1, 3]) < 1e-9


def test_fixed_base_model(talos, rng):
    """``floating_base=False``: the same kinematics with the base pose given."""
    from oracle import random_base

    fixed = rmp.Model.from_urdf(str(talos.urdf), floating_base=False)
    assert fixed.joint_names == talos.model.joint_names
    q, base = talos.random_q(rng), random_base(rng)
    assert_close(fixed.com(q, base), talos.model.com(q, base), what="fixed-base CoM")
    assert_close(fixed.frame_pose("left_sole_link", q, base),
                 talos.model.frame_pose("left_sole_link", q, base), what="fixed-base pose")


@pytest.mark.parametrize("bad", ["no_such_frame", "", "LEFT_SOLE_LINK"])
def test_unknown_frame(talos, bad):
    with pytest.raises(ValueError, match="no_such_frame|frame|LEFT_SOLE_LINK"):
        talos.model.frame_pose(bad, np.zeros(talos.nq), np.eye(4))
