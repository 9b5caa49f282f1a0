"""Push recovery of a humanoid in MuJoCo: joint-PD posture holding against rmp's stepping torque controller.

MuJoCo only simulates (_humanoid_sim.Sim: the URDF's robot with sole frames and PD actuators,
tau = clip(kp (q_ref - q) + kd (qd_ref - qd), +-effort), settled by 2 s of posture holding). At t = 0.5 s
the robot gets a horizontal push on its torso, NS N s in direction DEG (0 = forward +x, 90 = left +y) over
10 ms. `posture` holds the standing pose; `rmp` runs `rmp.control.TorqueBalanceController` (rmp-control's
step planner, regulator, velocity hierarchy and torque QP) on rmp's model of the same URDF text, at the
simulation's 500 Hz, its torque applied exactly by q_ref = q + (tau + (kd dt + armature) qdd) / kp,
qd_ref = qd (the dt term undoes MuJoCo's implicit damping); `stance` is `rmp` without steps; `rmp_no_drop`,
`rmp_undamped` and `rmp_neither` switch off the CoM's drop during a capture step, the held soles' velocity
damping, or both (the ablation of examples/push_evidence.py --controllers). A run falls
if the torso drops below half its height or tilts past 60 degrees, or if a tick's QP has no solution
(with the effort limits left out where they alone make it infeasible).

    python examples/push_recovery.py [--model URDF] [--controller posture|rmp|stance|...] [--impulse NS]
        [--direction DEG] [--seconds S] [--search] [--step NS] [--json OUT] [--mcap OUT]

Other humanoids of example-robot-data (_robots.talos_urdf(), romeo_urdf()), e.g.

    ERD=.venv/lib/python3.11/site-packages/cmeel.prefix/share/example-robot-data/robots
    python examples/push_recovery.py --model $ERD/talos_data/robots/talos_reduced_box.urdf \
        --controller posture --impulse 0 --seconds 3
    python examples/push_recovery.py --model $ERD/romeo_description/urdf/romeo_small.urdf \
        --controller posture --search --step 0.5 --seconds 3

--json: "fell", "impulse", "direction", "max_tilt" (rad), "com_excursion" (m), "final_qpos", with --mcap
"com_trace" (MuJoCo's CoM per logged sample); for rmp "steps" (planner events), "relaxed_ticks" (ticks the
effort limits made infeasible, solved without them: the actuators clip) and, over the other ticks, the QP's
worst torque / limit ratio and excesses (N, N m) of tangential forces and CoP moments over their cones'
bounds (0: none); a tick whose QP has no solution even so ends the run as a fall ("controller_error").
--search runs --step, 2 --step, ... N s until the first fall ("first_fall"; "max_impulse" the grid
point below). Needs mujoco, example-robot-data, for mesh feet coal and for --mcap mcap-ros2-support.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np

import rmp
from _humanoid_sim import ARMATURE, DT, Sim
from _robots import g1_urdf
from _ros2_log import Ros2Log

PUSH_TIME, PUSH_WINDOW = 0.5, 0.01  # s

class Rmp:
    """rmp.control.TorqueBalanceController (rmp-control's loop: step planner, regulator, velocity hierarchy,
    torque QP) on the measured state, at the simulation's rate; its torques through the PD actuators."""

    stepping = True
    # StepParams and TorqueQpParams switched off (the ablation's variants below)
    step_params: dict = {}
    qp_params: dict = {}

    def __init__(self, sim: Sim):
        self.sim = sim
        q, base, _, _ = sim.state()
        feet = [rmp.control.FootConfig(name, [(sx * s.half_length, sy * s.half_width)
                                              for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
                for name, s in sim.soles.items()]
        left, right = sorted(feet, key=lambda f: "right" in f.frame)
        config = rmp.control.StepConfig.from_model(sim.robot, q, base, left, right,
                                                   rmp.control.StepParams(**self.step_params))
        self.shapes = (sim.soles[left.frame], sim.soles[right.frame])
        torso = "torso_link" if "torso_link" in sim.robot.frame_names else None
        self.friction = 0.7
        # a tick the effort limits make infeasible is solved without them (the actuators clip)
        qp = rmp.control.TorqueQpParams(relax_effort_limits=True, **self.qp_params)
        self.control = rmp.control.TorqueBalanceController(sim.robot, config, dt=DT, qp=qp, friction=self.friction,
                                                           upright=torso, stepping=self.stepping)
        self.steps: list[dict] = []
        self.relaxed_ticks = 0
        self.worst = {"torque_ratio": 0.0, "friction_excess": 0.0, "cop_excess": 0.0}

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        sim = self.sim
        q, base, qd, twist = sim.state()
        out = self.control.tick(sim.d.time, rmp.control.TorqueState(q, base, qd, twist))
        event = self.control.last_event
        if event.kind in ("started", "landed"):
            step = event.step
            self.steps.append({"t": round(sim.d.time, 4), "kind": event.kind, "foot": event.foot,
                               "target": None if step is None else step.target.round(4).tolist()})
        if out.effort_limits_relaxed:
            self.relaxed_ticks += 1
        else:
            self.record(out)  # the worst figures of the effort-limited ticks
        tau = out.tau + (sim.kd * DT + ARMATURE) * out.nu_dot[6:]
        return q + tau / sim.kp, qd

    def record(self, out: rmp.control.TorqueSolution) -> None:
        """The worst ratio of a torque to its limit, and the worst excess (N, N m) of a tangential force
        over its friction pyramid's bound and of a CoP moment over the sole's (fz times the half size)."""
        w = self.worst
        w["torque_ratio"] = max(w["torque_ratio"], float(np.max(np.abs(out.tau) / self.sim.effort)))
        for (tx, ty, _, fx, fy, fz), s in zip(out.wrenches, self.shapes):
            w["friction_excess"] = max(w["friction_excess"], max(abs(fx), abs(fy)) - self.friction / math.sqrt(2) * fz)
            w["cop_excess"] = max(w["cop_excess"], abs(tx) - s.half_width * fz, abs(ty) - s.half_length * fz)


class Posture:
    """The standing pose as PD reference."""

    def __init__(self, sim: Sim):
        self.sim = sim

    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.q_stand, np.zeros(len(self.sim.names))


class Stance(Rmp):
    """`rmp` without steps (stepping=False): both soles held, the regulator's capture-point control."""

    stepping = False


class RmpNoDrop(Rmp):
    """`rmp` with the CoM kept at its height during a capture step (StepParams.swing_drop = 0)."""

    step_params = {"swing_drop": 0.0}


class RmpUndamped(Rmp):
    """`rmp` with held soles not brought to rest (TorqueQpParams.contact_damping = 0)."""

    qp_params = {"contact_damping": 0.0}


class RmpNeither(Rmp):
    """`rmp` with neither."""

    step_params, qp_params = RmpNoDrop.step_params, RmpUndamped.qp_params


CONTROLLERS = {"posture": Posture, "rmp": Rmp, "stance": Stance, "rmp_no_drop": RmpNoDrop,
               "rmp_undamped": RmpUndamped, "rmp_neither": RmpNeither}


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
        out.update(steps=ctl.steps, relaxed_ticks=ctl.relaxed_ticks, **ctl.worst)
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
