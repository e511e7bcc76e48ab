"""Time stamps, headers and poses (builtin_interfaces, std_msgs, geometry_msgs, rosgraph_msgs)."""
import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from .build import constructor

_time = constructor(Time)
_header = constructor(Header)
_point = constructor(Point)
_vector3 = constructor(Vector3)
_quaternion = constructor(Quaternion)
_pose = constructor(Pose)
_pose_stamped = constructor(PoseStamped)
_clock = constructor(Clock)


def stamp(t: float) -> Time:
    """builtin_interfaces/Time of a time in seconds (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return _time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame_id: str) -> Header:
    """std_msgs/Header stamped t (seconds) in frame_id."""
    return _header(stamp=stamp(t), frame_id=frame_id)


def point(p) -> Point:
    return _point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


def vector3(v) -> Vector3:
    return _vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def pose(position, orientation) -> Pose:
    """geometry_msgs/Pose of a position (x, y, z) and a quaternion (x, y, z, w)."""
    qx, qy, qz, qw = orientation
    return _pose(position=point(position),
                 orientation=_quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw)))


def pose_stamped(t: float, frame_id: str, position, orientation) -> PoseStamped:
    return _pose_stamped(header=header(t, frame_id), pose=pose(position, orientation))


def clock(t: float) -> Clock:
    """rosgraph_msgs/Clock at t seconds."""
    return _clock(clock=stamp(t))


def pose_arrays(msg: Pose):
    """(position (3,), quaternion xyzw (4,)) of a geometry_msgs/Pose, as numpy arrays."""
    p, q = msg.position, msg.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])
