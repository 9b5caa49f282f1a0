#!/usr/bin/env python3
"""Generate ``humanoid.urdf``, the humanoid model shipped with ``rmp``.

An ASIMO/HOAP-2 like humanoid: about 1.30 m tall, about 49 kg, 28 one-dof
revolute joints (6 per leg, 6 per arm, 2 in the waist, 2 in the neck) on a
floating base, the root link ``pelvis``.

Pure Python 3 standard library; run it from anywhere::

    python3 generate_humanoid.py            # writes humanoid.urdf next to this file
    python3 generate_humanoid.py -o out.urdf

Conventions
-----------
* x forward, y left, z up.
* Zero pose (all joint angles 0): standing straight, arms hanging at the
  sides. With the pelvis frame at the identity the soles are at
  z = -STANDING_PELVIS_HEIGHT, so put the pelvis at that height to stand on
  the floor z = 0.
* The model is designed in *world* coordinates at the zero pose (every link
  frame is given by its world position and orientation) and the URDF joint
  origins are computed as ``inv(world_from_parent) * world_from_child``. That
  lets some link frames be rotated (non-zero ``rpy`` on joint origins) while
  the zero pose stays exactly standing straight and the soles stay level.
* Right side = mirror image of the left side in the xz plane:
  positions (x, y, z) -> (x, -y, z), rotations R -> M R M with M = diag(1,-1,1),
  inertia tensors I -> M I M. A joint axis a (an axial vector) becomes
  -M a, which keeps the joint limits; for axes whose largest component is not
  y (roll and yaw joints) we use the equivalent +M a with the limits negated
  and swapped, so that roll and yaw axes keep pointing along +x / +z.

What this model exercises (for tests)
-------------------------------------
* A non-axis-aligned joint axis: the hip yaw joints are tilted by
  atan(0.1) ~ 5.7 deg about x, axis (0, +-0.0995037, 0.995037).
* Non-zero ``rpy`` on joint origins: shoulder pitch/roll (a canted shoulder
  mount, which also tilts the shoulder pitch axis in the world), knee and
  ankle pitch (the shin frame is pitched), shoulder yaw and elbow (the upper
  arm frame is yawed by 90 deg), the chest battery and the head camera.
* Inertials with CoM offsets, with a non-zero ``rpy`` on the inertial origin
  (upper arms, feet), and with off-diagonal tensor entries (shins, feet,
  chest battery).
* A fixed-joint child link that carries mass: ``chest_battery`` on ``chest``
  (fixed-joint inertia merging).
* Massless links (no <inertial>): ``head_camera_link`` (with a small visual),
  the tool frames ``left_hand`` / ``right_hand`` and the sole frames
  ``left_sole`` / ``right_sole``.

Inertia of the solid primitives (about the centroid, along the primitive's
own axes, mass m):
* box with side lengths (a, b, c) along (x, y, z):
      Ixx = m (b^2 + c^2) / 12, Iyy = m (a^2 + c^2) / 12, Izz = m (a^2 + b^2) / 12
* solid cylinder of radius r and length h along its z axis:
      Ixx = Iyy = m (3 r^2 + h^2) / 12, Izz = m r^2 / 2
A primitive rotated by R (relative to the frame the tensor is written in) has
the tensor R diag(Ixx, Iyy, Izz) R^T. These are physically consistent by
construction: positive definite, and every principal moment is at most the sum
of the other two.
"""

import argparse
import math
import os
import sys
import xml.etree.ElementTree as ET

# Height of the pelvis frame above the floor that puts both soles at z = 0
# when all joint angles are zero and the pelvis is level (checked by main()).
STANDING_PELVIS_HEIGHT = 0.68

ROBOT_NAME = "rmp_humanoid"

# --------------------------------------------------------------------------
# Small 3D linear algebra (3x3 matrices as lists of rows).
# --------------------------------------------------------------------------

I3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
M_MIRROR = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def matvec(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def add(u, v):
    return [u[i] + v[i] for i in range(3)]


def sub(u, v):
    return [u[i] - v[i] for i in range(3)]


def rot_x(t):
    c, s = math.cos(t), math.sin(t)
    return [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]


def rot_y(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]


def rot_z(t):
    c, s = math.cos(t), math.sin(t)
    return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]


def rpy_to_rot(rpy):
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    return matmul(rot_z(y), matmul(rot_y(p), rot_x(r)))


def rot_to_rpy(m):
    """Inverse of rpy_to_rot (pitch in [-pi/2, pi/2])."""
    sp = max(-1.0, min(1.0, -m[2][0]))
    p = math.asin(sp)
    if abs(sp) < 1.0 - 1e-12:
        r = math.atan2(m[2][1], m[2][2])
        y = math.atan2(m[1][0], m[0][0])
    else:  # gimbal lock: put everything in yaw
        r = 0.0
        y = math.atan2(-m[0][1], m[1][1])
    return [r, p, y]


def rot_axis_angle(axis, t):
    x, y, z = axis
    c, s = math.cos(t), math.sin(t)
    v = 1.0 - c
    return [
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ]


def normalize(v):
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def mirror_rot(r):
    return matmul(M_MIRROR, matmul(r, M_MIRROR))


def mirror_vec(v):
    return [v[0], -v[1], v[2]]


# --------------------------------------------------------------------------
# Solid primitives.
# --------------------------------------------------------------------------


def box_inertia(m, a, b, c):
    """Principal inertia of a solid box of sides (a, b, c) about its centroid."""
    return [m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0]


def cylinder_inertia(m, r, h):
    """Principal inertia of a solid cylinder (axis z, radius r, length h)."""
    i = m * (3.0 * r * r + h * h) / 12.0
    return [i, i, m * r * r / 2.0]


class Prim:
    """A solid primitive, given at the zero pose in world-aligned axes.

    ``center`` is the centroid relative to the owning link's origin, in world
    axes; ``rot`` is the primitive's orientation in the world.
    """

    def __init__(self, shape, dims, mass, center, rot=None):
        self.shape = shape  # "box" (a, b, c) or "cylinder" (r, h)
        self.dims = dims
        self.mass = mass
        self.center = center
        self.rot = rot if rot is not None else I3

    def principal(self):
        if self.shape == "box":
            return box_inertia(self.mass, *self.dims)
        return cylinder_inertia(self.mass, *self.dims)

    def mirrored(self):
        return Prim(self.shape, self.dims, self.mass, mirror_vec(self.center), mirror_rot(self.rot))


# --------------------------------------------------------------------------
# Model description (left side and centre line; the right side is mirrored).
# --------------------------------------------------------------------------


class Link:
    """A link at the zero pose.

    pos, rot: world position / orientation of the link frame (= joint frame).
    joint: None for the root, else dict(name, type, axis (in link frame),
           lower, upper, effort, velocity) for revolute, or type "fixed".
    prim: the solid primitive (None = massless, no <inertial>).
    inertial_mode: how the inertia is written in the URDF:
        "rpy"   inertial origin rpy = primitive rotation, diagonal tensor;
        "full"  inertial origin rpy = 0, full tensor (off-diagonals);
        ("mixed", R1) inertial origin rotated by R1 (link frame), the tensor
                expressed in that rotated frame (non-zero rpy and off-diagonals).
    visual: primitive used for the visual (defaults to prim).
    """

    def __init__(self, name, parent, pos, rot=None, joint=None, prim=None,
                 inertial_mode="rpy", visual=None, color="grey"):
        self.name = name
        self.parent = parent
        self.pos = pos
        self.rot = rot if rot is not None else I3
        self.joint = joint
        self.prim = prim
        self.inertial_mode = inertial_mode
        self.visual = visual if visual is not None else prim
        self.color = color


def rev(name, axis, lower, upper, effort, velocity):
    return dict(name=name, type="revolute", axis=normalize(axis), lower=lower,
                upper=upper, effort=effort, velocity=velocity)


def fixed(name):
    return dict(name=name, type="fixed")


# Key heights (world z at the zero pose, pelvis frame at the origin).
HIP_Y = 0.085          # lateral hip offset
HIP_YAW_Z = -0.06      # hip yaw joint
HIP_Z = -0.11          # hip roll and hip pitch joints (intersecting)
THIGH = 0.26
SHIN = 0.26
KNEE_Z = HIP_Z - THIGH
ANKLE_Z = KNEE_Z - SHIN  # ankle pitch and ankle roll joints (intersecting)
ANKLE_HEIGHT = 0.05      # ankle above the bottom of the sole
SOLE_Z = ANKLE_Z - ANKLE_HEIGHT
FOOT = (0.20, 0.10, 0.03)  # foot box (length, width, thickness)
FOOT_X = 0.03              # foot box centre ahead of the ankle

WAIST_YAW_Z = 0.06
WAIST_PITCH_Z = 0.14
CHEST_TOP_Z = 0.38
SHOULDER_Z = 0.33
SHOULDER_PITCH_Y = 0.16
SHOULDER_Y = 0.20       # shoulder roll / yaw, upper arm line
SHOULDER_YAW_Z = 0.30
ELBOW_Z = 0.11
WRIST_YAW_Z = -0.07
WRIST_PITCH_Z = -0.09
HAND_Z = -0.15          # tool frame, middle of the palm
NECK_YAW_Z = 0.38
NECK_PITCH_Z = 0.44

HIP_YAW_AXIS = normalize([0.0, 0.1, 1.0])   # tilted: (0, 0.0995037, 0.995037)
SHOULDER_CANT = 0.15                         # shoulder mount roll [rad]
SHIN_PITCH = -0.3                            # shin frame pitch [rad]
UPPER_ARM_YAW = math.pi / 2                  # upper arm frame yaw [rad]

# Colours for the visuals.
COLORS = {
    "grey": (0.6, 0.6, 0.65, 1.0),
    "white": (0.92, 0.92, 0.92, 1.0),
    "dark": (0.2, 0.2, 0.25, 1.0),
    "blue": (0.2, 0.35, 0.75, 1.0),
}


def left_leg():
    s = "left"
    y = HIP_Y
    return [
        Link(f"{s}_hip_yaw_link", "pelvis", [0.0, y, HIP_YAW_Z],
             joint=rev(f"{s}_hip_yaw", HIP_YAW_AXIS, -0.5, 0.8, 60.0, 6.0),
             prim=Prim("cylinder", (0.04, 0.05), 0.5, [0.0, 0.0, -0.025]), color="dark"),
        Link(f"{s}_hip_roll_link", f"{s}_hip_yaw_link", [0.0, y, HIP_Z],
             joint=rev(f"{s}_hip_roll", [1, 0, 0], -0.35, 0.6, 100.0, 6.0),
             prim=Prim("box", (0.08, 0.06, 0.06), 0.6, [0.0, 0.0, 0.0]), color="dark"),
        Link(f"{s}_thigh", f"{s}_hip_roll_link", [0.0, y, HIP_Z],
             joint=rev(f"{s}_hip_pitch", [0, 1, 0], -1.8, 0.6, 120.0, 6.0),
             prim=Prim("cylinder", (0.055, THIGH - 0.02), 4.0, [0.01, 0.0, -THIGH / 2]),
             color="white"),
        Link(f"{s}_shin", f"{s}_thigh", [0.0, y, KNEE_Z], rot=rot_y(SHIN_PITCH),
             joint=rev(f"{s}_knee", [0, 1, 0], -0.05, 2.4, 150.0, 7.0),
             prim=Prim("cylinder", (0.045, SHIN - 0.02), 2.5, [0.005, 0.0, -0.12]),
             inertial_mode="full", color="white"),
        Link(f"{s}_ankle_link", f"{s}_shin", [0.0, y, ANKLE_Z],
             joint=rev(f"{s}_ankle_pitch", [0, 1, 0], -0.9, 0.7, 80.0, 6.0),
             prim=Prim("box", (0.06, 0.05, 0.04), 0.3, [0.0, 0.0, 0.0]), color="dark"),
        Link(f"{s}_foot", f"{s}_ankle_link", [0.0, y, ANKLE_Z],
             joint=rev(f"{s}_ankle_roll", [1, 0, 0], -0.4, 0.4, 60.0, 6.0),
             prim=Prim("box", FOOT, 1.0, [FOOT_X, 0.0, -ANKLE_HEIGHT + FOOT[2] / 2]),
             inertial_mode=("mixed", rot_z(0.3)), color="grey"),
        # Centre of the bottom surface of the sole, world orientation.
        Link(f"{s}_sole", f"{s}_foot", [FOOT_X, y, SOLE_Z], joint=fixed(f"{s}_sole_joint")),
    ]


def left_arm():
    s = "left"
    y = SHOULDER_Y
    cant = rot_x(SHOULDER_CANT)
    return [
        Link(f"{s}_shoulder_pitch_link", "chest", [0.0, SHOULDER_PITCH_Y, SHOULDER_Z], rot=cant,
             joint=rev(f"{s}_shoulder_pitch", [0, 1, 0], -3.0, 1.0, 40.0, 6.0),
             prim=Prim("cylinder", (0.04, 0.04), 0.3, [0.0, 0.02, 0.0], rot=rot_x(-math.pi / 2)),
             color="dark"),
        Link(f"{s}_shoulder_roll_link", f"{s}_shoulder_pitch_link", [0.0, y, SHOULDER_Z],
             joint=rev(f"{s}_shoulder_roll", [1, 0, 0], -0.3, 2.8, 40.0, 6.0),
             prim=Prim("box", (0.06, 0.05, 0.05), 0.2, [0.0, 0.0, -0.01]), color="dark"),
        Link(f"{s}_upper_arm", f"{s}_shoulder_roll_link", [0.0, y, SHOULDER_YAW_Z],
             rot=rot_z(UPPER_ARM_YAW),
             joint=rev(f"{s}_shoulder_yaw", [0, 0, 1], -1.6, 1.6, 30.0, 7.0),
             prim=Prim("box", (0.08, 0.065, SHOULDER_YAW_Z - ELBOW_Z), 2.0,
                       [0.0, 0.0, -(SHOULDER_YAW_Z - ELBOW_Z) / 2]),
             color="white"),
        Link(f"{s}_forearm", f"{s}_upper_arm", [0.0, y, ELBOW_Z],
             joint=rev(f"{s}_elbow", [0, 1, 0], -2.4, 0.05, 30.0, 7.0),
             prim=Prim("cylinder", (0.03, 0.16), 1.2, [0.005, 0.0, -0.08]), color="white"),
        Link(f"{s}_wrist_link", f"{s}_forearm", [0.0, y, WRIST_YAW_Z],
             joint=rev(f"{s}_wrist_yaw", [0, 0, 1], -1.8, 1.8, 8.0, 8.0),
             prim=Prim("cylinder", (0.025, 0.02), 0.2, [0.0, 0.0, -0.01]), color="dark"),
        Link(f"{s}_palm", f"{s}_wrist_link", [0.0, y, WRIST_PITCH_Z],
             joint=rev(f"{s}_wrist_pitch", [0, 1, 0], -1.2, 1.2, 8.0, 8.0),
             prim=Prim("box", (0.08, 0.03, 0.10), 0.4, [0.0, 0.0, -0.05]), color="grey"),
        # Tool frame in the middle of the palm, world orientation.
        Link(f"{s}_hand", f"{s}_palm", [0.0, y, HAND_Z], joint=fixed(f"{s}_hand_joint")),
    ]


def centre_top():
    """Waist, chest (+ battery), neck, head (+ camera)."""
    battery_rot = matmul(rot_z(math.pi / 2), matmul(rot_y(0.15), rot_x(0.25)))
    camera_rot = rot_y(0.2)  # looking slightly down
    return [
        Link("torso", "pelvis", [0.0, 0.0, WAIST_YAW_Z],
             joint=rev("waist_yaw", [0, 0, 1], -1.0, 1.0, 80.0, 5.0),
             prim=Prim("box", (0.14, 0.20, WAIST_PITCH_Z - WAIST_YAW_Z), 4.5,
                       [0.0, 0.0, (WAIST_PITCH_Z - WAIST_YAW_Z) / 2]),
             color="grey"),
        Link("chest", "torso", [0.0, 0.0, WAIST_PITCH_Z],
             joint=rev("waist_pitch", [0, 1, 0], -0.3, 0.8, 100.0, 5.0),
             prim=Prim("box", (0.20, 0.30, CHEST_TOP_Z - WAIST_PITCH_Z), 7.5,
                       [0.0, 0.0, (CHEST_TOP_Z - WAIST_PITCH_Z) / 2]),
             color="white"),
        # A battery pack on the back of the chest: a fixed link with mass.
        Link("chest_battery", "chest", [-0.13, 0.0, 0.25], rot=battery_rot,
             joint=fixed("chest_battery_joint"),
             prim=Prim("box", (0.06, 0.16, 0.12), 1.5, [0.0, 0.0, 0.0]),
             inertial_mode="full", color="blue"),
        Link("neck_link", "chest", [0.0, 0.0, NECK_YAW_Z],
             joint=rev("neck_yaw", [0, 0, 1], -1.4, 1.4, 10.0, 6.0),
             prim=Prim("cylinder", (0.03, NECK_PITCH_Z - NECK_YAW_Z), 0.4,
                       [0.0, 0.0, (NECK_PITCH_Z - NECK_YAW_Z) / 2]),
             color="dark"),
        Link("head", "neck_link", [0.0, 0.0, NECK_PITCH_Z],
             joint=rev("neck_pitch", [0, 1, 0], -0.5, 0.8, 10.0, 6.0),
             prim=Prim("box", (0.16, 0.15, 0.18), 3.0, [0.01, 0.0, 0.09]), color="white"),
        # A massless camera frame with a small visual but no <inertial>.
        Link("head_camera_link", "head", [0.09, 0.0, NECK_PITCH_Z + 0.11], rot=camera_rot,
             joint=fixed("head_camera_joint"),
             visual=Prim("box", (0.02, 0.06, 0.02), 0.0, matvec(camera_rot, [-0.01, 0.0, 0.0]),
                        rot=camera_rot),
             color="dark"),
    ]


def mirror_link(link):
    """The right-side counterpart of a left-side link (see module docstring)."""
    def rname(n):
        return "right_" + n[len("left_"):] if n.startswith("left_") else n

    joint = None
    if link.joint is not None:
        joint = dict(link.joint)
        joint["name"] = rname(link.joint["name"])
        if joint["type"] == "revolute":
            a = link.joint["axis"]
            if abs(a[1]) >= max(abs(a[0]), abs(a[2])):
                joint["axis"] = [-a[0], a[1], -a[2]]  # -M a, same limits
            else:
                joint["axis"] = [a[0], -a[1], a[2]]   # +M a, limits negated
                joint["lower"], joint["upper"] = -link.joint["upper"], -link.joint["lower"]
    mode = link.inertial_mode
    if isinstance(mode, tuple):
        mode = (mode[0], mirror_rot(mode[1]))
    return Link(rname(link.name), rname(link.parent), mirror_vec(link.pos), mirror_rot(link.rot),
                joint=joint,
                prim=link.prim.mirrored() if link.prim is not None else None,
                inertial_mode=mode,
                visual=link.visual.mirrored() if link.visual is not None else None,
                color=link.color)


def build_links():
    pelvis = Link("pelvis", None, [0.0, 0.0, 0.0],
                  prim=Prim("box", (0.16, 0.22, 0.12), 6.0, [-0.01, 0.0, 0.0]), color="grey")
    leg = left_leg()
    arm = left_arm()
    links = [pelvis]
    links += leg + [mirror_link(l) for l in leg]
    top = centre_top()  # torso, chest, chest_battery, neck_link, head, head_camera_link
    # Kinematic-tree (depth-first) order with the chest's children sorted by
    # joint name (left arm, neck, right arm), which is also the order in which
    # urdfdom-based parsers such as Pinocchio visit them: the file order of the
    # revolute joints is then the same as Pinocchio's joint order.
    links += top[:3] + arm + top[3:] + [mirror_link(l) for l in arm]
    return links


# --------------------------------------------------------------------------
# URDF output.
# --------------------------------------------------------------------------


def fmt(x):
    if abs(x) < 1e-12:
        return "0"
    s = "%.15g" % x
    return "0" if s in ("-0", "0") else s


def fmt3(v):
    return " ".join(fmt(c) for c in v)


def local_frames(links):
    """Per link: (origin xyz, origin R) of its joint, relative to the parent frame."""
    by_name = {l.name: l for l in links}
    out = {}
    for l in links:
        if l.parent is None:
            continue
        p = by_name[l.parent]
        rt = transpose(p.rot)
        out[l.name] = (matvec(rt, sub(l.pos, p.pos)), matmul(rt, l.rot))
    return out


def prim_in_link(link, prim):
    """Centroid and orientation of a primitive in the link frame."""
    rt = transpose(link.rot)
    return matvec(rt, prim.center), matmul(rt, prim.rot)


def inertial_xml(link):
    prim = link.prim
    c, r = prim_in_link(link, prim)
    d = prim.principal()
    diag = [[d[0], 0, 0], [0, d[1], 0], [0, 0, d[2]]]
    mode = link.inertial_mode
    if mode == "rpy":
        frame = r
        tensor = diag
    elif mode == "full":
        frame = I3
        tensor = matmul(r, matmul(diag, transpose(r)))
    else:  # ("mixed", R1)
        frame = mode[1]
        rel = matmul(transpose(frame), r)
        tensor = matmul(rel, matmul(diag, transpose(rel)))
    t = tensor
    return (
        "    <inertial>\n"
        f"      <origin xyz=\"{fmt3(c)}\" rpy=\"{fmt3(rot_to_rpy(frame))}\"/>\n"
        f"      <mass value=\"{fmt(prim.mass)}\"/>\n"
        f"      <inertia ixx=\"{fmt(t[0][0])}\" ixy=\"{fmt(t[0][1])}\" ixz=\"{fmt(t[0][2])}\""
        f" iyy=\"{fmt(t[1][1])}\" iyz=\"{fmt(t[1][2])}\" izz=\"{fmt(t[2][2])}\"/>\n"
        "    </inertial>\n"
    )


def visual_xml(link):
    prim = link.visual
    c, r = prim_in_link(link, prim)
    if prim.shape == "box":
        geom = f"<box size=\"{fmt3(prim.dims)}\"/>"
    else:
        geom = f"<cylinder radius=\"{fmt(prim.dims[0])}\" length=\"{fmt(prim.dims[1])}\"/>"
    return (
        "    <visual>\n"
        f"      <origin xyz=\"{fmt3(c)}\" rpy=\"{fmt3(rot_to_rpy(r))}\"/>\n"
        f"      <geometry>{geom}</geometry>\n"
        f"      <material name=\"{link.color}\"/>\n"
        "    </visual>\n"
    )


def link_xml(link):
    body = ""
    if link.prim is not None:
        body += inertial_xml(link)
    if link.visual is not None:
        body += visual_xml(link)
    if not body:
        return f"  <link name=\"{link.name}\"/>\n"
    return f"  <link name=\"{link.name}\">\n{body}  </link>\n"


def joint_xml(link, origin):
    j = link.joint
    xyz, r = origin
    s = (f"  <joint name=\"{j['name']}\" type=\"{j['type']}\">\n"
         f"    <parent link=\"{link.parent}\"/>\n"
         f"    <child link=\"{link.name}\"/>\n"
         f"    <origin xyz=\"{fmt3(xyz)}\" rpy=\"{fmt3(rot_to_rpy(r))}\"/>\n")
    if j["type"] == "revolute":
        s += (f"    <axis xyz=\"{fmt3(j['axis'])}\"/>\n"
              f"    <limit lower=\"{fmt(j['lower'])}\" upper=\"{fmt(j['upper'])}\""
              f" effort=\"{fmt(j['effort'])}\" velocity=\"{fmt(j['velocity'])}\"/>\n")
    return s + "  </joint>\n"


def urdf_text(links):
    frames = local_frames(links)
    dof = sum(1 for l in links if l.joint is not None and l.joint["type"] == "revolute")
    mass = sum(l.prim.mass for l in links if l.prim is not None)
    out = [
        "<?xml version=\"1.0\"?>\n",
        f"<!-- standing pelvis height: {STANDING_PELVIS_HEIGHT:.2f} m -->\n",
        "<!-- Generated by generate_humanoid.py; do not edit by hand, edit the script. -->\n",
        f"<!-- {ROBOT_NAME}: {dof} revolute joints, total mass {mass:.2f} kg, x forward, y left,"
        " z up; zero pose = standing straight, arms down. Put the pelvis at the standing"
        " height above to have both soles on the floor z = 0. -->\n",
        f"<robot name=\"{ROBOT_NAME}\">\n",
    ]
    for name, rgba in COLORS.items():
        out.append(f"  <material name=\"{name}\"><color rgba=\"{fmt3(rgba[:3])} {fmt(rgba[3])}\"/>"
                   "</material>\n")
    for l in links:
        out.append("\n")
        out.append(link_xml(l))
        if l.joint is not None:
            out.append(joint_xml(l, frames[l.name]))
    out.append("</robot>\n")
    return "".join(out)


# --------------------------------------------------------------------------
# Self-check: parse the written URDF back (independently of the tables above)
# and check the zero-pose kinematics and the inertias.
# --------------------------------------------------------------------------


def parse_floats(s):
    return [float(x) for x in s.split()]


def check_urdf(text):
    root = ET.fromstring(text)
    assert root.tag == "robot" and root.get("name") == ROBOT_NAME
    links = {l.get("name"): l for l in root.findall("link")}
    joints = root.findall("joint")
    children = {}
    child_of = {}
    n_rev = 0
    for j in joints:
        p, c = j.find("parent").get("link"), j.find("child").get("link")
        assert p in links and c in links, j.get("name")
        assert c not in child_of, f"link {c} has two parents"
        child_of[c] = j
        children.setdefault(p, []).append(j)
        if j.get("type") == "revolute":
            n_rev += 1
            a = parse_floats(j.find("axis").get("xyz"))
            assert abs(math.sqrt(sum(x * x for x in a)) - 1.0) < 1e-9, j.get("name")
            lim = j.find("limit")
            assert float(lim.get("lower")) < float(lim.get("upper"))
            assert float(lim.get("effort")) > 0 and float(lim.get("velocity")) > 0
        else:
            assert j.get("type") == "fixed"
    roots = [n for n in links if n not in child_of]
    assert roots == ["pelvis"], roots
    assert n_rev == 28, n_rev

    # Zero-pose forward kinematics, pelvis at the identity.
    world = {"pelvis": ([0.0, 0.0, 0.0], I3)}
    stack = ["pelvis"]
    while stack:
        p = stack.pop()
        pp, pr = world[p]
        for j in children.get(p, []):
            o = j.find("origin")
            xyz, rpy = parse_floats(o.get("xyz")), parse_floats(o.get("rpy"))
            c = j.find("child").get("link")
            world[c] = (add(pp, matvec(pr, xyz)), matmul(pr, rpy_to_rot(rpy)))
            stack.append(c)
    assert len(world) == len(links)

    total_mass = 0.0
    com = [0.0, 0.0, 0.0]
    for name, l in links.items():
        inert = l.find("inertial")
        if inert is None:
            continue
        m = float(inert.find("mass").get("value"))
        assert m > 0, name
        t = inert.find("inertia")
        ixx, ixy, ixz, iyy, iyz, izz = (float(t.get(k)) for k in
                                        ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
        # Positive definite (Sylvester) ...
        d2 = ixx * iyy - ixy * ixy
        d3 = (ixx * (iyy * izz - iyz * iyz) - ixy * (ixy * izz - iyz * ixz)
              + ixz * (ixy * iyz - iyy * ixz))
        assert ixx > 0 and d2 > 0 and d3 > 0, name
        # ... and the triangle inequality on the principal moments, which is
        # equivalent to: tr(I)/2 * 1 - I (the second moment of the mass) is PSD.
        h = (ixx + iyy + izz) / 2.0
        s = [[h - ixx, -ixy, -ixz], [-ixy, h - iyy, -iyz], [-ixz, -iyz, h - izz]]
        assert s[0][0] >= -1e-12 and s[1][1] >= -1e-12 and s[2][2] >= -1e-12, name
        assert s[0][0] * s[1][1] - s[0][1] ** 2 >= -1e-12, name
        assert s[0][0] * s[2][2] - s[0][2] ** 2 >= -1e-12, name
        assert s[1][1] * s[2][2] - s[1][2] ** 2 >= -1e-12, name
        det = (s[0][0] * (s[1][1] * s[2][2] - s[1][2] ** 2)
               - s[0][1] * (s[0][1] * s[2][2] - s[1][2] * s[0][2])
               + s[0][2] * (s[0][1] * s[1][2] - s[1][1] * s[0][2]))
        assert det >= -1e-15, name
        o = inert.find("origin")
        wp, wr = world[name]
        c = add(wp, matvec(wr, parse_floats(o.get("xyz"))))
        total_mass += m
        com = add(com, [m * x for x in c])
    com = [x / total_mass for x in com]

    def pose(n):
        return world[n]

    ls, rs = pose("left_sole"), pose("right_sole")
    for p, r in (ls, rs):
        for i in range(3):
            for k in range(3):
                assert abs(r[i][k] - I3[i][k]) < 1e-9, "sole frame not world-aligned"
    assert abs(ls[0][2] - rs[0][2]) < 1e-9, "soles at different heights"
    assert abs(ls[0][0] - rs[0][0]) < 1e-9 and abs(ls[0][1] + rs[0][1]) < 1e-9, "soles asymmetric"
    lh, rh = pose("left_hand"), pose("right_hand")
    assert abs(lh[0][1] + rh[0][1]) < 1e-9 and abs(lh[0][2] - rh[0][2]) < 1e-9
    standing = -ls[0][2]
    assert abs(standing - STANDING_PELVIS_HEIGHT) < 1e-9, (standing, STANDING_PELVIS_HEIGHT)
    # Overall height: top of the head box.
    hp, hr = pose("head")
    top = None
    head = links["head"].find("visual")
    hz = parse_floats(head.find("origin").get("xyz"))[2] + parse_floats(
        head.find("geometry/box").get("size"))[2] / 2
    top = hp[2] + hz
    return dict(dof=n_rev, mass=total_mass, com=com, standing=standing,
                height=standing + top, left_sole=ls[0], right_sole=rs[0],
                left_hand=lh[0], right_hand=rh[0], n_links=len(links))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output",
                    default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                         "humanoid.urdf"))
    args = ap.parse_args(argv)
    text = urdf_text(build_links())
    info = check_urdf(text)
    with open(args.output, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"wrote {args.output}")
    print(f"  links {info['n_links']}, revolute joints {info['dof']}, "
          f"total mass {info['mass']:.3f} kg, height {info['height']:.3f} m")
    print(f"  standing pelvis height {info['standing']:.6f} m")
    print(f"  CoM at zero pose (pelvis frame) {fmt3([round(x, 5) for x in info['com']])}")
    print(f"  left_sole {fmt3(info['left_sole'])}, right_sole {fmt3(info['right_sole'])}")
    print(f"  left_hand {fmt3(info['left_hand'])}, right_hand {fmt3(info['right_hand'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
