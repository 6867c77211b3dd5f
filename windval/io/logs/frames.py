"""Frame conventions of flight logs: the one rotation path to windval's NED/FRD.

windval's internal convention (:mod:`windval.io.logs.streams`, ``state/build.py``) is a
north-east-down (NED) world frame, a forward-right-down (FRD) body frame and Z-Y-X Euler
angles (yaw about down, then pitch, then roll): roll right wing down, pitch nose up and
yaw clockwise from north positive. ROS (REP 103/105) logs use east-north-up (ENU) and
forward-left-up (FLU). Every conversion between them goes through :func:`to_ned_frd`
(and its inverse :func:`from_ned_frd`), built on :class:`scipy.spatial.transform.Rotation`.

An attitude quaternion ``q`` (Hamilton, scalar first: ``w, x, y, z``) in a world frame ``W``
and body frame ``B`` rotates body vectors into the world: ``v_W = R(q) v_B``. With ``C_W``
the rotation taking ``W`` coordinates to NED and ``C_B`` taking ``B`` coordinates to FRD,

``R_NED_FRD = C_W · R(q) · C_B⁻¹``,   ``v_NED = C_W v_W``,   ``v_FRD = C_B v_B``.

``C_ENU``: (x, y, z) -> (y, x, −z); ``C_FLU``: (x, y, z) -> (x, −y, −z). Both are proper
rotations (180° about a horizontal axis) and their own inverse.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = ["WORLD_FRAMES", "BODY_FRAMES", "NedFrd", "to_ned_frd", "from_ned_frd"]

#: World frames a log may use, and the rotation taking their coordinates to NED.
WORLD_FRAMES: dict[str, Rotation] = {
    "ned": Rotation.identity(),
    "enu": Rotation.from_matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
}
#: Body frames a log may use, and the rotation taking their coordinates to FRD.
BODY_FRAMES: dict[str, Rotation] = {
    "frd": Rotation.identity(),
    "flu": Rotation.from_matrix([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]),
}

#: Quaternions whose norm is further than this from 1 are normalised and counted.
NORM_TOLERANCE = 1e-3
#: Quaternions with a norm below this (or not finite) cannot be normalised: dropped.
MIN_NORM = 1e-6


@dataclass
class NedFrd:
    """Attitude and vectors in windval's convention (NED world, FRD body).

    Attributes
    ----------
    roll, pitch, yaw : numpy.ndarray or None
        Z-Y-X Euler angles [deg], yaw in [0, 360); None without an attitude.
    valid : numpy.ndarray of bool or None
        Rows whose attitude was usable (finite, normalisable quaternion); vectors that
        needed the attitude are NaN elsewhere.
    renormalised : int
        Quaternions with a norm further than :data:`NORM_TOLERANCE` from 1 (normalised).
    norm_range : tuple of float or None
        Smallest and largest norm of the valid quaternions.
    vectors : dict of str to numpy.ndarray
        Every vector given, as (N, 3) NED (world and body-to-world vectors) or FRD (body
        vectors) components.
    """

    roll: np.ndarray | None = None
    pitch: np.ndarray | None = None
    yaw: np.ndarray | None = None
    valid: np.ndarray | None = None
    renormalised: int = 0
    norm_range: tuple[float, float] | None = None
    vectors: dict[str, np.ndarray] = field(default_factory=dict)


def _frame(table: Mapping[str, Rotation], name: str, what: str) -> Rotation:
    try:
        return table[name.lower()]
    except (KeyError, AttributeError):
        raise ValueError(f"unknown {what} frame {name!r}; use one of: {', '.join(table)}") from None


def _vec(values: object, n: int | None, name: str) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3 or (n is not None and v.shape[0] != n):
        raise ValueError(f"vector {name!r} must have shape (N, 3) with N rows of the attitude")
    return v


def _attitude(
    quaternion: object, euler_deg: object, n: int | None
) -> tuple[Rotation | None, np.ndarray, int, tuple[float, float] | None, int]:
    """The attitude rotation of the valid rows, the valid mask, and quaternion statistics."""
    if quaternion is not None:
        q = np.asarray(quaternion, dtype=np.float64)
        if q.ndim != 2 or q.shape[1] != 4:
            raise ValueError("quaternion must have shape (N, 4), scalar first (w, x, y, z)")
        norm = np.linalg.norm(q, axis=1)
        valid = np.isfinite(norm) & (norm > MIN_NORM)
        if not valid.any():
            return None, valid, 0, None, q.shape[0]
        unit = q[valid] / norm[valid, None]
        off = int((np.abs(norm[valid] - 1.0) > NORM_TOLERANCE).sum())
        nr = (float(norm[valid].min()), float(norm[valid].max()))
        return Rotation.from_quat(unit[:, [1, 2, 3, 0]]), valid, off, nr, q.shape[0]
    e = np.asarray(euler_deg, dtype=np.float64)
    if e.ndim != 2 or e.shape[1] != 3:
        raise ValueError("euler_deg must have shape (N, 3): roll, pitch, yaw [deg]")
    valid = np.isfinite(e).all(axis=1)
    if not valid.any():
        return None, valid, 0, None, e.shape[0]
    return Rotation.from_euler("ZYX", e[valid][:, ::-1], degrees=True), valid, 0, None, e.shape[0]


def _rotate_rows(rot: Rotation, v: np.ndarray, valid: np.ndarray, inverse: bool = False):
    out = np.full(v.shape, np.nan)
    out[valid] = rot.apply(v[valid], inverse=inverse)
    return out


def to_ned_frd(
    world: str = "ned",
    body: str = "frd",
    *,
    quaternion: object = None,
    euler_deg: object = None,
    world_vectors: Mapping[str, object] | None = None,
    body_vectors: Mapping[str, object] | None = None,
    body_to_world: Mapping[str, object] | None = None,
) -> NedFrd:
    """Convert an attitude and vectors from a log's frames to NED world / FRD body.

    Parameters
    ----------
    world : {"ned", "enu"}
        The log's world frame.
    body : {"frd", "flu"}
        The log's body frame.
    quaternion : array_like (N, 4), optional
        Attitude as Hamilton quaternions, scalar first (``w, x, y, z``), rotating body
        vectors into the world. Non-unit quaternions are normalised (and counted);
        non-finite or zero ones make their row invalid.
    euler_deg : array_like (N, 3), optional
        Attitude as Z-Y-X Euler angles (roll, pitch, yaw) [deg] of ``body`` relative to
        ``world``, instead of ``quaternion``.
    world_vectors : mapping of str to array_like (N, 3), optional
        Vectors in the world frame (e.g. velocity): returned in NED.
    body_vectors : mapping of str to array_like (N, 3), optional
        Vectors in the body frame (e.g. body rates): returned in FRD.
    body_to_world : mapping of str to array_like (N, 3), optional
        Vectors in the body frame to be rotated into the world by the attitude (e.g. a
        body-frame velocity): returned in NED, NaN where the attitude is invalid.

    Returns
    -------
    NedFrd

    Raises
    ------
    ValueError
        For an unknown frame name, arrays of the wrong shape, both or neither attitude
        given with ``body_to_world`` vectors.

    Examples
    --------
    A 30° yaw in ENU/FLU (nose 30° north of east) is a heading of 60° in NED/FRD:

    >>> import numpy as np
    >>> c, s = np.cos(np.radians(15)), np.sin(np.radians(15))
    >>> out = to_ned_frd("enu", "flu", quaternion=[[c, 0, 0, s]])
    >>> round(float(out.yaw[0]), 9), round(float(out.roll[0]), 9) + 0.0
    (60.0, 0.0)
    """
    c_w = _frame(WORLD_FRAMES, world, "world")
    c_b = _frame(BODY_FRAMES, body, "body")
    if quaternion is not None and euler_deg is not None:
        raise ValueError("give the attitude as a quaternion or as Euler angles, not both")
    out = NedFrd()
    rot, valid, n = None, None, None
    if quaternion is not None or euler_deg is not None:
        rot_wb, valid, out.renormalised, out.norm_range, n = _attitude(quaternion, euler_deg, None)
        out.valid = valid
        rot = None if rot_wb is None else c_w * rot_wb * c_b.inv()
        angles = np.full((n, 3), np.nan)
        if rot is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # gimbal lock: yaw still defined
                angles[valid] = rot.as_euler("ZYX", degrees=True)
        out.yaw = np.mod(angles[:, 0], 360.0)
        out.pitch = angles[:, 1]
        out.roll = angles[:, 2]
    for name, values in (world_vectors or {}).items():
        out.vectors[name] = c_w.apply(_vec(values, n, name))
    for name, values in (body_vectors or {}).items():
        out.vectors[name] = c_b.apply(_vec(values, n, name))
    for name, values in (body_to_world or {}).items():
        if valid is None:
            raise ValueError(f"vector {name!r} is in the body frame: an attitude is needed")
        v = _vec(values, n, name)
        out.vectors[name] = (
            np.full(v.shape, np.nan) if rot is None else _rotate_rows(rot, c_b.apply(v), valid)
        )
    return out


def from_ned_frd(
    world: str,
    body: str,
    roll: object,
    pitch: object,
    yaw: object,
    *,
    world_vectors: Mapping[str, object] | None = None,
    body_vectors: Mapping[str, object] | None = None,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The inverse of :func:`to_ned_frd`: NED/FRD attitude and vectors in a log's frames.

    Parameters
    ----------
    world, body : str
        Target frames (as in :func:`to_ned_frd`).
    roll, pitch, yaw : array_like
        Z-Y-X Euler angles in NED/FRD [deg].
    world_vectors : mapping of str to array_like (N, 3), optional
        NED vectors, returned in ``world``.
    body_vectors : mapping of str to array_like (N, 3), optional
        FRD vectors, returned in ``body``.

    Returns
    -------
    quaternion : numpy.ndarray (N, 4)
        Scalar first (``w, x, y, z``), with ``w >= 0``.
    vectors : dict of str to numpy.ndarray
    """
    c_w = _frame(WORLD_FRAMES, world, "world")
    c_b = _frame(BODY_FRAMES, body, "body")
    e = np.column_stack(
        [np.atleast_1d(np.asarray(a, dtype=np.float64)) for a in (yaw, pitch, roll)]
    )
    rot = c_w.inv() * Rotation.from_euler("ZYX", e, degrees=True) * c_b
    q = rot.as_quat()[:, [3, 0, 1, 2]]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    vectors = {k: c_w.inv().apply(_vec(v, None, k)) for k, v in (world_vectors or {}).items()}
    vectors.update({k: c_b.inv().apply(_vec(v, None, k)) for k, v in (body_vectors or {}).items()})
    return q, vectors
