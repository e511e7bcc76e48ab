"""Node `intent_estimator`: intention estimates from gaze (paper §4; seed 001's LSTM heat map).

Publishes /intent/estimate (IntentEstimate) for every /gaze/aoi sample
(AoiLikelihoods), stamped with that sample's stamp. It never subscribes
/world/trial (ground truth). model_kind picks the estimator from ESTIMATORS
(the interface: gaze_intent_core.learned.api): naive | semantic, the GHMMs
(inputs /teleop/controller/joy: Joy, buttons[0] = trigger = grasp state, and
/world/scene, latched), and lstm, the heat map (learned.heatmap_estimator:
/gaze/sample, /teleop/controller/pose and /joy, /world/gripper/pose,
/world/scene). Before an AoI sample is scored every input message already
queued is passed on, so the estimate of a sample sees the inputs stamped
before it whichever subscription the executor served first.

Parameters (config/intent_estimator.yaml): model_kind (naive | semantic | lstm),
model_file, window_s, rate_hz, kappa (lstm: the heat-map mass threshold). The window is the last
W = round(window_s x rate_hz) valid AoI samples (invalid ones are skipped and
not counted; fewer before W have arrived), rate_hz the eye-tracker rate
(config/eye_tracker.yaml, 100 Hz); see gaze_intent_core.intent.features.
A missing or bad model file, a model of the other
kind, or a scene the model cannot score (naive with n, m != 3) is refused with
a clear error (run_node: exit code 2). The core is
gaze_intent_core.intent.estimator; `EstimatorCore` (gaze_intent_nodes.estimation) is its
message-level adapter
(Joy / AoiLikelihoods in, IntentEstimate out) shared by this node and the fast
in-process loop (datagen.loop), so both run one code path.

QoS of /intent/estimate (ESTIMATE_QOS): STREAM plus a 50 ms deadline and
automatic liveliness with a 100 ms lease. The estimator publishes at the AoI
rate (100 Hz), so a subscriber that requests the same deadline (arbitration)
is told within 50 ms when the stream stops, and at once when the publisher
goes away, and can fall back to teleoperation. Subscribers that request
nothing (the recorder) stay compatible.

Bad input (intent.estimator, Input checks): a refused AoI sample (likelihoods
not one per AoI, out of [0, 1] or not finite, a layout the model cannot score,
a stamp more than STAMP_AHEAD_S ahead of the node's clock) still gets an
estimate, with input_status saying what was wrong and no scores, so a consumer
learns at once that the input is bad instead of missing the deadline 50 ms
later, and the recording shows it; a Joy message with no buttons[0] or a stamp
ahead of the clock is dropped. Each is logged (throttled, one line naming what
was wrong) and counted on /diagnostics (NodeDiagnostics.count, topic/reason -> count).
"""
import math

from rclpy.node import Node

from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate
from gaze_intent_core.intent.estimator import INPUT_OK
from gaze_intent_core.timing import stamp_to_sec
from gaze_intent_nodes.common import clock_s, run_node, serve_queued, take_pending
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.estimation import EstimatorCore
from gaze_intent_nodes.messages.intent import estimate_to_msg
from gaze_intent_nodes.params import Param, declare_validated, finite, in_range, one_of
from gaze_intent_nodes.qos import BY_KIND, ESTIMATE_QOS, STREAM
from gaze_intent_nodes.bag.schema import (CONTROLLER_JOY, GAZE_AOI, INTENT_ESTIMATE, TOPIC_BY_NAME,
                                          msg_class)


MAX_BATCH = 1000          # AoI samples per wake-up at most
JOY_POLL_S = 0.005        # AoI stream time between takes of the queued Joy states


def auto_poll_period(poll_period_s, rate_hz):
    """The callback's polling period (nodes.common.serve_queued): as given if >= 0, else
    0.8 of the sample period at 300 Hz and above (the executor's ~0.3 ms wake-up per
    message would fill a core at 1 kHz) and 0 (one wake-up per sample) below."""
    if poll_period_s >= 0:
        return float(poll_period_s)
    return 0.8 / rate_hz if rate_hz >= 300.0 else 0.0


def _lazy(module, name):
    """The estimator class `name` of `module`, imported when the node asks for it (torch only
    then)."""
    def load():
        import importlib

        return getattr(importlib.import_module(module), name)
    return load


# model_kind -> the learned.api MessageEstimator class (a loader: imported only for the kind
# chosen)
ESTIMATORS = {
    "naive": lambda: EstimatorCore,
    "semantic": lambda: EstimatorCore,
    "lstm": _lazy("gaze_intent_core.learned.heatmap_estimator", "LstmEstimator"),
    "fused": _lazy("gaze_intent_nodes.fusion_estimator", "FusedEstimator"),
}


class IntentEstimatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("intent_estimator", **kwargs)
        p = declare_validated(self, [
            Param("model_kind", "semantic", " | ".join(ESTIMATORS), one_of(*ESTIMATORS),
                  read_only=True),
            Param("model_file", "models/semantic.npz", "model file written by intent.train "
                                                       "(GHMMs) or "
                  "intent.train_heatmap (lstm)", lambda v: None if v else "must name a model file",
                  read_only=True),
            Param("window_s", 0.9, "window Δt in seconds (§4.2): W = round(window_s × rate_hz) "
                                   "valid samples",
                  in_range(0.01, 60.0), read_only=True),
            Param("rate_hz", 100.0, "eye-tracker AoI rate in Hz (config/eye_tracker.yaml rate_hz)",
                  in_range(1.0, 2000.0), read_only=True),
            # κ may be negative (log-likelihoods of densities have no sign); not given (the NaN
            # default): the κ the model file was calibrated with
            Param("kappa", float("nan"), "log-likelihood threshold κ (§4.1; lstm: heat-map mass "
                                         "threshold); not "
                  "given: the model file's calibrated κ (metadata kappa, intent.train)", finite,
                  read_only=True),
            Param("poll_period_s", -1.0, "wait for the next AoI sample in the callback, polling "
                                         "at this period, "
                  "instead of one executor wake-up per sample (0: never; < 0: auto, 0.8 of the "
                  "sample period "
                  "from rate_hz 300 Hz up)",
                  lambda v: None if math.isfinite(v) and v <= 0.01 else
                  "must be finite and at most 0.01 s (0: off, < 0: auto), got %r" % (v,),
                  read_only=True),
        ], last=False)
        # the estimator's own parameters exist only once model_kind is known: overrides that
        # neither
        # set declares are refused by this second declaration
        cls = ESTIMATORS[p["model_kind"]]()
        p.update(declare_validated(self, cls.extra_params))
        # raises ValueError on a bad model file (run_node: exit code 2)
        self.core = cls.from_params(p)
        # the GHMM: the κ it resolved (the model file's if not given)
        if hasattr(self.core, "core"):
            p["kappa"] = self.core.core.kappa
        self.poll_s = auto_poll_period(p["poll_period_s"], p["rate_hz"])
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub = self.create_publisher(IntentEstimate, INTENT_ESTIMATE, ESTIMATE_QOS)
        self._aoi_sub = self.diag.subscribe(AoiLikelihoods, GAZE_AOI, self.on_aoi, STREAM)
        # streamed inputs are taken before each AoI sample (_take_inputs); the executor's callback
        # only
        # serves what arrives while no AoI sample comes. Of a latched input (the scene, 100 Hz)
        # only the
        # latest matters: the queue is drained there too, so a busy estimator does not overflow it.
        # Each input's type and QoS kind are bag.schema's (TOPICS).
        self._input_subs, self._latched_subs = [], []
        for topic in self.core.inputs:
            spec = TOPIC_BY_NAME[topic]
            sub = self.diag.subscribe(msg_class(spec.msgtype), topic,
                                      lambda m, t=topic: self.on_input(t, m), BY_KIND[spec.qos])
            (self._latched_subs if spec.qos == "latched" else self._input_subs).append((topic,
                                                                                        sub))
        self._joy_sub = dict(self._input_subs).get(CONTROLLER_JOY)
        self._out = IntentEstimate(check_fields=False)
        self._polled = -1e9
        self.get_logger().info(self.core.describe())

    def _fault(self):
        self.diag.count(self.core.last_fault)
        self.get_logger().warn(self.core.last_error, throttle_duration_sec=2.0)

    def on_input(self, topic, msg):
        if not self.core.on_input(topic, msg, clock_s(self)):
            self._fault()

    def on_joy(self, msg):
        self.on_input(CONTROLLER_JOY, msg)

    def on_aoi(self, msg):
        """Score `msg`, then every AoI sample already queued behind it (one wake-up per burst).

        Input messages already queued are taken first each time, so a sample's
        inputs (the grasp state read GRASP_LAG_S before its stamp, the gaze and
        pose samples at its stamp) are there whichever subscription the
        executor served first.
        """
        serve_queued(msg, self._aoi_sub, self._score, before=self._take_inputs, limit=MAX_BATCH,
                     poll_s=self.poll_s, ok=self.context.ok)

    def _take_inputs(self, aoi):
        # The GHMM reads only Joy, whose state matters GRASP_LAG_S (50 ms) after its stamp and
        # which
        # arrives some 30 ms before that: looking whenever the AoI stream has advanced JOY_POLL_S
        # (stream
        # time, so bursts are handled too) is enough, and spares a take per AoI sample at 1 kHz. An
        # estimator that reads streams at the sample's own stamp (gaze, poses) takes them every
        # sample.
        t = stamp_to_sec(aoi.header.stamp)
        if self._input_subs == [(CONTROLLER_JOY,
                                 self._joy_sub)] and abs(t - self._polled) < JOY_POLL_S:
            return
        self._polled = t
        for topic, sub in self._input_subs:
            while (m := take_pending(sub)) is not None:
                self.on_input(topic, m)
        for topic, sub in self._latched_subs:
            last = None
            while (m := take_pending(sub)) is not None:
                last = m
            if last is not None:
                self.on_input(topic, last)

    def _score(self, msg):
        est = self.core.estimate(msg, clock_s(self))
        if est.input_status != INPUT_OK:
            self._fault()
        self.pub.publish(estimate_to_msg(est, msg.header, self._out))


def main(args=None):
    return run_node(IntentEstimatorNode, args)
