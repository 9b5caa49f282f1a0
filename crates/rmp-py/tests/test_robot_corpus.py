"""Every URDF of example-robot-data that Pinocchio loads, rmp loads too,
and agrees with Pinocchio on it: joint names, total mass, CoM and centroidal
CRB inertia at seeded random poses, to ``RTOL`` (1e-9).

Pinocchio is built without mimic support (``mimic=False``, its default: mimic
followers are independent joints), which loads every file that urdfdom parses;
the followers are then set from their leaders (``m q_leader + o``, read from the
URDF here, independently of rmp), so both describe the same robot. Non-physical
link inertias (CAD exports) load with an ``rmp.PhysicsWarning`` per link and are
used as given, as Pinocchio does. No meshes are read.
"""

from __future__ import annotations

import functools
import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import rmp
from oracle import RTOL, Robot, assert_close, erd_robots_dir, pin, pin_inertia_to_ours, random_base

#: Random poses per robot (the first is the zero pose with an identity base).
N_POSES = 8


def corpus() -> list[Path]:
    """Every ``.urdf`` shipped by the installed example-robot-data."""
    return sorted(erd_robots_dir().glob("**/*.urdf"))


def corpus_id(path: Path) -> str:
    return str(path.relative_to(erd_robots_dir()))


@functools.lru_cache(maxsize=None)
def pinocchio_model(path: Path):
    """Pinocchio's model with a free-flyer root, or ``None`` where it refuses the
    file (``ur3.urdf``: no robot name, no links)."""
    try:
        return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer(), False)
    except (RuntimeError, ValueError):
        return None


def mimic_relations(path: Path) -> dict[str, tuple[str, float, float]]:
    """``follower -> (leader, multiplier, offset)`` from the URDF's ``<mimic>``
    elements, chains resolved, leaving out followers whose chain ends at no
    movable joint that mimics nothing (those are independent joints in both)."""
    root = ET.parse(path).getroot()
    movable = {}
    for j in root.findall("joint"):
        if j.get("type") in ("revolute", "continuous", "prismatic"):
            m = j.find("mimic")
            movable[j.get("name")] = None if m is None else (
                m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0)))
    out = {}
    for name, rel in movable.items():
        if rel is None:
            continue
        leader, mult, off = rel
        for _ in range(len(movable)):
            if leader not in movable:
                break
            nxt = movable[leader]
            if nxt is None:
                out[name] = (leader, mult, off)
                break
            leader, mult, off = nxt[0], mult * nxt[1], mult * nxt[2] + off
    return out


def depth_first_joints(path: Path, mimics, by_name: bool) -> list[str]:
    """The movable joints of the URDF that are not mimic followers, in
    depth-first pre-order from the root link, siblings in declaration order or
    (``by_name``) sorted by joint name: urdfdom keeps joints in a ``std::map``,
    so Pinocchio meets siblings in name order; rmp keeps the file's order."""
    root = ET.parse(path).getroot()
    joints = root.findall("joint")
    children: dict[str, list] = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
    child_links = {j.find("child").get("link") for j in joints}
    (base,) = [link.get("name") for link in root.findall("link") if link.get("name") not in child_links]

    def kids(link):
        js = children.get(link, [])
        return sorted(js, key=lambda j: j.get("name").encode()) if by_name else js

    out, stack = [], list(reversed(kids(base)))
    while stack:
        j = stack.pop()
        if j.get("type") in ("revolute", "continuous", "prismatic") and j.get("name") not in mimics:
            out.append(j.get("name"))
        stack.extend(reversed(kids(j.find("child").get("link"))))
    return out


class CorpusRobot(Robot):
    """``oracle.Robot`` with the mimic followers set from their leaders."""

    def __init__(self, name, urdf, model, pmodel, mimics):
        self.mimics = mimics
        super().__init__(name=name, urdf=urdf, model=model, pmodel=pmodel)

    def pin_q(self, q, base):
        out = super().pin_q(q, base)
        value = dict(zip(self.model.joint_names, np.asarray(q, dtype=float)))
        pm = self.pmodel
        for follower, (leader, mult, off) in self.mimics.items():
            j = pm.joints[pm.getJointId(follower)]
            x = mult * value[leader] + off
            if j.nq == 1:
                out[j.idx_q] = x
            else:  # continuous: (cos, sin)
                out[j.idx_q], out[j.idx_q + 1] = math.cos(x), math.sin(x)
        return out


PATHS = corpus()
LOADABLE = [p for p in PATHS if pinocchio_model(p) is not None]


def test_the_corpus_is_there():
    """example-robot-data 6.0.0: 69 URDF files, 68 of which Pinocchio loads."""
    assert len(PATHS) >= 60, PATHS
    assert len(LOADABLE) >= len(PATHS) - 1


@pytest.mark.parametrize("path", LOADABLE, ids=corpus_id)
def test_loads_and_agrees_with_pinocchio(path: Path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = rmp.Model.from_urdf(str(path))
    physics = [w for w in caught if issubclass(w.category, rmp.PhysicsWarning)]
    assert len(physics) == len(caught), [str(w.message) for w in caught]
    frames = set(model.frame_names)
    for w in physics:
        text = str(w.message)
        assert text.startswith("link '"), text
        assert text.split("'")[1] in frames, text
        # once per occurrence: no message repeats
    assert len({str(w.message) for w in physics}) == len(physics)

    pmodel = pinocchio_model(path)
    mimics = mimic_relations(path)
    robot = CorpusRobot(corpus_id(path), path, model, pmodel, mimics)

    # Joint names: Pinocchio's, the mimic followers aside. Both are depth-first;
    # siblings come in file order in rmp, in name order in Pinocchio.
    pin_names = [n for n in list(pmodel.names)[2:] if n not in mimics]
    assert sorted(model.joint_names) == sorted(pin_names)
    assert model.joint_names == depth_first_joints(path, mimics, by_name=False)
    assert pin_names == depth_first_joints(path, mimics, by_name=True)

    assert_close(model.total_mass, pin.computeTotalMass(pmodel), what="total mass")
    rng = np.random.default_rng(20090612)
    pd = pmodel.createData()
    for k in range(N_POSES):
        q, base = ((np.clip(np.zeros(robot.nq), robot.lower, robot.upper), np.eye(4)) if k == 0
                   else (robot.random_q(rng), random_base(rng)))
        pq = robot.pin_q(q, base)
        assert_close(model.com(q, base), pin.centerOfMass(pmodel, pd, pq), what=f"CoM, pose {k}")
        pin.ccrba(pmodel, pd, pq, np.zeros(pmodel.nv))
        assert_close(model.crb_inertia(q, base, frame="centroidal"), pin_inertia_to_ours(pd.Ig.matrix()),
                     what=f"centroidal inertia, pose {k}")


@pytest.mark.parametrize("path", [p for p in PATHS if pinocchio_model(p) is None], ids=corpus_id)
def test_what_pinocchio_refuses_is_a_clear_error(path: Path):
    """``ur3.urdf`` (an empty ``<robot/>``): a ValueError naming the problem."""
    with pytest.raises(ValueError, match="no links"):
        rmp.Model.from_urdf(str(path))


def test_strict_refuses_a_robot_with_non_physical_inertias():
    """The warnings of the corpus are refusals under ``strict=True``."""
    path = erd_robots_dir() / "allegro_hand_description/urdf/allegro_right_hand.urdf"
    with pytest.warns(rmp.PhysicsWarning, match="triangle inequality"):
        rmp.Model.from_urdf(str(path))
    with pytest.raises(ValueError, match="link '.*': principal moments .* violate the triangle inequality"):
        rmp.Model.from_urdf(str(path), strict=True)
    xml = path.read_text()
    with pytest.raises(ValueError, match="triangle inequality"):
        rmp.Model.from_urdf_string(xml, strict=True)
