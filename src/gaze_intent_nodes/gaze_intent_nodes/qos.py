"""QoS profiles of the topic contract, one per kind of stream (ARCHITECTURE.md).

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
- CLOCK: /clock, as rclpy's TimeSource subscribes it (best effort is compatible
  with our reliable publisher).
"""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

STREAM_DEPTH = 1000

STREAM = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

EVENTS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

CLOCK = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
