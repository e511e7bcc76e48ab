"""A paper-like scene for tests and the benchmark (§3.2; docs/CONVENTIONS.md frames).

Cylinders 20 cm high, 5 cm radius, 30 cm apart on the left (y > 0), place disks
on the right (y < 0), index 0 at the rear (largest x); a floating gripper; the
table top is z = 0. The viewer sits in front of the table (-x) and above it,
looking at the table centre. This is not the world's scene file, only a stand-in
with the same proportions so the AoI core can be tested without the world.
"""
from typing import Optional, Sequence

import numpy as np

from ..geometry import look_at_matrix, matrix_to_quat
from .scene import (KIND_EFFECTOR, KIND_PICKABLE, KIND_PLACE_TARGET, KIND_STATIC, SHAPE_BOX,
                    SHAPE_CYLINDER, SHAPE_DISK, ObjectDesc, SceneDesc)

VIEWER_POSITION = (-1.1, 0.0, 0.7)
IDENTITY = (0.0, 0.0, 0.0, 1.0)


def viewer_quat(position: Sequence[float] = VIEWER_POSITION,
                target: Sequence[float] = (0.0, 0.0, 0.1)) -> tuple:
    return tuple(matrix_to_quat(look_at_matrix(position, target)))


def lined_up_scene(n: int = 3, m: int = 3, spacing: float = 0.3,
                   place_visible: Sequence[bool] = (True,),
                   gripper: Optional[Sequence[float]] = (0.0, 0.0, 0.35),
                   table: bool = True) -> SceneDesc:
    """`n` cylinders, m disks (place_visible cycles over them), a gripper box, a table."""
    objs = []

    def xs(k):
        return spacing * ((k - 1) / 2.0 - np.arange(k))   # rear (largest x) first

    for i, x in enumerate(xs(n)):
        objs.append(ObjectDesc("cylinder_%d" % i, KIND_PICKABLE, i, SHAPE_CYLINDER,
                               (0.05, 0.05, 0.2),
                               (float(x), 0.3, 0.1), IDENTITY))
    for j, x in enumerate(xs(m)):
        vis = bool(place_visible[j % len(place_visible)])
        objs.append(ObjectDesc("place_%d" % j, KIND_PLACE_TARGET, j, SHAPE_DISK,
                               (0.07, 0.07, 0.005),
                               (float(x), -0.3, 0.0025), IDENTITY, visible=vis))
    if gripper is not None:
        objs.append(ObjectDesc("gripper", KIND_EFFECTOR, 0, SHAPE_BOX, (0.04, 0.12, 0.16),
                               tuple(gripper), IDENTITY))
    if table:
        objs.append(ObjectDesc("table", KIND_STATIC, 0, SHAPE_BOX, (1.2, 1.6, 0.05),
                               (0.0, 0.0, -0.025), IDENTITY))
    return SceneDesc(VIEWER_POSITION, viewer_quat(), objs)


def direction_to(scene: SceneDesc, point: Sequence[float]) -> np.ndarray:
    """Unit viewer-frame direction from the viewer to a world point."""
    from ..geometry import quat_to_matrix
    d = (np.asarray(point, float) - scene.viewer_position) @ quat_to_matrix(scene.viewer_quat)
    return d / np.linalg.norm(d)
