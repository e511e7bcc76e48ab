"""Gaze messages: GazeSample and AoiLikelihoods from the device model and the AoI analysis,
OperatorEye to the device model's input."""
import array

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3
from std_msgs.msg import Header

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye

from gaze_intent_core.aoi.analysis import DEFAULT_SIGMA_DEG
from gaze_intent_core.device import tracker as device
from gaze_intent_nodes.common import fast_header, fields_settable, new_msg, sec_to_stamp

# GazeSample and AoiLikelihoods number INVALID_INPUT differently (4 vs 5)
AOI_STATUS = {device.STATUS_VALID: AoiLikelihoods.STATUS_VALID, device.STATUS_BLINK: AoiLikelihoods.STATUS_BLINK,
              device.STATUS_LOW_CONFIDENCE: AoiLikelihoods.STATUS_LOW_CONFIDENCE,
              device.STATUS_LOST: AoiLikelihoods.STATUS_LOST,
              device.STATUS_INVALID_INPUT: AoiLikelihoods.STATUS_INVALID_INPUT}



# Fast construction (nodes.common.new_msg, as world.messages does for the scene)
_FAST = fields_settable(Time, Header, Vector3, GazeSample, AoiLikelihoods)


def gaze_sample_to_msg(s: device.GazeSampleData, frame_id="viewer") -> GazeSample:
    if _FAST:
        m, d = new_msg(GazeSample), new_msg(Vector3)
        m._header = fast_header(s.t, frame_id)
        d._x, d._y, d._z = s.direction
        m._direction = d
        m._azimuth, m._elevation, m._confidence = s.azimuth, s.elevation, s.confidence
        m._valid, m._status = s.valid, s.status
        return m
    m = GazeSample()
    m.header.stamp = sec_to_stamp(s.t)
    m.header.frame_id = frame_id
    m.direction.x, m.direction.y, m.direction.z = s.direction
    m.azimuth, m.elevation, m.confidence = s.azimuth, s.elevation, s.confidence
    m.valid, m.status = s.valid, s.status
    return m


def aoi_to_msg(t, scene, result=None, status=AoiLikelihoods.STATUS_VALID, sigma_deg=DEFAULT_SIGMA_DEG,
               frame_id="viewer") -> AoiLikelihoods:
    """AoiLikelihoods of one sample; without a result: invalid, zeros, the scene's AoI names if known."""
    if _FAST:
        m = new_msg(AoiLikelihoods)
        m._header = fast_header(t, frame_id)
        m._sigma_deg = float(sigma_deg)
        if scene is not None:
            m._names, m._object_names = list(scene.aoi_names), list(scene.aoi_object_names)
            m._kinds, m._indices = array.array("B", scene.aoi_kinds), array.array("I", scene.aoi_indices)
            n = len(scene.aoi_names)
        else:
            m._names, m._object_names, m._kinds, m._indices = [], [], array.array("B"), array.array("I")
            n = 0
        ok = result is not None and status == AoiLikelihoods.STATUS_VALID
        if ok:                       # [float(x) for x in ...] of float64 arrays: the same doubles
            m._likelihoods = array.array("d", np.asarray(result.likelihoods, np.float64).tobytes())
            m._visible_fraction = array.array("d", np.asarray(result.visible_fraction, np.float64).tobytes())
        else:
            m._likelihoods, m._visible_fraction = array.array("d", [0.0] * n), array.array("d", [0.0] * n)
        m._valid = ok
        m._status = status if (ok or status != AoiLikelihoods.STATUS_VALID) else AoiLikelihoods.STATUS_INVALID_INPUT
        return m
    m = AoiLikelihoods()
    m.header.stamp = sec_to_stamp(t)
    m.header.frame_id = frame_id
    m.sigma_deg = float(sigma_deg)
    if scene is not None:
        m.names, m.object_names = list(scene.aoi_names), list(scene.aoi_object_names)
        m.kinds, m.indices = list(scene.aoi_kinds), list(scene.aoi_indices)
    n = len(m.names)
    ok = result is not None and status == AoiLikelihoods.STATUS_VALID
    m.likelihoods = [float(x) for x in result.likelihoods] if ok else [0.0] * n
    m.visible_fraction = [float(x) for x in result.visible_fraction] if ok else [0.0] * n
    m.valid = ok
    m.status = status if (ok or status != AoiLikelihoods.STATUS_VALID) else AoiLikelihoods.STATUS_INVALID_INPUT
    return m


def eye_input_from_msg(m: OperatorEye) -> device.EyeInput:
    t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
    return device.EyeInput(t, (m.direction.x, m.direction.y, m.direction.z), m.eyes_open)
