"""Small rigid-body helpers in numpy (ROS-free). Quaternions are (x, y, z, w) as in
geometry_msgs and REP-103; rotation matrices act on column vectors."""
import numpy as np
from numpy.typing import ArrayLike


def quat_normalize(q: ArrayLike) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q)
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError("quaternion %s has no direction (norm %g)" % (q.tolist(), n))
    return q / n


def quat_to_matrix(q: ArrayLike) -> np.ndarray:
    x, y, z, w = quat_normalize(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: ArrayLike) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    return quat_normalize(q)


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    x, y, z, w = q
    return np.array([-x, -y, -z, w])


def slerp(q0: ArrayLike, q1: ArrayLike, t: float) -> np.ndarray:
    """Spherical interpolation from q0 (t=0) to q1 (t=1), shortest arc."""
    q0 = quat_normalize(q0)
    q1 = quat_normalize(q1)
    d = float(np.dot(q0, q1))
    if d < 0.0:
        q1, d = -q1, -d
    if d > 0.9995:
        return quat_normalize(q0 + t * (q1 - q0))
    th = np.arccos(d)
    return (np.sin((1 - t) * th) * q0 + np.sin(t * th) * q1) / np.sin(th)


def quat_angle(q0: ArrayLike, q1: ArrayLike) -> float:
    """Rotation angle (rad) between two orientations."""
    d = abs(float(np.dot(quat_normalize(q0), quat_normalize(q1))))
    return 2.0 * np.arccos(min(1.0, d))


def look_at_matrix(eye: ArrayLike, target: ArrayLike,
                   up: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Rotation whose +x axis points from eye to target and whose +z is as close to `up` as
    possible."""
    eye = np.asarray(eye, float)
    fwd = np.asarray(target, float) - eye
    fwd /= np.linalg.norm(fwd)
    left = np.cross(np.asarray(up, float), fwd)
    left /= np.linalg.norm(left)
    upv = np.cross(fwd, left)
    return np.column_stack([fwd, left, upv])


def transform_points(points: ArrayLike, position: ArrayLike, quat: ArrayLike) -> np.ndarray:
    """World points of body-frame `points` (N,3) for a body at position/quat."""
    return np.asarray(points, float) @ quat_to_matrix(quat).T + np.asarray(position, float)


def inverse_transform_points(points: ArrayLike, position: ArrayLike,
                             quat: ArrayLike) -> np.ndarray:
    """Body-frame coordinates of world `points` (N,3)."""
    return (np.asarray(points, float) - np.asarray(position, float)) @ quat_to_matrix(quat)
