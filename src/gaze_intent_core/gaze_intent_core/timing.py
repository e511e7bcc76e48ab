"""Device sampling on a clock (ROS-free).

A device samples at its own rate whatever the host's scheduling does: when a
node's timer callback comes late (a busy core, a sim-time timer that fires at
most once per /clock tick), the samples whose times have passed are all taken,
each stamped with its own sample time. The fast generator uses the same class on
its stepped clock, so both paths produce the same sample times.
"""
from typing import List, Optional, Protocol


class Stamp(Protocol):
    """What stamp_to_sec reads: builtin_interfaces/Time or any object with these fields."""

    sec: int
    nanosec: int


def stamp_to_sec(stamp: Stamp) -> float:
    """A builtin_interfaces/Time (or anything with `sec` and `nanosec`) in seconds: the one
    conversion of the nodes, the fast generator and the dataset reader, so that all three read
    the same float from a stamp."""
    return stamp.sec + stamp.nanosec * 1e-9


class Periodic:
    """Sample times k / rate_hz (k = 0, 1, ...) from `t0`, handed out once each."""

    def __init__(self, rate_hz: float, t0: Optional[float] = None, max_catch_up: int = 1000):
        self.period = 1.0 / float(rate_hz)
        self.t0 = t0
        self.k = 0
        # after a longer stall skip ahead instead of bursting. 10 s at 100 Hz: a live node starved
        # for over a second on a loaded machine (1.1 s measured beside CPU hogs at a load average
        # of 30) must still produce every sample; 1000 is also a stream's queue (qos.STREAM)
        self.max_catch_up = max_catch_up

    def due(self, t: float) -> List[float]:
        """Sample times <= t not handed out yet."""
        if self.t0 is None:
            self.t0 = t
        out = []
        while self.t0 + self.k * self.period <= t + 1e-9:
            out.append(self.t0 + self.k * self.period)
            self.k += 1
        if len(out) > self.max_catch_up:
            out = out[-1:]
        return out

    def take(self, t: float) -> Optional[float]:
        """The next sample time <= t not handed out yet, or None: due() one at a time, for a caller
        that spreads a backlog over several callbacks. More than max_catch_up due: skips to the
        last of them."""
        if self.t0 is None:
            self.t0 = t
        if self.t0 + self.k * self.period > t + 1e-9:
            return None
        if self.t0 + (self.k + self.max_catch_up) * self.period <= t + 1e-9:
            last = max(self.k, int((t + 1e-9 - self.t0) / self.period))
            while self.t0 + (last + 1) * self.period <= t + 1e-9:
                last += 1
            while last > self.k and self.t0 + last * self.period > t + 1e-9:
                last -= 1
            self.k = last
        out = self.t0 + self.k * self.period
        self.k += 1
        return out
