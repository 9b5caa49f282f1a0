"""Push recovery of a humanoid in MuJoCo: joint-PD posture holding against rmp's stepping torque controller.

MuJoCo only simulates. The settled robot (2 s of posture holding) gets at t = 0.5 s a horizontal push on
its torso, NS N s in direction DEG (0 = forward +x, 90 = left +y) over 10 ms. Both controllers drive every
joint through the same PD actuators, tau = clip(kp (q_ref - q) + kd (qd_ref - qd), +-effort):
`posture` holds the standing pose; `rmp` runs `rmp.control.StepBalance` (rmp-control's step planner,
swing and torque QP) on rmp's model of the same URDF text, its torque applied exactly by
q_ref = q + (tau + kd dt qdd) / kp, qd_ref = qd (the dt term undoes MuJoCo's implicit damping).
A `<foot>_sole` frame (massless) is added under each link with 3+ collision spheres, at their sole's
centre. A run falls if the torso drops below half its height or tilts past 60 degrees (or no QP solves).

    python examples/push_recovery.py [--model URDF] [--controller posture|rmp] [--impulse NS]
        [--direction DEG] [--seconds S] [--search] [--step NS] [--json OUT] [--mcap OUT]

--json: "fell", "impulse", "direction", "max_tilt" (rad), "com_excursion" (m), "final_qpos", with --mcap
"com_trace" (MuJoCo's CoM per logged sample); for rmp "steps" (planner events), "unlimited_ticks" and
the effort-limited QP's worst torque / limit ratio and excesses (N, N m) of tangential forces and CoP
moments over their cones' bounds (0: none).
--search runs --step, 2 --step, ... N s until the first fall ("first_fall"; "max_impulse" the grid
point below). Needs mujoco, example-robot-data and, for --mcap, mcap-ros2-support.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import rmp
from _robots import g1_urdf
from _ros2_log import Ros2Log

DT, PUSH_TIME, PUSH_WINDOW, SETTLE = 0.002, 0.5, 0.01, 2.0  # s
ARMATURE = 0.01  # kg m^2, MuJoCo's rotor inertia on each joint (not in the URDF, nor in rmp's model)
# PD gains by joint-name pattern (first match): (kp N m/rad, kd N m s/rad); the same for both controllers.
GAINS = [("ankle", 300.0, 40.0), ("knee", 300.0, 20.0), ("hip", 300.0, 20.0), ("waist", 300.0, 20.0), ("", 50.0, 2.0)]
# Standing pose of the G1 (rad), by joint-name pattern: knees slightly bent, feet flat.
G1_POSE = {"hip_pitch": -0.2, "knee": 0.42, "ankle_pitch": -0.23, "elbow": 0.9,
           "left_shoulder_roll": 0.2, "right_shoulder_roll": -0.2}


def with_soles(text: str) -> tuple[str, dict[str, rmp.control.ContactShape]]:
    """The URDF with a `<foot>_sole` frame under each link that has 3+ collision spheres (at the centre of
    their bottoms' bounding box), and each sole's rectangle (its half width the narrower pair's)."""
    root, soles = ET.fromstring(text), {}
    for link in root.findall("link"):
        spheres = [(np.array([float(v) for v in c.find("origin").get("xyz").split()]),
                    float(c.find("geometry/sphere").get("radius")))
                   for c in link.findall("collision") if c.find("geometry/sphere") is not None]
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
    return ET.tostring(root, encoding="unicode"), soles


def mujoco_spec(text: str) -> mujoco.MjSpec:
    """MuJoCo's spec of the URDF: visuals and mesh collisions dropped (the feet's spheres stay), a free
    joint on the root, armature 0.01 kg m^2 per joint, a floor, 2 ms implicitfast steps."""
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>(?:(?!</collision>).)*?<mesh[^>]*>.*?</collision>", "", text, flags=re.S)
    text = re.sub(r"(<robot\b[^>]*>)", r'\1<mujoco><compiler discardvisual="true" balanceinertia="false" '
                  r'fusestatic="false"/></mujoco>', text, count=1)
    spec = mujoco.MjSpec.from_string(text)
    spec.worldbody.first_body().add_freejoint()
    for j in spec.joints:
        if j.type != mujoco.mjtJoint.mjJNT_FREE:
            j.armature = ARMATURE
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], name="floor")
    spec.option.timestep, spec.option.integrator = DT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec


class Sim:
    """The robot in MuJoCo with the PD actuators both controllers share, and rmp's model of it."""

    def __init__(self, path: pathlib.Path):
        text, self.soles = with_soles(path.read_text())
        self.robot = rmp.Model.from_urdf_string(text)
        self.unlimited = rmp.Model.from_urdf_string(re.sub(r'\beffort="[^"]*"', "", text))  # no effort limits
        spec = mujoco_spec(text)
        mj = spec.compile()
        self.names = names = list(self.robot.joint_names)
        ids = [mj.joint(n).id for n in names]
        pick = [next((kp, kd) for pat, kp, kd in GAINS if pat in n) for n in names]
        self.kp, self.kd = np.array([p[0] for p in pick]), np.array([p[1] for p in pick])
        self.effort = np.array([np.abs(mj.jnt_actfrcrange[j]).max() if mj.jnt_actfrclimited[j] else 100.0 for j in ids])
        for a in list(spec.actuators):
            spec.delete(a)
        for n, kp, kd, tau in zip(names, self.kp, self.kd, self.effort):
            act = spec.add_actuator(name=n, target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, kv=kd)
            act.forcelimited, act.forcerange, act.ctrllimited = True, [-tau, tau], False
        self.mj = mj = spec.compile()
        self.d = mujoco.MjData(mj)
        self.qadr, self.vadr = mj.jnt_qposadr[ids], mj.jnt_dofadr[ids]
        self.torso = mj.body("torso_link").id if "torso_link" in text else 1
        self.feet = [mj.body(s[: -len("_sole")]).id for s in self.soles]
        lo, hi = np.asarray(self.robot.joint_limits).T
        pose = [next((v for pat, v in G1_POSE.items() if pat in n), 0.0) if "g1" in path.name.lower() else 0.0
                for n in names]
        self.q_stand = np.clip(pose, lo + 1e-3, hi - 1e-3)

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


class Rmp:
    """rmp.control.StepBalance on the measured state; its torques through the PD actuators."""

    def __init__(self, sim: Sim):
        self.sim = sim
        q, base, _, _ = sim.state()
        feet = [rmp.control.FootConfig(name, [(sx * s.half_length, sy * s.half_width)
                                              for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
                for name, s in sim.soles.items()]
        left, right = sorted(feet, key=lambda f: "right" in f.frame)
        config = rmp.control.StepConfig.from_model(sim.robot, q, base, left, right)
        soles = (sim.soles[left.frame], sim.soles[right.frame])
        torso = "torso_link" if "torso_link" in sim.robot.frame_names else None
        self.control = rmp.control.StepBalance(sim.robot, config, soles, q, DT, torso=torso,
                                               unlimited_model=sim.unlimited)
        self.friction = 0.7
        self.steps: list[dict] = []
        self.unlimited_ticks = 0
        self.worst = {"torque_ratio": 0.0, "friction_excess": 0.0, "cop_excess": 0.0}

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim = self.sim
        q, base, qd, twist = sim.state()
        out = self.control.tick(q, base, qd, twist, sim.contacts())
        event = self.control.event
        if event.kind in ("started", "landed"):
            step = event.step
            self.steps.append({"t": round(sim.d.time, 4), "kind": event.kind, "foot": event.foot,
                               "target": None if step is None else step.target.round(4).tolist()})
        if self.control.unlimited_ticks == self.unlimited_ticks:
            self.record(out)  # the worst figures of the effort-limited QP's ticks
        self.unlimited_ticks = self.control.unlimited_ticks
        tau = out.tau + (sim.kd * DT + ARMATURE) * out.nu_dot[6:]
        return q + tau / sim.kp, qd

    def record(self, out: rmp.control.TorqueSolution) -> None:
        """The worst ratio of a torque to its limit, and the worst excess (N, N m) of a tangential force
        over its friction pyramid's bound and of a CoP moment over the sole's (fz times the half size)."""
        w = self.worst
        w["torque_ratio"] = max(w["torque_ratio"], float(np.max(np.abs(out.tau) / self.sim.effort)))
        for (tx, ty, _, fx, fy, fz), contact in zip(out.wrenches, self.control.qp.contacts):
            s = contact.shape
            w["friction_excess"] = max(w["friction_excess"], max(abs(fx), abs(fy)) - self.friction / math.sqrt(2) * fz)
            w["cop_excess"] = max(w["cop_excess"], abs(tx) - s.half_width * fz, abs(ty) - s.half_length * fz)


class Posture:
    """The standing pose as PD reference."""

    def __init__(self, sim: Sim):
        self.sim = sim

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.q_stand, np.zeros(len(self.sim.names))


CONTROLLERS = {"posture": Posture, "rmp": Rmp}


def run(sim: Sim, controller: str, impulse: float, direction: float, seconds: float,
        mcap: pathlib.Path | None = None) -> dict:
    """One push; the figures of --json."""
    sim.reset_standing()
    d = sim.d
    ctl = CONTROLLERS[controller](sim)
    height, com0 = d.xpos[sim.torso, 2], d.subtree_com[1, :2].copy()
    a = math.radians(direction)
    force = impulse / PUSH_WINDOW * np.array([math.cos(a), math.sin(a), 0.0])
    log = Ros2Log(mcap, sim.names, sim.robot.link_names[0]) if mcap else None
    out = {"fell": False, "impulse": impulse, "direction": direction, "max_tilt": 0.0, "com_excursion": 0.0}
    trace = out.setdefault("com_trace", []) if log else None
    for k in range(int(round(seconds / DT))):
        if log:
            q, _, qd, _ = sim.state()
            log.write(d.time, q, qd, d.qpos[:3], d.qpos[3:7])
            trace.append(d.subtree_com[1].tolist())
        try:
            q_ref, qd_ref = ctl.reference()
        except rmp.UndefinedError as e:  # the QP has no solution: a fall
            out.update(fell=True, controller_error=str(e))
            break
        pushing = PUSH_TIME <= k * DT + 1e-9 < PUSH_TIME + PUSH_WINDOW - 1e-9
        sim.step(q_ref, qd_ref, force if pushing else None)
        out["max_tilt"] = max(out["max_tilt"], sim.tilt())
        out["com_excursion"] = max(out["com_excursion"], float(np.linalg.norm(d.subtree_com[1, :2] - com0)))
        if d.xpos[sim.torso, 2] < 0.5 * height or out["max_tilt"] > math.radians(60):
            out["fell"] = True
            break
    if log:
        log.close()
    if isinstance(ctl, Rmp):
        out.update(steps=ctl.steps, unlimited_ticks=ctl.unlimited_ticks, **ctl.worst)
    return {**out, "final_qpos": d.qpos.tolist()}


def search(sim: Sim, controller: str, direction: float, seconds: float, step: float = 0.25) -> dict:
    """The impulses step, 2 step, ... until the first fall (no monotone survival assumed below it)."""
    k = 1
    while not (r := run(sim, controller, k * step, direction, seconds))["fell"]:
        k += 1
        if k * step > 100.0:
            raise RuntimeError("no fall up to 100 N s: is the push applied?")
    return {**r, "first_fall": k * step, "max_impulse": (k - 1) * step}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=pathlib.Path, default=None, help="URDF (default: example-robot-data's G1)")
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="rmp")
    parser.add_argument("--impulse", type=float, default=5.0, help="N s")
    parser.add_argument("--direction", type=float, default=0.0, help="deg, 0 = forward (+x), 90 = left (+y)")
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time after the settling")
    parser.add_argument("--search", action="store_true", help="the lowest failing impulse on a --step grid")
    parser.add_argument("--step", type=float, default=0.25, help="the search's grid (N s)")
    parser.add_argument("--json", type=pathlib.Path, help="write the figures here")
    parser.add_argument("--mcap", type=pathlib.Path, help="write /joint_states and /tf here (ROS 2 MCAP)")
    args = parser.parse_args()
    sim = Sim(args.model or g1_urdf())
    if args.search:
        result = search(sim, args.controller, args.direction, args.seconds, args.step)
    else:
        result = run(sim, args.controller, args.impulse, args.direction, args.seconds, mcap=args.mcap)
    print(json.dumps({k: v for k, v in result.items() if k not in ("final_qpos", "com_trace")}))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
