"""Push recovery of a humanoid in MuJoCo: joint-PD posture holding against rmp's balance controller.

The robot stands on flat ground; at t = 0.5 s its torso receives a horizontal
impulse of NS N s in direction DEG (0 = forward, +x; 90 = left, +y), applied as
a constant `xfrc_applied` force NS / 0.01 s on the torso body for 0.01 s
(5 steps of 2 ms). Every controller drives every joint by the same PD law and
the same torque limits, tau = clip(kp (q_ref - q) + kd (qd_ref - qd), +-tau_max),
applied by MuJoCo position actuators (force-limited, kd integrated implicitly);
they differ only in the reference:

- `posture`: q_ref = the standing pose, qd_ref = 0 (stiff posture holding);
- `rmp`: at 500 Hz, the RMP state is read from MuJoCo's state,
  `rmp.BalanceRegulator` turns it into a desired RMP motion (CoM velocity,
  centroidal angular momentum) and `rmp.BalanceController.tick` solves the
  prioritized QP (feet held; CoM and k_G; posture; joint limits) at the
  measured state for the velocity to reach in 50 ms; a torque QP (inverse
  dynamics with contact forces at the sole spheres, friction pyramids and the
  effort limits; daqp) turns that into joint torques, which the PD actuators
  apply exactly (q_ref = q + tau / kp, qd_ref = qd); see RmpTorque;
- `rmp-velocity`: the same regulator and controller, their joint velocities
  integrated into the PD target on top of the standing pose (no dynamics
  model; see RmpBalance).

The run falls if the torso drops below half its standing height, or tilts past
60 degrees from vertical, within --seconds. Before t = 0 the robot settles for
2 s under posture holding (the standing keyframe is that settled state).

Models (--model): the default is the Unitree G1 (29 DoF, example-robot-data's
URDF, which rmp loads and MuJoCo imports; its four contact spheres per foot,
effort limits from the URDF, armature 0.01 kg m^2 added to each joint). Any
URDF or MJCF with a floating base that rmp loads can be given; gymnasium's
humanoid.xml loads too, but its feet are spheres (two point contacts, no ankle),
so it cannot stand still under posture holding and is no push-recovery test.

    python examples/push_recovery.py [--model PATH] [--controller rmp|rmp-velocity|posture]
        [--impulse NS] [--direction DEG] [--seconds S] [--search] [--json OUT] [--mcap OUT]
        [--gain NAME=VALUE ...]

`--json` writes {"fell", "impulse", "direction", "max_tilt" (rad), "com_excursion"
(m, horizontal, from the CoM before the push)}, plus "controller_error" when the
controller refused the state (counted as a fall); `--search` adds "max_impulse".

Needs the test-only packages `mujoco`, `example-robot-data` (the G1), `daqp`
(the torque QP of `rmp`) and, for --mcap, `mcap-ros2-support`
(crates/rmp-py/requirements-test.txt).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import pathlib
import re

import mujoco
import numpy as np

import rmp

DT = 0.002  # simulation step = control period (500 Hz)
PUSH_TIME = 0.5  # s
PUSH_WINDOW = 0.01  # s, the impulse is spread over this window
SETTLE = 2.0  # s of posture holding before t = 0
# PD gains by joint-name pattern (first match): (kp N m/rad, kd N m s/rad); the same for both controllers.
GAINS = [("ankle", 300.0, 40.0), ("knee", 300.0, 20.0), ("hip", 300.0, 20.0), ("waist", 300.0, 20.0),
         ("abdomen", 300.0, 20.0), ("", 50.0, 2.0)]
# Standing pose of the G1 (rad), by joint-name pattern: knees slightly bent, feet flat.
G1_POSE = {"hip_pitch": -0.2, "knee": 0.42, "ankle_pitch": -0.23, "elbow": 0.9,
           "left_shoulder_roll": 0.2, "right_shoulder_roll": -0.2}


def g1_urdf() -> pathlib.Path:
    """example-robot-data's G1 (the package ships its robots as files only)."""
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).replace("\\", "/").endswith("g1_description/urdf/g1_29dof_rev_1_0.urdf"):
            return pathlib.Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError("example-robot-data's g1_29dof_rev_1_0.urdf not found")


def robot_spec(path: pathlib.Path) -> mujoco.MjSpec:
    """MuJoCo's spec of the robot file: a URDF is imported without its visual and
    mesh collision geometry (the feet's primitive collision shapes stay), with a
    free joint on its root and armature on its joints; a floor is added if missing."""
    text = path.read_text()
    if re.search(r"<robot\b", text):
        text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
        text = re.sub(r"<collision>(?:(?!</collision>).)*?<mesh[^>]*>.*?</collision>", "", text, flags=re.S)
        text = re.sub(r"(<robot\b[^>]*>)", r'\1<mujoco><compiler discardvisual="true" balanceinertia="false" '
                      r'fusestatic="false"/></mujoco>', text, count=1)
        spec = mujoco.MjSpec.from_string(text)
        if not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in spec.joints):
            spec.worldbody.first_body().add_freejoint()
        for j in spec.joints:
            if j.type != mujoco.mjtJoint.mjJNT_FREE:
                j.armature = 0.01
    else:
        spec = mujoco.MjSpec.from_file(str(path))
    if not any(g.type == mujoco.mjtGeom.mjGEOM_PLANE for g in spec.geoms):
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1], name="floor")
    spec.option.timestep = DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec


def torque_limits(mj: mujoco.MjModel, ids: list[int]) -> np.ndarray:
    """Per joint: its actuator force range, else its motors' gear x ctrlrange, else 100 N m."""
    out = np.full(len(ids), 100.0)
    for k, j in enumerate(ids):
        if mj.jnt_actfrclimited[j]:
            out[k] = np.abs(mj.jnt_actfrcrange[j]).max()
        for a in range(mj.nu):
            if mj.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and mj.actuator_trnid[a, 0] == j:
                out[k] = abs(mj.actuator_gear[a, 0]) * np.abs(mj.actuator_ctrlrange[a]).max()
    return out


class Sim:
    """A robot in MuJoCo and in rmp, with the PD law both controllers share."""

    def __init__(self, path: pathlib.Path):
        self.path = path
        self.robot = rmp.Model.from_urdf(str(path)) if re.search(r"<robot\b", path.read_text()) else rmp.Model.from_mjcf(str(path))
        spec = robot_spec(path)
        mj = spec.compile()
        if mj.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"{path}: the robot needs a floating base (a free joint first)")
        self.base_body = int(mj.jnt_bodyid[0])
        names = list(self.robot.joint_names)
        ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        if min(ids) < 0:
            raise ValueError(f"{path}: joints {[n for n, i in zip(names, ids) if i < 0]} are not in MuJoCo's model")
        self.names = names
        self.kp = np.array([next(kp for pat, kp, _ in GAINS if pat in n) for n in names])
        self.kd = np.array([next(kd for pat, _, kd in GAINS if pat in n) for n in names])
        self.tau_max = torque_limits(mj, ids)
        # The PD law as MuJoCo position actuators (kv integrated implicitly), the model's own actuators replaced.
        for a in list(spec.actuators):
            spec.delete(a)
        for n, kp, kd, tau in zip(names, self.kp, self.kd, self.tau_max):
            act = spec.add_actuator(name=n, target=n, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            act.set_to_position(kp=kp, kv=kd)
            act.forcelimited, act.forcerange = True, [-tau, tau]
            act.ctrllimited = False
        self.mj = mj = spec.compile()
        self.d = mujoco.MjData(mj)
        self.qadr = mj.jnt_qposadr[ids]
        self.vadr = mj.jnt_dofadr[ids]
        self.act = np.array([mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in names])
        torso = next((b for b in ("torso_link", "torso") if mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, b) >= 0), None)
        self.torso = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, torso) if torso else self.base_body
        limits = np.asarray(self.robot.joint_limits)
        self.lo, self.hi = limits[:, 0], limits[:, 1]
        self.q_stand = self._standing_pose()

    def _standing_pose(self) -> np.ndarray:
        q = np.zeros(len(self.names))
        if "g1" in self.path.name.lower():
            for i, n in enumerate(self.names):
                for pat, v in G1_POSE.items():
                    if pat in n:
                        q[i] = v
        return np.clip(q, self.lo + 1e-3, self.hi - 1e-3)

    # --- state -------------------------------------------------------------------
    def q(self) -> np.ndarray:
        return self.d.qpos[self.qadr] - self.mj.qpos0[self.qadr]

    def qd(self) -> np.ndarray:
        return self.d.qvel[self.vadr].copy()

    def base(self) -> tuple[np.ndarray, np.ndarray]:
        """rmp's base pose (4x4) and body twist [omega_b; R^T v_world] from the free joint."""
        d = self.d
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, d.qpos[3:7])
        base = np.eye(4)
        base[:3, :3], base[:3, 3] = rot.reshape(3, 3), d.qpos[:3]
        twist = np.concatenate([d.qvel[3:6], base[:3, :3].T @ d.qvel[:3]])
        return base, twist

    def reset_standing(self) -> None:
        """The standing pose with its lowest collision point on the floor, then SETTLE s of posture holding."""
        mj, d = self.mj, self.d
        mujoco.mj_resetData(mj, d)
        d.qpos[self.qadr] = mj.qpos0[self.qadr] + self.q_stand
        mujoco.mj_kinematics(mj, d)
        low = min(d.geom_xpos[g, 2] - self._geom_reach(g) for g in range(mj.ngeom) if mj.geom_bodyid[g] != 0)
        d.qpos[2] -= low
        mujoco.mj_forward(mj, d)
        for _ in range(int(round(SETTLE / DT))):
            self.step(self.q_stand, np.zeros(len(self.names)))
        d.time = 0.0
        mujoco.mj_forward(mj, d)

    def _geom_reach(self, g: int) -> float:
        """How far below its centre a collision geom reaches (spheres, capsules exactly; else its bounding radius)."""
        mj, d = self.mj, self.d
        t, size = mj.geom_type[g], mj.geom_size[g]
        if t == mujoco.mjtGeom.mjGEOM_SPHERE:
            return size[0]
        if t == mujoco.mjtGeom.mjGEOM_CAPSULE:
            return size[0] + size[1] * abs(d.geom_xmat[g].reshape(3, 3)[2, 2])
        return mj.geom_rbound[g]

    def step(self, q_ref: np.ndarray, qd_ref: np.ndarray, push: np.ndarray | None = None) -> None:
        """One step of tau = clip(kp (q_ref - q) + kd (qd_ref - qd)): a position actuator's target
        q_ref + kd/kp qd_ref (MuJoCo qpos units) makes exactly that torque."""
        d = self.d
        d.ctrl[self.act] = self.mj.qpos0[self.qadr] + q_ref + self.kd / self.kp * qd_ref
        d.xfrc_applied[:] = 0.0
        if push is not None:
            d.xfrc_applied[self.torso, :3] = push
        mujoco.mj_step(self.mj, d)
        mujoco.mj_kinematics(self.mj, d)  # poses and CoM of the new qpos (mj_step leaves the old ones)
        mujoco.mj_comPos(self.mj, d)

    def support(self) -> tuple[list[str], list[tuple[str, np.ndarray]]]:
        """The links touching the floor (after reset_standing) and the centres of their collision
        geoms that touch it, each as (link, position in the link's frame)."""
        mj, d = self.mj, self.d
        geoms = sorted({int(g) for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2) if mj.geom_bodyid[g] != 0})
        bodies = sorted({mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, mj.geom_bodyid[g]) for g in geoms})
        points = []
        for g in geoms:
            b = mj.geom_bodyid[g]
            local = d.xmat[b].reshape(3, 3).T @ (d.geom_xpos[g] - d.xpos[b])
            points.append((mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, b), local))
        return bodies, points

    def tilt(self) -> float:
        """The torso's z axis from vertical (rad)."""
        return float(math.acos(max(-1.0, min(1.0, self.d.xmat[self.torso].reshape(3, 3)[2, 2]))))


class PostureHold:
    """The standing pose as PD reference."""

    def __init__(self, sim: Sim, **gains: float):
        if gains:
            raise ValueError(f"posture holding takes no gains, got {sorted(gains)}")
        self.sim = sim

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.q_stand, np.zeros(len(self.sim.names))


class RmpBalance:
    """rmp's regulator + prioritized-QP controller at 500 Hz, its joint velocities integrated into PD targets.

    Each tick: `BalanceRegulator.desired` at the measured state gives the CoM
    velocity and angular momentum one tick ahead, `cd + dt cdd*` and
    `k + dt kd*`; they are re-based on the reference's own velocity: the
    measured `cd`, `k` plus the lead of the last commanded motion over them,
    decayed with time constant `leak` (s; 0.3), so that the reference integrates
    the regulator's accelerations (feeding the measured velocity back into a PD
    target would be positive velocity feedback; without the decay the
    reference drifts and oscillates at rest);
    `BalanceController.tick` at `(q_ref, measured base)` returns `qd_ref`, and
    `q_ref += qd_ref dt`. `q_ref` starts at the measured (settled) `q` at t = 0,
    which is also the posture task's nominal; the PD target is the standing pose
    plus the integrated motion, `q_stand + (q_ref - q_ref(0))`, so that the
    torque that holds the robot up at rest (kp times the settled sag) is kept.
    The regulator's support polygon is the bounding box of the feet's contact
    points (the regulator's `support_points`: the centres of the collision spheres
    that touch the floor after settling, in their links' frames; `cop_margin` 0
    by default). Level 3 (the CRB inertia
    target) is off by default (`inertia=1` turns it on): its world-axes target
    fights the whole body's tilt on the feet: with it the loop survives less
    (5.5 against 6.5 N s forward on fc12d49, 0.75 against 6.75 on 0636d04).
    Other keywords go to the regulator or the controller."""

    def __init__(self, sim: Sim, leak: float = 0.3, inertia: float = 0.0, **gains: float):
        self.sim = sim
        self.keep = 1.0 - DT / leak  # per tick, of the reference's velocity lead over the measured one
        self.inertia = bool(inertia)
        ctl, reg = split_gains(gains, TUNED)
        feet, points = sim.support()
        robot = sim.robot
        self.robot = robot
        self.regulator = rmp.BalanceRegulator(robot, feet, support_points=points, **reg)
        self.controller = rmp.BalanceController(robot, feet, DT, **ctl)
        self.q0 = sim.q()
        self.q_ref = self.q0.copy()
        self.x_ref = np.zeros(6 + len(self.q_ref))

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim, robot = self.sim, self.robot
        q, qd = sim.q(), sim.qd()
        base, twist = sim.base()
        want = self.regulator.desired(q, base, qd, twist)
        x = np.concatenate([twist, qd])
        jcom, ag = robot.com_jacobian(q, base), robot.centroidal_momentum_matrix(q, base)[:3]
        lead = self.keep  # the reference's lead over the measured state decays with time constant `leak`
        desired = {"com": want.com,
                   "com_velocity": want.com_velocity + lead * (jcom @ self.x_ref - jcom @ x),
                   "angular_momentum": want.angular_momentum + lead * (ag @ self.x_ref - ag @ x),
                   "crb_inertia": want.crb_inertia if self.inertia else None}
        qd_ref, v0 = self.controller.tick(self.q_ref, base, self.x_ref[6:], self.x_ref[:6], desired)
        self.x_ref = np.concatenate([v0, qd_ref])
        self.q_ref = self.q_ref + qd_ref * DT
        return self.sim.q_stand + (self.q_ref - self.q0), qd_ref


# The regulator's and controller's gains of the rmp-velocity loop on the G1, others default.
# capture_point_gain (searched at 0 and 90 deg on 0636d04: 3 -> 3.25 / 5.75 N s, 1 -> 5.75 / 10.5,
# 0.5 -> 6.25 / 12, 0.25 -> 6.5 / 13.25, 0 -> 6.75 / 13.5): the capture point held where it is
# (p = xi), its position left to posture. angular_momentum_weight 0 (the k_G task off, the CoM task
# alone at level 2): with it on (1) the loop falls at 11 N s to the left (the torso pitched forward
# as the CoM swings back), off it survives 13.5; forward it changes nothing (6.5 survived, 7.5 not).
TUNED = {"cop_margin": 0.0, "horizon": DT, "capture_point_gain": 0.0, "angular_momentum_weight": 0.0}


class RmpTorque:
    """rmp's regulator and controller on the measured state, realized through inverse dynamics.

    Each tick: `BalanceRegulator.desired` at the measured state (horizon
    `horizon`, s: the commands are the CoM velocity and angular momentum
    `horizon` ahead) and `BalanceController.tick` at the measured state give
    the commanded velocity `x*`; its acceleration `(x* - x) / horizon` is
    realized by a small torque QP (daqp) over the joint accelerations and 3D
    contact forces at the sole spheres:

        min  |W (qacc - qacc*)|^2 + eps |f|^2
        s.t. M_b qacc + h_b = J_b^T f          (the floating base's 6 rows of M qacc + h = S^T tau + J^T f)
             J_foot qacc = -K_c J_foot qvel    (each held foot: 6 rows, its drift damped)
             |f_x|, |f_y| <= mu f_z, f_z >= 0  (friction pyramids; the CoP inside the soles)
             |tau| <= effort limit             (tau = (M qacc + h - J^T f) on the joints)

    with MuJoCo's mass matrix, bias forces and contact Jacobians (W: weight
    `base_weight` on the 6 base rows, 1 on the joints). The controller's
    level 2 also turns the torso back to its standing orientation at
    `torso_gain` (1/s; a frame motion, angular part only). The torque is applied
    through the same PD actuators as `posture`'s: `q_ref = q + tau / kp`,
    `qd_ref = qd` make `kp (q_ref - q) + kd (qd_ref - qd) = tau` (MuJoCo's
    implicit damping adds `kd (qd - qd')`, a few N m during fast motions), so
    the torque limits are the same. Other keywords go to the regulator or the
    controller (defaults in TORQUE_TUNED)."""

    def __init__(self, sim: Sim, horizon: float = 0.05, base_weight: float = 100.0, contact_damping: float = 20.0,
                 friction: float = 0.7, force_regularization: float = 1e-4, torso_gain: float = 0.5,
                 **gains: float):
        import daqp  # test-only dependency (crates/rmp-py/requirements-test.txt)

        self.daqp = daqp
        self.sim, self.horizon, self.kc = sim, horizon, contact_damping
        ctl, reg = split_gains(gains, TORQUE_TUNED)
        feet, points = sim.support()
        self.regulator = rmp.BalanceRegulator(sim.robot, feet, support_points=points, horizon=horizon, **reg)
        self.controller = rmp.BalanceController(sim.robot, feet, DT, **ctl)
        mj = sim.mj
        bodies = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f) for f in feet]
        self.feet = bodies
        # The contact points: the bottoms of the feet's collision spheres.
        self.spheres = [g for b in bodies for g in range(mj.ngeom)
                        if mj.geom_bodyid[g] == b and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        nv, npt = mj.nv, len(self.spheres)
        self.nv, self.n = nv, nv + 3 * npt
        self.weight = np.ones(nv)
        self.weight[:6] = base_weight
        self.mass = np.zeros((nv, nv))
        self.jp, self.jr = np.zeros((3, nv)), np.zeros((3, nv))
        # Friction pyramid rows of one point: +-f_x - mu f_z <= 0, +-f_y - mu f_z <= 0.
        self.pyramid = np.kron(np.eye(npt), np.array([[1, 0, -friction], [-1, 0, -friction],
                                                      [0, 1, -friction], [0, -1, -friction]]))
        self.torso_gain, self.torso_upright = torso_gain, None
        self.torso_name = mujoco.mj_id2name(mj, mujoco.mjtObj.mjOBJ_BODY, sim.torso)
        self.hessian = np.diag(np.concatenate([self.weight, np.full(3 * npt, force_regularization)]))

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim, mj, d = self.sim, self.sim.mj, self.sim.d
        mujoco.mj_forward(mj, d)
        q, qd = sim.q(), sim.qd()
        base, twist = sim.base()
        want = self.regulator.desired(q, base, qd, twist)
        desired = {"com": want.com, "com_velocity": want.com_velocity, "angular_momentum": want.angular_momentum}
        motion = None
        if self.torso_gain > 0:  # the torso back to its standing orientation
            rot = sim.robot.frame_pose(self.torso_name, q, base)[:3, :3]
            if self.torso_upright is None:
                self.torso_upright = rot.copy()
            motion = (self.torso_name, self.torso_gain * rotation_vector(self.torso_upright @ rot.T), None)
        qd_cmd, v0 = self.controller.tick(q, base, qd, twist, desired, frame_motion=motion)
        qvel_cmd = np.zeros(self.nv)  # rmp's [w_b; v_b; qd] as MuJoCo's free-joint [v_world; w_b] and joints
        qvel_cmd[:3], qvel_cmd[3:6], qvel_cmd[sim.vadr] = base[:3, :3] @ v0[3:], v0[:3], qd_cmd
        qacc_target = (qvel_cmd - d.qvel) / self.horizon
        mujoco.mj_fullM(mj, d, self.mass)
        bias = d.qfrc_bias - d.qfrc_passive
        jac = np.zeros((3 * len(self.spheres), self.nv))
        for k, g in enumerate(self.spheres):
            bottom = d.geom_xpos[g] - np.array([0.0, 0.0, mj.geom_size[g, 0]])
            mujoco.mj_jac(mj, d, self.jp, self.jr, bottom, mj.geom_bodyid[g])
            jac[3 * k:3 * k + 3] = self.jp
        nv, n, nf = self.nv, self.n, self.n - self.nv
        joints = sim.vadr
        dynamics = np.hstack([self.mass[:6], -jac[:, :6].T])
        feet = []
        for b in self.feet:
            mujoco.mj_jacBody(mj, d, self.jp, self.jr, b)
            feet.append(np.vstack([self.jp, self.jr]))
        feet = np.vstack(feet)
        held = np.hstack([feet, np.zeros((feet.shape[0], nf))])
        held_value = -self.kc * feet @ d.qvel
        friction = np.hstack([np.zeros((self.pyramid.shape[0], nv)), self.pyramid])
        torque = np.hstack([self.mass[joints], -jac[:, joints].T])
        a = np.vstack([dynamics, held, friction, torque])
        upper = np.concatenate([-bias[:6], held_value, np.zeros(len(self.pyramid)), sim.tau_max - bias[joints]])
        lower = np.concatenate([-bias[:6], held_value, np.full(len(self.pyramid), -1e9), -sim.tau_max - bias[joints]])
        sense = np.concatenate([np.full(6 + len(held_value), 5), np.zeros(len(self.pyramid) + len(joints))])
        # Simple bounds first (daqp's convention): accelerations free, normal forces >= 0.
        box_lo, box_hi = np.full(n, -1e6), np.full(n, 1e6)
        box_lo[nv + 2::3] = 0.0
        cost = np.concatenate([-self.weight * qacc_target, np.zeros(nf)])
        z, _, flag, _ = self.daqp.solve(self.hessian, cost, a, np.concatenate([box_hi, upper]),
                                        np.concatenate([box_lo, lower]),
                                        np.concatenate([np.zeros(n), sense]).astype(np.int32))
        if flag < 1:
            raise rmp.UndefinedError(f"the torque QP failed (daqp exit flag {flag})")
        tau = (self.mass @ z[:nv] + bias - jac.T @ z[nv:])[joints]
        return q + tau / sim.kp, qd


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of a rotation matrix."""
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0))))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return 0.5 * axis if angle < 1e-9 else angle / (2.0 * math.sin(angle)) * axis


# The gains of the torque loop on the G1, others default (searched forward and to the left, 3 s runs:
# horizon 0.02 s -> 7.5 / 13.25 N s, 0.05 s -> 7.75 / 14.75 (0.01 s: 1.25 / 2.25); base_weight 100 (1:
# 7.5 / 13.25); the k_G task on (angular_momentum_weight 1, default damping and hip strategy): 8.25 / 15.75,
# damping 2 /s 6.75 / 14.5, hip strategy 0: 7.75 / 15.25; capture_point_gain 1 (0: 6.75 / 11, 3: 8.25 / 15)).
# torso_gain 0.5 /s with frame_weight 0.1 (the torso's orientation task, weak beside the CoM and k_G): without
# it the torso stays bent after a push (31 degrees 4.5 s after 7.5 N s forward; 5.7 with it), at the cost of
# 1 N s sideways (8.25 / 14.75 N s; torso_gain 2: 8.0 / 14.5).
TORQUE_TUNED = {"cop_margin": 0.0, "capture_point_gain": 1.0, "angular_momentum_weight": 1.0, "velocity_limit": 20.0,
                "frame_weight": 0.1}

CONTROLLERS = {"posture": PostureHold, "rmp": RmpTorque, "rmp-velocity": RmpBalance}

# The keywords of rmp.BalanceController; the others go to rmp.BalanceRegulator.
CONTROLLER_KEYS = {"com_weight", "frame_weight", "angular_momentum_weight", "com_gain", "inertia_gain", "posture_gain",
                   "velocity_limit", "position_margin", "inertia_damping", "last_level"}


def split_gains(gains: dict[str, float], tuned: dict[str, float]) -> tuple[dict, dict]:
    """`--gain` keywords (over the loop's tuned defaults) as the controller's and the regulator's."""
    merged = {**tuned, **gains}
    ctl = {k: int(v) if k == "last_level" else v for k, v in merged.items() if k in CONTROLLER_KEYS}
    return ctl, {k: v for k, v in merged.items() if k not in CONTROLLER_KEYS}


class Logger:
    """/joint_states (sensor_msgs/msg/JointState) and /tf (world -> base) into a ROS 2 MCAP."""

    def __init__(self, out: pathlib.Path, sim: Sim):
        from mcap_ros2.writer import Writer

        sep = "=" * 80 + "\n"
        header = "builtin_interfaces/Time stamp\nstring frame_id\n"
        time = "int32 sec\nuint32 nanosec\n"
        joint_state = ("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
                       + sep + "MSG: std_msgs/Header\n" + header + sep + "MSG: builtin_interfaces/Time\n" + time)
        tf_message = ("geometry_msgs/TransformStamped[] transforms\n" + sep
                      + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
                      "geometry_msgs/Transform transform\n" + sep + "MSG: std_msgs/Header\n" + header + sep
                      + "MSG: builtin_interfaces/Time\n" + time + sep
                      + "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
                      + sep + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
                      + sep + "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n")
        self.file = open(out, "wb")
        self.writer = Writer(self.file)
        self.js = self.writer.register_msgdef("sensor_msgs/msg/JointState", joint_state)
        self.tf = self.writer.register_msgdef("tf2_msgs/msg/TFMessage", tf_message)
        self.sim, self.base_frame, self.seq = sim, sim.robot.link_names[0], 0
        self.t0 = 1_700_000_000_000_000_000

    def write(self) -> None:
        sim, d = self.sim, self.sim.d
        ns = self.t0 + int(round(d.time * 1e9))
        stamp = {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}
        self.writer.write_message("/joint_states", self.js, {
            "header": {"stamp": stamp, "frame_id": ""}, "name": sim.names,
            "position": sim.q().tolist(), "velocity": sim.qd().tolist(), "effort": []},
            log_time=ns, publish_time=ns, sequence=self.seq)
        w, x, y, z = d.qpos[3:7]
        self.writer.write_message("/tf", self.tf, {"transforms": [{
            "header": {"stamp": stamp, "frame_id": "world"}, "child_frame_id": self.base_frame,
            "transform": {"translation": dict(zip("xyz", map(float, d.qpos[:3]))),
                          "rotation": {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}}}]},
            log_time=ns, publish_time=ns, sequence=self.seq)
        self.seq += 1

    def close(self) -> None:
        self.writer.finish()
        self.file.close()


def run(sim: Sim, controller: str, impulse: float, direction: float, seconds: float,
        mcap: pathlib.Path | None = None, trace: list | None = None, **gains: float) -> dict:
    """One push; the figures of --json. `trace` gets (t, MuJoCo's whole-body CoM) at every logged step."""
    sim.reset_standing()
    d = sim.d
    ctl = CONTROLLERS[controller](sim, **gains)
    height = d.xpos[sim.torso, 2]
    com0 = d.subtree_com[sim.base_body, :2].copy()
    a = math.radians(direction)
    force = impulse / PUSH_WINDOW * np.array([math.cos(a), math.sin(a), 0.0])
    log = Logger(mcap, sim) if mcap else None
    fell, max_tilt, excursion, error = False, 0.0, 0.0, None
    for k in range(int(round(seconds / DT))):
        if log:
            log.write()
        if trace is not None:
            trace.append((d.time, d.subtree_com[sim.base_body].copy()))
        try:
            q_ref, qd_ref = ctl.reference()
        except rmp.UndefinedError as e:  # the controller gives up (e.g. the CoM not above the feet): a fall
            fell, error = True, str(e)
            break
        t = k * DT
        pushing = PUSH_TIME <= t + 1e-9 < PUSH_TIME + PUSH_WINDOW - 1e-9
        sim.step(q_ref, qd_ref, force if pushing else None)
        max_tilt = max(max_tilt, sim.tilt())
        excursion = max(excursion, float(np.linalg.norm(d.subtree_com[sim.base_body, :2] - com0)))
        if d.xpos[sim.torso, 2] < 0.5 * height or max_tilt > math.radians(60):
            fell = True
            break
    if log:
        log.close()
    out = {"fell": fell, "impulse": impulse, "direction": direction, "max_tilt": max_tilt, "com_excursion": excursion}
    return {**out, "controller_error": error} if error else out


def search(sim: Sim, controller: str, direction: float, seconds: float, start: float = 8.0,
           tol: float = 0.25, **gains: float) -> dict:
    """The largest survived impulse by bisection (assumes survival is monotone in the impulse):
    doubles from `start` until a fall, then halves [survived, fell] to `tol` N s."""
    lo, hi = 0.0, start
    best = run(sim, controller, 0.0, direction, seconds, **gains)
    if best["fell"]:
        return {**best, "max_impulse": 0.0}
    while not (r := run(sim, controller, hi, direction, seconds, **gains))["fell"]:
        lo, hi, best = hi, 2 * hi, r
        if hi > 1e3:
            raise RuntimeError("no fall up to 1000 N s: is the push applied?")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        r = run(sim, controller, mid, direction, seconds, **gains)
        if r["fell"]:
            hi = mid
        else:
            lo, best = mid, r
    return {**best, "max_impulse": lo}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=pathlib.Path, default=None, help="URDF or MJCF (default: example-robot-data's G1)")
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="rmp")
    parser.add_argument("--impulse", type=float, default=5.0, help="N s")
    parser.add_argument("--direction", type=float, default=0.0, help="deg, 0 = forward (+x), 90 = left (+y)")
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time after the settling")
    parser.add_argument("--search", action="store_true", help="bisect the largest survived impulse")
    parser.add_argument("--json", type=pathlib.Path, help="write the figures here")
    parser.add_argument("--mcap", type=pathlib.Path, help="write /joint_states and /tf here (ROS 2 MCAP)")
    parser.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE",
                        help="a keyword of rmp.BalanceRegulator or rmp.BalanceController (repeatable)")
    args = parser.parse_args()
    gains = {k: float(v) for k, v in (g.split("=", 1) for g in args.gain)}

    sim = Sim(args.model or g1_urdf())
    if args.search:
        result = search(sim, args.controller, args.direction, args.seconds, **gains)
    else:
        result = run(sim, args.controller, args.impulse, args.direction, args.seconds, mcap=args.mcap, **gains)
    print(json.dumps(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
