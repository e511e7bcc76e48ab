"""QoS profiles of the topic contract, one per kind of stream (users: docs/ARCHITECTURE.md).

- STREAM: sampled data that is recorded and scored (/gaze/*, /teleop/controller/*,
  /world/gripper/pose, /intent/estimate, /arbitration/*). Reliable with a queue of
  1 s at 1 kHz, so that nothing is dropped on loopback at device rates; keep-last
  bounds memory if a subscriber stalls for longer than that.
- LATCHED: state a late joiner needs at once and that is also recorded at its
  rate (/world/scene): reliable, transient-local, depth 100 (1 s at 100 Hz), so
  a slow subscriber such as the recorder does not lose samples; a late joiner
  gets the last second and keeps the newest.
- EVENTS: trial events (/world/trial): reliable, transient-local, a long history
  so a recorder started late still gets the whole session's events.
- CLOCK: /clock: reliable, 10 s of history at 100 Hz, so that the recorder keeps
  every sample through a stall (rclpy's TimeSource subscribes it best effort, depth
  1, which is compatible and needs only the newest).
- STATUS: /diagnostics (gaze_intent_nodes.diagnostics), 1 Hz per node: reliable, 100 s of history.
"""
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from .bag.schema import QOS_KINDS


def _profile(kind):
    depth, latched = QOS_KINDS[kind]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


STREAM_DEPTH = QOS_KINDS["stream"][0]
STREAM = _profile("stream")
LATCHED = _profile("latched")
EVENTS = _profile("events")
CLOCK = _profile("clock")
STATUS = _profile("status")
BY_KIND = {"stream": STREAM, "latched": LATCHED, "events": EVENTS, "clock": CLOCK,
           "status": STATUS}

# /intent/estimate: STREAM plus a 50 ms deadline and automatic liveliness with a 100 ms lease, so
# that a subscriber requesting the same (arbitration) learns within 50 ms that the stream stopped
# and at once that the estimator went away (nodes/intent_estimator.py); the recorder requests
# neither.
ESTIMATE_DEADLINE_S = 0.05
ESTIMATE_LEASE_S = 0.1
ESTIMATE_QOS = QoSProfile(history=STREAM.history, depth=STREAM.depth,
                          reliability=STREAM.reliability, durability=STREAM.durability,
                          deadline=Duration(seconds=ESTIMATE_DEADLINE_S),
                          liveliness=LivelinessPolicy.AUTOMATIC,
                          liveliness_lease_duration=Duration(seconds=ESTIMATE_LEASE_S))
