"""Reference intent estimator for the benchmarks: what the paper did, with hmmlearn.

Fuchs & Belardinelli (2021, §4.1, §4.3) score, at every gaze sample, the last
window under every intention's GHMM with hmmlearn's ``score()`` and take the
best one above kappa. This node does exactly that, so bench/bench_e2e.py can
run it in the same harness as the product node
(gaze_intent_nodes.nodes.intent_estimator) and compare latencies.

Same topics, QoS and parameters as the product node (model_kind, model_file,
window_s, rate_hz, kappa; /gaze/aoi, /teleop/controller/joy, /world/scene in,
/intent/estimate out, stamped with the AoI sample's stamp). Same model file,
loaded with ``intent.models.load_model``; each GHMM's parameters are copied
into an ``hmmlearn.hmm.GaussianHMM``. Same feature builder, window rule
(last W = round(window_s x rate_hz) valid samples; invalid samples skipped),
grasp rule (latest trigger state stamped at or before the AoI sample) and
decision (``intent.decision.decide``) as the product, so only the scoring
differs: W rows per intent re-scored from scratch per sample (hmmlearn also
re-validates its parameters on every call, its issue #314).

hmmlearn is allowed in bench/ only; the product never imports it.

    python bench/reference_estimator.py --ros-args -p model_file:=/tmp/m/semantic.npz -p use_sim_time:=false
"""
import bisect
import collections
import logging
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / p) for p in ("gaze_intent_core", "gaze_intent_nodes", "teleop_sim_node", "gaze_intent_experiments")]

from hmmlearn import hmm as hl  # noqa: E402

from gaze_intent_core.intent.decision import NONE, decide  # noqa: E402
from gaze_intent_core.intent.features import MODEL_KINDS, AoiLayout, model_of_intent, window_length  # noqa: E402

logging.getLogger("hmmlearn").setLevel(logging.ERROR)


def to_hmmlearn(m):
    """hmmlearn GaussianHMM with the parameters of a gaze_intent_core.hmm.GaussianHMM."""
    h = hl.GaussianHMM(m.n_components, m.covariance_type, init_params="", params="")
    h.startprob_, h.transmat_, h.means_ = m.startprob_, m.transmat_, m.means_
    h.covars_ = m._covars_
    return h


class ReferenceEstimator:
    """`step` like intent.estimator.IntentEstimator, scoring with hmmlearn's score() per window."""

    def __init__(self, model, window_s=0.9, kappa=0.0, rate_hz=100.0):
        self.model = model
        self.window = window_length(window_s, rate_hz)
        self.window_s, self.kappa = float(window_s), float(kappa)
        self.hmms = {name: to_hmmlearn(h) for name, h in model.hmms.items()}
        self._joy_t, self._joy_p = [], []
        self._key = None

    def on_joy(self, t, pressed):
        k = bisect.bisect_right(self._joy_t, t)
        self._joy_t.insert(k, t)
        self._joy_p.insert(k, 1.0 if pressed else 0.0)
        if len(self._joy_t) > 4096:                    # keep the recent states only
            del self._joy_t[:2048], self._joy_p[:2048]

    def grasp_at(self, t):
        k = bisect.bisect_right(self._joy_t, t) - 1
        return self._joy_p[k] if k >= 0 else 0.0

    def step(self, t, names, kinds, indices, likelihoods, valid):
        """-> (intent names, log-likelihoods, probabilities, winner, confidence, window samples)."""
        key = (tuple(names), tuple(kinds), tuple(indices))
        if key != self._key:                           # a new scene: a new stream
            layout = AoiLayout.from_fields(names, kinds, indices)
            self.model.check_layout(layout)
            self._key, self.layout = key, layout
            self.intents = layout.intent_names()
            self._scorers = [self.hmms[model_of_intent(self.model.kind, i)] for i in self.intents]
            self._rows = collections.deque(maxlen=self.window)   # (channels, d) per valid sample
            self._ll = np.full(len(self.intents), -np.inf)
        if valid and len(likelihoods) == self.layout.width:
            feats = self.model.builder.build(np.asarray(likelihoods, dtype=float)[None, :],
                                             [self.grasp_at(t)], self.layout)
            self._rows.append(np.stack([feats[name][0] for name in self.intents]))
            X = np.stack(self._rows)                   # (n, channels, d)
            # the paper: every model, every window, from scratch
            self._ll = np.array([h.score(X[:, c]) for c, h in enumerate(self._scorers)])
        n = len(self._rows)
        winner, probs, conf = decide(self._ll, n, self.kappa)
        return list(self.intents), self._ll.copy(), probs, winner, conf, n


def _node_class():
    from rclpy.node import Node
    from sensor_msgs.msg import Joy

    from gaze_intent_msgs.msg import AoiLikelihoods, IntentEstimate, SceneState
    from gaze_intent_core.intent.models import load_model
    from gaze_intent_core.timing import stamp_to_sec
    from gaze_intent_nodes.common import serve_queued, take_pending
    from gaze_intent_nodes.nodes.intent_estimator import MAX_BATCH, auto_poll_period
    from gaze_intent_nodes.params import Param, declare_validated, one_of, positive
    from gaze_intent_nodes.qos import ESTIMATE_QOS, LATCHED, STREAM

    class ReferenceEstimatorNode(Node):
        def __init__(self):
            super().__init__("intent_estimator_reference")
            p = declare_validated(self, [
                Param("model_kind", "semantic", "naive | semantic", one_of(*MODEL_KINDS), read_only=True),
                Param("model_file", "models/semantic.npz", "model file written by intent.train",
                      lambda v: None if v else "must name a model file", read_only=True),
                Param("window_s", 0.9, "window in seconds", positive, read_only=True),
                Param("rate_hz", 100.0, "eye-tracker AoI rate in Hz", positive, read_only=True),
                Param("kappa", 0.0, "log-likelihood threshold", read_only=True),
                Param("poll_period_s", -1.0, "as the product node's", read_only=True),
            ])
            self.model = load_model(p["model_file"], expect_kind=p["model_kind"])
            self.core = ReferenceEstimator(self.model, p["window_s"], p["kappa"], p["rate_hz"])
            self.poll_s = auto_poll_period(p["poll_period_s"], p["rate_hz"])
            self.pub = self.create_publisher(IntentEstimate, "/intent/estimate", ESTIMATE_QOS)
            self._aoi_sub = self.create_subscription(AoiLikelihoods, "/gaze/aoi", self.on_aoi, STREAM)
            self._joy_sub = self.create_subscription(Joy, "/teleop/controller/joy", self.on_joy, STREAM)
            self.create_subscription(SceneState, "/world/scene", lambda _msg: None, LATCHED)
            self.get_logger().info("reference (hmmlearn score per window): model %s, W = %d"
                                   % (p["model_file"], self.core.window))

        def on_joy(self, msg):
            if len(msg.buttons) >= 1:
                self.core.on_joy(stamp_to_sec(msg.header.stamp), bool(msg.buttons[0]))

        def on_aoi(self, msg):
            # the same transport handling as the product node: a wake-up serves what is queued
            serve_queued(msg, self._aoi_sub, self._score, before=self._take_joys, limit=MAX_BATCH,
                         poll_s=self.poll_s, ok=self.context.ok)

        def _take_joys(self, _aoi):
            while (joy := take_pending(self._joy_sub)) is not None:
                self.on_joy(joy)

        def _score(self, msg):
            try:
                names, ll, probs, winner, conf, n = self.core.step(
                    stamp_to_sec(msg.header.stamp), msg.names, msg.kinds, msg.indices, msg.likelihoods, msg.valid)
            except ValueError as exc:
                self.get_logger().warn("/gaze/aoi: %s" % exc, throttle_duration_sec=2.0)
                return
            self.pub.publish(IntentEstimate(
                header=msg.header, intent_names=names, log_likelihoods=[float(v) for v in ll],
                probabilities=[float(v) for v in probs], winner=int(winner),
                winner_name=names[winner] if winner != NONE else "", confident=winner != NONE,
                confidence=float(conf), kappa=self.core.kappa, window_s=self.core.window_s,
                window_samples=int(n), model_kind=self.model.kind, model_id=self.model.model_id))

    return ReferenceEstimatorNode


def main(args=None):
    from gaze_intent_nodes.common import run_node
    return run_node(_node_class(), args)


if __name__ == "__main__":
    sys.exit(main())
