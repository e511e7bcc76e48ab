"""Gaze messages: GazeSample and AoiLikelihoods from the device model and the AoI analysis,
OperatorEye to the device model's input."""
import array

import numpy as np

from gaze_intent_msgs.msg import AoiLikelihoods, GazeSample, OperatorEye

from gaze_intent_core.aoi.analysis import DEFAULT_SIGMA_DEG
from gaze_intent_core.device import tracker as device
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.messages.build import constructor
from gaze_intent_nodes.messages.std import header, vector3

# GazeSample and AoiLikelihoods number INVALID_INPUT differently (4 vs 5)
AOI_STATUS = {device.STATUS_VALID: AoiLikelihoods.STATUS_VALID,
              device.STATUS_BLINK: AoiLikelihoods.STATUS_BLINK,
              device.STATUS_LOW_CONFIDENCE: AoiLikelihoods.STATUS_LOW_CONFIDENCE,
              device.STATUS_LOST: AoiLikelihoods.STATUS_LOST,
              device.STATUS_INVALID_INPUT: AoiLikelihoods.STATUS_INVALID_INPUT}


_gaze_sample = constructor(GazeSample)
_aoi = constructor(AoiLikelihoods)


def gaze_sample_to_msg(s: device.GazeSampleData, frame_id="viewer") -> GazeSample:
    """`GazeSample` of one tracker sample."""
    return _gaze_sample(header=header(s.t, frame_id), direction=vector3(s.direction),
                        azimuth=s.azimuth, elevation=s.elevation, confidence=s.confidence,
                        valid=s.valid, status=s.status)


def aoi_to_msg(t, scene, result=None, status=AoiLikelihoods.STATUS_VALID,
               sigma_deg=DEFAULT_SIGMA_DEG, frame_id="viewer") -> AoiLikelihoods:
    """`AoiLikelihoods` of one sample; without a result: invalid, zeros, the scene's AoI names
    if known."""
    if scene is not None:
        names, object_names = list(scene.aoi_names), list(scene.aoi_object_names)
        kinds, indices = array.array("B", scene.aoi_kinds), array.array("I", scene.aoi_indices)
    else:
        names, object_names, kinds, indices = [], [], array.array("B"), array.array("I")
    ok = result is not None and status == AoiLikelihoods.STATUS_VALID
    if ok:                           # [float(x) for x in ...] of float64 arrays: the same doubles
        lik = array.array("d", np.asarray(result.likelihoods, np.float64).tobytes())
        vis = array.array("d", np.asarray(result.visible_fraction, np.float64).tobytes())
    else:
        lik, vis = array.array("d", [0.0] * len(names)), array.array("d", [0.0] * len(names))
    return _aoi(header=header(t, frame_id), names=names, object_names=object_names, kinds=kinds,
                indices=indices,
                likelihoods=lik, visible_fraction=vis, valid=ok, sigma_deg=float(sigma_deg),
                status=status if (ok or status != AoiLikelihoods.STATUS_VALID)
                else AoiLikelihoods.STATUS_INVALID_INPUT)


def eye_input_from_msg(m: OperatorEye) -> device.EyeInput:
    t = stamp_to_sec(m.header.stamp)
    return device.EyeInput(t, (m.direction.x, m.direction.y, m.direction.z), m.eyes_open)
