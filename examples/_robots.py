"""Robot files of example-robot-data shared by the examples and the benchmarks
(the package ships its robots as files only, with no Python module to ask)."""

from __future__ import annotations

import importlib.metadata
import math
import pathlib
import xml.etree.ElementTree as ET

import numpy as np

#: The Unitree G1 (29 DoF) inside example-robot-data's files.
G1_URDF = "g1_description/urdf/g1_29dof_rev_1_0.urdf"
#: PAL's Talos without hands' fingers, its feet collision boxes.
TALOS_URDF = "talos_data/robots/talos_reduced_box.urdf"
#: Aldebaran's Romeo without fingers, its feet collision meshes (Collada).
ROMEO_URDF = "romeo_description/urdf/romeo_small.urdf"


def erd_file(suffix: str) -> pathlib.Path:
    """The file of example-robot-data whose path ends with ``suffix``.

    Raises ``importlib.metadata.PackageNotFoundError`` without the package and
    ``FileNotFoundError`` when it lacks the file."""
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).replace("\\", "/").endswith(suffix):
            return pathlib.Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError(f"example-robot-data's {pathlib.PurePosixPath(suffix).name} not found")


def g1_urdf() -> pathlib.Path:
    """example-robot-data's G1 URDF (errors: :func:`erd_file`)."""
    return erd_file(G1_URDF)


def talos_urdf() -> pathlib.Path:
    """example-robot-data's Talos URDF with box feet (errors: :func:`erd_file`)."""
    return erd_file(TALOS_URDF)


def romeo_urdf() -> pathlib.Path:
    """example-robot-data's Romeo URDF with mesh feet (errors: :func:`erd_file`)."""
    return erd_file(ROMEO_URDF)


def mesh_file(uri: str, urdf: pathlib.Path | None) -> pathlib.Path:
    """A URDF mesh's file: ``package://PKG/rest`` under the URDF's nearest ancestor directory named PKG
    (example-robot-data's layout), a relative name against the URDF's directory, ``file://`` as is."""
    if uri.startswith("file://"):
        return pathlib.Path(uri[len("file://"):])
    if urdf is None:
        raise ValueError(f"mesh {uri!r}: the URDF's path is needed to find it")
    urdf = pathlib.Path(urdf).resolve()
    if uri.startswith("package://"):
        pkg, _, rest = uri[len("package://"):].partition("/")
        for d in urdf.parents:
            if d.name == pkg:
                return d / rest
        raise FileNotFoundError(f"mesh {uri!r}: no directory {pkg!r} above {urdf}")
    return urdf.parent / uri


def mesh_vertices(path: pathlib.Path, scale: np.ndarray) -> np.ndarray:
    """The mesh's vertices (n x 3, m) in its own frame, scaled; read by coal (assimp: STL, OBJ, Collada)."""
    import coal  # Pinocchio's collision library, only for mesh feet

    if not path.is_file():
        raise FileNotFoundError(f"mesh {path} not found")
    return np.asarray(coal.MeshLoader().load(str(path), np.asarray(scale, dtype=float)).vertices())


def rpy_matrix(rpy: list[float]) -> np.ndarray:
    """URDF's fixed-axis roll, pitch, yaw as a rotation matrix, Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], [-sp, cp * sr, cp * cr]])


def collision_points(collision: ET.Element, urdf: pathlib.Path | None) -> np.ndarray | None:
    """Points (n x 3, m, link frame) with the bounding box of a URDF ``<collision>``'s geometry: a box's,
    cylinder's or sphere's box corners, a mesh's vertices (found from the URDF's path ``urdf``); None for
    other geometry."""
    g, o = collision.find("geometry")[0], collision.find("origin")
    if g.tag == "mesh":
        scale = [float(v) for v in g.get("scale", "1 1 1").split()]
        pts = mesh_vertices(mesh_file(g.get("filename"), urdf), np.array(scale))
    else:
        half = {"box": lambda: [float(v) / 2 for v in g.get("size").split()],
                "cylinder": lambda: [float(g.get("radius"))] * 2 + [float(g.get("length")) / 2],
                "sphere": lambda: [float(g.get("radius"))] * 3}.get(g.tag)
        if half is None:
            return None
        pts = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half()
    xyz, rpy = (o.get("xyz", "0 0 0"), o.get("rpy", "0 0 0")) if o is not None else ("0 0 0", "0 0 0")
    return pts @ rpy_matrix([float(v) for v in rpy.split()]).T + [float(v) for v in xyz.split()]
