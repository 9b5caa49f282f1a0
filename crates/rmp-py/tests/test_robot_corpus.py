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


# ---- MJCF: gymnasium's and dm_control's asset folders, and the test models ----

mujoco = pytest.importorskip("mujoco")

#: The MJCF models written for rmp's tests: ball joints, mesh inertia, sites
#: named like their bodies.
TEST_MJCF = [Path(__file__).resolve().parents[2] / "rmp-core" / "tests" / "data" / "ball_walker.xml"]


def package_dir(name: str) -> Path | None:
    """An installed package's directory, found without importing it."""
    import importlib.util

    spec = importlib.util.find_spec(name)
    return None if spec is None or spec.origin is None else Path(spec.origin).parent


def mjcf_corpus() -> list[Path]:
    """Every ``.xml`` of gymnasium's MuJoCo assets and of dm_control's suite and
    locomotion folders that MuJoCo itself compiles to at least one body (the
    others are fragments: included files, materials), then the test models."""
    dirs = []
    gym = package_dir("gymnasium")
    if gym is not None:
        dirs.append(gym / "envs" / "mujoco" / "assets")
    dmc = package_dir("dm_control")
    if dmc is not None:
        dirs += [dmc / "suite", dmc / "locomotion"]
    files = sorted(f for d in dirs for f in d.glob("**/*.xml"))
    # A fragment may compile to an empty world (materials, defaults): not a robot.
    return [f for f in files if mujoco_model(f) is not None and mujoco_model(f).nbody > 1] + TEST_MJCF


def mjcf_id(path: Path) -> str:
    parts = path.parts
    for anchor in ("gymnasium", "dm_control", "rmp-core"):
        if anchor in parts:
            return "/".join(parts[parts.index(anchor):])
    return path.name


@functools.lru_cache(maxsize=None)
def mujoco_model(path: Path):
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError:
        return None


#: What rmp refuses of the MJCF corpus, and the words of its error (none now:
#: the dog's and the quadruped's second free body, a ball, is left out).
MJCF_REFUSED: dict[str, str] = {}

#: The models with free bodies beside the robot (props), each left out with a
#: PhysicsWarning naming it.
MJCF_PROPS = {
    "dm_control/suite/dog.xml": ["ball"],
    "dm_control/suite/quadruped.xml": ["ball"],
}

#: Where rmp and MuJoCo disagree by more than 1e-9, and why: the fused fruit
#: fly's centroidal inertia, relative 0.73e-9 to 1.05e-9 at the four states (CoM,
#: mass and CMM agree). MuJoCo's compiler diagonalizes each mesh's unit-density
#: inertia (about 3e-7 for a leg segment) by a Jacobi iteration (mjuu_eig3) that
#: stops at an absolute 1e-12 off-diagonal and keeps the diagonal only: for
#: tarsus_T2_2_right_body.msh it drops 9.3e-8 of the tensor (that iteration run
#: on rmp's exact tensor gives MuJoCo's mesh_quat to 9e-12). With MuJoCo's body
#: poses and rmp's per-body tensors the fly's centroidal inertia equals rmp's to
#: 5e-15 at all four states: the whole difference is MuJoCo's truncation, which
#: rmp does not copy.
MJCF_DISAGREE = {
    "dm_control/locomotion/walkers/assets/build_fruitfly/assets/drosophila_fused.xml":
        "MuJoCo keeps a truncated diagonalization of the fly's tiny mesh inertias: 1.05e-9 at one state",
}


def robot_root(mj) -> int:
    """The robot's root body as rmp chooses it, from MuJoCo's model: among the
    free top-level bodies, the one with the most bodies in its subtree (the
    first of those); 0 (the world) when there is no free top-level body."""
    free = [mj.jnt_bodyid[j] for j in range(mj.njnt)
            if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE and mj.body_parentid[mj.jnt_bodyid[j]] == 0]
    if not free:
        return 0
    size = {b: int(np.sum(mj.body_rootid == b)) for b in free}
    return max(free, key=lambda b: (size[b], -b))


class MjcfRobot:
    """An rmp model and MuJoCo's of the same file, with MuJoCo's state as rmp's
    inputs: q is qpos (hinge and slide entries minus qpos0, ball joints' quaternions
    as they are) but the free joint's; qd is qvel but the free joint's. Only the
    robot counts: the subtree of its free body (static scenery and other free
    bodies beside it are not in the rmp model), else every body but the world."""

    def __init__(self, model, mj):
        self.model, self.mj, self.data = model, mj, mujoco.MjData(mj)
        self.root = robot_root(mj)
        self.free = self.root != 0
        self.bodies = [b for b in range(1, mj.nbody) if not self.free or mj.body_rootid[b] == self.root]
        in_robot = set(self.bodies)
        self.joints = [j for j in range(mj.njnt) if mj.jnt_bodyid[j] in in_robot]
        self.dofs = [v for v in range(mj.nv) if mj.dof_bodyid[v] in in_robot]
        self.first = 1 if self.free else 0  # the free joint is the robot's first

    def random_state(self, rng):
        mj, d = self.mj, self.data
        d.qpos[:] = mj.qpos0
        for j in range(mj.njnt):
            adr, kind = mj.jnt_qposadr[j], mj.jnt_type[j]
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                d.qpos[adr:adr + 3] = rng.normal(size=3)
                quat = rng.normal(size=4)
                d.qpos[adr + 3:adr + 7] = quat / np.linalg.norm(quat)
            elif kind == mujoco.mjtJoint.mjJNT_BALL:
                quat = rng.normal(size=4)
                d.qpos[adr:adr + 4] = quat / np.linalg.norm(quat)
            else:
                d.qpos[adr] += rng.uniform(-1.0, 1.0)
        d.qvel[:] = rng.normal(size=mj.nv)
        mujoco.mj_forward(mj, d)

    def inputs(self):
        mj, d = self.mj, self.data
        q = []
        for j in self.joints[self.first:]:
            adr = mj.jnt_qposadr[j]
            if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
                q.extend(d.qpos[adr:adr + 4])
            else:
                q.append(d.qpos[adr] - mj.qpos0[adr])
        base = np.eye(4)
        if self.free:
            base[:3, :3] = d.xmat[self.root].reshape(3, 3)
            base[:3, 3] = d.xpos[self.root]
        elif self.model.link_names[0] != "world":  # a jointless top-level body is the base
            b = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, self.model.link_names[0])
            base[:3, :3], base[:3, 3] = d.xmat[b].reshape(3, 3), d.xpos[b]
        return np.array(q), base

    def centroidal(self):
        """MuJoCo's CoM, centroidal inertia and centroidal momentum matrix (each
        body's mj_jac at its CoM), columns MuJoCo's qvel."""
        mj, d = self.mj, self.data
        mass = mj.body_mass[self.bodies]
        com = (mass[:, None] * d.xipos[self.bodies]).sum(axis=0) / mass.sum()
        inertia, cmm = np.zeros((3, 3)), np.zeros((6, mj.nv))
        jacp, jacr = np.zeros((3, mj.nv)), np.zeros((3, mj.nv))
        for b in self.bodies:
            r = d.ximat[b].reshape(3, 3)
            i_world = r @ np.diag(mj.body_inertia[b]) @ r.T
            off, m = d.xipos[b] - com, mj.body_mass[b]
            inertia += i_world + m * (off @ off * np.eye(3) - np.outer(off, off))
            mujoco.mj_jac(mj, d, jacp, jacr, d.xipos[b], b)
            cmm[:3] += i_world @ jacr + m * np.cross(off, jacp.T).T
            cmm[3:] += m * jacp
        return com, inertia, cmm[:, self.dofs]

    def rmp_columns(self, base):
        """P with rmp's [v0; qd] = P qvel (the robot's entries of qvel; zero base
        columns for a fixed base)."""
        nv = len(self.dofs)
        p = np.zeros((6 + nv - 6 * self.free, nv))
        if self.free:
            p[:3, 3:6] = np.eye(3)
            p[3:6, :3] = base[:3, :3].T
            p[6:, 6:] = np.eye(nv - 6)
        else:
            p[6:, :] = np.eye(nv)
        return p


MJCF = mjcf_corpus()


def test_the_mjcf_corpus_is_there():
    """gymnasium 1.4.0's 14 models and dm_control 1.0.38's suite and walkers."""
    ids = [mjcf_id(p) for p in MJCF]
    assert "dm_control/suite/humanoid_CMU.xml" in ids, ids
    assert "gymnasium/envs/mujoco/assets/humanoid.xml" in ids, ids
    assert len(MJCF) >= 30, ids


@pytest.mark.parametrize("path", [
    pytest.param(p, marks=pytest.mark.xfail(reason=MJCF_DISAGREE[mjcf_id(p)], strict=True))
    if mjcf_id(p) in MJCF_DISAGREE else p for p in MJCF], ids=mjcf_id)
def test_mjcf_loads_and_agrees_with_mujoco(path: Path):
    """Mass, CoM, centroidal inertia and centroidal momentum matrix at seeded
    random states, to 1e-9 (relative to the robot's scale); a refusal is
    expected only where MJCF_REFUSED says, with its words."""
    key = mjcf_id(path)
    if key in MJCF_REFUSED:
        with pytest.raises(ValueError, match=MJCF_REFUSED[key]):
            rmp.Model.from_mjcf(str(path))
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", rmp.PhysicsWarning)
        model = rmp.Model.from_mjcf(str(path))
    left_out = [str(w.message).split("'")[1] for w in caught if "a free body beside the robot" in str(w.message)]
    assert left_out == MJCF_PROPS.get(key, []), [str(w.message) for w in caught]
    if left_out:
        with pytest.raises(ValueError, match=f"body '{left_out[0]}': a free body beside the robot"):
            rmp.Model.from_mjcf(str(path), strict=True)
    robot = MjcfRobot(model, mujoco_model(path))
    mj = robot.mj
    assert model.nqdot == len(robot.dofs) - 6 * robot.free
    assert model.link_names[0] == mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, robot.root) or not robot.free
    total = mj.body_mass[robot.bodies].sum()
    assert_close(model.total_mass, total, what="total mass")
    if total <= 0.0:
        return
    rng = np.random.default_rng(20090612)
    for k in range(4):
        robot.random_state(rng)
        q, base = robot.inputs()
        com, inertia, cmm = robot.centroidal()
        assert_close(model.com(q, base), com, what=f"CoM, state {k}")
        assert_close(model.crb_inertia(q, base, "centroidal")[:3, :3], inertia, what=f"centroidal inertia, state {k}")
        got = model.centroidal_momentum_matrix(q, base) @ robot.rmp_columns(base)
        assert_close(got, cmm, what=f"CMM, state {k}")
