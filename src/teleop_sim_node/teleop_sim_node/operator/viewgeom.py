"""Viewing geometry of the operator: directions in the viewer frame and how
badly a position is judged from a 2-D screen.

Frames as in docs/CONVENTIONS.md: the viewer looks along its +x, +y left, +z up.

Perceived positions (`perceived_offset`): the operator estimates where an
object is from its image. A visual direction error of sigma (rad) displaces the
estimate by about sigma * r across the line of sight, but along the line of
sight on the table plane the image is foreshortened: a depth step dx at
horizontal range r seen from height h changes the elevation angle by
dx * h / r^2, so the same image error is a depth error of sigma * r^2 / h. This
is why the rear position is the worst judged (paper §3.4: "3D depth on a 2D
plane is badly estimated").
"""
import numpy as np

from gaze_intent_core.geometry import quat_to_matrix


def to_viewer(point, viewer_position, viewer_quat):
    """Viewer-frame coordinates of a world point."""
    return quat_to_matrix(viewer_quat).T @ (np.asarray(point,
                                                       float) - np.asarray(viewer_position, float))


def direction_to(point, viewer_position, viewer_quat):
    """Unit gaze direction (viewer frame) toward a world point."""
    v = to_viewer(point, viewer_position, viewer_quat)
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])


def angle_deg(u, v):
    c = float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v) + 1e-12))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def rotate_towards(u, v, frac):
    """Unit vector a fraction `frac` of the way from u to v along the great circle (frac may be
    < 0 or > 1)."""
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    c = float(np.clip(np.dot(u, v), -1.0, 1.0))
    th = np.arccos(c)
    if th < 1e-9:
        return u.copy()
    w = v - c * u
    w /= np.linalg.norm(w)
    a = frac * th
    return np.cos(a) * u + np.sin(a) * w


def perturb_direction(u, sigma_rad, rng):
    """Return u rotated by an isotropic 2-D normal error of sd sigma_rad."""
    u = u / np.linalg.norm(u)
    a = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(a, u)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    d = rng.normal(0.0, sigma_rad, 2)
    w = u + d[0] * e1 + d[1] * e2
    return w / np.linalg.norm(w)


def ray_table_point(viewer_position, viewer_quat, z=0.0, fallback_range=1.5):
    """Where the viewer's optical axis meets the table plane (the screen centre: the fixation
    cross)."""
    p = np.asarray(viewer_position, float)
    fwd = quat_to_matrix(viewer_quat)[:, 0]
    if fwd[2] < -1e-3:
        s = (z - p[2]) / fwd[2]
        if 0 < s < 20:
            return p + s * fwd
    return p + fallback_range * fwd


def eccentricity_deg(point, viewer_position, viewer_quat):
    """Angle between the screen centre (optical axis) and a point."""
    return angle_deg(direction_to(point, viewer_position, viewer_quat), np.array([1.0, 0.0, 0.0]))


def view_axes(point, viewer_position):
    """Return (depth, lateral) horizontal unit vectors at a point: along and across the
    horizontal line of sight."""
    d = np.asarray(point, float) - np.asarray(viewer_position, float)
    d[2] = 0.0
    n = np.linalg.norm(d)
    depth = d / n if n > 1e-9 else np.array([1.0, 0.0, 0.0])
    lateral = np.array([-depth[1], depth[0], 0.0])
    return depth, lateral


def perceived_offset(point, viewer_position, sigma_rad, depth_gain, depth_bias_frac, rng):
    """A random error (world vector) of the judged position of `point` (module docstring)."""
    p = np.asarray(point, float)
    v = np.asarray(viewer_position, float)
    depth, lateral = view_axes(p, v)
    r = float(np.linalg.norm((p - v)[:2]))
    h = max(0.1, float(v[2] - p[2]))
    dist = float(np.linalg.norm(p - v))
    sd_depth = depth_gain * sigma_rad * r * r / h
    sd_lat = sigma_rad * dist
    e = depth * (rng.normal(0.0, sd_depth) + depth_bias_frac * r)
    e = e + lateral * rng.normal(0.0, sd_lat)
    # The height of an object standing on the table is well judged (its base is on a known plane).
    e = e + np.array([0.0, 0.0, rng.normal(0.0, 0.3 * sd_lat)])
    return e


def occluders(target, others, viewer_position):
    """Objects in `others` nearer to the viewer than `target` that overlap it on the screen."""
    v = np.asarray(viewer_position, float)
    tp = np.asarray(target.position, float)
    dt = np.linalg.norm(tp - v)
    out = []
    for o in others:
        if o.name == target.name or not o.visible:
            continue
        op = np.asarray(o.position, float)
        do = np.linalg.norm(op - v)
        if do >= dt:
            continue
        sep = np.radians(angle_deg(tp - v, op - v))
        size = np.arctan2(max(target.radius, target.half_height),
                          dt) + np.arctan2(max(o.radius, o.half_height), do)
        if sep < size:
            out.append(o)
    return out
