"""Arbitration messages: GripperCommand, ArbitrationState, and the arbitration's inputs
(the controller's Joy trigger, IntentEstimate, the SceneState as the arbitration core sees it)."""
import numpy as np

from gaze_intent_msgs.msg import (ArbitrationState, GripperCommand, IntentEstimate, SceneObject,
                                  SceneState)

from gaze_intent_core.arbitration.core import Cylinder, Disk, EstimateInfo, SceneInfo
from gaze_intent_core.intent.estimator import INPUT_STATUS_NAMES
from gaze_intent_core.timing import stamp_to_sec
from .build import constructor
from .std import pose, pose_arrays

# autopilot and learned have no MODE_ constant in the message: adding one would change
# ArbitrationState's definition in every recorded bag (mode_name says "autopilot", the reason
# whether the robot or the user is in control)
MODE_AUTOPILOT = 3
MODE_LEARNED = 4          # the same for learned (arbitration.learned)
MODE_IDS = {"off": ArbitrationState.MODE_OFF, "blend": ArbitrationState.MODE_BLEND,
            "expected": ArbitrationState.MODE_EXPECTED, "autopilot": MODE_AUTOPILOT,
            "learned": MODE_LEARNED}


_command = constructor(GripperCommand)
_state = constructor(ArbitrationState)


def command_to_msg(result, header):
    """Build the GripperCommand of a core.ArbitrationResult; `header` is taken as it is (the
    controller sample's)."""
    return _command(header=header, pose=pose(result.position, result.orientation),
                    grasp=result.grasp)


def state_to_msg(result, header):
    """Build the ArbitrationState of a core.ArbitrationResult (what was blended, how and why)."""
    return _state(header=header, mode=MODE_IDS[result.mode], mode_name=result.mode,
                  alpha=float(result.alpha), assisted_goal=result.assisted_goal,
                  assisted_goal_index=int(result.assisted_goal_index),
                  assist_pose=pose(result.assist_position, result.assist_orientation),
                  user_pose=pose(result.user.position, result.user.orientation),
                  command_pose=pose(result.position, result.orientation),
                  estimate_stale=bool(result.estimate_stale), clamped=bool(result.clamped),
                  reason=result.reason)


def joy_pressed(msg):
    """The trigger (grasp) state of a controller Joy message; None if malformed."""
    if len(msg.buttons) < 1:
        return None
    return bool(msg.buttons[0])


def estimate_from_msg(msg):
    """Convert an IntentEstimate to a core.EstimateInfo, as it is (the core judges it:
    core.check_estimate)."""
    status = int(msg.input_status)
    error = "" if status == IntentEstimate.INPUT_OK else "input_status %d, %s" % (
        status, INPUT_STATUS_NAMES.get(status, "unknown"))
    return EstimateInfo(t=stamp_to_sec(msg.header.stamp), intent_names=list(msg.intent_names),
                        probabilities=np.asarray(msg.probabilities, float), winner=int(msg.winner),
                        input_error=error)


def scene_object_info(o):
    """A SceneObject as the arbitration sees it: core.Cylinder, core.Disk, or None (others)."""
    if o.kind == SceneObject.KIND_PICKABLE:
        pos, q = pose_arrays(o.pose)
        return Cylinder(int(o.index), pos, q, float(o.dimensions[0]), 0.5 * float(o.dimensions[2]))
    if o.kind == SceneObject.KIND_PLACE_TARGET:
        pos, _ = pose_arrays(o.pose)
        return Disk(int(o.index), pos, 0.5 * float(o.dimensions[2]))
    return None


def scene_from_msg(msg, object_info=scene_object_info):
    """Convert a SceneState to a core.SceneInfo (cylinders, place disks, the viewer, whether a
    task is shown).
    `object_info`: scene_object_info or one that returns the same (the generator's, which
    converts only the objects that changed)."""
    cyl, disks = [], []
    for o in msg.objects:
        info = object_info(o)
        if type(info) is Cylinder:
            cyl.append(info)
        elif type(info) is Disk:
            disks.append(info)
    viewer, _ = pose_arrays(msg.viewer_pose)
    return SceneInfo(task_shown=msg.display == SceneState.DISPLAY_CUE, viewer_position=viewer,
                     cylinders=cyl, disks=disks)
