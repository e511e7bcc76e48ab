"""The message-level estimator interface of `intent_estimator` (model_kind), ROS-free.

An estimator takes messages (rclpy's or rosbags' deserialised ones: only
fields are read, nothing is imported from ROS) and gives one estimate per
/gaze/aoi sample (`intent.estimator.Estimate`; the node turns it into the
IntentEstimate with the sample's header, `gaze_intent_nodes.messages.intent.estimate_to_msg`).
The node (nodes/intent_estimator.py) looks the model_kind up in its ESTIMATORS
registry, declares the common parameters plus the estimator's `extra_params`, builds it with
`from_params(p)` once at start-up (a bad model file raises ValueError naming
the file and the field: the node exits with code 2), subscribes every topic
of `inputs` with the type and QoS kind gaze_intent_nodes.bag.schema's TOPICS
give it (a latched one: only its latest message counts), and before it
scores an AoI sample passes on every input message already queued, so inputs
stamped at or before the sample are in whichever order the executor served the
subscriptions.

    class MessageEstimator(Protocol):
        kind: str                       # IntentEstimate.model_kind
        model_id: str
        inputs: tuple                   # the topics it reads besides /gaze/aoi (bag.schema TOPICS)
        extra_params: list              # gaze_intent_nodes.params.Param beyond the common ones
        last_error: str                 # after a refusal: one line for the node's throttled log
        last_fault: str                 # after a refusal: "<topic>: <reason>" for /diagnostics
        @classmethod
        def from_params(cls, p: dict) -> "MessageEstimator"
        def on_input(self, topic, msg, now) -> bool     # False: dropped (last_error / last_fault)
        def estimate(self, msg, now=None) -> Estimate   # the AoI sample's estimate;
                                        # input_status != 0: refused, no scores (see last_error)
        def describe(self) -> str                       # the start-up log line
"""
from typing import TYPE_CHECKING, Any, Optional, Protocol

if TYPE_CHECKING:
    from ..intent.estimator import Estimate


class MessageEstimator(Protocol):
    kind: str
    model_id: str
    inputs: tuple
    extra_params: list
    last_error: str
    last_fault: str

    @classmethod
    def from_params(cls, p: dict) -> "MessageEstimator": ...

    def on_input(self, topic: str, msg: Any, now: Optional[float]) -> bool: ...

    def estimate(self, msg: Any, now: Optional[float] = None) -> "Estimate": ...

    def describe(self) -> str: ...
