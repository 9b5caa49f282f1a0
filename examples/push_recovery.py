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
  apply exactly (q_ref = q + tau / kp, qd_ref = qd); when the capture point
  leaves the feet it takes a step (a foot released at level 1, its path a frame
  motion at level 2 and an acceleration task of the torque QP, landing beyond
  the capture point predicted for touchdown); see RmpTorque;
- `rmp-stance`: the same loop with both feet kept down (no steps);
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

    python examples/push_recovery.py [--model PATH] [--controller rmp|rmp-stance|rmp-velocity|posture]
        [--impulse NS] [--direction DEG] [--seconds S] [--search] [--json OUT] [--mcap OUT]
        [--gain NAME=VALUE ...]

`--json` writes {"fell", "impulse", "direction", "max_tilt" (rad), "com_excursion"
(m, horizontal, from the CoM before the push)}, plus "controller_error" when the
controller refused the state (counted as a fall), "steps" for `rmp` (per step: the
foot, its start time, where it left, its target and landing point, xy in m, its
landing time, and "closing": true for a closing step); `--search` adds "max_impulse".

Needs the test-only packages `mujoco`, `example-robot-data` (the G1), `daqp`
(the torque QP of `rmp`) and, for --mcap, `mcap-ros2-support`
(crates/rmp-py/requirements-test.txt).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import pathlib
import re

import mujoco
import numpy as np

import rmp
from _robots import g1_urdf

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
    """rmp's regulator and controller on the measured state, realized through inverse dynamics, with a step
    when the capture point leaves the feet.

    Each tick: `BalanceRegulator.desired` at the measured state (horizon
    `horizon`, s: the commands are the CoM velocity and angular momentum
    `horizon` ahead) and `BalanceController.tick` at the measured state give
    the commanded velocity `x*`; its acceleration `(x* - x) / horizon` is
    realized by a small torque QP (daqp) over the joint accelerations and 3D
    contact forces at the sole spheres:

        min  |W (qacc - qacc*)|^2 + eps |f|^2 (+ w_s |J_swing qacc - a_swing|^2 during a step)
        s.t. M_b qacc + h_b = J_b^T f          (the floating base's 6 rows of M qacc + h = S^T tau + J^T f)
             J_foot qacc = -K_c J_foot qvel    (each held foot: 6 rows, its drift damped)
             |f_x|, |f_y| <= mu f_z, f_z >= 0  (friction pyramids; the CoP inside the soles)
             |tau| <= effort limit             (tau = (M qacc + h - J^T f) on the joints)

    with MuJoCo's mass matrix, bias forces and contact Jacobians (W: weight
    `base_weight` on the 6 base rows, 1 on the joints). The controller's
    level 2 also turns the torso back to its standing orientation at
    `torso_gain` (1/s; a frame motion, angular part only). The torque is applied
    through the same PD actuators as `posture`'s: `q_ref = q + tau / kp`,
    `qd_ref = qd` make `kp (q_ref - q) + kd (qd_ref - qd) = tau`, and the torque
    adds `kd dt qacc` for the damping MuJoCo integrates implicitly
    (`kd (qd - qd')`), so the torque limits are the same.

    **Steps** (`steps` 1; 0 keeps both feet down: the `rmp-stance` loop). A
    step starts when the CoM's capture point `c + cd / omega0` (the LIPM's,
    omega0 = sqrt(g / z) at the standing CoM height) leaves the hull of the
    sole spheres scaled by `first_trigger` about its centre (`next_trigger`
    for the steps after the first, `dwell` s after a landing). Its foot and
    target use the capture point with the body's spin, `xi = c + (cd +
    spin_capture (L x e_z) / (M z)) / omega0` (L the angular momentum about the
    CoM, which the CoP must take out too). The swing foot is the one on the
    side of `xi` when it lies more than `side_step` m sideways of the CoM (a
    side step), else the one on the other side (for a push forward or
    backward: the right foot); a later step swings the foot whose sole's
    centre is farther from `xi` (the nearer one stands). It lands at the
    capture point predicted for touchdown with the CoP at the stance sole's
    centre, `xi_T = p + (xi - p) exp(omega0 swing_time)`, plus `step_margin` m
    beyond it, at least `min_width` and at most `max_width` m sideways from
    the stance foot on its own side and at most `max_reach` m ahead or behind
    it, `sink` m below the floor: a minimum-jerk path of `swing_time` s and
    `swing_height` m, then down at 0.2 m/s until it touches the floor (after
    half the swing at least). The swing foot is released at level 1
    (`set_contact_active`), its path (with `swing_feedback` 1/s on the measured
    pose) is a frame motion at level 2, its contact forces are zero in the
    torque QP and its acceleration (PD `swing_kp`, `swing_kd` on the path,
    weight `swing_weight`) is a task there; the regulator's support is the
    stance sole; the CoM command is the LIPM's own motion with the CoP at the
    point of the stance sole (`stance_cop_margin` m inside its spheres' box)
    nearest `xi`, lowered by `swing_drop` m (at `drop_gain` 1/s: the leg
    reaches farther), `k_G` asked to zero; each stance sphere pushes at least
    `min_normal_force` N. On landing the foot is held again where it is; if
    it landed more than `close_width` m sideways of the other foot, the other
    foot takes a closing step to `close_to` m beside it (the same swing, the
    CoM not lowered, at most `close_shift` m ahead or behind where it stood)
    as soon as the CoM's capture point is within `close_reach` m of the
    landed foot sideways: legs that far apart cannot keep both soles flat
    (the ankle rolls by at most 15 degrees), a closing step while the CoM is
    still between the feet leaves it on a sole far from the CoM, which
    slides, and a diagonal one swings the leg across the stance foot, which
    lifts and turns. The robot faces +x: sideways is world y. Other keywords
    go to the regulator or the controller (defaults in TORQUE_TUNED)."""

    def __init__(self, sim: Sim, horizon: float = 0.05, base_weight: float = 100.0, contact_damping: float = 20.0,
                 friction: float = 0.7, force_regularization: float = 1e-4, torso_gain: float = 0.5,
                 steps: float = 1.0, first_trigger: float = 0.6, next_trigger: float = 1.2, dwell: float = 0.1,
                 side_step: float = 0.05, swing_time: float = 0.15, swing_height: float = 0.04,
                 step_margin: float = 0.06, min_width: float = 0.2, max_reach: float = 0.35, sink: float = 0.01,
                 swing_feedback: float = 30.0, swing_kp: float = 1500.0, swing_kd: float = 77.0,
                 swing_weight: float = 3000.0, stance_cop_margin: float = 0.02, min_normal_force: float = 30.0,
                 swing_drop: float = 0.06, drop_gain: float = 10.0, spin_capture: float = 1.0, max_width: float = 0.47,
                 close_width: float = 0.45, close_reach: float = 0.06, close_to: float = 0.24, close_shift: float = 0.04,
                 **gains: float):
        import daqp  # test-only dependency (crates/rmp-py/requirements-test.txt)

        self.daqp = daqp
        self.sim, self.horizon, self.kc = sim, horizon, contact_damping
        ctl, reg = split_gains(gains, TORQUE_TUNED)
        feet, points = sim.support()
        self.points = points
        self.regulator = rmp.BalanceRegulator(sim.robot, feet, support_points=points, horizon=horizon, **reg)
        self.controller = rmp.BalanceController(sim.robot, feet, DT, **ctl)
        mj, d = sim.mj, sim.d
        self.foot_names = feet
        self.feet = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f) for f in feet]
        # The contact points: the bottoms of the feet's collision spheres.
        self.spheres = [g for b in self.feet for g in range(mj.ngeom)
                        if mj.geom_bodyid[g] == b and mj.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        self.sphere_foot = np.array([self.feet.index(mj.geom_bodyid[g]) for g in self.spheres])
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
        self.steps, self.triggers, self.dwell = bool(steps), (first_trigger, next_trigger), dwell
        self.side_step, self.swing_time, self.swing_height = side_step, swing_time, swing_height
        self.step_margin, self.min_width, self.max_reach, self.sink = step_margin, min_width, max_reach, sink
        self.swing_feedback, self.swing_kp, self.swing_kd = swing_feedback, swing_kp, swing_kd
        self.swing_weight, self.stance_cop_margin = swing_weight, stance_cop_margin
        self.min_normal_force, self.spin_capture = min_normal_force, spin_capture
        self.swing_drop, self.drop_gain = swing_drop, drop_gain
        self.max_width, self.close_width, self.close_reach, self.close_to = max_width, close_width, close_reach, close_to
        self.close_shift = close_shift
        self.height = d.subtree_com[sim.base_body][2]
        self.omega = math.sqrt(9.81 / self.height)
        self.swing: Swing | None = None
        self.taken, self.last_swing, self.since_landing = 0, None, 0.0
        self.record: list[dict] = []  # per step: foot, start time, from, target, landing (xy, m) and its time

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim, mj, d = self.sim, self.sim.mj, self.sim.d
        mujoco.mj_forward(mj, d)
        if self.steps:
            mujoco.mj_subtreeVel(mj, d)  # the CoM velocity and angular momentum of capture_point (not in mj_forward)
            self._plan_step()
        q, qd = sim.q(), sim.qd()
        base, twist = sim.base()
        want = self.regulator.desired(q, base, qd, twist)
        desired = {"com": want.com, "com_velocity": want.com_velocity, "angular_momentum": want.angular_momentum}
        motions = []
        if self.swing is not None:
            desired["com_velocity"] = self._single_support_com(want.com_velocity)
            desired["angular_momentum"] = np.zeros(3)
            motions.append(self.swing.frame_motion(self))
        if self.torso_gain > 0:  # the torso back to its standing orientation
            rot = sim.robot.frame_pose(self.torso_name, q, base)[:3, :3]
            if self.torso_upright is None:
                self.torso_upright = rot.copy()
            motions.append((self.torso_name, self.torso_gain * rotation_vector(self.torso_upright @ rot.T), None))
        qd_cmd, v0 = self.controller.tick(q, base, qd, twist, desired, frame_motion=motions or None)
        qvel_cmd = np.zeros(self.nv)  # rmp's [w_b; v_b; qd] as MuJoCo's free-joint [v_world; w_b] and joints
        qvel_cmd[:3], qvel_cmd[3:6], qvel_cmd[sim.vadr] = base[:3, :3] @ v0[3:], v0[:3], qd_cmd
        tau = self._torques((qvel_cmd - d.qvel) / self.horizon)
        return q + tau / sim.kp, qd

    def _torques(self, qacc_target: np.ndarray) -> np.ndarray:
        """The torque QP (see the class doc) for `qacc_target`; the joint torques, with the implicit damping's share."""
        sim, mj, d = self.sim, self.sim.mj, self.sim.d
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
        swing = None if self.swing is None else self.swing.foot
        feet = np.vstack([self._foot_jacobian(k) for k in range(len(self.feet)) if k != swing])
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
        hessian = self.hessian
        if swing is not None:
            for k in np.flatnonzero(self.sphere_foot == swing):  # the swing foot pushes nowhere
                box_lo[nv + 3 * k:nv + 3 * k + 3] = box_hi[nv + 3 * k:nv + 3 * k + 3] = 0.0
            for k in np.flatnonzero(self.sphere_foot != swing):
                box_lo[nv + 3 * k + 2] = self.min_normal_force
            js = self._foot_jacobian(swing)
            hessian = hessian.copy()
            hessian[:nv, :nv] += self.swing_weight * js.T @ js
            cost[:nv] -= self.swing_weight * js.T @ self.swing.acceleration(self, js @ d.qvel)
        z, _, flag, _ = self.daqp.solve(hessian, cost, a, np.concatenate([box_hi, upper]),
                                        np.concatenate([box_lo, lower]),
                                        np.concatenate([np.zeros(n), sense]).astype(np.int32))
        if flag < 1:
            raise rmp.UndefinedError(f"the torque QP failed (daqp exit flag {flag})")
        tau = (self.mass @ z[:nv] + bias - jac.T @ z[nv:])[joints]
        return tau + sim.kd * DT * z[:nv][joints]

    def _foot_jacobian(self, k: int) -> np.ndarray:
        """Foot k's world [linear; angular] Jacobian (6 x nv) at its body origin."""
        mujoco.mj_jacBody(self.sim.mj, self.sim.d, self.jp, self.jr, self.feet[k])
        return np.vstack([self.jp, self.jr])

    def foot_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Foot k's origin and rotation in the world."""
        d, b = self.sim.d, self.feet[k]
        return d.xpos[b].copy(), d.xmat[b].reshape(3, 3).copy()

    def sole(self, k: int) -> np.ndarray:
        """The xy of foot k's sphere centres."""
        return np.array([self.sim.d.geom_xpos[g][:2] for g, f in zip(self.spheres, self.sphere_foot) if f == k])

    def capture_point(self, spin: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The capture point (xy), the CoM and its velocity, from MuJoCo's state: the LIPM's `c + v / omega0`,
        with `spin` plus `spin_capture (L x e_z) / (M z omega0)`, L the angular momentum about the CoM (the
        CoM velocity that taking the body's spin out through the CoP adds)."""
        d, b = self.sim.d, self.sim.base_body
        c, v = d.subtree_com[b].copy(), d.subtree_linvel[b].copy()
        lead = v[:2].copy()
        if spin:
            angular = d.subtree_angmom[b]
            lead += self.spin_capture * np.array([angular[1], -angular[0]]) / (self.sim.mj.body_subtreemass[b] * self.height)
        return c[:2] + lead / self.omega, c, v

    def _plan_step(self) -> None:
        """Lands the swing foot; then closes the feet in if they landed wide apart, or starts a step when the
        CoM's capture point (without the spin term: it arrives with the push and would start the step before
        the push is all there) leaves the scaled sole hull."""
        d = self.sim.d
        if self.swing is not None:
            self.swing.elapsed += DT
            if self.swing.elapsed > 0.5 * self.swing_time and self._touches(self.swing.foot):
                self.controller.set_contact_active(self.foot_names[self.swing.foot], True)
                self.regulator.set_support_points(self.points)
                self.record[-1].update(landed=self.foot_pose(self.swing.foot)[0][:2].round(4).tolist(),
                                       landed_at=round(d.time, 4))
                self.swing, self.since_landing = None, 0.0
            return
        self.since_landing += DT
        xi = self.capture_point(spin=False)[0]
        feet = [self.foot_pose(k)[0] for k in range(2)]
        landed = self.last_swing
        if (self.taken and abs(feet[0][1] - feet[1][1]) > self.close_width
                and abs(xi[1] - feet[landed][1]) < self.close_reach):
            self._close_in(1 - landed, feet)
            return
        scale = self.triggers[min(self.taken, 1)]
        soles = np.vstack([self.sole(0), self.sole(1)])
        if self.since_landing > self.dwell and not inside(xi, soles, scale):
            self._start_step()

    def _start_step(self) -> None:
        """Picks the swing foot and its landing point (see the class doc) and releases it."""
        xi, c, _ = self.capture_point()
        ys = [self.foot_pose(k)[0][1] for k in range(2)]
        side = xi[1] - c[1]
        foot = int(np.argmin(ys)) if side >= 0 else int(np.argmax(ys))  # the foot away from the capture point
        if self.taken == 0 and abs(side) > self.side_step:
            foot = 1 - foot
        elif self.taken > 0:
            foot = int(np.argmax([np.linalg.norm(self.sole(k).mean(axis=0) - xi) for k in range(2)]))
        start, stance = self.foot_pose(foot)[0], self.foot_pose(1 - foot)[0]
        centre = self.sole(1 - foot).mean(axis=0)
        xi_t = centre + (xi - centre) * math.exp(self.omega * self.swing_time)
        away = (xi_t - centre) / (np.linalg.norm(xi_t - centre) + 1e-9)
        target = xi_t + self.step_margin * away + start[:2] - self.sole(foot).mean(axis=0)
        width = start[1] - stance[1]
        if np.sign(target[1] - stance[1]) != np.sign(width) or abs(target[1] - stance[1]) < self.min_width:
            target[1] = stance[1] + np.sign(width) * self.min_width
        target[1] = stance[1] + np.clip(target[1] - stance[1], -self.max_width, self.max_width)
        target[0] = stance[0] + np.clip(target[0] - stance[0], -self.max_reach, self.max_reach)
        self._release(foot, target, self.swing_drop)

    def _close_in(self, foot: int, feet: list[np.ndarray]) -> None:
        """A closing step: foot `foot` to `close_to` m sideways of the other one, beside it but at most
        `close_shift` m ahead of or behind where it stands."""
        other, own = feet[1 - foot], feet[foot]
        x = own[0] + np.clip(other[0] - own[0], -self.close_shift, self.close_shift)
        self._release(foot, np.array([x, other[1] + np.sign(own[1] - other[1]) * self.close_to]), 0.0)
        self.record[-1]["closing"] = True

    def _release(self, foot: int, target: np.ndarray, drop: float) -> None:
        """Starts the swing of foot `foot` to `target` (xy; `sink` below the floor), the CoM lowered by `drop` m."""
        start, rot = self.foot_pose(foot)
        floor = min(start[2], self.foot_pose(1 - foot)[0][2])  # a foot that has lifted aims at the floor
        self.swing = Swing(foot, start, np.array([target[0], target[1], floor - self.sink]), rot, drop)
        self.taken, self.last_swing = self.taken + 1, foot
        self.record.append({"foot": self.foot_names[foot], "at": round(self.sim.d.time, 4),
                            "from": start[:2].round(4).tolist(), "target": self.swing.target[:2].round(4).tolist()})
        self.controller.set_contact_active(self.foot_names[foot], False)
        self.regulator.set_support_points([p for p in self.points if p[0] == self.foot_names[1 - foot]])

    def _single_support_com(self, com_velocity: np.ndarray) -> np.ndarray:
        """The LIPM's CoM velocity `horizon` ahead with the CoP at the stance sole's point nearest the capture point,
        the CoM lowered by the swing's drop (m, at `drop_gain` 1/s)."""
        xi, c, v = self.capture_point()
        sole = self.sole(1 - self.swing.foot)
        cop = np.clip(xi, sole.min(axis=0) + self.stance_cop_margin, sole.max(axis=0) - self.stance_cop_margin)
        out = np.array(com_velocity, dtype=float)
        out[:2] = v[:2] + self.horizon * self.omega**2 * (c[:2] - cop)
        if self.swing.drop:
            out[2] = self.drop_gain * (self.height - self.swing.drop - c[2])
        return out

    def _touches(self, k: int) -> bool:
        """Whether foot k has a contact in MuJoCo."""
        mj, d = self.sim.mj, self.sim.d
        return any(self.feet[k] in (mj.geom_bodyid[c.geom1], mj.geom_bodyid[c.geom2]) for c in d.contact[: d.ncon])


class Swing:
    """A swing foot's path: minimum jerk from `start` to `target` in the loop's `swing_time`, lifted by
    `swing_height` at mid-swing, then down at 0.2 m/s; its orientation held at `rot`; the CoM lowered by
    `drop` m meanwhile."""

    def __init__(self, foot: int, start: np.ndarray, target: np.ndarray, rot: np.ndarray, drop: float):
        self.foot, self.start, self.target, self.rot, self.drop, self.elapsed = foot, start, target, rot, drop, 0.0

    def path(self, loop: RmpTorque) -> tuple[np.ndarray, np.ndarray]:
        """The foot origin's position and velocity now."""
        T, s = loop.swing_time, min(self.elapsed / loop.swing_time, 1.0)
        blend, rate = 10 * s**3 - 15 * s**4 + 6 * s**5, (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        p = self.start + blend * (self.target - self.start)
        v = rate * (self.target - self.start)
        p[2] += loop.swing_height * 16 * s**2 * (1 - s) ** 2
        v[2] = -0.2 if s >= 1 else v[2] + loop.swing_height * 32 * s * (1 - s) * (1 - 2 * s) / T
        return p, v

    def frame_motion(self, loop: RmpTorque) -> tuple[str, np.ndarray, np.ndarray]:
        """Level 2's frame motion: the path's velocity plus feedback on the measured pose."""
        p, v = self.path(loop)
        pos, rot = loop.foot_pose(self.foot)
        k = loop.swing_feedback
        return loop.foot_names[self.foot], k * rotation_vector(self.rot @ rot.T), v + k * (p - pos)

    def acceleration(self, loop: RmpTorque, velocity: np.ndarray) -> np.ndarray:
        """The torque QP's [linear; angular] acceleration task: PD on the path and the start orientation."""
        p, v = self.path(loop)
        pos, rot = loop.foot_pose(self.foot)
        kp, kd = loop.swing_kp, loop.swing_kd
        return np.concatenate([kp * (p - pos) + kd * (v - velocity[:3]),
                               kp * rotation_vector(self.rot @ rot.T) - kd * velocity[3:]])


def inside(point: np.ndarray, pts: np.ndarray, scale: float) -> bool:
    """Whether `point` is inside the convex hull of `pts` (xy) scaled by `scale` about their mean."""
    centre = pts.mean(axis=0)
    hull = [centre + scale * (np.array(p) - centre) for p in convex_hull(sorted(map(tuple, pts)))]
    return all((q[0] - p[0]) * (point[1] - p[1]) - (q[1] - p[1]) * (point[0] - p[0]) >= 0
               for p, q in zip(hull, hull[1:] + hull[:1]))


def convex_hull(pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Andrew's monotone chain, counter-clockwise, of sorted points."""
    hull: list[tuple[float, float]] = []
    for chain in (pts, pts[::-1]):
        start = len(hull)
        for p in chain:
            while len(hull) >= start + 2 and ((hull[-1][0] - hull[-2][0]) * (p[1] - hull[-2][1])
                                               - (hull[-1][1] - hull[-2][1]) * (p[0] - hull[-2][0])) <= 0:
                hull.pop()
            hull.append(p)
        hull.pop()
    return hull


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector (axis times angle, rad) of a rotation matrix."""
    angle = math.acos(max(-1.0, min(1.0, 0.5 * (np.trace(r) - 1.0))))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return 0.5 * axis if angle < 1e-9 else angle / (2.0 * math.sin(angle)) * axis


# The gains of the torque loop on the G1, others default (searched forward and to the left, 3 s runs:
# horizon 0.02 s -> 7.5 / 13.25 N s, 0.05 s -> 7.75 / 14.75 (0.01 s: 1.25 / 2.25); base_weight 100 (1:
# 7.5 / 13.25); the k_G task on (angular_momentum_weight 1, default damping and hip strategy): 8.25 / 15.75,
# damping 2 /s 6.75 / 14.5, hip strategy 0: 7.75 / 15.25; capture_point_gain 1 (0: 6.75 / 11, 3: 8.25 / 15)).
# torso_gain 0.5 /s (the torso's orientation task): without it the torso stays bent after a push (31 degrees
# 4.5 s after 7.5 N s forward; 5.7 with it). frame_weight 1 (the torso's and a swing foot's frame motions
# beside the CoM and k_G; at 0.1, before the loop stepped, stance survived 8.25 / 14.75 N s).
# The step's figures (RmpTorque's keywords; bisections at 0, 45, ..., 315 degrees, 5 s runs, in N s):
# swing_time 0.2 s, step_margin 0.03 m and no side step (the unloaded foot always), in a scratch version that
# started no step before 12 ms after the push (which the controller cannot know): 15.75 / 11.75 / 14.5 /
# 13.5 / 18.25 / 13.5 / 14.5 / 12.75; this loop with swing_time 0.15, step_margin 0.06, the side step (side_step
# 0.05 m, min_width 0.2 m, next_trigger 1.2) and first_trigger 0.9: 16.25 / 12.5 / 14.5 / 17.5 / 16.0 /
# 17.5 / 15.0 / 13.5; first_trigger 0.75: 16.25 / 15.75 / 13.75 / 18.0 / 17.0 / 17.25 / 13.75 / 15.5; 0.6
# (the default: the step starts before the push has tipped the robot onto one sole): 15.5 / 15.75 / 15.25 /
# 17.25 / 17.0 / 17.25 / 15.25 / 15.75. Sideways (90 / 270) with first_trigger 0.6: swing_time 0.12 and
# step_margin 0.1 give 17.0 / 17.0 but 9.75 forward; 0.12 and 0.06: 15.75 / 16.0, 11.0 at 315. Stepping
# in place unpushed fell with swing_kp 400 /s^2 and swing_weight 100 (the foot 2.5 cm behind its path,
# landing 0.1 s late) and stood with swing_kp 1500 and swing_weight 1000 or more; 12 N s forward fell with
# sink 0 (a late landing) and stood with 0.01 m (3 s runs, swing_time 0.2).
# The side step (first falls on a 0.25 N s grid to the left / right, 5 s runs; the loop before these keywords:
# bisection 15.25 / 15.25): swing_drop 0.06 m (no spin_capture): 18.0 to the left (a 0.5 N s grid from 15);
# with spin_capture 1 (the trigger too): 20.0 / 20.0 (swing_drop 0.05: 20.0, 0.07: 19.0 to the left; at 20 N s
# the trigger fired 2 ms into the push instead of 4, and the step landed 8 cm short); the trigger on the CoM's
# capture point alone (spin_capture in the foot, target and CoP): 20.0 to the left; then max_width 0.47 m and the
# closing step (close_width 0.45 m, close_reach 0.06 m): 21.25 / 21.25 (max_width 0.46: 20.75 / 20.5, 0.485:
# 21.75 / 16.5). Closing in at once on landing (no close_reach): with close_width 0.4 the diagonal pushes closed in
# too and fell from 7.5 N s at 45 and 315 degrees, with 0.45 from 10.25 N s at 60 degrees (the robot left on a sole
# far from its CoM, which slid). A closing step only once the CoM had slowed below 0.3 m/s fell from 12 N s.
# Between the table's directions (every 15 degrees, first falls on a 0.25 N s grid from 6 N s): the closing foot
# beside the landed one (no close_shift) fell from 17.0 / 17.75 N s at 75 / 285 degrees (the landed foot lifted,
# turned by 37 degrees and slid 11 cm under the diagonal swing); close_shift 0.04 m: from 20.5 / 20.5, but at 60
# degrees from 12.5 (the feet alternating, the right foot stepped with the CoM 0.3 m from the left sole it stood
# on); a later step by the foot farther from the capture point: from 16.75 at 60, 1.5x posture or more in all 24.
TORQUE_TUNED = {"cop_margin": 0.0, "capture_point_gain": 1.0, "angular_momentum_weight": 1.0, "velocity_limit": 20.0,
                "frame_weight": 1.0}

CONTROLLERS = {"posture": PostureHold, "rmp": RmpTorque, "rmp-stance": functools.partial(RmpTorque, steps=0.0),
               "rmp-velocity": RmpBalance}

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
    if getattr(ctl, "steps", False):
        out["steps"] = ctl.record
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
