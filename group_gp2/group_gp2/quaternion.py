"""Planar yaw <-> orientation quaternion, with scipy (the assignment's formula).

scipy orders quaternions scalar-last ``[x, y, z, w]``, like ``geometry_msgs/Quaternion``; the
extrinsic ``"xyz"`` Euler angles are (roll, pitch, yaw), so element 2 is the heading.
"""

from __future__ import annotations

from scipy.spatial.transform import Rotation


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw of an orientation quaternion: ``Rotation.from_quat([x, y, z, w]).as_euler("xyz")[2]``.

    Args:
        x: Vector part x.
        y: Vector part y.
        z: Vector part z (``sin(yaw / 2)`` for a planar pose).
        w: Scalar part (``cos(yaw / 2)`` for a planar pose).

    Returns:
        Yaw in ``[-pi, pi]`` (rad).

    Raises:
        ValueError: For the all-zero quaternion, which scipy rejects.
    """
    return float(Rotation.from_quat([x, y, z, w]).as_euler("xyz")[2])


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """Planar orientation quaternion of a yaw.

    Args:
        yaw: Heading about the z axis (rad).

    Returns:
        ``(x, y, z, w)`` = ``(0, 0, sin(yaw / 2), cos(yaw / 2))``.
    """
    x, y, z, w = Rotation.from_euler("z", yaw).as_quat()
    return float(x), float(y), float(z), float(w)
