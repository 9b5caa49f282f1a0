"""The oracle side of the Python suite: real humanoid URDFs, the matching
Pinocchio models and the conversions between the two libraries' conventions.

Conventions bridged here (rmp's are those of the chapter and DESIGN.md):

==================  ==================================  ==================================
                    rmp                                 Pinocchio
==================  ==================================  ==================================
twists / wrenches   angular-first ``[w; v]``, ``[m; f]``  linear-first ``[v; w]``, ``[f; m]``
joint vector        ``q`` in ``model.joint_names`` order   ``[p; quat_xyzw; joints...]``, by
                                                        ``idx_q`` (continuous: cos, sin)
base pose           4x4 ``T0`` (world from base)          ``q[:7]``
base velocity       body twist ``T0^-1 dT0/dt``, ang.-1st  ``v[:6]`` local frame, linear-first
==================  ==================================  ==================================

The Pinocchio model is built with ``JointModelFreeFlyer`` so that its root joint
is our floating base; fixed joints are frames in both.
"""

from __future__ import annotations

import dataclasses
import functools
import glob
import importlib.metadata
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np


import rmp

import pinocchio as pin  # the oracle: a hard requirement of this suite

#: Relative tolerance of the Pinocchio cross-checks of the model methods.
RTOL = 1e-9

REPO = Path(__file__).resolve().parents[3]
HUMANOID_URDF = REPO / "crates" / "rmp-core" / "models" / "humanoid.urdf"
#: A synthetic robot with every URDF feature rmp supports (continuous,
#: prismatic, tilted axes, welded links, a mimic joint).
FEATURES_URDF = Path(__file__).resolve().parent / "data" / "features.urdf"

#: URDF robots of example-robot-data used by the suite: name -> path inside its
#: ``robots`` directory.
ERD_ROBOTS = {
    "talos_reduced": "talos_data/robots/talos_reduced.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
}


# --------------------------------------------------------------------------
# numeric checks
# --------------------------------------------------------------------------
def run_example(name: str, *args: str) -> None:
    """Runs ``examples/NAME`` as a script with this suite's interpreter and rmp (its sys.path as
    PYTHONPATH), pictures drawn off screen; it must exit 0 within 10 minutes."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path), "MPLBACKEND": "Agg"}
    subprocess.run([sys.executable, str(REPO / "examples" / name), *args], check=True, env=env,
                   capture_output=True, timeout=600)


def rel_err(a, b) -> float:
    """``|a - b| / max(1, |b|)`` in the Frobenius norm (``b`` is the reference)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"shape {a.shape} != reference shape {b.shape}"
    return float(np.linalg.norm(a - b) / max(1.0, np.linalg.norm(b)))


def assert_close(a, b, rtol: float = RTOL, what: str = "") -> None:
    """Norm-relative check ``|a - b| <= rtol * max(1, |b|)``; ``b`` is the oracle."""
    err = rel_err(a, b)
    assert np.all(np.isfinite(a)), f"{what}: non-finite values in {a}"
    assert err <= rtol, (
        f"{what}: relative error {err:.3e} > {rtol:.0e}\n"
        f"ours=\n{np.asarray(a)}\nreference=\n{np.asarray(b)}"
    )


def skew(w) -> np.ndarray:
    """``S(w)`` with ``S(w) x = w x x``."""
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# Swaps the two 3-blocks of a 6-vector: linear-first <-> angular-first.
SWAP6 = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])


def pin_inertia_to_ours(mat6) -> np.ndarray:
    """A Pinocchio 6x6 spatial inertia (linear-first) to angular-first (eq. 9)."""
    return SWAP6 @ np.asarray(mat6) @ SWAP6


def pin_mass_matrix(robot, q, base) -> np.ndarray:
    """Pinocchio's joint-space mass matrix (crba fills the upper triangle only)."""
    pm, pd = robot.pmodel, robot.pin_data()
    mass_matrix = pin.crba(pm, pd, robot.pin_q(q, base))
    return np.triu(mass_matrix) + np.triu(mass_matrix, 1).T


# --------------------------------------------------------------------------
# robots
# --------------------------------------------------------------------------
def erd_robots_dir() -> Path:
    """The ``robots`` directory of the installed example-robot-data (no download).

    example-robot-data 6 ships no Python module, only files under
    ``cmeel.prefix/share``; older versions had ``example_robot_data.getModelPath``.
    """
    try:  # pragma: no cover - depends on the installed version
        import example_robot_data as erd  # type: ignore

        if hasattr(erd, "getModelPath"):
            return Path(erd.getModelPath(ERD_ROBOTS["talos_reduced"]))
    except ImportError:
        pass
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        s = str(f).replace(os.sep, "/")
        if s.endswith(ERD_ROBOTS["talos_reduced"]):
            full = Path(dist.locate_file(f)).resolve()
            return Path(str(full)[: -len(ERD_ROBOTS["talos_reduced"])])
    hits = glob.glob(str(Path(dist.locate_file("")) / "**" / "talos_reduced.urdf"), recursive=True)
    if hits:
        return Path(hits[0]).parents[2]
    raise FileNotFoundError("example-robot-data is installed but talos_reduced.urdf was not found")


@functools.lru_cache(maxsize=None)
def erd_urdf(name: str) -> Path:
    path = erd_robots_dir() / ERD_ROBOTS[name]
    assert path.is_file(), f"{path} missing"
    return path


#: Per robot: two contact frames (feet), the first one the stance foot.
SOLES = {
    "talos_reduced": ("left_sole_link", "right_sole_link"),
    "simple_humanoid": ("l_ankle", "r_ankle"),
    "humanoid": ("left_sole", "right_sole"),
    "features": ("foot_sole", "tool_tip"),
}


@dataclasses.dataclass
class Robot:
    """One robot seen by both libraries, with the conversions between them."""

    name: str
    urdf: Path
    model: "rmp.Model"
    pmodel: "pin.Model"

    def __post_init__(self):
        pm = self.pmodel
        assert pm.joints[1].shortname() == "JointModelFreeFlyer"
        self.idx_q = []
        self.idx_v = []
        self.nq_pin_joint = []
        self.lower = []
        self.upper = []
        for name in self.model.joint_names:
            assert pm.existJointName(name), f"{self.name}: joint {name!r} unknown to Pinocchio"
            j = pm.joints[pm.getJointId(name)]
            assert j.nv == 1, f"{name}: nv={j.nv}"
            self.idx_q.append(j.idx_q)
            self.idx_v.append(j.idx_v)
            self.nq_pin_joint.append(j.nq)
            lo, hi = pm.lowerPositionLimit[j.idx_q], pm.upperPositionLimit[j.idx_q]
            if j.nq == 2 or not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 2 * math.pi:
                lo, hi = -math.pi, math.pi  # continuous joint: any angle
            self.lower.append(lo)
            self.upper.append(hi)
        self.lower = np.array(self.lower)
        self.upper = np.array(self.upper)
        self.idx_v = np.array(self.idx_v, dtype=int)

    @property
    def nq(self) -> int:
        return len(self.model.joint_names)

    @property
    def soles(self):
        return SOLES[self.name]

    # ---- configurations ------------------------------------------------
    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform within the URDF joint limits (continuous joints: [-pi, pi])."""
        return rng.uniform(self.lower, self.upper)

    def pin_q(self, q, base) -> np.ndarray:
        """Our ``(q, base)`` to Pinocchio's configuration vector."""
        q = np.asarray(q, dtype=float)
        base = np.asarray(base, dtype=float)
        out = pin.neutral(self.pmodel)
        out[:7] = pin.SE3ToXYZQUAT(pin.SE3(base[:3, :3], base[:3, 3]))
        for k, (iq, nqj) in enumerate(zip(self.idx_q, self.nq_pin_joint)):
            if nqj == 1:
                out[iq] = q[k]
            else:  # continuous joint: (cos, sin)
                out[iq] = math.cos(q[k])
                out[iq + 1] = math.sin(q[k])
        return out

    def pin_v(self, qd, base_twist) -> np.ndarray:
        """Our ``(qdot, base body twist angular-first)`` to Pinocchio's ``v``."""
        v = np.zeros(self.pmodel.nv)
        base_twist = np.asarray(base_twist, dtype=float)
        v[0:3] = base_twist[3:6]  # linear
        v[3:6] = base_twist[0:3]  # angular
        v[self.idx_v] = qd
        return v

    def pin_columns_to_ours(self, jac) -> np.ndarray:
        """Columns of a Pinocchio ``(.., nv)`` matrix to ours ``(.., 6 + nq)``:
        ``[base body twist angular-first; qdot in joint_names order]``."""
        jac = np.asarray(jac)
        return np.hstack([jac[:, 3:6], jac[:, 0:3], jac[:, self.idx_v]])

    def pin_data(self):
        return self.pmodel.createData()

    def pin_frame_id(self, name: str) -> int:
        """A Pinocchio frame of that URDF name, a BODY frame when there is one."""
        pm = self.pmodel
        if pm.existFrame(name, pin.FrameType.BODY):
            return pm.getFrameId(name, pin.FrameType.BODY)
        assert pm.existFrame(name), f"{self.name}: frame {name!r} unknown to Pinocchio"
        return pm.getFrameId(name)


def random_base(rng: np.random.Generator, spread: float = 1.0) -> np.ndarray:
    """A random rigid transform: uniform rotation, translation ~ N(0, spread)."""
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    rot = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).toRotationMatrix()
    base = np.eye(4)
    base[:3, :3] = rot
    base[:3, 3] = rng.normal(scale=spread, size=3)
    return base


def random_twist(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    return rng.normal(scale=scale, size=6)


@functools.lru_cache(maxsize=None)
def load_robot(name: str) -> Robot:
    if name == "humanoid":
        assert HUMANOID_URDF.is_file(), f"shipped humanoid URDF missing at {HUMANOID_URDF}"
        model = rmp.Model.humanoid()
        urdf = HUMANOID_URDF
    elif name == "features":
        urdf = FEATURES_URDF
        model = rmp.Model.from_urdf(str(urdf))
    else:
        urdf = erd_urdf(name)
        model = rmp.Model.from_urdf(str(urdf), floating_base=True)
    # mimic=True: Pinocchio models URDF mimic joints as followers (JointModelMimic)
    pmodel = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer(), True)
    return Robot(name=name, urdf=urdf, model=model, pmodel=pmodel)




# --------------------------------------------------------------------------
# the CRB inertia 9-vector (eq. 24) and contact-constrained motion, Pinocchio side
# --------------------------------------------------------------------------
def unskew(m) -> np.ndarray:
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def strung(rot, first_moment) -> np.ndarray:
    """``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)``."""
    return np.array([rot[0, 0], rot[0, 1], rot[0, 2], rot[1, 1], rot[1, 2], rot[2, 2], *first_moment])


def pin_strung(robot, q, base, frame: str) -> np.ndarray:
    """The 9-vector of the CRB inertia in ``frame`` from Pinocchio alone."""
    pm, pd = robot.pmodel, robot.pin_data()
    if frame == "base":
        mat = pin_inertia_to_ours(pin_mass_matrix(robot, q, base)[:6, :6])
        return strung(mat[:3, :3], unskew(mat[:3, 3:]))
    pin.forwardKinematics(pm, pd, robot.pin_q(q, base))
    total = pin.Inertia.Zero()
    for i in range(1, pm.njoints):
        total += pd.oMi[i].act(pm.inertias[i])
    mat = pin_inertia_to_ours(total.matrix())  # about the world origin, world axes
    first_moment = unskew(mat[:3, 3:])  # m c
    if frame == "world":
        return strung(mat[:3, :3], first_moment)
    assert frame == "centroidal"
    return strung(np.array(total.inertia), first_moment)  # Pinocchio's inertia is about the CoM


def pin_frame_pose(robot, q, base, name) -> "pin.SE3":
    pm, pd = robot.pmodel, robot.pin_data()
    pin.framesForwardKinematics(pm, pd, robot.pin_q(q, base))
    return pin.SE3(pd.oMf[robot.pin_frame_id(name)])


def base_keeping_contact(robot, q, contact: str, world_from_contact: "pin.SE3") -> np.ndarray:
    """The base pose that puts ``contact`` at ``world_from_contact`` at joint
    vector ``q``: ``T0 = T_c (T0^-1 T_c)(q)^-1`` (Pinocchio FK)."""
    base_from_contact = pin_frame_pose(robot, q, np.eye(4), contact)
    return (world_from_contact * base_from_contact.inverse()).homogeneous


def base_exp(base, xi) -> np.ndarray:
    """``T0 exp(xi)``, ``xi`` angular-first (Pinocchio's exp6 is linear-first)."""
    xi = np.asarray(xi, dtype=float)
    return base @ pin.exp6(pin.Motion(xi[3:], xi[:3])).homogeneous


def pin_acc(robot, qdd, base_acc) -> np.ndarray:
    """Our ``(qddot, d/dt base body twist, angular-first)`` to Pinocchio's ``a``
    (the free-flyer acceleration is the derivative of its local velocity)."""
    return robot.pin_v(qdd, base_acc)


def pin_centroidal(robot, q, base, qd, v0, qdd, a0):
    """Pinocchio's ``(h_G, dh_G/dt, CoM)`` reordered angular-first."""
    pm, pd = robot.pmodel, robot.pin_data()
    pin.computeCentroidalMomentumTimeVariation(
        pm, pd, robot.pin_q(q, base), robot.pin_v(qd, v0), pin_acc(robot, qdd, a0))
    hg, dhg = pd.hg, pd.dhg
    return (np.concatenate([hg.angular, hg.linear]), np.concatenate([dhg.angular, dhg.linear]),
            np.array(pd.com[0]))


def random_motion(robot, rng, scale=1.0):
    """Random ``(qd, base_twist, qdd, base_acc)``."""
    return (rng.normal(scale=scale, size=robot.nq), rng.normal(scale=scale, size=6),
            rng.normal(scale=scale, size=robot.nq), rng.normal(scale=scale, size=6))


def reference_cop(mass, com, dhg, gravity, normal, height):
    """Independent solution: ``f_r = dl/dt - M g``; the CoP on the plane is where
    ``dk_G/dt - (r_P - r_G) x f_r`` is along the normal (no tangential moment)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    dk, dl = dhg[:3], dhg[3:]
    f = dl - mass * np.asarray(gravity, float)
    # unknown r_P = p: (dk - (p - c) x f) x n = 0, i.e. (p x f) x n = (dk + c x f) x n,
    # linear in p (rank 2), completed by the plane n . p = h; solved in least squares
    a = np.array([np.cross(np.cross(e, f), n) for e in np.eye(3)]).T  # a @ p = (p x f) x n
    a = np.vstack([a, n])
    rhs = np.concatenate([np.cross(dk + np.cross(com, f), n), [height]])
    p = np.linalg.lstsq(a, rhs, rcond=None)[0]
    m_n = n @ (dk - np.cross(p - com, f))
    return p, f, m_n
