"""Gaze from a Pupil Core through Pupil Capture's network API (ROS-free).

Pupil Remote (a ZeroMQ REP socket, port 50020 by default) answers 'SUB_PORT'
with the port of the IPC backbone's PUB socket and 't' with the current Pupil
time. We subscribe `topic` there ('gaze.3d.' for gaze in the world camera, or
'surfaces.<name>' for gaze on a marker-tracked surface, i.e. the screen);
every message is a multipart [topic, msgpack payload]. A gaze datum carries
norm_pos (x, y in [0, 1], origin bottom left), confidence and timestamp (Pupil
time); a surface datum carries gaze_on_surfaces, a list of such data in the
surface's own normalised coordinates, with on_surf.

Mapping to our gaze (aoi.device.GazeSampleData): world-camera norm_pos is
taken to the screen's normalised coordinates by the perspective transform of
the screen's four corners as seen by the world camera (`screen_corners`,
cv2.getPerspectiveTransform, as seed 001 does); surface coordinates are the
screen's already. A screen point is a direction of the viewer camera that
drew the screen (viewer frame: +x forward, +y left, +z up; horizontal field of
view = the scene's viewer_hfov, `set_view`), so the AoI analysis is the same
as for the simulated tracker. Confidence below min_confidence is
STATUS_LOW_CONFIDENCE; a gaze off the screen is STATUS_LOST.

Time: Pupil time has its own epoch. `sync()` asks 't' and takes the offset to
our clock at the middle of the round trip, so a sample is stamped with
timestamp - offset in our clock. No data for `lost_after_s` gives LOST samples
and, every `reconnect_s`, a new SUB_PORT request and a new clock sync (a
restarted Capture has a new port and a new clock). Every request has a bounded
timeout: a missing device is a PupilError at start-up, never a hang.
"""
import math
import time
from typing import Any, Callable, List, Optional, Sequence, Tuple

import msgpack
import numpy as np
import zmq

from gaze_intent_core.device.tracker import (STATUS_LOST, STATUS_LOW_CONFIDENCE, STATUS_VALID,
                                             GazeSampleData)

REQUEST_TIMEOUT_S = 2.0
MAX_PER_STEP = 1000


class PupilError(OSError):
    """Pupil Capture cannot be reached or answers nonsense; the message says which."""


def screen_transform(screen_corners: Optional[Sequence[Sequence[float]]]) -> np.ndarray:
    """3x3 homography from world-camera norm_pos to screen coordinates (0..1, origin bottom left).

    screen_corners: the screen's bottom-left, bottom-right, top-right, top-left
    corners in world-camera norm_pos."""
    import cv2

    src = np.asarray(screen_corners, np.float32).reshape(4, 2)
    dst = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    return cv2.getPerspectiveTransform(src, dst)


def apply_transform(H: np.ndarray, xy: Sequence[float]) -> Tuple[float, float]:
    p = H @ np.array([xy[0], xy[1], 1.0])
    return p[0] / p[2], p[1] / p[2]


def screen_to_direction(sx: float, sy: float, hfov: float, aspect: float) -> np.ndarray:
    """Unit viewer-frame direction of screen point (sx, sy) (0..1, origin bottom left)
    for a pinhole viewer camera of horizontal field of view hfov and width/height aspect."""
    tx = math.tan(0.5 * hfov)
    d = np.array([1.0, -(2.0 * sx - 1.0) * tx, (2.0 * sy - 1.0) * tx / aspect])
    return d / np.linalg.norm(d)


class PupilRemote:
    """The REQ side: SUB_PORT and time sync, each request bounded by `timeout_s`."""

    def __init__(self, ctx: "zmq.Context", host: str = "127.0.0.1", port: int = 50020,
                 timeout_s: float = REQUEST_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic):
        self.ctx, self.host, self.port = ctx, host, int(port)
        self.timeout_s, self.clock = timeout_s, clock
        self.sock = None

    def _request(self, text):
        # a REQ socket that missed a reply is stuck in its state machine: a new one per failure
        if self.sock is None:
            self.sock = self.ctx.socket(zmq.REQ)
            self.sock.setsockopt(zmq.LINGER, 0)
            self.sock.setsockopt(zmq.RCVTIMEO, int(self.timeout_s * 1000))
            self.sock.setsockopt(zmq.SNDTIMEO, int(self.timeout_s * 1000))
            self.sock.connect("tcp://%s:%d" % (self.host, self.port))
        try:
            self.sock.send_string(text)
            return self.sock.recv_string()
        except zmq.Again:
            self.close()
            raise PupilError("Pupil Remote at %s:%d did not answer %r within %.1f s (is Pupil "
                             "Capture running with Pupil Remote on?)"
                             % (self.host, self.port, text, self.timeout_s)) from None

    def sub_port(self) -> int:
        reply = self._request("SUB_PORT")
        if not reply.isdigit():
            raise PupilError("Pupil Remote at %s:%d answered SUB_PORT with %r"
                             % (self.host, self.port, reply))
        return int(reply)

    def clock_offset(self) -> float:
        """Pupil time minus our clock (seconds), at the middle of a 't' round trip."""
        t0 = self.clock()
        reply = self._request("t")
        t1 = self.clock()
        try:
            pupil_t = float(reply)
        except ValueError:
            raise PupilError("Pupil Remote at %s:%d answered 't' with %r"
                             % (self.host, self.port, reply)) from None
        return pupil_t - 0.5 * (t0 + t1)

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close(0)
            self.sock = None


class PupilGazeSource:
    """step(t) -> [GazeSampleData] of the gaze data received since the last step."""

    def __init__(self, host: str = "127.0.0.1", port: int = 50020, topic: str = "gaze.3d.",
                 screen_corners: Optional[Sequence[Sequence[float]]] = None,
                 min_confidence: float = 0.6, hfov: float = math.radians(60.0),
                 aspect: float = 16 / 9, lost_after_s: float = 0.1, reconnect_s: float = 1.0,
                 timeout_s: float = REQUEST_TIMEOUT_S,
                 clock: Callable[[], float] = time.monotonic):
        if not (topic.startswith("gaze.") or topic.startswith("surfaces.")):
            raise ValueError("pupil topic must start with 'gaze.' or 'surfaces.', got %r" % topic)
        self.topic = topic
        self.surface = topic.startswith("surfaces.")
        corners = screen_corners if screen_corners is not None else [[0, 0], [1, 0], [1, 1],
                                                                     [0, 1]]
        self.H = screen_transform(corners)
        self.min_confidence = float(min_confidence)
        self.hfov, self.aspect = float(hfov), float(aspect)
        self.lost_after_s, self.reconnect_s = float(lost_after_s), float(reconnect_s)
        self.clock = clock
        self.ctx = zmq.Context()
        self.remote = PupilRemote(self.ctx, host, port, timeout_s, clock)
        self.sub = None
        self.last_data = None           # our clock time of the last datum received
        self.last_connect = None
        try:
            self.connect()              # raises PupilError when the device is not there
        except PupilError:
            self.close()
            raise

    def connect(self) -> None:
        port = self.remote.sub_port()
        self.offset = self.remote.clock_offset()
        if self.sub is not None:
            self.sub.close(0)
        self.sub = self.ctx.socket(zmq.SUB)
        self.sub.setsockopt(zmq.LINGER, 0)
        self.sub.connect("tcp://%s:%d" % (self.remote.host, port))
        self.sub.subscribe(self.topic)
        self.last_connect = self.clock()

    def set_view(self, hfov: float) -> None:
        """The viewer camera's horizontal field of view (SceneState.viewer_hfov)."""
        if hfov > 0 and math.isfinite(hfov):
            self.hfov = float(hfov)

    def push(self, _eye_msg: Any) -> None:
        """The simulated operator's eyes are not this source's input."""

    def _sample(self, pupil_t, norm_pos, confidence, on_screen=True):
        t = float(pupil_t) - self.offset
        conf = float(confidence)
        if not (math.isfinite(conf) and conf >= self.min_confidence):
            return GazeSampleData(t, (0.0, 0.0, 0.0), 0.0, 0.0,
                                  conf if math.isfinite(conf) else 0.0,
                                  STATUS_LOW_CONFIDENCE)
        sx, sy = norm_pos if self.surface else apply_transform(self.H, norm_pos)
        if not (on_screen and math.isfinite(sx) and math.isfinite(sy) and 0 <= sx <= 1
                and 0 <= sy <= 1):
            return GazeSampleData(t, (0.0, 0.0, 0.0), 0.0, 0.0, conf, STATUS_LOST)
        d = screen_to_direction(sx, sy, self.hfov, self.aspect)
        return GazeSampleData(t, tuple(float(c) for c in d), math.atan2(d[1], d[0]),
                              math.asin(d[2]), conf,
                              STATUS_VALID)

    def decode(self, payload: bytes) -> List[GazeSampleData]:
        """[GazeSampleData] of one msgpack payload (a gaze datum or a surface datum)."""
        m = msgpack.unpackb(payload, raw=False)
        if self.surface:
            return [self._sample(g["timestamp"], g["norm_pos"], g["confidence"],
                                 bool(g.get("on_surf", True)))
                    for g in m.get("gaze_on_surfaces", [])]
        return [self._sample(m["timestamp"], m["norm_pos"], m["confidence"])]

    def step(self, t: float) -> List[GazeSampleData]:
        out = []
        now = self.clock()
        while len(out) < MAX_PER_STEP:
            try:
                frames = self.sub.recv_multipart(flags=zmq.NOBLOCK)
            except zmq.Again:
                break
            try:
                out += self.decode(frames[1])
            except (IndexError, KeyError, TypeError, ValueError, msgpack.UnpackException):
                continue        # a malformed datum is skipped, never turned into a sample
            self.last_data = now
        if out:
            return out
        since = now - (self.last_data if self.last_data is not None else self.last_connect)
        if since < self.lost_after_s:
            return []
        if now - self.last_connect >= self.reconnect_s:
            try:
                self.connect()   # Capture restarted: maybe a new SUB port, surely a new clock
            except PupilError:
                self.last_connect = now
        return [GazeSampleData(t, (0.0, 0.0, 0.0), 0.0, 0.0, 0.0, STATUS_LOST)]

    def close(self) -> None:
        """Close the sockets and the ZeroMQ context (an open socket would block the process's
        exit)."""
        self.remote.close()
        self.sub = None
        self.ctx.destroy(linger=0)
