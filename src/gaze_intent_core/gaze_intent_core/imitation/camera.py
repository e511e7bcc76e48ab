"""The operator's view camera and its image codec (ROS-free, shared by the world's renderer
teleop_sim_node.world.view and the learners here).

The viewer camera is the one the AoI analysis, the operator model (operator/viewgeom)
and the operator video (live/video.Camera) use: at the scene's viewer position, looking
along its +x, +y left, +z up, horizontal field of view viewer_hfov, square pixels. So a
gaze direction in the viewer frame (GazeSample.direction) maps into the image by
`ViewCamera.project_direction`, and a world point by `project_point`.

Pixel coordinates are continuous, u to the right and v down, pixel (i, j) covering
[i, i + 1) x [j, j + 1): the image centre is (width / 2, height / 2). CameraInfo
follows the ROS convention (pixel centres at integers), so its principal point is
(width / 2 - 0.5, height / 2 - 0.5) in the optical frame (z forward, x right, y
down: x_opt = -y_viewer, y_opt = -z_viewer, z_opt = x_viewer).
"""
import math
from dataclasses import dataclass
from typing import Any, Tuple

import cv2
import numpy as np
from numpy.typing import ArrayLike

from gaze_intent_core.geometry import quat_to_matrix


@dataclass(frozen=True)
class ViewCamera:
    """Pinhole model of the viewer camera at one image size."""

    width: int
    height: int
    f: float                         # focal length [px], the same for u and v
    position: tuple                  # viewer position (world)
    rotation: np.ndarray             # (3, 3) viewer -> world

    @classmethod
    def from_viewer(cls, position: ArrayLike, orientation: ArrayLike, hfov: float, width: int,
                    height: int) -> "ViewCamera":
        """The camera of a viewer (position, quaternion xyzw, horizontal fov [rad]) at
        width x height px."""
        if int(width) < 8 or int(height) < 8:
            raise ValueError("view image size must be at least 8 x 8 px, got %r x %r"
                             % (width, height))
        f = 0.5 * int(width) / math.tan(0.5 * float(hfov))
        return cls(int(width), int(height), f, tuple(float(v) for v in position),
                   quat_to_matrix(orientation))

    @classmethod
    def from_scene(cls, scene: Any, width: int, height: int) -> "ViewCamera":
        """The camera of a world scene's viewer (teleop_sim_node.world.scene.Scene)."""
        return cls.from_viewer(scene.viewer_position, scene.viewer_orientation, scene.viewer_hfov,
                               width, height)

    @classmethod
    def from_camera_info(cls, info: Any) -> "ViewCamera":
        """The image geometry of a sensor_msgs/CameraInfo as view_info_msg writes it (no pose: the
        viewer frame is the image's; project_point is then meaningless)."""
        width, height, f = int(info.width), int(info.height), float(info.k[0])
        if width < 8 or height < 8 or not f > 0 or abs(float(info.k[4]) - f) > 1e-9 * f:
            raise ValueError("CameraInfo %dx%d with fx %r fy %r is not a view camera"
                             % (width, height, info.k[0], info.k[4]))
        return cls(width, height, f, (0.0, 0.0, 0.0), np.eye(3))

    @property
    def vfov(self) -> float:
        """Vertical field of view [rad] of the image."""
        return 2.0 * math.atan(0.5 * self.height / self.f)

    def project_direction(self, d: ArrayLike) -> np.ndarray:
        """Pixels (..., 2) (u right, v down) of viewer-frame directions (..., 3) with x > 0;
        NaN where a direction does not point forward."""
        d = np.asarray(d, float)
        x = d[..., 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = 0.5 * self.width - self.f * d[..., 1] / x
            v = 0.5 * self.height - self.f * d[..., 2] / x
        uv = np.stack([u, v], axis=-1)
        uv[x <= 1e-9] = np.nan
        return uv

    def project_point(self, p: ArrayLike) -> np.ndarray:
        """Pixels (..., 2) of world points (..., 3)."""
        v = (np.asarray(p, float) - np.asarray(self.position)) @ self.rotation
        return self.project_direction(v)

    def direction_of_pixel(self, uv: ArrayLike) -> np.ndarray:
        """Unit viewer-frame directions (..., 3) through pixels (..., 2): the inverse of
        project_direction."""
        uv = np.asarray(uv, float)
        d = np.stack([np.full(uv.shape[:-1], self.f), 0.5 * self.width - uv[..., 0],
                      0.5 * self.height - uv[..., 1]], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def intrinsics(self) -> Tuple[tuple, tuple]:
        """The CameraInfo's K (row-major 3x3) and P (3x4), the ROS pixel-centre convention."""
        cx, cy = 0.5 * self.width - 0.5, 0.5 * self.height - 0.5
        k = (self.f, 0.0, cx, 0.0, self.f, cy, 0.0, 0.0, 1.0)
        p = (self.f, 0.0, cx, 0.0, 0.0, self.f, cy, 0.0, 0.0, 0.0, 1.0, 0.0)
        return k, p


def encode_jpeg(rgb: np.ndarray, quality: int = 90) -> bytes:
    """JPEG bytes of an RGB uint8 image (OpenCV writes BGR)."""
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[:, :, ::-1]),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("OpenCV could not JPEG-encode an image of shape %s" % (rgb.shape,))
    return buf.tobytes()


def decode_jpeg(data: bytes) -> np.ndarray:
    """RGB uint8 (height, width, 3) of JPEG bytes; ValueError if they are not an image."""
    img = cv2.imdecode(np.frombuffer(bytes(data), np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError("not a decodable JPEG/PNG image (%d bytes)" % len(data))
    return np.ascontiguousarray(img[:, :, ::-1])
