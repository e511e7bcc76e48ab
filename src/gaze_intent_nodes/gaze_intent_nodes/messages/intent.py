"""IntentEstimate from the estimator core's Estimate."""
import array

import numpy as np

from gaze_intent_msgs.msg import IntentEstimate


def estimate_to_msg(est, header, out=None):
    """Estimate (intent.estimator) -> IntentEstimate with the AoI sample's header.

    Every field is built here with its exact type (float64 arrays as
    array.array('d')), so the generated class's per-element checks are skipped
    (check_fields=False: they cost more than the HMM update at 1 kHz). `out`,
    if given, is filled instead of a new message (the node publishes one
    message object again and again: publish serialises it at once).
    """
    if out is None:
        out = IntentEstimate(check_fields=False)
    out.header = header
    out.intent_names = list(est.intent_names)
    out.log_likelihoods = array.array("d", np.asarray(est.log_likelihoods, dtype=float).tobytes())
    out.probabilities = array.array("d", np.asarray(est.probabilities, dtype=float).tobytes())
    out.winner = int(est.winner)
    out.winner_name = str(est.winner_name)
    out.confident = est.winner != IntentEstimate.NONE
    out.confidence = float(est.confidence)
    out.kappa = float(est.kappa)
    out.window_s = float(est.window_s)
    out.window_samples = int(est.window_samples)
    out.model_kind = str(est.model_kind)
    out.model_id = str(est.model_id)
    out.input_status = int(est.input_status)
    return out
