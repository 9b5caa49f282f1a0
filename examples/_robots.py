"""Robot files of example-robot-data shared by the examples and the benchmarks
(the package ships its robots as files only, with no Python module to ask)."""

from __future__ import annotations

import importlib.metadata
import pathlib

#: The Unitree G1 (29 DoF) inside example-robot-data's files.
G1_URDF = "g1_description/urdf/g1_29dof_rev_1_0.urdf"


def g1_urdf() -> pathlib.Path:
    """example-robot-data's G1 URDF.

    Raises ``importlib.metadata.PackageNotFoundError`` without the package and
    ``FileNotFoundError`` when it lacks the file."""
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).replace("\\", "/").endswith(G1_URDF):
            return pathlib.Path(dist.locate_file(f)).resolve()
    raise FileNotFoundError("example-robot-data's g1_29dof_rev_1_0.urdf not found")
