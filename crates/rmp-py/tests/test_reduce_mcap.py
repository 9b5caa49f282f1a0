"""``rmp.reduce_mcap``: ROS 2 logs written with the official
``mcap-ros2-support`` writer from an analytic motion, reduced by the Rust
pipeline of ``rmp-cli reduce``, checked against Pinocchio at every sample."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import rmp
from oracle import REPO, load_robot, pin, pin_centroidal, reference_cop

mcap_ros2_writer = pytest.importorskip("mcap_ros2.writer")

DEMO_LOG = REPO / "crates" / "rmp-cli" / "data" / "demo.mcap"

TIME_MSGDEF = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER_MSGDEF = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
SEP = "=" * 80 + "\n"
JOINT_STATE_MSGDEF = (
    "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
    + SEP + HEADER_MSGDEF + SEP + TIME_MSGDEF
)
TF_MSGDEF = (
    "geometry_msgs/TransformStamped[] transforms\n"
    + SEP + "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
    "geometry_msgs/Transform transform\n"
    + SEP + HEADER_MSGDEF + SEP + TIME_MSGDEF
    + SEP + "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n"
    + SEP + "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
    + SEP + "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
)
STRING_MSGDEF = "string data\n"

T0_NS = 1_700_000_000_000_000_000


def rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


class Motion:
    """A smooth analytic motion: joints ``qc + A sin(w t + phase)``, base
    swaying and turning a little above ``base0``."""

    def __init__(self, robot, q_center, base0, rng, amplitude=0.08):
        self.robot = robot
        span = np.minimum(q_center - robot.lower, robot.upper - q_center)
        self.qc = q_center
        self.amp = np.minimum(amplitude, 0.9 * span)
        self.w = rng.uniform(1.0, 2.5, robot.nq)
        self.phase = rng.uniform(0, 2 * np.pi, robot.nq)
        self.base0 = base0

    def q(self, t):
        return self.qc + self.amp * np.sin(self.w * t + self.phase)

    def qd(self, t):
        return self.amp * self.w * np.cos(self.w * t + self.phase)

    def qdd(self, t):
        return -self.amp * self.w**2 * np.sin(self.w * t + self.phase)

    def base(self, t):
        out = self.base0.copy()
        out[:3, :3] = rz(0.2 * math.sin(0.9 * t)) @ ry(0.05 * math.sin(1.1 * t)) @ self.base0[:3, :3]
        out[:3, 3] += [0.04 * math.sin(1.3 * t), 0.03 * math.sin(2.1 * t), 0.015 * math.cos(1.7 * t)]
        return out

    def base_twist(self, t, h=1e-5):
        """Body twist ``T^-1 dT/dt`` (angular-first) by central differences of the analytic pose."""
        tm = np.linalg.inv(self.base(t)) @ (self.base(t + h) - self.base(t - h)) / (2 * h)
        return np.array([tm[2, 1], tm[0, 2], tm[1, 0], *tm[:3, 3]])

    def base_acc(self, t, h=1e-4):
        return (self.base_twist(t + h) - self.base_twist(t - h)) / (2 * h)


def write_log(path, robot, motion, duration=2.0, joint_rate=100.0, tf_rate=60.0, tf_phase=0.0033,
              rng=None, extra_joint=True, velocities=False, description=None, base_frame=None):
    """A ROS 2 MCAP log: /joint_states (names shuffled, an unknown extra joint),
    /tf (world -> base link) at another rate and phase, and optionally
    /robot_description."""
    rng = rng or np.random.default_rng(0)
    names = list(robot.model.joint_names)
    base_frame = base_frame or robot.model.link_names[0]
    with open(path, "wb") as f:
        w = mcap_ros2_writer.Writer(f)
        js = w.register_msgdef("sensor_msgs/msg/JointState", JOINT_STATE_MSGDEF)
        tf = w.register_msgdef("tf2_msgs/msg/TFMessage", TF_MSGDEF)
        if description is not None:
            sd = w.register_msgdef("std_msgs/msg/String", STRING_MSGDEF)
            w.write_message("/robot_description", sd, {"data": description}, log_time=T0_NS - 10**8)
        events = []
        n_tf = int((duration + 0.2) * tf_rate) + 1
        for k in range(n_tf):
            events.append((-0.1 + tf_phase + k / tf_rate, "tf"))
        n_js = int(round(duration * joint_rate))
        for k in range(n_js):
            events.append((k / joint_rate, "js"))
        for t, kind in sorted(events):
            ns = T0_NS + int(round(t * 1e9))
            stamp = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            if kind == "tf":
                base = motion.base(t)
                quat = pin.Quaternion(base[:3, :3])
                msg = {"transforms": [{
                    "header": {"stamp": stamp, "frame_id": "world"},
                    "child_frame_id": base_frame,
                    "transform": {"translation": dict(zip("xyz", base[:3, 3])),
                                  "rotation": {"x": quat.x, "y": quat.y, "z": quat.z, "w": quat.w}},
                }]}
                w.write_message("/tf", tf, msg, log_time=ns)
            else:
                order = rng.permutation(len(names))
                q = motion.q(t)
                msg_names = [names[i] for i in order]
                pos = [float(q[i]) for i in order]
                vel = [float(motion.qd(t)[i]) for i in order] if velocities else []
                if extra_joint:
                    msg_names.insert(3, "not_in_the_urdf_joint")
                    pos.insert(3, 0.25)
                    if velocities:
                        vel.insert(3, 0.0)
                msg = {"header": {"stamp": stamp, "frame_id": ""}, "name": msg_names, "position": pos,
                       "velocity": vel, "effort": []}
                w.write_message("/joint_states", js, msg, log_time=ns)
        w.finish()
    return n_js


def standing_talos():
    from test_shaping import standing

    robot = load_robot("talos_reduced")
    q, base = standing(robot)
    return robot, q, base


@pytest.fixture(scope="module")
def talos_log(tmp_path_factory):
    robot, q, base = standing_talos()
    motion = Motion(robot, q, base, np.random.default_rng(7))
    path = tmp_path_factory.mktemp("logs") / "talos.mcap"
    n = write_log(path, robot, motion)
    return robot, motion, path, n


def test_reduce_matches_pinocchio_at_every_sample(talos_log):
    robot, motion, path, n = talos_log
    out = rmp.reduce_mcap(str(path), urdf=str(robot.urdf))
    assert len(out["com"]) == n, out["info"]
    assert out["com"].shape == (n, 3) and out["inertia"].shape == (n, 3, 3)
    assert out["coordinates"].shape == (n, 11)
    assert any("not_in_the_urdf_joint" in w for w in out["warnings"]), out["warnings"]
    times = (out["stamp"].astype(np.int64) - T0_NS) * 1e-9
    assert np.all(np.diff(out["stamp"].astype(np.int64)) > 0)
    mass = robot.model.total_mass
    assert np.allclose(out["mass"], mass)
    pm, pd = robot.pmodel, robot.pin_data()
    worst = dict(com=0.0, inertia=0.0, cop=0.0, k_G=0.0, omega=0.0)
    for i, t in enumerate(times):
        q, base = motion.q(t), motion.base(t)
        pin.ccrba(pm, pd, robot.pin_q(q, base), np.zeros(pm.nv))
        com_ref, ig_ref = np.array(pd.com[0]), np.array(pd.Ig.inertia)
        worst["com"] = max(worst["com"], np.linalg.norm(out["com"][i] - com_ref))
        worst["inertia"] = max(worst["inertia"], np.linalg.norm(out["inertia"][i] - ig_ref) / np.linalg.norm(ig_ref))
        hg, dhg, com = pin_centroidal(robot, q, base, motion.qd(t), motion.base_twist(t), motion.qdd(t), motion.base_acc(t))
        cop_ref, _, _ = reference_cop(mass, com, dhg, (0, 0, -9.81), (0, 0, 1), 0.0)
        worst["cop"] = max(worst["cop"], np.linalg.norm(out["cop"][i] - cop_ref))
        # k_G and omega = Ig^-1 k_G from Pinocchio's hg and Ig
        worst["k_G"] = max(worst["k_G"], np.linalg.norm(out["angular_momentum"][i] - hg[:3]))
        omega_ref = np.linalg.solve(ig_ref, hg[:3])
        worst["omega"] = max(worst["omega"], np.linalg.norm(out["angular_velocity"][i] - omega_ref))
    print("worst errors vs Pinocchio:", worst)
    assert worst["com"] <= 2e-4, worst
    assert worst["inertia"] <= 1e-4, worst
    assert worst["cop"] <= 1e-2, worst
    # the base twist is differentiated from the logged poses (2nd order), the
    # joint velocities are logged: about 1.6e-4 N m s and 2.6e-5 rad/s measured
    assert worst["k_G"] <= 1e-3 and worst["omega"] <= 2e-4, worst
    assert not out.flight.any() and out.tilt.shape == (n, 2) and out.info["flight_samples"] == 0
    leg = (out.com - out.cop) / out.leg_length[:, None]
    assert np.allclose(out.tilt, leg[:, :2], atol=1e-12), "tilt is the unit leg's ground-plane part"


def test_output_fields_consistent(talos_log):
    robot, _, path, n = talos_log
    out = rmp.reduce_mcap(path, urdf=robot.urdf)
    assert out["coordinate_names"] == rmp.RmpState.coordinate_names
    # semi-axes and the inertia agree (eq. 18), the rotation is right-handed
    for i in range(0, n, 17):
        rot, a = out["rotation"][i], out["semi_axes"][i]
        a2 = a**2
        sigma = out["mass"][i] / 5 * np.array([a2[1] + a2[2], a2[0] + a2[2], a2[0] + a2[1]])
        assert np.allclose(rot @ np.diag(sigma) @ rot.T, out["inertia"][i], rtol=1e-9, atol=1e-9)
        assert abs(np.linalg.det(rot) - 1) < 1e-9
        x, y, z, w = out["orientation"][i]
        assert np.allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), rot, atol=1e-9)
        assert abs(out["leg_length"][i] - np.linalg.norm(out["com"][i] - out["cop"][i])) < 1e-9
    assert out["info"]["samples"] == n and out["info"]["damage"] is None
    assert out["info"]["robot"] == "talos"


def test_robot_description_from_log(tmp_path, rng):
    robot = load_robot("humanoid")
    from test_shaping import standing

    q, base = standing(robot)
    motion = Motion(robot, q, base, rng)
    path = tmp_path / "humanoid.mcap"
    n = write_log(path, robot, motion, duration=1.0, velocities=True, description=robot.urdf.read_text())
    out = rmp.reduce_mcap(path)
    assert len(out["com"]) == n
    assert "robot_description" in out["info"]["urdf_source"]
    pm, pd = robot.pmodel, robot.pin_data()
    for i in range(0, n, 9):
        t = (int(out["stamp"][i]) - T0_NS) * 1e-9
        com_ref = pin.centerOfMass(pm, pd, robot.pin_q(motion.q(t), motion.base(t)))
        assert np.linalg.norm(out["com"][i] - com_ref) <= 2e-4


def test_demo_log():
    out = rmp.reduce_mcap(DEMO_LOG)
    n = len(out["com"])
    assert n > 50
    assert np.allclose(out["mass"], rmp.Model.humanoid().total_mass)
    assert np.all(np.isfinite(out["coordinates"]))
    assert np.all(np.abs(out["cop"][:, 2]) < 1e-9)


def test_missing_joint_is_an_error(tmp_path):
    robot, q, base = standing_talos()
    motion = Motion(robot, q, base, np.random.default_rng(1))

    class Fewer:
        model = type("M", (), {})()

    fewer = Fewer()
    fewer.model.joint_names = robot.model.joint_names[:-2]
    fewer.model.link_names = robot.model.link_names

    class Sliced(Motion):
        def q(self, t):
            return super().q(t)[:-2]

        def qd(self, t):
            return super().qd(t)[:-2]

    sliced = Sliced(robot, q, base, np.random.default_rng(1))
    path = tmp_path / "missing.mcap"
    write_log(path, fewer, sliced, duration=0.5)
    missing = robot.model.joint_names[-2:]
    with pytest.raises(ValueError, match="|".join(missing)):
        rmp.reduce_mcap(path, urdf=robot.urdf)
    del motion


def test_truncated_log(talos_log, tmp_path):
    robot, _, path, n = talos_log
    data = Path(path).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(0.7 * len(data))])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = rmp.reduce_mcap(cut, urdf=robot.urdf)
    assert 0 < len(out["com"]) < n
    assert out["info"]["damage"]
    assert any("truncated" in str(w.message) for w in caught)


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.mcap"):
        rmp.reduce_mcap(tmp_path / "nowhere.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(3).bytes(5000))
    with pytest.raises(ValueError):
        rmp.reduce_mcap(junk)
    with pytest.raises(FileNotFoundError, match="no_such.urdf"):
        rmp.reduce_mcap(DEMO_LOG, urdf=tmp_path / "no_such.urdf")
    with pytest.raises(ValueError, match="start"):
        rmp.reduce_mcap(DEMO_LOG, start=10, end=5)


def test_special_files():
    import os

    if os.path.exists("/dev/zero"):
        with pytest.raises(ValueError, match="MCAP"):
            rmp.reduce_mcap("/dev/zero")
        with pytest.raises(ValueError, match="regular file"):
            rmp.reduce_mcap(DEMO_LOG, urdf="/dev/zero")


class Jump(Motion):
    """The same joints, the base still until ``t_jump``, then accelerating
    down at 1.5 g: the ground cannot push. (In exact free fall the ground
    reaction is zero, the knife edge of the definition: the interpolation's
    rounding would decide each sample.)"""

    t_jump = 0.8

    def base(self, t):
        out = self.base0.copy()
        if t > self.t_jump:
            out[2, 3] -= 0.5 * 1.5 * 9.81 * (t - self.t_jump) ** 2
        return out


def test_flight_samples_are_reduced_with_nan_cop(tmp_path):
    """Without a ground reaction the samples are written, with ``flight`` True and
    the CoP, leg and tilt NaN; the ellipsoid, CoM and momenta as usual (the
    CoM against Pinocchio), and ``info["flight_samples"]`` counts them."""
    robot, q, base = standing_talos()
    motion = Jump(robot, q, base, np.random.default_rng(3), amplitude=0.0)
    path = tmp_path / "jump.mcap"
    n = write_log(path, robot, motion, duration=1.6, extra_joint=False)
    out = rmp.reduce_mcap(path, urdf=robot.urdf)
    assert len(out.com) == n
    times = (out.stamp.astype(np.int64) - T0_NS) * 1e-9
    falling = times > Jump.t_jump + 0.1  # clear of the take-off's finite-difference stencil
    standing = times < Jump.t_jump - 0.1
    assert falling.sum() > 40 and standing.sum() > 40
    assert out.flight[falling].all() and not out.flight[standing].any()
    assert out.info["flight_samples"] == int(out.flight.sum())
    for key in ("cop", "tilt", "leg_length", "theta", "phi"):
        assert np.isnan(out[key][falling]).all(), key
        assert np.isfinite(out[key][standing]).all(), key
    assert np.isfinite(out.semi_axes).all() and np.isfinite(out.angular_momentum).all()
    pm, pd = robot.pmodel, robot.pin_data()
    for i in np.flatnonzero(falling)[::10]:
        pin.centerOfMass(pm, pd, robot.pin_q(motion.q(times[i]), motion.base(times[i])))
        assert np.linalg.norm(out.com[i] - pd.com[0]) < 1e-3
