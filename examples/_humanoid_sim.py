"""A URDF humanoid in MuJoCo for the push experiments (push_recovery.py, push_evidence.py,
reaction_mass_bounds.py): MuJoCo simulates, rmp models.

`Sim(urdf)` adds a `<foot>_sole` frame (massless) under each link with 3+ collision spheres, at their
sole's centre; a robot without such links first gets 4 spheres at the bottom corners of the bounding box
of its feet's collision boxes or meshes (the two links reaching lowest). MuJoCo's model of the URDF text
drives every joint through PD actuators, tau = clip(kp (q_ref - q) + kd (qd_ref - qd), +-effort), with
gains scaled by the robot's weight times its CoM height (GAINS); rmp's model is of the same text. The G1
stands in G1_POSE, other robots in a pose derived from their legs' kinematics (KNEE_BEND).
"""

from __future__ import annotations

import math
import pathlib
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import rmp
from _robots import collision_points

DT, SETTLE = 0.002, 2.0  # s: the simulation's step, the posture holding before a run
ARMATURE = 0.01  # kg m^2, MuJoCo's rotor inertia on each joint (not in the URDF, nor in rmp's model)
G = 9.81  # m/s^2
# PD gains by joint class, the same for both controllers: (kp / (M g l), kd / (M g l sqrt(l / g))), M the robot's
# mass and l its standing CoM height above the soles; the products rounded to two significant digits (the G1's
# 300 / 20, 40 at the ankles, 50 / 2). "ankle": the leg joints below the knee; "leg": the other joints between
# the root and a foot or the torso; "other": the rest (arms, wrists, head). kp at most KP_PER_EFFORT times the
# joint's effort limit (its torque saturates no sooner than 0.1 rad off target), kd scaled down with it.
GAINS = {"ankle": (1.34, 0.676), "leg": (1.34, 0.338), "other": (0.223, 0.0338)}
KP_PER_EFFORT = 10.0  # 1/rad
# Standing pose of the G1 (rad), by joint-name pattern: knees slightly bent, feet flat.
G1_POSE = {"hip_pitch": -0.2, "knee": 0.42, "ankle_pitch": -0.23, "elbow": 0.9,
           "left_shoulder_roll": 0.2, "right_shoulder_roll": -0.2}
# Other robots' pose: each knee bent by KNEE_BEND (the G1's), its leg's hip and ankle pitch joints turned back so
# the three sum to 0 about the lateral axis (pelvis upright, soles flat), split so the CoM is over the soles'
# midpoint; every other joint at 0.
KNEE_BEND = 0.42  # rad
# Feet without 3+ collision spheres: the links whose collision boxes or meshes reach within FOOT_DEPTH of the
# robot's lowest point in the neutral pose; their geometry becomes 4 spheres of SOLE_SPHERE radius (the G1's foot
# spheres') at the bottom corners of its bounding box.
FOOT_DEPTH, SOLE_SPHERE = 0.01, 0.005  # m


def _spheres(link: ET.Element) -> list[tuple[np.ndarray, float]]:
    """The link's collision spheres: (centre in the link frame, radius)."""
    return [(np.array([float(v) for v in c.find("origin").get("xyz").split()]),
             float(c.find("geometry/sphere").get("radius")))
            for c in link.findall("collision") if c.find("geometry/sphere") is not None]


def _sphere_feet(root: ET.Element, urdf: pathlib.Path | None) -> list[str]:
    """Replaces the collision geometry of the feet (FOOT_DEPTH's rule) by 4 corner spheres; the feet, left
    (+y) first."""
    model = rmp.Model.from_urdf_string(ET.tostring(root, encoding="unicode"))
    q, base, world = np.zeros(model.nq), np.eye(4), {}
    for link in root.findall("link"):
        pts = [p for c in link.findall("collision") if (p := collision_points(c, urdf)) is not None]
        if pts:
            pose = np.asarray(model.frame_pose(link.get("name"), q, base))
            world[link.get("name")] = np.vstack(pts) @ pose[:3, :3].T + pose[:3, 3]
    if not world:
        raise ValueError("no collision geometry: the feet are unknown")
    lowest = min(p[:, 2].min() for p in world.values())
    feet = sorted((n for n, p in world.items() if p[:, 2].min() <= lowest + FOOT_DEPTH),
                  key=lambda n: -world[n][:, 1].mean())
    if len(feet) != 2:
        raise ValueError(f"{len(feet)} links reach within {FOOT_DEPTH} m of the lowest point, not 2 feet: {feet}")
    for name in feet:
        pose = np.asarray(model.frame_pose(name, q, base))
        if not np.allclose(pose[:3, :3], np.eye(3), atol=1e-9):
            raise ValueError(f"foot {name}: its frame is not level and facing +x in the neutral pose")
        lo, hi = world[name].min(0) - pose[:3, 3], world[name].max(0) - pose[:3, 3]
        link = root.find(f"link[@name='{name}']")
        for c in link.findall("collision"):
            link.remove(c)
        for x in (lo[0], hi[0]):
            for y in (lo[1], hi[1]):
                c = ET.SubElement(link, "collision")
                xyz = " ".join(repr(float(v)) for v in (x, y, lo[2] + SOLE_SPHERE))
                ET.SubElement(c, "origin", xyz=xyz, rpy="0 0 0")
                ET.SubElement(ET.SubElement(c, "geometry"), "sphere", radius=repr(SOLE_SPHERE))
    return feet


def with_soles(text: str, urdf: pathlib.Path | None = None) -> tuple[str, dict[str, rmp.control.ContactShape]]:
    """The URDF with a `<foot>_sole` frame under each link that has 3+ collision spheres (at the centre of
    their bottoms' bounding box), and each sole's rectangle (its half width the narrower pair's). Without
    such links, the feet's boxes or meshes (meshes found from `urdf`'s path) become corner spheres first."""
    root, soles = ET.fromstring(text), {}
    feet = None if any(len(_spheres(link)) >= 3 for link in root.findall("link")) else _sphere_feet(root, urdf)
    for link in root.findall("link"):
        spheres = _spheres(link)
        if len(spheres) < 3:
            continue
        pts = np.array([p - [0.0, 0.0, r] for p, r in spheres])
        centre = np.array([(pts[:, 0].max() + pts[:, 0].min()) / 2, pts[:, 1].mean(), pts[:, 2].min()])
        name = link.get("name") + "_sole"
        ET.SubElement(root, "link", name=name)
        joint = ET.SubElement(root, "joint", name=name + "_joint", type="fixed")
        ET.SubElement(joint, "origin", xyz=" ".join(map(str, centre)), rpy="0 0 0")
        ET.SubElement(joint, "parent", link=link.get("name"))
        ET.SubElement(joint, "child", link=name)
        soles[name] = rmp.control.ContactShape.Rectangle(
            half_length=float(np.ptp(pts[:, 0]) / 2), half_width=float(np.abs(pts[:, 1] - centre[1]).min()))
    if feet is not None:
        soles = {f + "_sole": soles[f + "_sole"] for f in feet}
    return ET.tostring(root, encoding="unicode"), soles


def mujoco_spec(text: str) -> mujoco.MjSpec:
    """MuJoCo's spec of the URDF: visuals and mesh collisions dropped (the feet's spheres stay), a free
    joint on the root, armature 0.01 kg m^2 per joint, a floor, 2 ms implicitfast steps. Inertias that
    violate the triangle inequality are balanced (Romeo's RShoulderYawLink and RElbowYawLink; none of the
    G1's or Talos's)."""
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>(?:(?!</collision>).)*?<mesh[^>]*>.*?</collision>", "", text, flags=re.S)
    text = re.sub(r"(<robot\b[^>]*>)", r'\1<mujoco><compiler discardvisual="true" balanceinertia="true" '
                  r'fusestatic="false"/></mujoco>', text, count=1)
    spec = mujoco.MjSpec.from_string(text)
    spec.worldbody.first_body().add_freejoint()
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_FREE:
            j.armature = ARMATURE
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], name="floor")
    spec.option.timestep, spec.option.integrator = DT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec


def _sig2(x: float) -> float:
    """x rounded to two significant digits."""
    return round(x, 1 - math.floor(math.log10(abs(x)))) if x else 0.0


class Sim:
    """The robot in MuJoCo with the PD actuators both controllers share, and rmp's model of it.

    The torso body: the deepest link on a moving joint whose name holds "torso" or "chest", else the root."""

    def __init__(self, path: pathlib.Path):
        text, self.soles = with_soles(path.read_text(), path)
        self.robot = rmp.Model.from_urdf_string(text)
        spec = mujoco_spec(text)
        mj = spec.compile()
        self.names = names = list(self.robot.joint_names)
        ids = [mj.joint(n).id for n in names]
        self.effort = np.array([np.abs(mj.jnt_actfrcrange[j]).max() if mj.jnt_actfrclimited[j] else 100.0 for j in ids])
        self._tree(text)
        lo, hi = np.asarray(self.robot.joint_limits).T
        if "g1" in path.name.lower():
            pose = [next((v for pat, v in G1_POSE.items() if pat in n), 0.0) for n in names]
        else:
            pose = self._derived_pose(lo, hi)
        self.q_stand = np.clip(pose, lo + 1e-3, hi - 1e-3)
        self.kp, self.kd = self._gains()
        for a in list(spec.actuators):
            spec.delete(a)
        for n, kp, kd, tau in zip(names, self.kp, self.kd, self.effort):
            act = spec.add_actuator(name=n, target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, kv=kd)
            act.forcelimited, act.forcerange, act.ctrllimited = True, [-tau, tau], False
        self.mj = mj = spec.compile()
        self.d = mujoco.MjData(mj)
        self.qadr, self.vadr = mj.jnt_qposadr[ids], mj.jnt_dofadr[ids]
        self.torso = mj.body(self.torso_name).id
        self.feet = [mj.body(s[: -len("_sole")]).id for s in self.soles]

    def _tree(self, text: str) -> None:
        """From the URDF: each leg's moving joints (root to foot), the torso's, the torso link."""
        root = ET.fromstring(text)
        up = {j.find("child").get("link"): j for j in root.findall("joint")}

        def chain(link: str) -> list[ET.Element]:
            out = []
            while link in up:
                out.append(up[link])
                link = up[link].find("parent").get("link")
            return out[::-1]

        self.joint_of = {j.get("name"): j for j in up.values()}
        self.legs = [[j.get("name") for j in chain(s[: -len("_sole")]) if j.get("type") != "fixed"] for s in self.soles]
        links = [l.get("name") for l in root.findall("link")]
        named = [l for l in links if ("torso" in l.lower() or "chest" in l.lower()) and l in up
                 and up[l].get("type") != "fixed"]
        self.torso_name = max(named, key=lambda l: len(chain(l))) if named else next(l for l in links if l not in up)
        self.spine = [j.get("name") for j in chain(self.torso_name) if j.get("type") != "fixed"]

    def _pitch_joints(self, leg: list[str]) -> tuple[list[str], np.ndarray]:
        """The leg's joints about the lateral axis in the neutral pose (hip, knee, ankle: top to bottom) and
        each one's sign (+1: its positive rotation is about +y)."""
        q, base, rows = np.zeros(self.robot.nq), np.eye(4), []
        for n in leg:
            j = self.joint_of[n]
            pose = np.asarray(self.robot.frame_pose(j.find("child").get("link"), q, base))
            xyz = j.find("axis").get("xyz") if j.find("axis") is not None else "1 0 0"  # URDF's default axis
            axis = pose[:3, :3] @ [float(v) for v in xyz.split()]
            if abs(axis[1]) > 0.9 * np.linalg.norm(axis):
                rows.append((-pose[2, 3], n, math.copysign(1.0, axis[1])))
        if len(rows) < 3:
            raise ValueError(f"leg {leg}: {len(rows)} pitch joints, not hip, knee and ankle")
        rows.sort()
        z = [r[0] for r in rows]
        k = max(range(1, len(rows) - 1), key=lambda i: min(z[i] - z[0], z[-1] - z[i]))
        picked = [rows[0], rows[k], rows[-1]]
        return [r[1] for r in picked], np.array([r[2] for r in picked])

    def _com_offset(self, q: np.ndarray) -> np.ndarray:
        """The CoM minus the soles' midpoint (world, base at the identity)."""
        base = np.eye(4)
        mid = np.mean([np.asarray(self.robot.frame_pose(s, q, base))[:3, 3] for s in self.soles], axis=0)
        return np.asarray(self.robot.com(q, base)) - mid

    def _derived_pose(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """KNEE_BEND's pose: knees bent towards their wider limit, hip and ankle pitch the remainder, the
        ankles' share bisected so the CoM is over the soles' midpoint in x."""
        idx = {n: i for i, n in enumerate(self.names)}
        legs = [self._pitch_joints(leg) for leg in self.legs]

        def pose(share: float) -> np.ndarray:
            q = np.zeros(len(self.names))
            for (hip, knee, ankle), sign in legs:
                k = idx[knee]
                bend = sign[1] * math.copysign(KNEE_BEND, hi[k] + lo[k])  # about +y
                q[k] = sign[1] * bend
                q[idx[ankle]] = -sign[2] * share * bend
                q[idx[hip]] = -sign[0] * (1.0 - share) * bend
            return np.clip(q, lo, hi)

        a, b = 0.0, 1.0
        fa, fb = self._com_offset(pose(a))[0], self._com_offset(pose(b))[0]
        if fa * fb > 0:
            return pose(a if abs(fa) < abs(fb) else b)
        for _ in range(40):
            m = (a + b) / 2
            fm = self._com_offset(pose(m))[0]
            a, fa, b = (m, fm, b) if fa * fm > 0 else (a, fa, m)
        return pose((a + b) / 2)

    def _gains(self) -> tuple[np.ndarray, np.ndarray]:
        """GAINS' kp and kd per joint for this robot's M and l (see GAINS), capped by KP_PER_EFFORT."""
        mass, height = self.robot.total_mass, float(self._com_offset(self.q_stand)[2])
        kp_unit, kd_unit = mass * G * height, mass * G * height * math.sqrt(height / G)
        below_knee = {n for leg in self.legs for n in leg[leg.index(self._pitch_joints(leg)[0][1]) + 1:]}
        posture = {n for leg in self.legs for n in leg} | set(self.spine)
        kp, kd = np.zeros(len(self.names)), np.zeros(len(self.names))
        for i, (n, effort) in enumerate(zip(self.names, self.effort)):
            cp, cd = GAINS["ankle" if n in below_knee else "leg" if n in posture else "other"]
            kp[i], kd[i] = _sig2(cp * kp_unit), _sig2(cd * kd_unit)
            if kp[i] > KP_PER_EFFORT * effort:
                kp[i], kd[i] = KP_PER_EFFORT * effort, kd[i] * KP_PER_EFFORT * effort / kp[i]
        return kp, kd

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """rmp's (q, base 4x4, qd, base body twist [w_b; R^T v]) from MuJoCo's free joint and joints."""
        d, base = self.d, np.eye(4)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])
        base[:3, :3], base[:3, 3] = rot.reshape(3, 3), d.qpos[:3]
        twist = np.concatenate([d.qvel[3:6], base[:3, :3].T @ d.qvel[:3]])
        return d.qpos[self.qadr] - self.mj.qpos0[self.qadr], base, d.qvel[self.vadr].copy(), twist

    def contacts(self) -> tuple[bool, bool]:
        """Whether each foot (left, right) touches the floor."""
        touching = {int(self.mj.geom_bodyid[g]) for c in self.d.contact[: self.d.ncon] for g in (c.geom1, c.geom2)}
        return tuple(f in touching for f in self.feet)

    def reset_standing(self) -> None:
        """The standing pose with its lowest collision geom on the floor (a sphere exactly, else its bounding radius), then SETTLE s of posture holding."""
        mj, d = self.mj, self.d
        mujoco.mj_resetData(mj, d)
        d.qpos[self.qadr] = mj.qpos0[self.qadr] + self.q_stand
        mujoco.mj_kinematics(mj, d)
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        d.qpos[2] -= min(d.geom_xpos[g, 2] - (mj.geom_size[g, 0] if mj.geom_type[g] == sphere else mj.geom_rbound[g])
                         for g in range(mj.ngeom) if mj.geom_bodyid[g])
        for _ in range(int(round(SETTLE / DT))):
            self.step(self.q_stand, np.zeros(len(self.names)))
        d.time = 0.0
        mujoco.mj_forward(mj, d)

    def step(self, q_ref: np.ndarray, qd_ref: np.ndarray, push: np.ndarray | None = None) -> None:
        """tau = clip(kp (q_ref - q) + kd (qd_ref - qd)): the position target q_ref + kd/kp qd_ref."""
        d = self.d
        d.ctrl[:] = self.mj.qpos0[self.qadr] + q_ref + self.kd / self.kp * qd_ref
        d.xfrc_applied[:] = 0.0
        if push is not None:
            d.xfrc_applied[self.torso, :3] = push
        mujoco.mj_step(self.mj, d)
        mujoco.mj_forward(self.mj, d)  # poses, CoM and contacts of the new state

    def tilt(self) -> float:
        """The torso's z axis from vertical (rad)."""
        return float(math.acos(np.clip(self.d.xmat[self.torso][8], -1.0, 1.0)))
