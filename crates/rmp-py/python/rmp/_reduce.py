"""The result of :func:`rmp.reduce_log` (alias ``reduce_mcap``): typed
attributes, and ``result["com"]`` as before."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, fields
from typing import Any, Optional, Sequence, Union

import numpy as np

from ._rmp import reduce_log as _native_reduce_log  # type: ignore[import-not-found]


@dataclass(frozen=True, match_args=False)
class ReduceResult(Mapping[str, Any]):
    """The RMP at every joint-state sample of a log, one row per sample.

    Every attribute is also an item (``result["com"]``), and ``keys()`` lists
    them, so code written for the earlier dict keeps working.
    """

    log_time: np.ndarray
    """Log time of each source joint-state message (ns, uint64, ``(N,)``)."""
    stamp: np.ndarray
    """Sample time: the header stamp (ns, uint64, ``(N,)``)."""
    time: np.ndarray
    """Seconds since the first sample, ``(N,)``."""
    mass: np.ndarray
    """Total mass (kg), ``(N,)``."""
    com: np.ndarray
    """Center of mass, world (m), ``(N, 3)``."""
    cop: np.ndarray
    """Center of pressure on the ground plane, world (m), ``(N, 3)``."""
    measured_cop: np.ndarray
    """Center of pressure measured by the force plates (``grf=``), on the
    plane of ``cop`` (m), ``(N, 3)``; NaN without force plates, outside their
    time span, or where they carry under 20 N."""
    measured_force: np.ndarray
    """Total ground reaction force of the force plates, world axes (N),
    ``(N, 3)``; NaN without force plates or outside their time span."""
    inertia: np.ndarray
    """Centroidal rotational inertia, world axes (kg m^2), ``(N, 3, 3)``."""
    semi_axes: np.ndarray
    """Semi-axes of the equimomental ellipsoid (m), ``(N, 3)``: along the
    columns of ``rotation`` (the outputs' ``semi_axis_x``, ``_y``, ``_z``),
    continuous in time, not sorted by size."""
    orientation: np.ndarray
    """Principal axes as a quaternion ``(x, y, z, w)``, ``(N, 4)``, its sign
    continuous from sample to sample."""
    moment_gap: np.ndarray
    """Smallest relative gap between principal moments, ``(N,)``: near 0 the
    axes in that plane are free to turn."""
    leg_length: np.ndarray
    """Leg length CoP to CoM (m), ``(N,)``."""
    theta: np.ndarray
    """Leg elevation above the ground (rad), ``(N,)``."""
    phi: np.ndarray
    """Leg azimuth about world z from world x (rad), ``(N,)``; held at its
    previous value near upright (see ``tilt``)."""
    tilt: np.ndarray
    """The unit leg vector's components along the ground's x and y axes,
    ``(N, 2)``: smooth through upright, where ``phi`` is undefined."""
    coordinates: np.ndarray
    """The 11 RMP coordinates of Table 1, ``(N, 11)``, named by ``coordinate_names``."""
    angular_momentum: np.ndarray
    """Centroidal angular momentum ``k_G``, world axes (N m s), ``(N, 3)``."""
    angular_velocity: np.ndarray
    """``I_G^-1 k_G``: the angular velocity consistent with the momentum,
    world axes (rad/s), ``(N, 3)``."""
    flight: np.ndarray
    """``True`` where the ground does not push (bool, ``(N,)``): the CoP, the
    leg and the tilt are NaN there."""
    rotation: np.ndarray
    """Principal axes as the columns of a rotation, ``(N, 3, 3)``."""
    coordinate_names: list[str]
    """Names of the columns of ``coordinates``."""
    frame: str
    """The world frame of every vector."""
    info: dict[str, Any]
    """Provenance (tool, input, URDF source and SHA-256, robot, topics,
    frames), ``samples``, ``skipped`` (count by reason key, e.g.
    ``"pose_gap"``), ``flight_samples``, ``damage`` (``None`` unless the log was cut short),
    ``messages`` and ``elapsed_s``."""
    warnings: list[str]
    """Every warning of the run, once each."""

    def __getitem__(self, key: str) -> Any:
        if key not in _NAMES:
            raise KeyError(key)
        return getattr(self, key)

    def __iter__(self) -> Iterator[str]:
        return iter(_NAMES)

    def __len__(self) -> int:
        return len(_NAMES)


_NAMES = tuple(f.name for f in fields(ReduceResult))


def _topics(joints_topic: Union[None, str, Sequence[str]]) -> list[str]:
    if joints_topic is None:
        return []
    if isinstance(joints_topic, str):
        return [joints_topic]
    topics = list(joints_topic)
    if not all(isinstance(t, str) for t in topics):
        raise TypeError("joints_topic must be a topic name or a sequence of topic names")
    return topics


def reduce_log(path: Any, urdf: Any = None,
               joints_topic: Union[None, str, Sequence[str]] = None,
               base_topic: Optional[str] = None, base_frame: Optional[str] = None,
               world_frame: Optional[str] = None, fixed_base: bool = False,
               ground_height: float = 0.0, start: Optional[int] = None,
               end: Optional[int] = None, strict: bool = False, model: Any = None,
               grf: Any = None, speeds: Any = None,
               angles: Optional[str] = None) -> ReduceResult:
    return ReduceResult(**_native_reduce_log(
        path, urdf=urdf, joints_topics=_topics(joints_topic), base_topic=base_topic,
        base_frame=base_frame, world_frame=world_frame, fixed_base=fixed_base,
        ground_height=ground_height, start=start, end=end, strict=strict, model=model,
        grf=grf, speeds=speeds, angles=angles))


def reduce_to_file(path: Any, output: Any, urdf: Any = None,
                   joints_topic: Union[None, str, Sequence[str]] = None,
                   base_topic: Optional[str] = None, base_frame: Optional[str] = None,
                   world_frame: Optional[str] = None, fixed_base: bool = False,
                   ground_height: float = 0.0, start: Optional[int] = None,
                   end: Optional[int] = None, strict: bool = False,
                   log_column: Optional[str] = None, model: Any = None, grf: Any = None,
                   speeds: Any = None, angles: Optional[str] = None) -> dict[str, Any]:
    """Reduces a ROS 2 log as :func:`reduce_log` does, streaming the
    trajectory into ``output`` instead of memory (memory bounded whatever the
    log's length; the GIL released): ``.csv`` is CSV, ``.parquet`` Parquet,
    anything else MCAP, written to a temporary file and renamed when done.
    ``log_column`` (Parquet only): a first column ``log`` with this value on
    every row, so that many outputs read as one dataset.

    Returns ``{"info": ..., "warnings": [...]}`` as in :class:`ReduceResult`.
    Raises what :func:`reduce_log` raises; no partial file is left behind.
    """
    result = _native_reduce_log(
        path, urdf=urdf, joints_topics=_topics(joints_topic), base_topic=base_topic,
        base_frame=base_frame, world_frame=world_frame, fixed_base=fixed_base,
        ground_height=ground_height, start=start, end=end, strict=strict, output=output,
        log_column=log_column, model=model, grf=grf, speeds=speeds, angles=angles)
    return {"info": result["info"], "warnings": result["warnings"]}


reduce_log.__doc__ = _native_reduce_log.__doc__
reduce_mcap = reduce_log
