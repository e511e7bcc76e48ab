"""Operator and controller messages: OperatorEye, OperatorHand (the synthetic operator's
eye and hand), its head's PoseStamped, the VR controller's PoseStamped and Joy (axes[0]
trigger travel, buttons[0] trigger pressed, docs/CONVENTIONS.md)."""
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import OperatorEye, OperatorHand

from .build import constructor
from .std import header, point, pose, pose_stamped, vector3

VIEWER_FRAME = "viewer"
WORLD_FRAME = "world"

_eye = constructor(OperatorEye)
_hand = constructor(OperatorHand)
_joy = constructor(Joy)


def eye_to_msg(eye, t: float, frame_id: str = VIEWER_FRAME) -> OperatorEye:
    """Build the OperatorEye of the model's eye state (direction, point of regard, ...)."""
    return _eye(header=header(t, frame_id), direction=vector3(eye.direction),
                point_of_regard=point(eye.point_of_regard), movement=int(eye.movement),
                eyes_open=bool(eye.eyes_open), fixated=eye.fixated)


def hand_to_msg(hand, t: float) -> OperatorHand:
    """Build the OperatorHand of the operator model's hand state (pose, trigger)."""
    return _hand(header=header(t, WORLD_FRAME), pose=pose(hand.position, hand.quat),
                 trigger=float(hand.trigger), trigger_pressed=bool(hand.trigger_pressed))


def head_to_msg(head, frame_id: str = VIEWER_FRAME) -> PoseStamped:
    """Build the PoseStamped of an operator.head.HeadState: orientation only, at the viewer."""
    return pose_stamped(head.t, frame_id, (0.0, 0.0, 0.0), head.quat)


def controller_pose_msg(s, frame_id: str = WORLD_FRAME) -> PoseStamped:
    """Build the PoseStamped of a controller sample (t, position, quat), stamped with its time."""
    return pose_stamped(s.t, frame_id, s.position, s.quat)


def controller_joy_msg(s, frame_id: str = "controller") -> Joy:
    """Joy of a controller sample: axes [trigger travel], buttons [pressed]."""
    return _joy(header=header(s.t, frame_id), axes=[float(s.trigger)],
                buttons=[1 if s.pressed else 0])
