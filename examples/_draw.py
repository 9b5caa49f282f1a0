"""Drawing helpers shared by the examples (matplotlib is optional).

The skeleton is read from the URDF's joints (parent link -> child link); the
RMP overlays are the equimomental ellipsoid at the CoM, the CoM and the CoP
with the CoP-to-CoM leg, as in Figs. 1, 4, 6 and 7 of the chapter.
"""

from __future__ import annotations

import pathlib
import xml.etree.ElementTree as ET

import numpy as np

HUMANOID_URDF = pathlib.Path(__file__).resolve().parent.parent / "crates/rmp-core/models/humanoid.urdf"


def have_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("matplotlib is not installed: skipping the picture (pip install matplotlib)")
        return False
    return True


def segments(model, q, base, urdf=HUMANOID_URDF):
    """Pairs of world points (parent link origin, child link origin), one per URDF joint."""
    root = ET.parse(urdf).getroot()
    out = []
    for joint in root.iter("joint"):
        parent = joint.find("parent").get("link")
        child = joint.find("child").get("link")
        a = model.frame_pose(parent, q, base)[:3, 3]
        b = model.frame_pose(child, q, base)[:3, 3]
        out.append((a, b))
    return out


def ellipsoid_surface(center, semi_axes, rotation, n=24):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2))
    unit = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    points = (unit * semi_axes) @ rotation.T + center
    return points[..., 0], points[..., 1], points[..., 2]


def draw_pose_3d(ax, model, q, base, title=""):
    """The skeleton and its equimomental ellipsoid on a 3D axis."""
    for a, b in segments(model, q, base):
        ax.plot(*zip(a, b), color="0.2", lw=2)
    com = model.com(q, base)
    semi_axes, rotation = model.equimomental_ellipsoid(q, base)
    ax.plot_surface(*ellipsoid_surface(com, semi_axes, rotation), color="tab:green", alpha=0.25, linewidth=0)
    ax.scatter(*com, color="tab:red", s=20)
    r = 0.8
    ax.set(xlim=(com[0] - r, com[0] + r), ylim=(com[1] - r, com[1] + r), zlim=(com[2] - r, com[2] + r), title=title)
    ax.set_box_aspect((1, 1, 1))


def draw_side_view(ax, model, q, base, title=""):
    """Fig. 7 style, seen from the side (x forward, z up): skeleton, CoP-to-CoM
    leg, and a circle whose radius is the centroidal radius of gyration about y."""
    for a, b in segments(model, q, base):
        ax.plot([a[0], b[0]], [a[2], b[2]], color="0.2", lw=2)
    com = model.com(q, base)
    ig = model.crb_inertia(q, base, frame="centroidal")
    radius = np.sqrt(ig[1, 1] / model.total_mass)
    ax.plot([com[0], com[0]], [0.0, com[2]], color="tab:blue", lw=1.5)
    ax.add_patch(__import__("matplotlib.patches", fromlist=["Circle"]).Circle((com[0], com[2]), radius, fill=False, color="tab:green"))
    ax.plot(com[0], com[2], "o", color="tab:red")
    ax.axhline(0.0, color="0.6", lw=1)
    ax.set(xlim=(-0.6, 0.6), ylim=(-0.05, 1.4), aspect="equal", title=title)
