"""The Pupil Core source against a fake Pupil Capture speaking the network API: Pupil Remote
(REP: 'SUB_PORT', 't') and the IPC backbone's PUB socket (multipart topic + msgpack)."""
import math
import socket
import threading
import time

import msgpack
import numpy as np
import pytest
import zmq

from gaze_intent_core.device import tracker as device
from gaze_intent_core.device.pupil import PupilError, PupilGazeSource, apply_transform, screen_transform

OFFSET = 1000.0          # the fake Capture's clock = ours + OFFSET


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class FakeCapture:
    """Pupil Remote on `remote_port` and a PUB backbone; its clock is time.monotonic() + offset."""

    def __init__(self, remote_port, offset=OFFSET):
        self.ctx = zmq.Context()
        self.offset = offset
        self.rep = self.ctx.socket(zmq.REP)
        self.rep.setsockopt(zmq.LINGER, 0)
        self.rep.bind("tcp://127.0.0.1:%d" % remote_port)
        self.pub = self.ctx.socket(zmq.PUB)
        self.pub.setsockopt(zmq.LINGER, 0)
        self.sub_port = self.pub.bind_to_random_port("tcp://127.0.0.1")
        self.datum = None             # what to publish: (topic, dict without timestamp)
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def now(self):
        return time.monotonic() + self.offset

    def _run(self):
        poller = zmq.Poller()
        poller.register(self.rep, zmq.POLLIN)
        while not self._stop:
            if poller.poll(5):
                req = self.rep.recv_string()
                self.rep.send_string(str(self.sub_port) if req == "SUB_PORT" else
                                     repr(self.now()) if req == "t" else "Unknown command.")
            if self.datum is not None:
                topic, d = self.datum
                d = dict(d)
                if "gaze_on_surfaces" in d:
                    d["gaze_on_surfaces"] = [dict(g, timestamp=self.now()) for g in d["gaze_on_surfaces"]]
                d["timestamp"] = self.now()
                self.pub.send_multipart([topic.encode(), msgpack.packb(d, use_bin_type=True)])

    def close(self):
        self._stop = True
        self._thread.join(timeout=5)
        self.rep.close(0)
        self.pub.close(0)
        self.ctx.term()


def _collect(src, pred, timeout_s=30.0):
    """Step the source (as the node's timer does) until pred(samples) or the deadline."""
    got = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not pred(got):
        got += src.step(time.monotonic())
        time.sleep(0.005)
    return got


def _valid(samples):
    return [s for s in samples if s.status == device.STATUS_VALID]


@pytest.fixture
def capture():
    port = _free_port()
    cap = FakeCapture(port)
    yield cap, port
    cap.close()


def test_gaze_is_mapped_to_the_screen_and_stamped_in_our_clock(capture):
    cap, port = capture
    # the screen seen by the world camera as a quadrilateral (seed 001's homography)
    corners = [[0.2, 0.1], [0.8, 0.15], [0.75, 0.9], [0.25, 0.85]]
    centre = apply_transform(np.linalg.inv(screen_transform(corners)), (0.5, 0.5))
    src = PupilGazeSource(port=port, topic="gaze.3d.", screen_corners=corners, hfov=1.0, aspect=16 / 9,
                          clock=time.monotonic)
    try:
        cap.datum = ("gaze.3d.01.", {"topic": "gaze.3d.01.", "norm_pos": list(centre), "confidence": 0.95})
        got = _valid(_collect(src, lambda g: len(_valid(g)) >= 5))
        assert len(got) >= 5
        s = got[-1]
        assert s.direction == pytest.approx((1.0, 0.0, 0.0), abs=1e-6)   # screen centre = line of sight
        # Pupil time 1000 s ahead: the stamp is in our clock (sent a few ms ago at most; loaded machine: 5 s)
        assert 0 <= time.monotonic() - s.t < 5.0
        # the screen's top-right corner: left is +y, so right is -y; up is +z
        top_right = corners[2]
        cap.datum = ("gaze.3d.01.", {"norm_pos": [top_right[0] - 1e-4, top_right[1] - 1e-4], "confidence": 0.9})
        got = _collect(src, lambda g: any(x.valid and x.direction[1] < -0.1 for x in g))
        d = [x for x in got if x.valid and x.direction[1] < -0.1][-1].direction
        assert d[1] == pytest.approx(-math.tan(0.5) / math.hypot(1, math.tan(0.5), math.tan(0.5) * 9 / 16), rel=1e-2)
        assert d[2] > 0
        # low confidence: invalid, no direction
        cap.datum = ("gaze.3d.01.", {"norm_pos": list(centre), "confidence": 0.3})
        got = _collect(src, lambda g: any(x.status == device.STATUS_LOW_CONFIDENCE for x in g))
        low = [x for x in got if x.status == device.STATUS_LOW_CONFIDENCE][-1]
        assert not low.valid and low.direction == (0.0, 0.0, 0.0) and low.confidence == pytest.approx(0.3)
    finally:
        src.close()


def test_surface_gaze_uses_surface_coordinates(capture):
    cap, port = capture
    src = PupilGazeSource(port=port, topic="surfaces.screen", hfov=1.0)
    try:
        cap.datum = ("surfaces.screen", {"name": "screen", "gaze_on_surfaces": [
            {"norm_pos": [0.5, 0.5], "confidence": 0.9, "on_surf": True},
            {"norm_pos": [1.4, 0.5], "confidence": 0.9, "on_surf": False}]})
        got = _collect(src, lambda g: len(g) >= 4)
        assert any(s.valid and s.direction == pytest.approx((1, 0, 0), abs=1e-9) for s in got)
        assert any(s.status == device.STATUS_LOST for s in got)      # off the screen: no gaze on it
    finally:
        src.close()


def test_a_dropped_connection_is_lost_then_resumes_with_the_new_clock():
    port = _free_port()
    cap = FakeCapture(port, offset=OFFSET)
    src = PupilGazeSource(port=port, lost_after_s=0.1, reconnect_s=0.2, timeout_s=0.5)
    try:
        cap.datum = ("gaze.3d.01.", {"norm_pos": [0.5, 0.5], "confidence": 0.9})
        assert _valid(_collect(src, lambda g: len(_valid(g)) >= 3))
        cap.close()                                 # Capture quits
        lost = _collect(src, lambda g: any(s.status == device.STATUS_LOST for s in g))
        assert any(s.status == device.STATUS_LOST for s in lost)
        assert not _valid(lost[-1:])
        cap = FakeCapture(port, offset=-5000.0)     # restarted: new SUB port, new clock
        cap.datum = ("gaze.3d.01.", {"norm_pos": [0.5, 0.5], "confidence": 0.9})
        got = _valid(_collect(src, lambda g: len(_valid(g)) >= 3))
        assert got, "no gaze after the restart"
        assert 0 <= time.monotonic() - got[-1].t < 5.0          # stamped with the new offset, in our clock
    finally:
        src.close()
        cap.close()


def test_a_missing_device_is_a_clear_error_not_a_hang():
    port = _free_port()
    with pytest.raises(PupilError) as exc:
        PupilGazeSource(port=port, timeout_s=0.3)
    text = str(exc.value)
    assert "did not answer 'SUB_PORT'" in text and "Pupil Capture" in text and "\n" not in text


def test_eye_tracker_node_publishes_pupil_gaze_and_refuses_a_missing_device(ros, capture):
    import rclpy  # noqa: F401
    from rclpy.parameter import Parameter

    from gaze_intent_msgs.msg import GazeSample
    from gaze_intent_nodes import qos
    from gaze_intent_nodes.nodes.eye_tracker import EyeTracker

    cap, port = capture
    cap.datum = ("gaze.3d.01.", {"norm_pos": [0.5, 0.5], "confidence": 0.9})
    over = [Parameter("source", value="pupil_core"), Parameter("pupil_port", value=port)]
    ros.add(EyeTracker(context=ros.context, parameter_overrides=over))
    got = []
    ros.node("listener").create_subscription(GazeSample, "/gaze/sample", got.append, qos.STREAM)
    assert ros.spin_until(lambda: any(m.valid for m in got), timeout_s=30.0)
    m = [m for m in got if m.valid][-1]
    assert (m.direction.x, m.direction.y, m.direction.z) == pytest.approx((1.0, 0.0, 0.0), abs=1e-6)
    assert abs(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec - time.time()) < 10.0   # system time, not Pupil's
    with pytest.raises(PupilError, match="did not answer 'SUB_PORT'"):
        EyeTracker(context=ros.context, parameter_overrides=[Parameter("source", value="pupil_core"),
                                                             Parameter("pupil_port", value=_free_port())])
