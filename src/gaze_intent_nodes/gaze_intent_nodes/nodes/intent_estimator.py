"""Node `intent_estimator`: GHMM intention estimates from gaze (paper §4).

Subscribes /gaze/aoi (AoiLikelihoods), /teleop/controller/joy (Joy,
buttons[0] = trigger = grasp state) and /world/scene (SceneState, latched);
publishes /intent/estimate (IntentEstimate) for every AoI sample, stamped with
that sample's stamp. It never subscribes /world/trial (ground truth).

Parameters (config/intent_estimator.yaml): model_kind (naive | semantic),
model_file, window_s, rate_hz, kappa. The window is the last
W = round(window_s x rate_hz) valid AoI samples (invalid ones are skipped and
not counted; fewer before W have arrived), rate_hz the eye-tracker rate
(config/eye_tracker.yaml, 100 Hz); see gaze_intent_core.intent.features.
A missing or bad model file, a model of the other
kind, or a scene the model cannot score (naive with n, m != 3) is refused with
a clear error (run_node: exit code 2). The core is
gaze_intent_core.intent.estimator; `EstimatorCore` is its message-level adapter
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
from sensor_msgs.msg import Joy

from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate, SceneState
from gaze_intent_core.intent.estimator import INPUT_OK
from gaze_intent_core.intent.features import KIND_PICKABLE, KIND_PLACE_TARGET, MODEL_KINDS
from gaze_intent_core.intent.models import load_model
from gaze_intent_nodes.common import clock_s, run_node, serve_queued, stamp_to_sec, take_pending
from gaze_intent_nodes.diagnostics import NodeDiagnostics
from gaze_intent_nodes.estimation import EstimatorCore
from gaze_intent_nodes.params import Param, declare_validated, finite, in_range, one_of
from gaze_intent_nodes.qos import ESTIMATE_QOS, LATCHED, STREAM

MAX_BATCH = 1000          # AoI samples per wake-up at most
JOY_POLL_S = 0.005        # AoI stream time between takes of the queued Joy states


def auto_poll_period(poll_period_s, rate_hz):
    """The callback's polling period (nodes.common.serve_queued): as given if >= 0, else
    0.8 of the sample period at 300 Hz and above (the executor's ~0.3 ms wake-up per
    message would fill a core at 1 kHz) and 0 (one wake-up per sample) below."""
    if poll_period_s >= 0:
        return float(poll_period_s)
    return 0.8 / rate_hz if rate_hz >= 300.0 else 0.0


class IntentEstimatorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("intent_estimator", **kwargs)
        p = declare_validated(self, [
            Param("model_kind", "semantic", "naive | semantic", one_of(*MODEL_KINDS), read_only=True),
            Param("model_file", "models/semantic.npz", "model file written by intent.train",
                  lambda v: None if v else "must name a model file", read_only=True),
            Param("window_s", 0.9, "window Δt in seconds (§4.2): W = round(window_s × rate_hz) valid samples",
                  in_range(0.01, 60.0), read_only=True),
            Param("rate_hz", 100.0, "eye-tracker AoI rate in Hz (config/eye_tracker.yaml rate_hz)",
                  in_range(1.0, 2000.0), read_only=True),
            # κ may be negative (log-likelihoods of densities have no sign); not given (the NaN
            # default): the κ the model file was calibrated with
            Param("kappa", float("nan"), "log-likelihood threshold κ (§4.1); not given: the model file's "
                  "calibrated κ (metadata kappa, intent.train)", finite, read_only=True),
            Param("poll_period_s", -1.0, "wait for the next AoI sample in the callback, polling at this period, "
                  "instead of one executor wake-up per sample (0: never; < 0: auto, 0.8 of the sample period "
                  "from rate_hz 300 Hz up)",
                  lambda v: None if math.isfinite(v) and v <= 0.01 else
                  "must be finite and at most 0.01 s (0: off, < 0: auto), got %r" % (v,),
                  read_only=True),
        ])
        model = load_model(p["model_file"], expect_kind=p["model_kind"])   # raises ValueError on a bad file
        self.core = EstimatorCore(model, window_s=p["window_s"], kappa=p["kappa"], rate_hz=p["rate_hz"])
        p["kappa"] = self.core.core.kappa
        self.poll_s = auto_poll_period(p["poll_period_s"], p["rate_hz"])
        self.diag = NodeDiagnostics(self)   # /diagnostics: losses per subscription, counters
        self.pub = self.create_publisher(IntentEstimate, "/intent/estimate", ESTIMATE_QOS)
        self._aoi_sub = self.diag.subscribe(AoiLikelihoods, "/gaze/aoi", self.on_aoi, STREAM)
        self._joy_sub = self.diag.subscribe(Joy, "/teleop/controller/joy", self.on_joy, STREAM)
        self.diag.subscribe(SceneState, "/world/scene", self.on_scene, LATCHED)
        self._scene_shape = None
        self._out = IntentEstimate(check_fields=False)
        self._joy_polled = -1e9
        self.get_logger().info("model %s (%s, %d HMMs), window %.2f s = last %d valid samples at %g Hz, kappa %g"
                               % (model.model_id, model.name, len(model.hmms), p["window_s"],
                                  self.core.core.window, p["rate_hz"], p["kappa"]))

    def _fault(self):
        self.diag.count(self.core.last_fault)
        self.get_logger().warn(self.core.last_error, throttle_duration_sec=2.0)

    def on_joy(self, msg):
        if not self.core.on_joy(msg, clock_s(self)):
            self._fault()

    def on_scene(self, msg):
        # the scene tells early whether the model can serve it (the AoI layout decides per sample)
        shape = (sum(o.kind == KIND_PICKABLE for o in msg.objects), sum(o.kind == KIND_PLACE_TARGET for o in msg.objects))
        if shape != self._scene_shape:
            self._scene_shape = shape
            if self.core.model.kind == "naive" and shape != (3, 3):
                self.get_logger().error("scene %s has %d pickables and %d place targets: the naive model "
                                        "serves 3 and 3 only (use model_kind semantic)" % (msg.scene_name, *shape))

    def on_aoi(self, msg):
        """Score `msg`, then every AoI sample already queued behind it (one wake-up per burst).

        Joy messages already queued are taken first each time, so a sample's
        grasp state (read GRASP_LAG_S before its stamp) is there whichever
        subscription the executor served first.
        """
        serve_queued(msg, self._aoi_sub, self._score, before=self._take_joys, limit=MAX_BATCH,
                     poll_s=self.poll_s, ok=self.context.ok)

    def _take_joys(self, aoi):
        # A Joy state matters GRASP_LAG_S (50 ms) after its stamp and arrives some 30 ms before
        # that: looking whenever the AoI stream has advanced JOY_POLL_S (stream time, so bursts
        # are handled too) is enough, and spares a take per AoI sample at 1 kHz.
        t = stamp_to_sec(aoi.header.stamp)
        if abs(t - self._joy_polled) < JOY_POLL_S:
            return
        self._joy_polled = t
        while (joy := take_pending(self._joy_sub)) is not None:
            self.on_joy(joy)

    def _score(self, msg):
        out = self.core.on_aoi(msg, self._out, clock_s(self))
        if out.input_status != INPUT_OK:
            self._fault()
        self.pub.publish(out)


def main(args=None):
    return run_node(IntentEstimatorNode, args)
